"""Fixed-step master algorithm over fmpy's FMI 2.0 co-simulation API.

Jacobi: every FMU steps from the outputs of the previous communication point.
Gauss–Seidel: FMUs step in an order derived from the connection graph (sources first,
cycles broken at the component with most outputs consumed), each one seeing the
outputs already computed in this step.

Value references are resolved once; each FMU gets one fmi2SetReal and one
fmi2GetReal per step through preallocated ctypes arrays that are views of numpy
buffers (no Python lists in the loop).

``Master(system, …)`` returns the master of ``system.experiment.algorithm``: this class
for jacobi and gauss-seidel, :class:`~cosimshaft.cosim.iterative.IterativeMaster`,
:class:`~cosimshaft.cosim.variable_step.VariableStepMaster` or
:class:`~cosimshaft.cosim.multirate.MultirateMaster` for the others (subclasses sharing
the set-up, wiring and buffers defined here).
"""
from __future__ import annotations

import atexit
import ctypes
import os
import shutil
import signal
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from . import compiled_loop
from .results import Result
from .system import ScenarioError, System


class MasterError(RuntimeError):
    """The run stopped; the message names component, variable and time."""

    def __init__(self, message: str, result: Result | None = None):
        super().__init__(message)
        self.result = result


class StepDiscarded(MasterError):
    """An FMU answered fmi2Discard: it rejected the step at this size (its state is the
    step start's); a master may roll back and retry smaller."""

    def __init__(self, message: str, component: str, time: float):
        super().__init__(message)
        self.component, self.time = component, time


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) or SIGTERM during a run: a KeyboardInterrupt whose message says
    when, ``result`` holds what was recorded up to then (also written to the results
    file) and ``signum`` which signal it was."""

    def __init__(self, message: str, result: Result | None = None, signum: int = signal.SIGINT):
        super().__init__(message)
        self.result = result
        self.signum = int(signum)


@dataclass
class _Instance:
    name: str
    path: Path
    md: object
    fmu: FMU2Slave
    log: list = field(default_factory=list)
    in_vr: np.ndarray = None
    in_src: np.ndarray = None        # indices into the global output vector
    in_extrap: np.ndarray = None     # bool per input: linear extrapolation
    in_fresh: np.ndarray = None      # bool per input: source stepped before this FMU (Gauss–Seidel)
    out_slice: slice = None
    in_buf: np.ndarray = None
    in_c: object = None
    in_vr_c: object = None
    out_vr_c: object = None
    out_c: object = None
    n_in: int = 0
    n_out: int = 0
    seconds: float = 0.0
    variables: dict = field(default_factory=dict)
    any_extrap: bool = False
    raw_set: object = None           # the library's fmi2SetReal / fmi2DoStep / fmi2GetReal
    raw_step: object = None
    raw_get: object = None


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


#: rows of the record allocated before the run (beyond, it grows as it fills)
PREALLOCATED_ROWS = 1 << 20


def _physical_memory() -> int:
    """Bytes of memory of this machine (a bound for the record; inf where unknown)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 2**63


def remove_extracted() -> None:
    """Delete the folders FMUs were unzipped into (their libraries stay mapped). For a
    process that leaves with ``os._exit``, which skips the atexit clean-up."""
    while _EXTRACTED:
        unzip, _ = _EXTRACTED.popitem()[1]
        shutil.rmtree(Path(unzip), ignore_errors=True)


def _extracted(path: Path):
    """Unzip an FMU once per process (per file version): its library is loaded once and
    shared by every instance and every run, as FMI intends."""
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


def _algorithm_class(algorithm: str):
    if algorithm == "iterative":
        from .iterative import IterativeMaster
        return IterativeMaster
    if algorithm == "variable-step":
        from .variable_step import VariableStepMaster
        return VariableStepMaster
    if algorithm == "multirate":
        from .multirate import MultirateMaster
        return MultirateMaster
    return Master


class Master:
    """Runs a :class:`System` with fixed communication steps."""

    #: does this algorithm roll FMUs back (needs canGetAndSetFMUstate)?
    needs_rollback = False

    def __new__(cls, system: System, *args, **kwargs):
        if cls is Master:
            cls = _algorithm_class(system.experiment.algorithm)
        return super().__new__(cls)

    def __init__(self, system: System, fmu_dir: str | Path | None = None, progress: bool | None = None,
                 init_propagation: bool = True, discard_retries: int = 0):
        """``discard_retries`` = n > 0: a macro step an FMU discards (fmi2Discard) is rolled
        back (every FMU to the step start, through FMU state) and redone as 2, 4 … 2^n
        equal substeps; still discarded after n halvings, the run stops. 0: stop at the
        first discard (the variable-step algorithm retries by its own step control)."""
        system.validate()
        if isinstance(discard_retries, bool) or not isinstance(discard_retries, int) or discard_retries < 0:
            raise ScenarioError(f"discard_retries = {discard_retries!r}; must be an integer >= 0")
        if discard_retries and system.experiment.algorithm in ("variable-step", "multirate"):
            raise ScenarioError(f"discard_retries applies to jacobi, gauss-seidel and iterative, not "
                                f"algorithm = {system.experiment.algorithm!r}"
                                + (" (it retries discarded steps smaller by itself)"
                                   if system.experiment.algorithm == "variable-step" else ""))
        self.discard_retries = discard_retries
        self.system = system
        self.fmu_dir = Path(fmu_dir) if fmu_dir else None
        self.progress = progress
        self.init_propagation = init_propagation
        self.instances: dict[str, _Instance] = {}
        self._sigint, self._t_interrupt, self._states = False, None, None
        #: run statistics (accepted/rejected steps, iterations …), copied into the Result
        self.stats: dict = {}

    def check_state_support(self, required: bool) -> list[str]:
        """Names of the components whose FMU cannot get and set its state; with
        ``required`` a :class:`ScenarioError` naming the first one, before any FMU is
        instantiated."""
        missing = []
        for comp in self.system.components.values():
            path = resolve_fmu(comp.fmu, self.fmu_dir).resolve()
            md = _extracted(path)[1]
            if not md.coSimulation.canGetAndSetFMUstate:
                missing.append(comp.name)
        if missing and required:
            name = missing[0]
            raise ScenarioError(
                f"{self.system.components[name].where or name}: FMU of {name!r} "
                f"({Path(self.system.components[name].fmu).name}) cannot get and set its state "
                f"(canGetAndSetFMUstate is false), which algorithm = "
                f"{self.system.experiment.algorithm!r} needs for rollback")
        return missing

    # ---- set-up -----------------------------------------------------------------------
    def _logger_for(self, inst_log: list):
        def logger(env, instance_name, status, category, message):
            text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
            inst_log.append((status, text))
        return logger

    def _instantiate(self):
        for comp in self.system.components.values():
            path = resolve_fmu(comp.fmu, self.fmu_dir).resolve()
            unzip, md = _extracted(path)
            log: list = []
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=comp.name)
            _LOADED.append(fmu.dll._handle)
            if (md.generationTool or "").lower().startswith("pythonfmu"):
                PYTHONFMU_LOADED[0] = True
            inst = _Instance(comp.name, path, md, fmu, log)
            inst.variables = {v.name: v for v in md.modelVariables}
            # own callbacks per instance, keeping its log messages (fmpy's default is global)
            cbs = fmi2CallbackFunctions()
            cbs.logger = fmi2CallbackLoggerTYPE(self._logger_for(log))
            cbs.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cbs.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            inst._cb = cbs
            self.instances[comp.name] = inst
            try:
                fmu.instantiate(callbacks=cbs, loggingOn=True)
            except Exception:
                raise MasterError(f"{comp.name}: fmi2Instantiate of {path.name} failed: "
                                  f"{self._fmu_message(inst)}") from None

    def _fmu_message(self, inst: _Instance) -> str:
        """The root cause: the first warning-or-worse message the FMU logged
        (pythonfmu adds a generic 'Fatal py exception' line after our own message)."""
        msgs = [m for s, m in inst.log if s >= 2 and "Fatal py exception" not in m]
        msgs = msgs or [m for s, m in inst.log if s >= 1] or [m for _, m in inst.log]
        return " ".join(msgs[0].split()) if msgs else "no log message"

    def _set_parameters(self, inst: _Instance, params: dict, where: str):
        for name, value in params.items():
            var = inst.variables.get(name)
            if var is None or var.causality not in ("parameter", "input"):
                allowed = sorted(v.name for v in inst.variables.values() if v.causality == "parameter")
                raise ScenarioError(f"{where or inst.name}: {inst.name} has no parameter {name!r}; "
                                    f"parameters: {', '.join(allowed)}")
            vr = [var.valueReference]
            try:
                if isinstance(value, bool) and var.type != "Boolean":   # r = true is no 1.0
                    raise TypeError(value)
                if var.type == "Real":
                    inst.fmu.setReal(vr, [float(value)])
                elif var.type in ("Integer", "Enumeration"):
                    inst.fmu.setInteger(vr, [int(value)])
                elif var.type == "Boolean":
                    inst.fmu.setBoolean(vr, [bool(value)])
                else:
                    inst.fmu.setString(vr, [str(value)])
            except (TypeError, ValueError):
                raise ScenarioError(f"{where or inst.name}: {inst.name}.{name} = {value!r}; "
                                    f"expected a {var.type}") from None
            except FMICallException:
                raise MasterError(f"{inst.name}: setting {name} = {value!r} failed: {self._fmu_message(inst)}") from None

    def _wire(self):
        # global output vector: every output Real of every component
        self.out_names: list[str] = []
        self.out_units: list[str] = []
        offset = 0
        for inst in self.instances.values():
            outs = [v for v in inst.md.modelVariables if v.causality == "output" and v.type == "Real"]
            inst.n_out = len(outs)
            inst.out_slice = slice(offset, offset + len(outs))
            offset += len(outs)
            inst.out_vr_c = (ctypes.c_uint * len(outs))(*[v.valueReference for v in outs])
            for v in outs:
                self.out_names.append(f"{inst.name}.{v.name}")
                self.out_units.append(v.unit or (v.declaredType.unit if v.declaredType else "") or "")
        self.Y = np.zeros(offset)
        self.Y_prev = np.zeros(offset)
        index = {n: i for i, n in enumerate(self.out_names)}
        for inst in self.instances.values():
            inst.out_c = np.ctypeslib.as_ctypes(self.Y[inst.out_slice]) if inst.n_out else None
            conns = [c for c in self.system.connections if c.dst.split(".", 1)[0] == inst.name]
            vrs, srcs, ext = [], [], []
            for c in conns:
                sc, sv, dc, dv = c.split()
                if c.src not in index:
                    src_inst = self.instances[sc]
                    outs = sorted(v.name for v in src_inst.md.modelVariables if v.causality == "output")
                    raise ScenarioError(f"{c.where or 'connection'}: {c.src} is not a Real output of {sc}; "
                                        f"outputs: {', '.join(outs)}")
                var = inst.variables.get(dv)
                if var is None or var.causality != "input" or var.type != "Real":
                    ins = sorted(v.name for v in inst.md.modelVariables if v.causality == "input")
                    raise ScenarioError(f"{c.where or 'connection'}: {c.dst} is not a Real input of {dc}; "
                                        f"inputs: {', '.join(ins)}")
                vrs.append(var.valueReference)
                srcs.append(index[c.src])
                e = self.system.experiment.extrapolation if c.extrapolation is None else c.extrapolation
                ext.append(e == 1)
            inst.n_in = len(vrs)
            inst.in_vr = np.array(vrs, dtype=np.uint32)
            inst.in_src = np.array(srcs, dtype=np.intp)
            inst.in_extrap = np.array(ext, dtype=bool)
            inst.any_extrap = bool(inst.in_extrap.any())
            inst.in_buf = np.zeros(len(vrs))
            inst.in_c = np.ctypeslib.as_ctypes(inst.in_buf) if vrs else None
            inst.in_vr_c = (ctypes.c_uint * len(vrs))(*vrs)
            fn = inst.fmu._functions
            inst.raw_set, inst.raw_step, inst.raw_get = fn["fmi2SetReal"], fn["fmi2DoStep"], fn["fmi2GetReal"]
        self.order = self._order()

    def _order(self) -> list[str]:
        """Gauss–Seidel order: topological over the connection graph, cycles broken at the
        component whose outputs feed the most inputs."""
        names = list(self.instances)
        deps = {n: set() for n in names}
        fan = {n: 0 for n in names}
        for c in self.system.connections:
            sc, _, dc, _ = c.split()
            if sc != dc:
                deps[dc].add(sc)
                fan[sc] += 1
        order, left = [], set(names)
        while left:
            ready = [n for n in names if n in left and not (deps[n] & left)]
            if not ready:   # cycle: step the strongest source first
                ready = [max((n for n in names if n in left), key=lambda n: (fan[n], -names.index(n)))]
            for n in ready[:1]:
                order.append(n)
                left.discard(n)
        return order

    # ---- run ----------------------------------------------------------------------------
    def _gather(self, inst: _Instance):
        if inst.n_in:
            y = self.Y[inst.in_src]
            if inst.any_extrap:
                if self._gs and inst.in_fresh.any():
                    # Gauss–Seidel: a source already stepped holds y(t + h); its mid-step
                    # value is the interpolant's, the others' the extrapolant's
                    ys = self._Y_start[inst.in_src]
                    yp = self.Y_prev[inst.in_src] if self._have_prev else ys
                    mid = np.where(inst.in_fresh, 0.5 * (y + ys), 1.5 * y - 0.5 * yp)
                    y = np.where(inst.in_extrap, mid, y)
                elif self._have_prev:
                    # linear extrapolation, mid-step value of the extrapolant
                    yp = self.Y_prev[inst.in_src]
                    y = np.where(inst.in_extrap, 1.5 * y - 0.5 * yp, y)
            inst.in_buf[:] = y

    def _push_and_step(self, inst: _Instance, t: float, h: float):
        if self._sigint:
            # Ctrl-C is taken here, between FMU calls: raised inside a pythonfmu slave's
            # Python code it would reach pythonfmu as an exception (fmi2Fatal, and a
            # corrupted interpreter, measured for exceptions in slaves)
            self._t_interrupt = t
            raise KeyboardInterrupt
        # the library's ctypes functions directly (fmpy's call wrapper costs ≈ 1 µs a
        # call); a status above warning raises what fmpy would
        t0 = time.perf_counter()
        c = inst.fmu.component
        if inst.n_in and (st := inst.raw_set(c, inst.in_vr_c, inst.n_in, inst.in_c)) > 1:
            raise FMICallException(function="fmi2SetReal", status=st)
        if (st := inst.raw_step(c, t, h, 1)) > 1:
            raise FMICallException(function="fmi2DoStep", status=st)
        if inst.n_out and (st := inst.raw_get(c, inst.out_vr_c, inst.n_out, inst.out_c)) > 1:
            raise FMICallException(function="fmi2GetReal", status=st)
        inst.seconds += time.perf_counter() - t0

    def initialize(self) -> None:
        """Instantiate, set parameters, wire the connections, leave initialisation mode."""
        ex = self.system.experiment
        self._instantiate()
        for inst in self.instances.values():
            comp = self.system.components[inst.name]
            inst.fmu.setupExperiment(startTime=ex.start_time, stopTime=ex.stop_time)
            inst.fmu.enterInitializationMode()
            self._set_parameters(inst, comp.parameters, comp.where)
        self._wire()
        # Consistent start: FMUs leave initialisation in the connection-graph order, each
        # one first receiving the outputs of those already initialised (our FMUs compute
        # their outputs when initialisation ends, so values copied earlier would be start
        # values). Measured: without it the first step runs on gas and film forces of the
        # inputs' start values, a kick worth 1–5 % of the peak torques over a 0.5 s run.
        done = np.zeros(len(self.Y), dtype=bool)
        for name in (self.order if self.init_propagation else list(self.instances)):
            inst = self.instances[name]
            if self.init_propagation and inst.n_in:
                ready = done[inst.in_src]
                if ready.any():
                    vr = (ctypes.c_uint * int(ready.sum()))(*inst.in_vr[ready].tolist())
                    vals = np.ascontiguousarray(self.Y[inst.in_src[ready]])
                    inst.fmu.fmi2SetReal(inst.fmu.component, vr, len(vr), np.ctypeslib.as_ctypes(vals))
            try:
                inst.fmu.exitInitializationMode()
                status = max([s for s, _ in inst.log] or [0])
            except FMICallException as exc:
                status = exc.status
            if status >= 3:    # an error logged counts even if the call said OK
                raise MasterError(f"{inst.name}: initialisation failed (status {status}): "
                                  f"{self._fmu_message(inst)}")
            if inst.n_out:
                inst.fmu.fmi2GetReal(inst.fmu.component, inst.out_vr_c, inst.n_out, inst.out_c)
                done[inst.out_slice] = True
        order = self.order if ex.algorithm == "gauss-seidel" else list(self.instances)
        self._set_order(order, ex.algorithm == "gauss-seidel")
        self._have_prev = False
        self._Y_start = np.empty_like(self.Y)

    def _set_order(self, order: list[str], gauss_seidel: bool) -> None:
        """Step the FMUs in ``order``; with ``gauss_seidel`` each sees the outputs of
        those before it (marks which of its sources are then already at t + h)."""
        self._stepping = [self.instances[n] for n in order]
        self._gs = gauss_seidel
        done: set[int] = set()
        for inst in self._stepping:
            inst.in_fresh = np.array([int(i) in done for i in inst.in_src], dtype=bool) if gauss_seidel \
                else np.zeros(inst.n_in, dtype=bool)
            done.update(range(inst.out_slice.start, inst.out_slice.stop))

    def do_step(self, t: float, h: float) -> None:
        """One communication step from t to t + h (Jacobi or Gauss–Seidel)."""
        self._Y_start[:] = self.Y
        insts = self._stepping
        if not self._gs:
            for inst in insts:
                self._gather(inst)
        for inst in insts:
            if self._gs:
                self._gather(inst)
            try:
                self._push_and_step(inst, t, h)
            except FMICallException as exc:
                raise self._step_error(inst, t, h, exc) from None
        if not np.isfinite(self.Y).all():
            bad = self.out_names[int(np.flatnonzero(~np.isfinite(self.Y))[0])]
            raise MasterError(f"{bad} is not finite at t = {t + h:.6g} s")
        self.Y_prev[:] = self._Y_start
        self._have_prev = True

    def _step_error(self, inst: _Instance, t: float, h: float, exc: FMICallException) -> MasterError:
        """The exception for a failed doStep: fmi2Discard (retryable) or a failure."""
        if getattr(exc, "status", None) == 2:
            hint = (f"still discarded after {self.discard_retries} halvings of the step"
                    if self.discard_retries else
                    "Master(..., discard_retries=n) retries with halved steps, algorithm = "
                    "'variable-step' with smaller ones")
            return StepDiscarded(f"{inst.name} discarded the step at t = {t:.6g} s (step {h:.3g} s, "
                                 f"fmi2Discard): {self._fmu_message(inst)}; {hint}", inst.name, t)
        return MasterError(f"{inst.name} failed at t = {t:.6g} s: {self._fmu_message(inst)}")

    def _step_with_retries(self, t: float, h: float) -> None:
        """``do_step`` from t to t + h; a discarded step is rolled back and redone as 2^k
        equal substeps, k = 1 … discard_retries (see ``__init__``)."""
        if not self.discard_retries:
            self.do_step(t, h)
            return
        from .iterative import _States
        if self._states is None:
            self.check_state_support(required=True)
            self._states = _States(list(self.instances.values()))
        self._states.save()
        Y0, Yp, have_prev = self.Y.copy(), self.Y_prev.copy(), self._have_prev
        for level in range(self.discard_retries + 1):
            n = 2 ** level
            try:
                for j in range(n):
                    self.do_step(t + j * h / n, h / n)
                break
            except StepDiscarded as exc:
                if level == self.discard_retries:
                    raise
                self._states.restore()
                self.Y[:], self.Y_prev[:], self._have_prev = Y0, Yp, have_prev
                self.stats.setdefault("discard_retries", []).append((t, exc.component, 2 * n))
        # the next macro step extrapolates from the outputs at t, not at the last substep
        self.Y_prev[:] = Y0

    def run(self, out_csv: str | Path | None = None) -> Result:
        """Run the experiment; on an error or Ctrl-C the results recorded so far are
        written to ``out_csv`` before the exception propagates, and its message says
        what happened, at which time and where the results are."""
        wall0 = time.perf_counter()
        result = None
        self._states = None
        self._sigint, self._t_interrupt, self.signal_received = False, None, None
        previous = {}
        if threading.current_thread() is threading.main_thread():
            # SIGTERM (a batch scheduler, `timeout`) is taken like Ctrl-C: what was
            # computed is written, then RunInterrupted (the command leaves with 143)
            previous = {sig: signal.signal(sig, self._on_sigint) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            self.initialize()
            result = self._new_result()
            self._loop(result)
            self._finish(result, wall0)
        except (MasterError, KeyboardInterrupt) as exc:
            written = None
            if result is not None:
                self._finish(result, wall0)
                # only the start point: an interruption during initialisation keeps
                # an existing results file rather than replacing it with one row
                if out_csv and (result.n > 1 or isinstance(exc, MasterError)):
                    written = self._write(result, out_csv, keep_going=True)
            if isinstance(exc, MasterError):
                exc.result = result
                if written:
                    exc.args = (f"{exc.args[0]} (results up to the failure written to {written})",)
                raise
            raise RunInterrupted(self._interrupted_message(result, written), result,
                                 self.signal_received or signal.SIGINT) from None
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            if self._states is not None:
                self._states.free()
                self._states = None
            self._terminate()
        if out_csv:
            self._write(result, out_csv)
        return result

    def _on_sigint(self, signum, frame):
        """First Ctrl-C (or SIGTERM): stop at the next FMU call boundary; a second one: at once."""
        self.signal_received = signum
        if self._sigint:
            raise KeyboardInterrupt
        self._sigint = True

    signal_received: int | None = None

    def _interrupted_message(self, result: Result | None, written) -> str:
        if result is None or result.n <= 1:
            kept = " (the results file was left as it was)" if written is None else ""
            return f"interrupted during initialisation of {self.system.name!r}; nothing computed yet{kept}"
        at = f" at t = {self._t_interrupt:.6g} s" if self._t_interrupt is not None else ""
        if self.signal_received == signal.SIGTERM:
            at = f" by SIGTERM{at}"
        where = f"written to {written}" if written else "kept in the exception's result"
        return (f"interrupted{at} after {result.macro_steps} macro steps of {self.system.name!r}; "
                f"results up to t = {result.time[-1]:.6g} s {where}")

    @staticmethod
    def _write(result: Result, out_csv, keep_going: bool = False):
        """Write the results; if ``out_csv`` cannot be written (a folder, no permission,
        disk full) they go to a temporary file instead, named in the error, so a long
        run is never lost to its output path."""
        try:
            return result.to_csv(out_csv)
        except OSError as exc:
            fd, alt = tempfile.mkstemp(prefix="cosimshaft_results_", suffix=".csv")
            os.close(fd)
            result.to_csv(alt)
            if keep_going:
                return f"{alt} ({out_csv} could not be written: {exc.strerror or exc})"
            raise MasterError(f"cannot write results to {out_csv}: {exc.strerror or exc}; "
                              f"written to {alt} instead", result) from None

    def _new_result(self) -> Result:
        ex = self.system.experiment
        n_steps = int(round((ex.stop_time - ex.start_time) / ex.step_size))
        rec_every = 1 if ex.record_interval is None else max(1, int(round(ex.record_interval / ex.step_size)))
        rows = n_steps // rec_every + 1
        need = rows * (len(self.out_names) + 1) * 8
        if need > _physical_memory():
            raise ScenarioError(f"{self.system.name}: the record would need {need / 2**30:.3g} GiB "
                                f"({rows} rows of {len(self.out_names)} outputs), more than this machine's "
                                "memory; raise experiment.record_interval or shorten the run")
        # preallocated up to a bound; a longer record grows as it fills (Result doubles)
        result = Result(self.system.name, self.out_names, self.out_units, min(rows, PREALLOCATED_ROWS))
        result.record(ex.start_time, self.Y)
        return result

    def _loop(self, result: Result) -> None:
        """The fixed-step loop: ``do_step`` per communication step, recording every
        ``record_interval``."""
        ex = self.system.experiment
        h = ex.step_size
        n_steps = int(round((ex.stop_time - ex.start_time) / h))
        rec_every = 1 if ex.record_interval is None else max(1, int(round(ex.record_interval / h)))
        bar = self._progress(n_steps)
        fast = compiled_loop.for_master(self, result)
        if fast is not None:          # the same steps in C (bit-identical records)
            try:
                fast.run(n_steps, rec_every, ex.start_time, h, bar)
            finally:
                if bar is not None:
                    bar.close()
            return
        for k in range(n_steps):
            self._step_with_retries(ex.start_time + k * h, h)
            result.macro_steps = k + 1
            if (k + 1) % rec_every == 0:
                result.record(ex.start_time + (k + 1) * h, self.Y)
            if bar is not None and (k + 1) % 500 == 0:
                bar.update(500)
        if bar is not None:
            bar.close()

    def _progress(self, n_steps: int):
        if self.progress is False:
            return None
        try:
            from tqdm import tqdm
        except ImportError:
            return None
        # shown only when the run lasts longer than a few seconds
        return tqdm(total=n_steps, unit="step", delay=3.0, desc=self.system.name, leave=False,
                    disable=None if self.progress is None else not self.progress)

    def _finish(self, result: Result, wall0: float):
        result.wall_time_s = time.perf_counter() - wall0
        result.fmu_seconds = {n: i.seconds for n, i in self.instances.items()}
        result.stats = dict(self.stats)

    def _terminate(self):
        for inst in self.instances.values():
            try:
                inst.fmu.terminate()
            except Exception:
                pass
            try:
                # free the instance but keep the library loaded: unloading and reloading
                # pythonfmu's library in one process corrupts the heap at exit (measured)
                inst.fmu.fmi2FreeInstance(inst.fmu.component)
            except Exception:
                pass
        self.instances = {}


def simulate(system: System, fmu_dir=None, out_csv=None, progress=None) -> Result:
    """Run ``system`` with the fixed-step master; see :class:`Master`."""
    return Master(system, fmu_dir, progress).run(out_csv)
