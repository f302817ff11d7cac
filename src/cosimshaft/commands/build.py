"""``cosimshaft build [--out DIR]``: build every FMU of the FMU definitions."""
from __future__ import annotations

import importlib.util
import tempfile
from pathlib import Path

from cosimshaft import fmu_definitions
from cosimshaft.commands import DEFAULT_FMU_DIR, error
from cosimshaft.fmubuild.native import load_definition

#: the FMU definitions: a folder per model
FMU_SOURCES = fmu_definitions.SOURCES


def register(subparsers) -> None:
    b = subparsers.add_parser("build", help="build every FMU")
    b.add_argument("--out", default=str(DEFAULT_FMU_DIR), help="output folder (default build/fmus)")
    b.set_defaults(fn=cmd_build)


def _load_module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def build_definition(name: str, out: Path) -> Path:
    """Build the native FMU of definition ``name`` (``fmus/<name>/model.py``, e.g.
    ``"oilfilm_bearing"``) into the folder ``out``; the FMU's path."""
    return Path(load_definition(FMU_SOURCES / name / "model.py").build_fmu(Path(out)))


def build_all(out: Path, sources: Path = FMU_SOURCES, quiet: bool = False) -> list[Path]:
    """Build every FMU of ``sources``: the native models ``*/model.py`` (each with a
    ``build_fmu(out_dir)``) and the pythonfmu scripts ``*/*_fmu.py``."""
    from cosimshaft.fmubuild.pyfmu import build_python_fmu

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    built = []
    for definition in sorted(Path(sources).glob("*/model.py")):
        built.append(Path(load_definition(definition).build_fmu(out)))
        if not quiet:
            print(f"built {built[-1]}")
    for script in sorted(Path(sources).glob("*/*_fmu.py")):
        extra = script.parent / "resources.py"   # build-time resources (e.g. compiled C)
        with tempfile.TemporaryDirectory(prefix="cosimshaft_res_") as work:
            files = (_load_module(extra, f"cosimshaft_res_{script.parent.name}").build_resources(Path(work))
                     if extra.exists() else [])
            built.append(build_python_fmu(script, out, project_files=files))
        if not quiet:
            print(f"built {built[-1]}")
    return built


def cmd_build(a) -> int:
    built = build_all(Path(a.out))
    if not built:     # e.g. an install without the FMU definitions
        return error(f"no FMU definitions found in {FMU_SOURCES}; nothing built")
    return 0
