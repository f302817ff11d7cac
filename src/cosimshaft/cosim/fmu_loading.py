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


def resolve_fmu(ref: str, fmu_dir: Path | None) -> Path:
    """An FMU path from a model name in ``fmu_dir`` or a path."""
    p = Path(ref)
    if p.suffix == ".fmu" and p.exists():
        return p
    if fmu_dir is not None:
        cand = Path(fmu_dir) / (ref if ref.endswith(".fmu") else ref + ".fmu")
        if cand.exists():
            return cand
    raise ScenarioError(f"FMU {ref!r} not found (looked in {fmu_dir}); run 'cosimshaft build' first")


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
