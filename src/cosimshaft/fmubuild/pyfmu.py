"""Package a pythonfmu slave script (from ``fmus/``) into an FMU.

The FMU carries the ``cosimshaft`` package in its resources, so the physics it wraps
travels with it (the host still needs a Python with numpy/scipy/casadi).
"""
from __future__ import annotations

from pathlib import Path

import cosimshaft

PACKAGE_DIR = Path(cosimshaft.__file__).resolve().parent


def build_python_fmu(script: Path, out_dir: Path, project_files=()) -> Path:
    """Build ``script`` (a pythonfmu slave module with a unique name) into ``out_dir``."""
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [PACKAGE_DIR, *map(Path, project_files)]
    return Path(FmuBuilder.build_FMU(Path(script), dest=out_dir, project_files=files))
