"""A scenario named on the command line (a file or an embedded name) as a :class:`System`.

Its own module because it reads both formats: :mod:`~cosimshaft.cosim.ssp` builds on
:mod:`~cosimshaft.cosim.system`, so the one function that chooses between them sits above
both (no import cycle).
"""
from __future__ import annotations

from pathlib import Path

from .ssp import read_ssp
from .system import DATA, DEFAULT_SCENARIO, System


def load_system(scenario: str | Path | None) -> System:
    """The system of a scenario named on the command line.

    Parameters
    ----------
    scenario : str or Path or None
        A scenario file (``.toml``, or ``.ssp``: an SSP archive, whose FMUs are unpacked
        and become the system's :attr:`System.fmu_dir`), the name of an embedded scenario
        (``default``, ``rigid``, ``mc``, …: ``DATA/<name>.toml``, used when no such file
        exists), or None for :data:`DEFAULT_SCENARIO`.

    Returns
    -------
    System
        The system, validated.

    Raises
    ------
    ScenarioError
        The file cannot be read or is not a valid scenario (for an SSP archive its
        subclass :class:`~cosimshaft.cosim.ssp.SSPError`).
    """
    path = Path(scenario) if scenario else DEFAULT_SCENARIO
    if path.suffix == ".ssp":
        return read_ssp(path)
    if not path.exists() and (DATA / f"{path.name}.toml").exists():
        path = DATA / f"{path.name}.toml"   # embedded scenario by name
    return System.from_toml(path)
