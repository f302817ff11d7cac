"""Variable communication step with error control and rollback.

Every step from t to t + h saves the state of every FMU (all must support
fmi2GetFMUstate/SetFMUstate; checked before any FMU is instantiated), makes one Jacobi
or Gauss–Seidel sweep (``experiment.sweep``) and estimates its coupling error:

``step_control = "error"``
    per connected input, the distance between the value the consumer held over the step
    (held, or extrapolated linearly over the unequal previous step for extrapolation 1;
    for a Gauss–Seidel source already at t + h, the end or the mid-step value) and the
    mid-step value of the actual source output, 0.5·(y(t) + y(t + h)) — the constant
    input that matches the true one to second order; scaled by
    ``abs_tolerance + tolerance·peak`` (running peak of |y| over the coupling signals of
    the same unit, so a signal starting at zero is judged on its peers' scale; a group
    still all zero at t — a start from rest — has no scale yet and is skipped for that
    step), max over inputs. The tolerance bounds this local input error; on the test
    oscillator the global error came out at 0.4 × tolerance with Gauss–Seidel sweeps,
    1.1–1.8 × with Jacobi sweeps.
``step_control = "energy"``
    in the spirit of ECCO (Sadjina et al. 2017): per declared power bond, the power each
    side sees — its own output times the input it received, e.g. T_out·ω_in on the crank
    side and T_in·ω_out on the motor side — differs when the coupling is not exact; the
    residual energy h·|P_1 − P_2| is scaled by ``abs_tolerance + tolerance·h·peak|P|``.

An error above 1 rejects the step: the FMUs are set back to t and the step is retried
with a smaller h; an FMU answering fmi2Discard (e.g. the crank train's pin-contact
blow-up guard) is treated the same way, with h/4. The accepted step sizes follow a PI
controller (Hairer–Wanner form, h·0.9·err^(−0.7/q)·err_prev^(0.4/q), factor in
[0.2, 5], no growth right after a rejection; q = 1 for held inputs, 2 with
extrapolation) within [step_min, step_max]; at step_min a step is accepted whatever its
error (counted as ``forced``). The execution cuts the steps to land on every record
point (``record_interval``; without it every accepted step is recorded) and on
stop_time; a step so cut does not shrink the next one.

Statistics (``Result.stats``): ``accepted``, ``rejected``, ``discarded``, ``forced``,
``h_min``, ``h_max``, ``h_mean`` of the accepted steps, ``rejections`` (the first 1000 as
(t, h, err)), ``step_times``/``step_sizes`` (every accepted step).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .algorithm import ACCEPTED, Algorithm, StepOutcome
from .errors import MasterError, step_failure
from .inputs import gather
from .instance import States

if TYPE_CHECKING:
    from .execution import Execution
    from .instance import Instance

SAFETY = 0.9
FAC_MIN, FAC_MAX = 0.2, 5.0


class _Discarded(Exception):
    def __init__(self, inst: Instance):
        self.inst = inst


class VariableStepAlgorithm(Algorithm):
    """Error- or energy-controlled communication step with rollback (module docstring).

    Configured by ``experiment``: ``sweep``, ``step_control``, ``tolerance``,
    ``abs_tolerance``, ``step_min``/``step_max`` (``step_bounds``), ``step_size`` (the
    first step); the execution runs it on adaptive steps (``fixed_grid`` is False),
    asking :meth:`step_size` for each.

    Attributes
    ----------
    states : States
        Every FMU's state at the step start (all must support it).
    stats : dict
        ``accepted``, ``rejected``, ``discarded``, ``forced``, ``rejections``,
        ``step_times``, ``step_sizes``, ``bond_energy_residual``; after the run
        ``h_min``, ``h_max``, ``h_mean``.
    """

    name = "variable-step"
    needs_rollback = True
    fixed_grid = False
    accepts_discard_retries = False

    def __init__(self):
        super().__init__()
        self.states: States | None = None

    def initialize(self, execution: Execution) -> None:
        self.execution = x = execution
        ex = x.system.experiment
        self.gauss_seidel = gs = ex.sweep == "gauss-seidel"
        self.stepping = x.set_stepping(x.order if gs else list(x.instances), gs)
        self.states = States(self.stepping)
        self._buffers()
        self._bonds = []
        index = {nm: i for i, nm in enumerate(x.out_names)}
        for b in x.system.power_bonds:
            e_in, f_in = x.system.bond_inputs(b)
            self._bonds.append((index[b.effort], index[b.flow], self._input_pos(e_in), self._input_pos(f_in)))
        self._peak_P = np.zeros(len(self._bonds))
        self._energy = ex.step_control == "energy"
        self._lo, self._hi = ex.step_bounds
        self._h = ex.step_size
        self._h_prev = None
        self._proposal = min(max(ex.step_size, self._lo), self._hi)
        self._err_prev, self._just_rejected = 1.0, False
        self.stats = {"accepted": 0, "rejected": 0, "discarded": 0, "forced": 0, "rejections": [],
                      "step_times": [], "step_sizes": [], "bond_energy_residual": 0.0}

    def _buffers(self) -> None:
        """All inputs in one buffer ``_U`` (the error estimate is one vector operation),
        their sources ``_S`` and the unit groups sharing a scale."""
        x = self.execution
        n = sum(i.n_in for i in self.stepping)
        self._U = np.zeros(n)
        src, ext, a = [], [], 0
        self._in_offset = {}
        for inst in self.stepping:
            self._in_offset[inst.name] = a
            inst.in_buf = self._U[a:a + inst.n_in]
            inst.in_c = np.ctypeslib.as_ctypes(inst.in_buf) if inst.n_in else None
            src.extend(inst.in_src)
            ext.extend(inst.in_extrap)
            a += inst.n_in
        self._S = np.array(src, dtype=np.intp)
        # signals of one unit share one scale (a signal starting at 0 borrows its peers')
        units = [x.out_units[i] for i in src]
        groups = {u: k for k, u in enumerate(dict.fromkeys(units))}
        self._group = np.array([groups[u] for u in units], dtype=np.intp)
        self._n_groups = len(groups)
        self._peak_in = np.zeros(self._n_groups)
        if len(src):
            np.maximum.at(self._peak_in, self._group, np.abs(x.Y[self._S]))
        self._order_q = 2 if any(ext) else 1

    def _input_pos(self, dst: str) -> int:
        comp, var = dst.split(".", 1)
        inst = self.execution.instances[comp]
        vr = inst.variables[var].valueReference
        return self._in_offset[comp] + int(np.flatnonzero(inst.in_vr == vr)[0])

    def step_size(self) -> float:
        return self._proposal

    # ---- one trial step ---------------------------------------------------------------------
    def _gather(self, inst: Instance) -> None:
        x = self.execution
        ratio = 0.5 * self._h / self._h_prev if self._h_prev else 0.0
        gather(inst, x.Y, x.Y_start, x.Y_prev, have_prev=bool(self._h_prev), gauss_seidel=self.gauss_seidel,
               ratio=ratio)

    def _step_failed(self, inst: Instance, t: float, h: float, exc) -> Exception:
        if getattr(exc, "status", None) == 2:         # fmi2Discard: retry smaller
            return _Discarded(inst)
        return step_failure(inst, t, h, exc, show_step=True)

    def _error(self, h: float) -> tuple[float, np.ndarray, np.ndarray]:
        x = self.execution
        ys = x.Y[self._S]
        peak_in = self._peak_in.copy()
        if len(ys):
            np.maximum.at(peak_in, self._group, np.abs(ys))
        ex = x.system.experiment
        if self._energy:
            P = np.array([[x.Y[e] * self._U[fi], self._U[ei] * x.Y[f]] for e, f, ei, fi in self._bonds])
            peak_P = np.maximum(self._peak_P, np.abs(P).max(axis=1))
            err = np.abs(P[:, 0] - P[:, 1]) * h / (ex.abs_tolerance + ex.tolerance * h * peak_P)
            self._last_residual = float(np.sum(np.abs(P[:, 0] - P[:, 1])) * h)
            return float(err.max()), peak_in, peak_P
        mid = 0.5 * (x.Y_start[self._S] + ys)
        err = np.abs(self._U - mid) / (ex.abs_tolerance + ex.tolerance * peak_in[self._group])
        # a group still identically zero at t has no scale yet (a start from rest): skip it
        err = err[self._peak_in[self._group] > 0]
        return (float(err.max()) if len(err) else 0.0), peak_in, self._peak_P

    def _try(self, t: float, h: float):
        """One sweep from t; returns the error, or None for a discarded step."""
        try:
            self.execution.sweep(self.stepping, t, h, self._gather, self.gauss_seidel, self._step_failed)
        except _Discarded as exc:
            self._discarded_by = exc.inst.name
            return None
        if not self.execution.all_finite():
            return np.inf, None, None
        return self._error(h)

    # ---- one step ---------------------------------------------------------------------------
    def do_step(self, t: float, h: float, t_end: float | None = None) -> StepOutcome:
        """One trial step from t over h: accepted (the controller proposes the next
        step), or rejected and rolled back (a smaller step proposed); at step_min
        accepted whatever its error (forced), or an error for non-finite outputs or a
        discard."""
        x, st = self.execution, self.stats
        x.Y_start[:] = x.Y
        self.states.save()
        self._h = h
        out = self._try(t, h)
        forced = False
        if out is None or not out[0] <= 1.0:
            err = np.inf if out is None else out[0]
            if out is None:
                st["discarded"] += 1
            fac = max(FAC_MIN, SAFETY * err ** (-1.0 / self._order_q)) if np.isfinite(err) else FAC_MIN
            if out is None:
                fac = 0.25
            if h > self._lo * (1 + 1e-9):           # reject: roll back, retry smaller
                return self._reject(t, h, err, fac, out)
            if not np.isfinite(err):
                bad = "a discarded step" if out is None else "non-finite outputs"
                raise MasterError(f"{bad} at t = {t:.6g} s with the smallest step, step_min = {self._lo:.3g} s")
            st["forced"] += 1
            forced = True
        self._accept(t, h, t_end, *out)
        return StepOutcome(True, "forced at step_min") if forced else ACCEPTED

    def _reject(self, t: float, h: float, err: float, fac: float, out) -> StepOutcome:
        st = self.stats
        st["rejected"] += 1
        if len(st["rejections"]) < 1000:
            st["rejections"].append((t, h, err))
        self.states.restore()
        self.execution.Y[:] = self.execution.Y_start
        self._proposal = max(self._lo, h * fac)
        self._just_rejected = True
        reason = (f"{self._discarded_by} discarded the step (fmi2Discard)" if out is None else
                  "non-finite outputs" if not np.isfinite(err) else f"error estimate {err:.3g} > 1")
        return StepOutcome(False, reason)

    def _accept(self, t: float, h: float, t_end: float | None, err: float, peak_in, peak_P) -> None:
        x, st, q = self.execution, self.stats, self._order_q
        self._peak_in = peak_in
        if peak_P is not None:
            self._peak_P = peak_P
        if self._energy:
            st["bond_energy_residual"] += self._last_residual
        x.Y_prev[:] = x.Y_start
        x.have_prev = True
        self._h_prev = h
        cut = t_end is not None
        st["accepted"] += 1
        st["step_times"].append(t_end if cut else t + h)
        st["step_sizes"].append(h)
        e = max(err, 1e-10)
        fac = SAFETY * e ** (-0.7 / q) * self._err_prev ** (0.4 / q)
        fac = min(FAC_MAX, max(FAC_MIN, fac))
        if self._just_rejected:
            fac = min(fac, 1.0)
        h_new = h * fac
        if cut:
            h_new = max(h_new, self._proposal) if err <= 1.0 else h_new
        self._proposal = min(self._hi, max(self._lo, h_new))
        self._err_prev = max(err, 1e-4)
        self._just_rejected = False

    def finish(self) -> None:
        st = self.stats
        sizes = np.array(st["step_sizes"]) if st["step_sizes"] else np.array([np.nan])
        st.update(h_min=float(sizes.min()), h_max=float(sizes.max()), h_mean=float(sizes.mean()))

    def release(self) -> None:
        if self.states is not None:
            self.states.free()
            self.states = None
