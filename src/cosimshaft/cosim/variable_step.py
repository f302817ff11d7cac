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
error (counted as ``forced``). Steps are cut to land on every record point
(``record_interval``; without it every accepted step is recorded) and on stop_time.

Statistics (``Result.stats``): ``accepted``, ``rejected``, ``discarded``, ``forced``,
``h_min``, ``h_max``, ``h_mean`` of the accepted steps, ``rejections`` (the first 1000 as
(t, h, err)), ``step_times``/``step_sizes`` (every accepted step).
"""
from __future__ import annotations

import numpy as np
from fmpy.fmi1 import FMICallException

from .iterative import IterativeMaster
from .master import MasterError, _Instance
from .results import Result

SAFETY = 0.9
FAC_MIN, FAC_MAX = 0.2, 5.0


class _Discarded(Exception):
    def __init__(self, inst: _Instance):
        self.inst = inst


class VariableStepMaster(IterativeMaster):
    """Error- or energy-controlled communication step with rollback (module docstring)."""

    rollback_optional = False

    def initialize(self) -> None:
        super().initialize()
        ex = self.system.experiment
        # all inputs in one buffer, so the error estimate is one vector operation
        insts = self._stepping
        n = sum(i.n_in for i in insts)
        self._U = np.zeros(n)
        src, ext, a = [], [], 0
        self._in_offset = {}
        for inst in insts:
            self._in_offset[inst.name] = a
            inst.in_buf = self._U[a:a + inst.n_in]
            inst.in_c = np.ctypeslib.as_ctypes(inst.in_buf) if inst.n_in else None
            src.extend(inst.in_src)
            ext.extend(inst.in_extrap)
            a += inst.n_in
        self._S = np.array(src, dtype=np.intp)
        # signals of one unit share one scale (a signal starting at 0 borrows its peers')
        units = [self.out_units[i] for i in src]
        groups = {u: k for k, u in enumerate(dict.fromkeys(units))}
        self._group = np.array([groups[u] for u in units], dtype=np.intp)
        self._n_groups = len(groups)
        self._peak_in = np.zeros(self._n_groups)
        if len(src):
            np.maximum.at(self._peak_in, self._group, np.abs(self.Y[self._S]))
        self._order_q = 2 if any(ext) else 1
        self._bonds = []
        index = {nm: i for i, nm in enumerate(self.out_names)}
        for b in self.system.power_bonds:
            e_in, f_in = self.system.bond_inputs(b)
            self._bonds.append((index[b.effort], index[b.flow], self._input_pos(e_in), self._input_pos(f_in)))
        self._peak_P = np.zeros(len(self._bonds))
        self._energy = ex.step_control == "energy"
        self._h = ex.step_size
        self._h_prev = None
        self.stats = {"accepted": 0, "rejected": 0, "discarded": 0, "forced": 0, "rejections": [],
                      "step_times": [], "step_sizes": [], "bond_energy_residual": 0.0}

    def _input_pos(self, dst: str) -> int:
        comp, var = dst.split(".", 1)
        inst = self.instances[comp]
        vr = inst.variables[var].valueReference
        return self._in_offset[comp] + int(np.flatnonzero(inst.in_vr == vr)[0])

    # ---- one trial step ---------------------------------------------------------------------
    def _vs_gather(self, inst: _Instance):
        if not inst.n_in:
            return
        y = self.Y[inst.in_src]
        if inst.in_extrap.any():
            y0 = self._Y0[inst.in_src]
            if self._h_prev:
                ext = y0 + (y0 - self.Y_prev[inst.in_src]) * (0.5 * self._h / self._h_prev)
            else:
                ext = y0
            mid = np.where(inst.in_fresh, 0.5 * (y + y0), ext) if self._gs else ext
            y = np.where(inst.in_extrap, mid, y)
        inst.in_buf[:] = y

    def _step_failed(self, inst: _Instance, t: float, h: float, exc):
        if getattr(exc, "status", None) == 2:         # fmi2Discard: retry smaller
            raise _Discarded(inst)
        raise MasterError(f"{inst.name} failed at t = {t:.6g} s (step {h:.3g} s): {self._fmu_message(inst)}") from None

    def _error(self, h: float) -> tuple[float, np.ndarray, np.ndarray]:
        ys = self.Y[self._S]
        peak_in = self._peak_in.copy()
        if len(ys):
            np.maximum.at(peak_in, self._group, np.abs(ys))
        ex = self.system.experiment
        if self._energy:
            P = np.array([[self.Y[e] * self._U[fi], self._U[ei] * self.Y[f]] for e, f, ei, fi in self._bonds])
            peak_P = np.maximum(self._peak_P, np.abs(P).max(axis=1))
            err = np.abs(P[:, 0] - P[:, 1]) * h / (ex.abs_tolerance + ex.tolerance * h * peak_P)
            self._last_residual = float(np.sum(np.abs(P[:, 0] - P[:, 1])) * h)
            return float(err.max()), peak_in, peak_P
        mid = 0.5 * (self._Y0[self._S] + ys)
        err = np.abs(self._U - mid) / (ex.abs_tolerance + ex.tolerance * peak_in[self._group])
        # a group still identically zero at t has no scale yet (a start from rest): skip it
        err = err[self._peak_in[self._group] > 0]
        return (float(err.max()) if len(err) else 0.0), peak_in, self._peak_P

    def _try(self, t: float, h: float):
        """One sweep from t; returns the error, or None for a discarded step."""
        try:
            self._sweep(self._stepping, t, h, self._vs_gather)
        except _Discarded:
            return None
        if not np.isfinite(self.Y).all():
            return np.inf, None, None
        return self._error(h)

    # ---- the loop ---------------------------------------------------------------------------
    def _loop(self, result: Result) -> None:
        ex = self.system.experiment
        lo, hi = ex.step_bounds
        t, t_end = ex.start_time, ex.stop_time
        rec = ex.record_interval
        k_rec = 1
        eps = 1e-12 * max(1.0, abs(t_end))
        h = min(max(ex.step_size, lo), hi)
        err_prev = 1.0
        just_rejected = False
        st = self.stats
        q = self._order_q
        while t < t_end - eps:
            target = t_end if rec is None else min(t_end, ex.start_time + k_rec * rec)
            h_try = h
            cut = False
            if t + h_try >= target - 0.5 * lo:       # land on the record point / stop time
                h_try, cut = target - t, True
            self._Y0[:] = self.Y
            self._states.save()
            self._h = h_try
            out = self._try(t, h_try)
            if out is None or not out[0] <= 1.0:
                err = np.inf if out is None else out[0]
                if out is None:
                    st["discarded"] += 1
                fac = max(FAC_MIN, SAFETY * err ** (-1.0 / q)) if np.isfinite(err) else FAC_MIN
                if out is None:
                    fac = 0.25
                if h_try > lo * (1 + 1e-9):           # reject: roll back, retry smaller
                    st["rejected"] += 1
                    if len(st["rejections"]) < 1000:
                        st["rejections"].append((t, h_try, err))
                    self._states.restore()
                    self.Y[:] = self._Y0
                    h = max(lo, h_try * fac)
                    just_rejected = True
                    continue
                if not np.isfinite(err):
                    bad = "a discarded step" if out is None else "non-finite outputs"
                    raise MasterError(f"{bad} at t = {t:.6g} s with the smallest step, step_min = {lo:.3g} s")
                st["forced"] += 1
            err, peak_in, peak_P = out
            self._peak_in = peak_in
            if peak_P is not None:
                self._peak_P = peak_P
            if self._energy:
                st["bond_energy_residual"] += self._last_residual
            # accepted
            self.Y_prev[:] = self._Y0
            self._have_prev = True
            self._h_prev = h_try
            t = target if cut else t + h_try
            st["accepted"] += 1
            st["step_times"].append(t)
            st["step_sizes"].append(h_try)
            result.macro_steps += 1
            e = max(err, 1e-10)
            fac = SAFETY * e ** (-0.7 / q) * err_prev ** (0.4 / q)
            fac = min(FAC_MAX, max(FAC_MIN, fac))
            if just_rejected:
                fac = min(fac, 1.0)
            h_new = h_try * fac
            if cut:
                h_new = max(h_new, h) if err <= 1.0 else h_new
            h = min(hi, max(lo, h_new))
            err_prev = max(err, 1e-4)
            just_rejected = False
            if rec is None or cut and abs(t - (ex.start_time + k_rec * rec)) <= eps:
                result.record(t, self.Y)
                if rec is not None:
                    k_rec += 1
        sizes = np.array(st["step_sizes"]) if st["step_sizes"] else np.array([np.nan])
        st.update(h_min=float(sizes.min()), h_max=float(sizes.max()), h_mean=float(sizes.mean()))

    def _new_result(self) -> Result:
        ex = self.system.experiment
        cap = 1024 if ex.record_interval is None else int(round((ex.stop_time - ex.start_time) / ex.record_interval)) + 1
        result = Result(self.system.name, self.out_names, self.out_units, cap)
        result.record(ex.start_time, self.Y)
        return result
