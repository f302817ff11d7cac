"""System description, master algorithms, SSP export/import, results."""
