"""Finding, unzipping and loading FMUs, once per process.

An FMU file is unzipped once per process (per file version); its library is loaded once
and shared by every instance and every run, as FMI intends, and unloaded once at exit.
Used by the execution and, through :func:`resolve_fmu`, by the SSP writer, the parameter
sweep and the external hosts.
"""
from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from .instance import Instance
from .system import ScenarioError

_EXTRACTED: dict[tuple[Path, float], tuple[str, object]] = {}
_LOADED: list[int] = []          # library handles of every FMU2Slave created here
#: whether a pythonfmu FMU was loaded in this process (its teardown at exit is unsafe)
PYTHONFMU_LOADED = [False]


@atexit.register
def _unload_libraries():
    """Unload the FMU libraries while Python is still fully alive. Left to the C
    runtime's exit, pythonfmu 0.7.0's library finaliser reads state its own static
    destructors already freed (seen as heap corruption at exit with two pythonfmu
    FMUs in one process); unloading and *reloading* mid-process corrupts it as well,
    so libraries stay loaded for the whole process and are released once, here."""
    from fmpy import freeLibrary
    while _LOADED:
        try:
            freeLibrary(_LOADED.pop())
        except Exception:
            pass


def remove_extracted() -> None:
    """Delete the folders FMUs were unzipped into (their libraries stay mapped). For a
    process that leaves with ``os._exit``, which skips the atexit clean-up."""
    while _EXTRACTED:
        unzip, _ = _EXTRACTED.popitem()[1]
        shutil.rmtree(Path(unzip), ignore_errors=True)


def extracted(path: Path):
    """``(unzip folder, model description)`` of the FMU at ``path``, unzipped once per
    process (per file version)."""
    key = (path, path.stat().st_mtime)
    if key not in _EXTRACTED:
        try:
            md = read_model_description(str(path))
        except Exception as exc:        # not a zip, no or a broken modelDescription.xml
            raise ScenarioError(f"{path}: not a readable FMU ({type(exc).__name__}: {exc})") from None
        tmp = tempfile.mkdtemp(prefix="cosimshaft_")
        atexit.register(shutil.rmtree, tmp, True)
        _EXTRACTED[key] = (extract(str(path), unzipdir=tmp), md)
    return _EXTRACTED[key]


_extracted = extracted


#: where ``cosimshaft build`` writes the FMUs (relative to the working folder): looked in
#: when no FMU folder is given (the same folder as ``cosimshaft.commands.DEFAULT_FMU_DIR``)
DEFAULT_FMU_DIR = Path("build") / "fmus"


def fmu_folders(fmu_dir: str | Path | None, system_dir: str | Path | None = None) -> list[Path]:
    """The folders a model name is looked up in, in order.

    Parameters
    ----------
    fmu_dir : str or Path or None
        The FMU folder given by the caller (``Master(system, fmu_dir)``, ``--fmus``).
    system_dir : str or Path or None
        The system's own FMU folder (:attr:`System.fmu_dir`, set for an SSP archive).

    Returns
    -------
    list of Path
        ``[fmu_dir]`` when one is given; else the system's own folder (when it has one)
        and then :data:`DEFAULT_FMU_DIR`.
    """
    if fmu_dir is not None:
        return [Path(fmu_dir)]
    return [Path(d) for d in (system_dir,) if d is not None] + [DEFAULT_FMU_DIR]


def resolve_fmu(ref: str, fmu_dir: str | Path | None, system_dir: str | Path | None = None) -> Path:
    """An FMU path from a model name or a path.

    Parameters
    ----------
    ref : str
        A component's ``fmu``: a path to a ``.fmu`` file, or a model name (``"CrankTrain"``)
        looked up as ``<folder>/<name>.fmu`` in the folders of :func:`fmu_folders`.
    fmu_dir : str or Path or None
        The FMU folder given by the caller; None: the system's own, then ``build/fmus``.
    system_dir : str or Path or None
        The system's own FMU folder (only used when ``fmu_dir`` is None).

    Returns
    -------
    Path
        The FMU file.

    Raises
    ------
    ScenarioError
        Not found; the message names every folder looked in (absolute) and how to build
        the FMUs.
    """
    p = Path(ref)
    if p.suffix == ".fmu" and p.exists():
        return p
    folders = fmu_folders(fmu_dir, system_dir)
    for folder in folders:
        cand = folder / (ref if ref.endswith(".fmu") else ref + ".fmu")
        if cand.exists():
            return cand
    default = f"{DEFAULT_FMU_DIR} of the working folder ({Path.cwd() / DEFAULT_FMU_DIR})"
    if fmu_dir is not None:
        where = f"not found in {Path(fmu_dir).absolute()}"
    elif system_dir is not None:
        where = (f"not found: no FMU folder was given, so it was looked for in the system's own FMU "
                 f"folder {Path(system_dir).absolute()} and in {default}")
    else:
        where = (f"not found: no FMU folder was given, so it was looked for in {default}; the system "
                 "has no FMU folder of its own (a system read from an SSP archive has)")
    raise ScenarioError(f"FMU {ref!r} {where}. Build the FMUs with 'cosimshaft build' (writes "
                        f"{DEFAULT_FMU_DIR}; 'make build' in the checkout) or give their folder: "
                        "Master(system, FMU_DIR), cosimshaft run --fmus FMU_DIR")


def _logger_for(inst_log: list):
    def logger(env, instance_name, status, category, message):
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        inst_log.append((status, text))
    return logger


def load_instance(path: Path, name: str) -> Instance:
    """The FMU at ``path`` loaded as instance ``name``, not yet instantiated: its library
    handle kept for the unload at exit, its own callbacks keeping its log messages
    (fmpy's default logger is global). ``inst.fmu.instantiate(callbacks=inst.callbacks,
    loggingOn=True)`` instantiates it."""
    unzip, md = extracted(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    _LOADED.append(fmu.dll._handle)
    if (md.generationTool or "").lower().startswith("pythonfmu"):
        PYTHONFMU_LOADED[0] = True
    inst = Instance(name, path, md, fmu, [])
    inst.variables = {v.name: v for v in md.modelVariables}
    cbs = fmi2CallbackFunctions()
    cbs.logger = fmi2CallbackLoggerTYPE(_logger_for(inst.log))
    cbs.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cbs.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    inst.callbacks = cbs
    return inst
