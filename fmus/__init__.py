"""The FMU definitions of cosimshaft, one folder per FMU: a pythonfmu script
``<name>/<name>_fmu.py`` (with optional build-time ``resources.py``) or a native model
definition ``<name>/model.py``. Installed as the package ``cosimshaft.fmu_definitions``
(pyproject maps this folder there), so ``cosimshaft build`` works from a wheel as from
a checkout."""
from pathlib import Path

#: the folder of the definitions, wherever the package was installed
SOURCES = Path(__file__).resolve().parent
