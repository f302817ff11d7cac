"""Multi-rate fixed-step coupling: component ``step_multiple`` m steps m·step_size.

The base step h is ``experiment.step_size``; at base step k every component with
k mod m = 0 steps from t_k over m·h (cut at stop_time). Components due at the same
point step slowest first, group by group (one group per multiple; Jacobi inside a
group), so a fast component sees the slow outputs already computed for the coming
interval (:func:`~cosimshaft.cosim.inputs.gather_multirate`):

* a source that has already stepped past t (a slower one, or one stepped earlier in this
  point's sweep) is **interpolated** linearly between its last step's start and end
  values, at the middle of the consumer's step;
* a source at t is held (extrapolation 0) or extrapolated linearly from its own last two
  points to the middle of the consumer's step (extrapolation 1).

With every multiple 1 this is the Jacobi coupling (to rounding: the interpolation
weights come from the step times, not the fixed-step algorithm's equal-step form). The
recorded values of a slow component between its points are the same interpolants (not
its future end values).

Why not a decimation factor of :class:`~cosimshaft.cosim.fixed_step.FixedStepAlgorithm`
(libcosim's multi-rate): the slowest-first groups, the per-output step times and the
interpolated record are this algorithm's own, and its arithmetic differs from the
fixed-step one in the last bit even with every multiple 1.

Statistics (``Result.stats``): ``steps`` per component.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from fmpy.fmi1 import FMICallException

from .algorithm import ACCEPTED, Algorithm, StepOutcome
from .errors import step_failure
from .inputs import gather_multirate

if TYPE_CHECKING:
    from .execution import Execution


class MultirateAlgorithm(Algorithm):
    """Per-component step multiples (module docstring).

    Configured by each component's ``step_multiple`` and ``experiment.step_size`` (the
    base step); runs on the execution's fixed grid of base steps.

    Attributes
    ----------
    stats : dict
        ``steps`` (per component) and ``step_multiple``.
    """

    name = "multirate"
    accepts_discard_retries = False

    def initialize(self, execution: Execution) -> None:
        self.execution = x = execution
        ex = x.system.experiment
        self.stepping = x.set_stepping(list(x.instances), False)
        mult = {n: x.system.components[n].step_multiple for n in x.instances}
        self._groups = [(m, [i for i in x.instances.values() if mult[i.name] == m])
                        for m in sorted(set(mult.values()), reverse=True)]
        self._Ya = x.Y.copy()                      # each output at its source's last step start
        self._Ta = np.full(len(x.Y), ex.start_time)
        self._Tb = np.full(len(x.Y), ex.start_time)  # time of the value in Y
        self._k = 0
        self._t_stop = ex.stop_time
        self._t_end = ex.start_time
        self._Yrec = np.empty_like(x.Y)
        self.stats = {"steps": {n: 0 for n in x.instances}, "step_multiple": mult}

    def do_step(self, t: float, h: float, t_end: float | None = None) -> StepOutcome:
        """Base step k from t over h: every group due at k, slowest first."""
        x = self.execution
        k = self._k
        for m, group in self._groups:
            if k % m:
                continue
            H = min(m * h, self._t_stop - t)
            for inst in group:
                gather_multirate(inst, x.Y, self._Ya, self._Ta, self._Tb, t, H)
            for inst in group:
                sl = inst.out_slice
                self._Ya[sl] = x.Y[sl]
                try:
                    x.push_and_step(inst, t, H)
                except FMICallException as exc:
                    raise step_failure(inst, t, H, exc) from None
                self._Ta[sl] = t
                self._Tb[sl] = t + H
                self.stats["steps"][inst.name] += 1
        self._k = k + 1
        self._t_end = t + h
        x.check_finite(t + h)
        return ACCEPTED

    def sample(self, t: float) -> tuple[float, np.ndarray]:
        """The outputs at the end of the last base step, t_k + h as that step computed it
        (not the clock's start + (k+1)·h): a slow component's interpolant between its
        points."""
        t = self._t_end
        x = self.execution
        span = self._Tb - self._Ta
        w = np.where((self._Tb > t) & (span > 0), (t - self._Tb) / np.where(span > 0, span, 1.0), 0.0)
        np.multiply(x.Y - self._Ya, w, out=self._Yrec)
        self._Yrec += x.Y
        return t, self._Yrec
