"""Python FMUs: pythonfmu packaging plus the fmi2Fatal -> fmi2Error status shim.

``build_python_fmu`` runs pythonfmu's builder with the cosimshaft package as a project
file (so the FMU carries the physics it adapts), then rewrites the archive: pythonfmu's
export library becomes ``binaries/linux64/<id>_pythonfmu.so`` and the compiled shim
(``c/pyfmu_status_shim.c``, also shipped under ``sources/``) takes its place as
``<id>.so``. Only linux64 is shimmed (the only platform built here).
"""
from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import Iterable

from lxml import etree

from .native import C_DIR, compile_shared, fmi_headers_dir

SHIM_C = C_DIR / "pyfmu_status_shim.c"

#: Put in front of every slave script. pythonfmu runs all its FMUs in one interpreter,
#: with each FMU's resources/ folder (holding its bundled cosimshaft) at the front of
#: sys.path; once a host has freed an FMU and deleted its folder (fmpy's simulate_fmu
#: does), that FMU's cosimshaft stays in sys.modules and the next FMU's imports fail
#: ("No module named 'cosimshaft.physics.gas_force'"). Forget a cosimshaft whose files
#: are gone, so this FMU imports its own; a package still on disk (installed, or of an
#: FMU still loaded) is kept.
SCRIPT_PREAMBLE = """\
import os as _os, sys as _sys
if not _os.path.exists(getattr(_sys.modules.get("cosimshaft"), "__file__", None) or _os.curdir):
    for _name in [n for n in _sys.modules if n.split(".")[0] == "cosimshaft"]:
        del _sys.modules[_name]
"""
PACKAGE_DIR = Path(__file__).resolve().parents[1]   # src/cosimshaft
PLATFORM = "linux64"


def compile_shim(out: Path, cc: str = "gcc") -> Path:
    """Compile the status shim into ``out`` (a ``.so`` path)."""
    return compile_shared([SHIM_C], [fmi_headers_dir()], out, cc=cc, libs=("-ldl", "-lpthread"))


def _model_identifier(z: zipfile.ZipFile) -> str:
    md = etree.fromstring(z.read("modelDescription.xml"))
    return md.find("CoSimulation").get("modelIdentifier")


def add_status_shim(fmu: Path, cc: str = "gcc") -> Path:
    """Rewrite ``fmu`` in place so that the shim wraps pythonfmu's binary."""
    fmu = Path(fmu)
    with tempfile.TemporaryDirectory(prefix="cosimshaft_shim_") as tmp:
        tmp = Path(tmp)
        with zipfile.ZipFile(fmu) as z:
            ident = _model_identifier(z)
            shim = compile_shim(tmp / f"{ident}.so", cc=cc)
            orig = f"binaries/{PLATFORM}/{ident}.so"
            if orig not in z.namelist():
                raise FileNotFoundError(f"{fmu.name}: no {orig}")
            if f"binaries/{PLATFORM}/{ident}_pythonfmu.so" in z.namelist():
                raise ValueError(f"{fmu.name}: already shimmed")
            new = tmp / fmu.name
            with zipfile.ZipFile(new, "w", zipfile.ZIP_DEFLATED) as out:
                for info in z.infolist():
                    data = z.read(info)
                    name = info.filename
                    if name == orig:
                        name = f"binaries/{PLATFORM}/{ident}_pythonfmu.so"
                    out.writestr(name, data)
                out.write(shim, orig)
                out.write(SHIM_C, f"sources/{SHIM_C.name}")
        shutil.move(new, fmu)
    return fmu


def build_python_fmu(script: Path, out_dir: Path, project_files: Iterable[Path] = (),
                     cc: str = "gcc") -> Path:
    """Build the pythonfmu FMU of ``script`` (a CosimSlave subclass; its module name
    must be unique among the FMUs loaded in one process) into ``out_dir``, carrying the
    cosimshaft package and ``project_files``, with the status shim; returns its path."""
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="cosimshaft_pkg_") as tmp:
        # a clean copy of the package: no caches, no build products
        pkg = Path(tmp) / PACKAGE_DIR.name
        shutil.copytree(PACKAGE_DIR, pkg, ignore=shutil.ignore_patterns(
            "__pycache__", "*.pyc", "*.so", "*.fmu", "*.egg-info"))
        slave = Path(tmp) / Path(script).name         # same name: pythonfmu's module name
        slave.write_text(SCRIPT_PREAMBLE + Path(script).read_text())
        fmu = FmuBuilder.build_FMU(slave, dest=out_dir,
                                   project_files=[pkg, *map(Path, project_files)])
    return add_status_shim(Path(fmu), cc=cc)
