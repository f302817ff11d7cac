"""One co-simulation run of a :class:`~cosimshaft.cosim.system.System` with a pluggable
coupling algorithm (:mod:`~cosimshaft.cosim.algorithm`).

The execution instantiates the FMUs (:mod:`~cosimshaft.cosim.fmu_loading`), sets their
parameters, wires the connections into one global output vector ``Y`` (every Real output
of every FMU) and per-FMU input buffers, brings the FMUs out of initialisation
consistently, then runs the clock: on the fixed grid ``start + k·step_size`` (with the
``discard_retries`` substeps) or, for an adaptive algorithm, on the steps it proposes,
cut to land on every record point. It records, takes Ctrl-C and SIGTERM between FMU
calls, writes the results on the way out and frees the FMUs.

Gauss–Seidel order (:attr:`Execution.order`): topological over the connection graph,
sources first, cycles broken at the component with most outputs consumed.
"""
from __future__ import annotations

import ctypes
import os
import signal
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np
from fmpy.fmi1 import FMICallException

from .algorithm import Algorithm, StepOutcome
from .errors import MasterError, RunInterrupted, StepDiscarded, not_finite
from .fmu_loading import extracted, load_instance, resolve_fmu
from .instance import Instance, States
from .results import Result
from .system import ScenarioError, System

#: rows of the record allocated before the run (beyond, it grows as it fills)
PREALLOCATED_ROWS = 1 << 20


def _physical_memory() -> int:
    """Bytes of memory of this machine (a bound for the record; inf where unknown)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 2**63


class Execution:
    """Runs a :class:`System` with a coupling :class:`~cosimshaft.cosim.algorithm.Algorithm`.

    Parameters
    ----------
    system : System
        What to run (validated here); its ``experiment`` configures the algorithm.
    algorithm : Algorithm
        How the FMUs step (a fresh instance per execution).
    fmu_dir : str or Path, optional
        Where component ``fmu`` names are looked up; None: the system's own FMU folder
        (:attr:`System.fmu_dir`, an SSP archive's), then ``build/fmus`` of the working folder
        (:func:`~cosimshaft.cosim.fmu_loading.resolve_fmu`).
    progress : bool, optional
        Progress bar of a fixed-grid run: None shows it on a terminal for runs longer
        than a few seconds.
    init_propagation : bool
        Consistent start: FMUs leave initialisation in :attr:`order`, each receiving the
        outputs of those already initialised.
    discard_retries : int
        n > 0: a macro step an FMU discards (fmi2Discard) is rolled back (every FMU to
        the step start, through FMU state) and redone as 2, 4 … 2^n equal substeps;
        still discarded after n halvings, the run stops. 0: stop at the first discard
        (the variable-step algorithm retries by its own step control).

    Attributes
    ----------
    system : System
        What runs.
    algorithm : Algorithm
        How the FMUs step.
    instances : dict of str to Instance
        The FMUs, by component name (while initialised).
    Y, Y_start, Y_prev : ndarray
        Every Real output now, at the step start and at the previous communication point.
    have_prev : bool
        ``Y_prev`` holds a previous point.
    out_names, out_units : list of str
        ``component.variable`` and unit of each entry of ``Y``.
    order : list of str
        The connection-graph order (Gauss–Seidel sweeps, consistent initialisation).
    without_state : list of str
        Components whose FMU cannot get and set its state (for an algorithm with
        ``rollback_optional``).
    stats : dict
        The algorithm's run statistics.
    signal_received : int or None
        SIGINT or SIGTERM when one arrived during :meth:`run`, else None.

    Raises
    ------
    ScenarioError
        The system is invalid, ``discard_retries`` is not an integer >= 0, or it is
        given for an algorithm that does not take it (variable-step, multirate).
    """

    signal_received: int | None = None

    def __init__(self, system: System, algorithm: Algorithm, fmu_dir: str | Path | None = None,
                 progress: bool | None = None, init_propagation: bool = True, discard_retries: int = 0):
        system.validate()
        if isinstance(discard_retries, bool) or not isinstance(discard_retries, int) or discard_retries < 0:
            raise ScenarioError(f"discard_retries = {discard_retries!r}; must be an integer >= 0")
        name = system.experiment.algorithm
        if discard_retries and not algorithm.accepts_discard_retries:
            raise ScenarioError(f"discard_retries applies to jacobi, gauss-seidel and iterative, not "
                                f"algorithm = {name!r}"
                                + (" (it retries discarded steps smaller by itself)"
                                   if name == "variable-step" else ""))
        self.algorithm = algorithm
        self.discard_retries = discard_retries
        self.system = system
        self.fmu_dir = Path(fmu_dir) if fmu_dir else None
        self.progress = progress
        self.init_propagation = init_propagation
        self.instances: dict[str, Instance] = {}
        self.without_state: list[str] = []
        self._sigint, self._t_interrupt, self._retry_states = False, None, None

    @property
    def stats(self) -> dict:
        """Run statistics of the algorithm (accepted/rejected steps, iterations …).

        Returns
        -------
        dict
            The algorithm's own dict (not a copy); with ``discard_retries`` the retried
            steps under ``"discard_retries"`` as (t [s], component, substeps).
        """
        return self.algorithm.stats

    def check_state_support(self, required: bool) -> list[str]:
        """Names of the components whose FMU cannot get and set its state; with
        ``required`` a :class:`ScenarioError` naming the first one, before any FMU is
        instantiated.

        Parameters
        ----------
        required : bool
            Raise when a component's FMU lacks ``canGetAndSetFMUstate``.

        Returns
        -------
        list of str
            The components without state support, in component order.

        Raises
        ------
        ScenarioError
            ``required`` and a component lacks state support, or an FMU is not found.
        """
        missing = []
        for comp in self.system.components.values():
            path = resolve_fmu(comp.fmu, self.fmu_dir, self.system.fmu_dir).resolve()
            md = extracted(path)[1]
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
    def _instantiate(self):
        for comp in self.system.components.values():
            path = resolve_fmu(comp.fmu, self.fmu_dir, self.system.fmu_dir).resolve()
            inst = load_instance(path, comp.name)
            self.instances[comp.name] = inst
            try:
                inst.fmu.instantiate(callbacks=inst.callbacks, loggingOn=True)
            except Exception:
                raise MasterError(f"{comp.name}: fmi2Instantiate of {path.name} failed: "
                                  f"{inst.message()}") from None

    def _set_parameters(self, inst: Instance, params: dict, where: str):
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
                raise MasterError(f"{inst.name}: setting {name} = {value!r} failed: {inst.message()}") from None

    def _wire(self):
        """The global output vector (every output Real of every component), each FMU's
        input buffers from the connections, and :attr:`order`."""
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
            self._wire_inputs(inst, index)
        self.order = self._order()

    def _wire_inputs(self, inst: Instance, index: dict[str, int]) -> None:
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

    def initialize(self) -> None:
        """Instantiate, set parameters, wire the connections, leave initialisation mode
        consistently, then initialise the algorithm.

        Raises
        ------
        ScenarioError
            An FMU not found or without the state support the algorithm needs, an
            unknown parameter or a value of the wrong type, a connection end that is
            not a Real output / input.
        MasterError
            An FMU fails to instantiate, to take a parameter or to leave initialisation.
        """
        alg = self.algorithm
        self.without_state = (self.check_state_support(required=not alg.rollback_optional)
                              if alg.needs_rollback else [])
        ex = self.system.experiment
        self._instantiate()
        for inst in self.instances.values():
            comp = self.system.components[inst.name]
            inst.fmu.setupExperiment(startTime=ex.start_time, stopTime=ex.stop_time)
            inst.fmu.enterInitializationMode()
            self._set_parameters(inst, comp.parameters, comp.where)
        self._wire()
        self._consistent_start()
        self.have_prev = False
        self.Y_start = np.empty_like(self.Y)
        alg.initialize(self)

    def _consistent_start(self) -> None:
        """FMUs leave initialisation in the connection-graph order, each one first
        receiving the outputs of those already initialised (our FMUs compute their
        outputs when initialisation ends, so values copied earlier would be start values).
        Measured: without it the first step runs on gas and film forces of the inputs'
        start values, a kick worth 1–5 % of the peak torques over a 0.5 s run."""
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
                raise MasterError(f"{inst.name}: initialisation failed (status {status}): {inst.message()}")
            if inst.n_out:
                inst.fmu.fmi2GetReal(inst.fmu.component, inst.out_vr_c, inst.n_out, inst.out_c)
                done[inst.out_slice] = True

    # ---- what the algorithms step with -----------------------------------------------
    def set_stepping(self, order: list[str], gauss_seidel: bool) -> list[Instance]:
        """The instances of ``order``, in that order; with ``gauss_seidel`` each one's
        ``in_fresh`` marks the sources stepped before it (those of every other instance
        are cleared).

        Parameters
        ----------
        order : list of str
            Component names in calling order (a subset of :attr:`instances`).
        gauss_seidel : bool
            Mark the inputs whose source is stepped earlier in ``order`` as fresh; False:
            none is.

        Returns
        -------
        list of Instance
            The instances of ``order``.
        """
        stepping = [self.instances[n] for n in order]
        for inst in self.instances.values():
            inst.in_fresh = np.zeros(inst.n_in, dtype=bool)
        done: set[int] = set()
        for inst in stepping:
            inst.in_fresh = np.array([int(i) in done for i in inst.in_src], dtype=bool) if gauss_seidel \
                else np.zeros(inst.n_in, dtype=bool)
            done.update(range(inst.out_slice.start, inst.out_slice.stop))
        return stepping

    def push_and_step(self, inst: Instance, t: float, h: float) -> None:
        """One FMU's step (:meth:`Instance.step`). Ctrl-C is taken here, between FMU
        calls: raised inside a pythonfmu slave's Python code it would reach pythonfmu as
        an exception (fmi2Fatal, and a corrupted interpreter, measured for exceptions in
        slaves).

        Parameters
        ----------
        inst : Instance
            The FMU (its ``in_buf`` already gathered).
        t, h : float
            Start and size of the step [s].

        Raises
        ------
        KeyboardInterrupt
            A Ctrl-C or SIGTERM arrived since the last call (``t`` is kept as the
            interruption time); the FMU is not stepped.
        FMICallException
            An FMU call returned a status above warning.
        """
        if self._sigint:
            self._t_interrupt = t
            raise KeyboardInterrupt
        inst.step(t, h)

    def sweep(self, insts: list[Instance], t: float, h: float, gather: Callable[[Instance], None],
              gauss_seidel: bool, failure: Callable[..., Exception]) -> None:
        """Step ``insts`` from t over h: Jacobi (every input gathered first) or
        Gauss–Seidel (each FMU's inputs gathered just before its step); a failed FMU call
        raises ``failure(inst, t, h, exc)``.

        Parameters
        ----------
        insts : list of Instance
            The FMUs, in calling order.
        t, h : float
            Start and size of the step [s].
        gather : callable
            ``gather(inst)`` fills the instance's input buffer.
        gauss_seidel : bool
            Gather each input just before its FMU's step (else all before the first).
        failure : callable
            ``failure(inst, t, h, exc)`` → the exception to raise for an
            ``FMICallException`` (e.g. :func:`~cosimshaft.cosim.errors.step_failure`).

        Raises
        ------
        Exception
            What ``failure`` returns, for a failed FMU call.
        KeyboardInterrupt
            A pending Ctrl-C or SIGTERM (:meth:`push_and_step`).
        """
        if not gauss_seidel:
            for inst in insts:
                gather(inst)
        for inst in insts:
            if gauss_seidel:
                gather(inst)
            try:
                self.push_and_step(inst, t, h)
            except FMICallException as exc:
                raise failure(inst, t, h, exc) from None

    def all_finite(self) -> bool:
        """Every output in ``Y`` is finite.

        Returns
        -------
        bool
            No NaN or infinite entry in ``Y``.
        """
        return bool(np.isfinite(self.Y).all())

    def check_finite(self, t: float) -> None:
        """Raise the error naming the first output in ``Y`` that is not finite at ``t``.

        Parameters
        ----------
        t : float
            Time of the outputs [s], for the message.

        Raises
        ------
        MasterError
            An output in ``Y`` is NaN or infinite (the first one is named).
        """
        if not np.isfinite(self.Y).all():
            raise not_finite(self.out_names[int(np.flatnonzero(~np.isfinite(self.Y))[0])], t)

    # ---- stepping ---------------------------------------------------------------------
    def do_step(self, t: float, h: float, t_end: float | None = None) -> StepOutcome:
        """One communication step from t over h, by the algorithm (see
        :meth:`Algorithm.do_step <cosimshaft.cosim.algorithm.Algorithm.do_step>`).

        Parameters
        ----------
        t, h : float
            Start and size of the step [s].
        t_end : float, optional
            The communication point the step lands on when it was shortened to reach it;
            None: t + h.

        Returns
        -------
        StepOutcome
            Accepted, or rejected with a reason (the FMUs are back at t).
        """
        return self.algorithm.do_step(t, h, t_end)

    def _step_with_retries(self, t: float, h: float) -> None:
        """``do_step`` from t to t + h; a discarded step is rolled back and redone as 2^k
        equal substeps, k = 1 … discard_retries (see the class)."""
        if not self.discard_retries or not self.algorithm.raises_step_discarded:
            self.do_step(t, h)
            return
        if self._retry_states is None:
            self.check_state_support(required=True)
            self._retry_states = States(list(self.instances.values()))
        self._retry_states.save()
        Y0, Yp, have_prev = self.Y.copy(), self.Y_prev.copy(), self.have_prev
        for level in range(self.discard_retries + 1):
            n = 2 ** level
            try:
                for j in range(n):
                    self.do_step(t + j * h / n, h / n)
                break
            except StepDiscarded as exc:
                if level == self.discard_retries:
                    raise
                self._retry_states.restore()
                self.Y[:], self.Y_prev[:], self.have_prev = Y0, Yp, have_prev
                self.stats.setdefault("discard_retries", []).append((t, exc.component, 2 * n))
        # the next macro step extrapolates from the outputs at t, not at the last substep
        self.Y_prev[:] = Y0

    def _loop(self, result: Result) -> None:
        """Every step of the run, recorded into ``result``."""
        if self.algorithm.fixed_grid:
            self._fixed_grid_loop(result)
        else:
            self._adaptive_loop(result)
        self.algorithm.finish()

    def _fixed_grid_loop(self, result: Result) -> None:
        """``do_step`` per communication step (with the discard retries), recording every
        ``record_interval``; the algorithm's compiled loop where it has one."""
        ex = self.system.experiment
        h = ex.step_size
        n_steps = int(round((ex.stop_time - ex.start_time) / h))
        rec_every = 1 if ex.record_interval is None else max(1, int(round(ex.record_interval / h)))
        bar = self._progress(n_steps)
        fast = self.algorithm.fast_loop(self, result)
        if fast is not None:          # the same steps in C (bit-identical records)
            try:
                fast.run(n_steps, rec_every, ex.start_time, h, bar)
            finally:
                if bar is not None:
                    bar.close()
            return
        sample = self.algorithm.sample
        for k in range(n_steps):
            self._step_with_retries(ex.start_time + k * h, h)
            result.macro_steps = k + 1
            if (k + 1) % rec_every == 0:
                result.record(*sample(ex.start_time + (k + 1) * h))
            if bar is not None and (k + 1) % 500 == 0:
                bar.update(500)
        if bar is not None:
            bar.close()

    def _adaptive_loop(self, result: Result) -> None:
        """Steps of the size the algorithm proposes, cut to land on every record point
        (``record_interval``; without it every accepted step is recorded) and on
        stop_time; a rejected step is asked for again."""
        ex = self.system.experiment
        lo = ex.step_bounds[0]
        t, t_stop = ex.start_time, ex.stop_time
        rec = ex.record_interval
        k_rec = 1
        eps = 1e-12 * max(1.0, abs(t_stop))
        while t < t_stop - eps:
            target = t_stop if rec is None else min(t_stop, ex.start_time + k_rec * rec)
            h = self.algorithm.step_size()
            cut = t + h >= target - 0.5 * lo       # land on the record point / stop time
            if cut:
                h = target - t
            if not self.do_step(t, h, target if cut else None).accepted:
                continue
            t = target if cut else t + h
            result.macro_steps += 1
            if rec is None or cut and abs(t - (ex.start_time + k_rec * rec)) <= eps:
                result.record(*self.algorithm.sample(t))
                if rec is not None:
                    k_rec += 1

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

    # ---- run ----------------------------------------------------------------------------
    def run(self, out_csv: str | Path | None = None) -> Result:
        """Run the experiment; on an error or Ctrl-C the results recorded so far are
        written to ``out_csv`` before the exception propagates, and its message says
        what happened, at which time and where the results are.

        Ctrl-C and SIGTERM are taken (on the main thread only) at the next FMU call
        boundary; a second one interrupts at once. The FMUs are terminated and freed on
        every way out.

        Parameters
        ----------
        out_csv : str or Path, optional
            Results file (:meth:`Result.to_csv`); None: nothing written. Unwritable: the
            results go to a temporary file, named in the error.

        Returns
        -------
        Result
            Every recorded communication point, with the run's wall time, time spent
            in each FMU and the algorithm's statistics.

        Raises
        ------
        MasterError
            A failed FMU call, a non-finite output, a failed initialisation, or
            ``out_csv`` not writable; ``exc.result`` holds what was recorded (None for
            a failure before the start point was recorded), written to ``out_csv``
            first, which the message says.
        RunInterrupted
            Ctrl-C or SIGTERM: ``result`` and ``signum`` set, the results written to
            ``out_csv`` unless interrupted during initialisation.
        ScenarioError
            A scenario problem found while setting up (FMU, parameter, connection, a
            record larger than the machine's memory); nothing is written.
        """
        wall0 = time.perf_counter()
        result = None
        self._retry_states = None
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
            if self._retry_states is not None:
                self._retry_states.free()
                self._retry_states = None
            warnings = self._terminate()
            if result is not None:
                result.fmu_warnings = warnings
        if out_csv:
            self._write(result, out_csv)
        return result

    def _on_sigint(self, signum, frame):
        """First Ctrl-C (or SIGTERM): stop at the next FMU call boundary; a second one: at once."""
        self.signal_received = signum
        if self._sigint:
            raise KeyboardInterrupt
        self._sigint = True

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

    def _new_result(self, preallocated_rows: int | None = None) -> Result:
        """The record, holding the start point: on the fixed grid sized for the whole run
        up to ``preallocated_rows`` (default :data:`PREALLOCATED_ROWS`; beyond, it grows
        as it fills) and refused beyond this machine's memory; for adaptive steps one
        row per record point, or 1024 to start with."""
        ex = self.system.experiment
        if self.algorithm.fixed_grid:
            n_steps = int(round((ex.stop_time - ex.start_time) / ex.step_size))
            rec_every = 1 if ex.record_interval is None else max(1, int(round(ex.record_interval / ex.step_size)))
            rows = n_steps // rec_every + 1
            need = rows * (len(self.out_names) + 1) * 8
            if need > _physical_memory():
                raise ScenarioError(f"{self.system.name}: the record would need {need / 2**30:.3g} GiB "
                                    f"({rows} rows of {len(self.out_names)} outputs), more than this machine's "
                                    "memory; raise experiment.record_interval or shorten the run")
            cap = min(rows, PREALLOCATED_ROWS if preallocated_rows is None else preallocated_rows)
        elif ex.record_interval is None:
            cap = 1024
        else:
            cap = int(round((ex.stop_time - ex.start_time) / ex.record_interval)) + 1
        result = Result(self.system.name, self.out_names, self.out_units, cap)
        result.record(ex.start_time, self.Y)
        return result

    def _finish(self, result: Result, wall0: float):
        result.wall_time_s = time.perf_counter() - wall0
        result.fmu_seconds = {n: i.seconds for n, i in self.instances.items()}
        result.stats = dict(self.stats)

    def _terminate(self):
        """Release the algorithm's FMU states, terminate and free every instance (the
        libraries stay loaded: unloading and reloading pythonfmu's library in one
        process corrupts the heap at exit, measured). Returns the warnings the FMUs
        logged (:func:`fmu_warnings`), those of fmi2Terminate included."""
        self.algorithm.release()
        for inst in self.instances.values():
            try:
                inst.fmu.terminate()
            except Exception:
                pass
            try:
                inst.fmu.fmi2FreeInstance(inst.fmu.component)
            except Exception:
                pass
        warnings = fmu_warnings(self.instances.values())
        self.instances = {}
        return warnings


#: warnings kept per instance in ``Result.fmu_warnings`` (a discard retried at every
#: step would log thousands)
WARNINGS_PER_INSTANCE = 5


def fmu_warnings(instances) -> list[str]:
    """The fmi2Warning messages the instances logged, ``"<instance>: <message>"``, the
    first :data:`WARNINGS_PER_INSTANCE` of each and a count of the rest."""
    out = []
    for inst in instances:
        msgs = list(dict.fromkeys(m for s, m in inst.log if s == 1))
        out += [f"{inst.name}: {' '.join(m.split())}" for m in msgs[:WARNINGS_PER_INSTANCE]]
        if len(msgs) > WARNINGS_PER_INSTANCE:
            out.append(f"{inst.name}: … and {len(msgs) - WARNINGS_PER_INSTANCE} more warnings")
    return out
