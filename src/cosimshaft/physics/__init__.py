"""Pure numerics (SI units throughout), no FMI: every FMU adapter in ``fmus/`` is a
thin shell over a module in this package."""
