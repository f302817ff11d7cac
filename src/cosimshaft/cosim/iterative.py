"""Iterative (strong) coupling: fixed-point iteration of each macro step with rollback.

One macro step from t to t + h:

1. every FMU that can get and set its state saves it (fmi2GetFMUstate);
2. a predictor sweep: the plain Jacobi or Gauss–Seidel step of the fixed-step algorithm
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

An fmi2Discard is a failure here (``discard_retries`` does not apply to it).

Statistics (``Result.stats``): ``iterations`` (sweeps in total, predictor included),
``max_iterations_used``, ``unconverged_steps`` (steps that hit the cap, accepted anyway),
``not_rolled_back`` (components stepped once per step).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .algorithm import ACCEPTED, Algorithm, StepOutcome
from .errors import step_failure
from .inputs import gather
from .instance import States

if TYPE_CHECKING:
    from .execution import Execution
    from .instance import Instance

#: the saved FMU states (kept under its former name)
_States = States


class IterativeAlgorithm(Algorithm):
    """Fixed macro steps, each iterated to convergence with rollback (module docstring).

    Configured by ``experiment``: ``sweep``, ``tolerance``, ``abs_tolerance``,
    ``max_iterations``, ``relaxation``, ``aitken``.

    Attributes
    ----------
    stepping : list of Instance
        The iterated FMUs (those with state support), in sweep order.
    states : States
        Their saved states at the step start.
    stats : dict
        ``iterations``, ``max_iterations_used``, ``unconverged_steps``, ``steps``,
        ``not_rolled_back``.
    """

    name = "iterative"
    needs_rollback = True
    #: an FMU without state support is stepped once per step instead of being an error
    rollback_optional = True

    def __init__(self):
        super().__init__()
        self.states: States | None = None

    def initialize(self, execution: Execution) -> None:
        self.execution = x = execution
        missing = x.without_state
        self.gauss_seidel = gs = x.system.experiment.sweep == "gauss-seidel"
        order = x.order if gs else list(x.instances)
        self.stepping = x.set_stepping([n for n in order if n not in missing], gs)
        self._once = [x.instances[n] for n in order if n in missing]
        self.states = States(self.stepping)
        coupled = sorted({int(i) for inst in x.instances.values() for i in inst.in_src})
        self._coupled = np.array(coupled, dtype=np.intp)
        self._peak = np.abs(x.Y[self._coupled])
        self._X = np.empty(len(coupled))
        self.stats = {"iterations": 0, "max_iterations_used": 0, "unconverged_steps": 0,
                      "steps": 0, "not_rolled_back": [i.name for i in self._once]}

    # ---- one sweep ------------------------------------------------------------------------
    def _predictor(self, inst: Instance) -> None:
        x = self.execution
        gather(inst, x.Y, x.Y_start, x.Y_prev, have_prev=x.have_prev, gauss_seidel=self.gauss_seidel)

    def _corrector(self, inst: Instance) -> None:
        x = self.execution
        gather(inst, x.Y, x.Y_start, x.Y_prev, have_prev=x.have_prev, stepped=True)

    def _sweep(self, insts: list[Instance], t: float, h: float, inputs) -> None:
        self.execution.sweep(insts, t, h, inputs, self.gauss_seidel, step_failure)

    def _converged_error(self) -> float:
        y = self.execution.Y[self._coupled]
        np.maximum(self._peak, np.abs(y), out=self._peak)
        ex = self.execution.system.experiment
        scale = ex.abs_tolerance + ex.tolerance * self._peak
        return float(np.max(np.abs(y - self._X) / scale)) if len(y) else 0.0

    # ---- one macro step -----------------------------------------------------------------
    def do_step(self, t: float, h: float, t_end: float | None = None) -> StepOutcome:
        """One macro step from t to t + h, iterated to convergence (accepted, with a
        remark when it hit ``max_iterations``)."""
        x = self.execution
        ex = x.system.experiment
        x.Y_start[:] = x.Y
        self.states.save()
        self._sweep(self.stepping, t, h, self._predictor)
        n, converged = self._iterate(t, h, ex)
        if self._once:
            self._sweep(self._once, t, h, self._corrector if n > 1 else self._predictor)
        st = self.stats
        st["iterations"] += n
        st["steps"] += 1
        if n > st["max_iterations_used"]:
            st["max_iterations_used"] = n
        x.check_finite(t + h)
        x.Y_prev[:] = x.Y_start
        x.have_prev = True
        return ACCEPTED if converged else StepOutcome(True, f"not converged in {n} sweeps")

    def _iterate(self, t: float, h: float, ex) -> tuple[int, bool]:
        """Corrector sweeps after the predictor until converged or ``max_iterations``:
        (sweeps made, predictor included; converged)."""
        x = self.execution
        omega, r_prev = ex.relaxation, None
        n = 1
        while n < ex.max_iterations:
            self._X[:] = x.Y[self._coupled]
            self.states.restore()
            self._sweep(self.stepping, t, h, self._corrector)
            n += 1
            err = self._converged_error()
            if err <= 1.0:
                break
            if n == ex.max_iterations:
                self.stats["unconverged_steps"] += 1
                return n, False
            r = x.Y[self._coupled] - self._X
            if ex.aitken and r_prev is not None:
                dr = r - r_prev
                den = float(dr @ dr)
                if den > 0:
                    omega = float(np.clip(-omega * float(r_prev @ dr) / den, 0.05, 1.95))
            r_prev = r
            if omega != 1.0:
                x.Y[self._coupled] = self._X + omega * r
        return n, True

    def release(self) -> None:
        if self.states is not None:
            self.states.free()
            self.states = None
