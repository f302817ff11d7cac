"""Iterative (strong) coupling: fixed-point iteration of each macro step with rollback.

One macro step from t to t + h:

1. every FMU that can get and set its state saves it (fmi2GetFMUstate);
2. a predictor sweep: the plain Jacobi or Gauss–Seidel step of :class:`Master`
   (``experiment.sweep``), inputs held or extrapolated as configured;
3. corrector sweeps: the FMUs are set back to t (fmi2SetFMUstate) and stepped again
   with inputs from the latest iterate of the outputs at t + h, until the outputs stop
   changing: ``max |y_k+1 − y_k| / (abs_tolerance + tolerance·peak|y|) ≤ 1`` over the
   coupled outputs (peak: running maximum of each signal), or ``max_iterations`` sweeps.

The corrector input of a connection with extrapolation 1 is the mid-step value of the
line through the output at t and the iterate at t + h (a trapezoidal, second-order
coupling); a connection with extrapolation 0 keeps the value at t it had in the
predictor (some inputs are a start value by contract: the crank train integrates the
motor angle from phi_motor at the step start with omega_motor), so only extrapolated
connections are iterated. Converged, the step solves the coupled problem with that input
approximation; the remaining error is the FMUs' own.

``relaxation`` under-relaxes the iterate (x ← x + ω (G(x) − x)); ``aitken`` adapts ω
per sweep (vector Aitken Δ², Irons–Tuck form). An FMU without canGetAndSetFMUstate is
not iterated: its outputs are held at their value at t during the sweeps and it is
stepped once, after the others have converged, with the converged inputs.

Statistics (``Result.stats``): ``iterations`` (sweeps in total, predictor included),
``max_iterations_used``, ``unconverged_steps`` (steps that hit the cap, accepted anyway),
``not_rolled_back`` (components stepped once per step).
"""
from __future__ import annotations

import ctypes

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2FMUstate

from .master import Master, MasterError, _Instance


class _States:
    """One saved FMU state per instance (freed and re-taken per save)."""

    def __init__(self, insts: list[_Instance]):
        self.insts = insts
        self.handles = [fmi2FMUstate() for _ in insts]

    def save(self):
        for inst, st in zip(self.insts, self.handles):
            fmu = inst.fmu
            if st:
                fmu.fmi2FreeFMUstate(fmu.component, ctypes.byref(st))
            fmu.fmi2GetFMUstate(fmu.component, ctypes.byref(st))

    def restore(self):
        for inst, st in zip(self.insts, self.handles):
            inst.fmu.fmi2SetFMUstate(inst.fmu.component, st)

    def free(self):
        for inst, st in zip(self.insts, self.handles):
            if st:
                try:
                    inst.fmu.fmi2FreeFMUstate(inst.fmu.component, ctypes.byref(st))
                except Exception:
                    pass


class IterativeMaster(Master):
    """Fixed macro steps, each iterated to convergence with rollback (module docstring)."""

    needs_rollback = True
    #: an FMU without state support is stepped once per step instead of being an error
    rollback_optional = True

    def initialize(self) -> None:
        missing = self.check_state_support(required=not self.rollback_optional)
        super().initialize()
        ex = self.system.experiment
        gs = ex.sweep == "gauss-seidel"
        order = self.order if gs else list(self.instances)
        self._set_order([n for n in order if n not in missing], gs)
        self._once = [self.instances[n] for n in order if n in missing]
        self._states = _States(self._stepping)
        coupled = sorted({int(i) for inst in self.instances.values() for i in inst.in_src})
        self._coupled = np.array(coupled, dtype=np.intp)
        self._peak = np.abs(self.Y[self._coupled])
        self._X = np.empty(len(coupled))
        self._Y0 = np.empty_like(self.Y)
        self.stats = {"iterations": 0, "max_iterations_used": 0, "unconverged_steps": 0,
                      "steps": 0, "not_rolled_back": [i.name for i in self._once]}

    # ---- one sweep ------------------------------------------------------------------------
    def _corrector_inputs(self, inst: _Instance):
        if inst.n_in:
            y0 = self._Y0[inst.in_src]
            if inst.in_extrap.any():
                y0 = np.where(inst.in_extrap, 0.5 * (y0 + self.Y[inst.in_src]), y0)
            inst.in_buf[:] = y0

    def _sweep(self, insts, t: float, h: float, gather):
        if not self._gs:
            for inst in insts:
                gather(inst)
        for inst in insts:
            if self._gs:
                gather(inst)
            try:
                self._push_and_step(inst, t, h)
            except FMICallException as exc:
                self._step_failed(inst, t, h, exc)

    def _step_failed(self, inst: _Instance, t: float, h: float, exc):
        raise MasterError(f"{inst.name} failed at t = {t:.6g} s: {self._fmu_message(inst)}") from None

    def _converged_error(self) -> float:
        y = self.Y[self._coupled]
        np.maximum(self._peak, np.abs(y), out=self._peak)
        ex = self.system.experiment
        scale = ex.abs_tolerance + ex.tolerance * self._peak
        return float(np.max(np.abs(y - self._X) / scale)) if len(y) else 0.0

    # ---- one macro step -----------------------------------------------------------------
    def do_step(self, t: float, h: float) -> None:
        """One macro step from t to t + h, iterated to convergence."""
        ex = self.system.experiment
        self._Y_start[:] = self.Y
        self._Y0[:] = self.Y
        self._states.save()
        self._sweep(self._stepping, t, h, self._gather)           # predictor
        omega, r_prev = ex.relaxation, None
        n = 1
        while n < ex.max_iterations:
            self._X[:] = self.Y[self._coupled]
            self._states.restore()
            self._sweep(self._stepping, t, h, self._corrector_inputs)
            n += 1
            err = self._converged_error()
            if err <= 1.0:
                break
            if n == ex.max_iterations:
                self.stats["unconverged_steps"] += 1
                break
            r = self.Y[self._coupled] - self._X
            if ex.aitken and r_prev is not None:
                dr = r - r_prev
                den = float(dr @ dr)
                if den > 0:
                    omega = float(np.clip(-omega * float(r_prev @ dr) / den, 0.05, 1.95))
            r_prev = r
            if omega != 1.0:
                self.Y[self._coupled] = self._X + omega * r
        if self._once:
            self._sweep(self._once, t, h, self._corrector_inputs if n > 1 else self._gather)
        st = self.stats
        st["iterations"] += n
        st["steps"] += 1
        if n > st["max_iterations_used"]:
            st["max_iterations_used"] = n
        if not np.isfinite(self.Y).all():
            bad = self.out_names[int(np.flatnonzero(~np.isfinite(self.Y))[0])]
            raise MasterError(f"{bad} is not finite at t = {t + h:.6g} s")
        self.Y_prev[:] = self._Y_start
        self._have_prev = True

    def _terminate(self):
        states = getattr(self, "_states", None)
        if states is not None:
            states.free()
            self._states = None
        super()._terminate()
