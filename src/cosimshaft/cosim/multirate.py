"""Multi-rate fixed-step master: component ``step_multiple`` m steps m·step_size.

The base step h is ``experiment.step_size``; at base step k every component with
k mod m = 0 steps from t_k over m·h (cut at stop_time). Components due at the same
point step slowest first, group by group (one group per multiple; Jacobi inside a
group), so a fast component sees the slow outputs already computed for the coming
interval:

* a source that has already stepped past t (a slower one, or one stepped earlier in this
  point's sweep) is **interpolated** linearly between its last step's start and end
  values, at the middle of the consumer's step;
* a source at t is held (extrapolation 0) or extrapolated linearly from its own last two
  points to the middle of the consumer's step (extrapolation 1).

With every multiple 1 this is the Jacobi master. The recorded values of a slow
component between its points are the same interpolants (not its future end values).

Statistics (``Result.stats``): ``steps`` per component.
"""
from __future__ import annotations

import numpy as np
from fmpy.fmi1 import FMICallException

from .master import Master, MasterError, _Instance
from .results import Result


class MultirateMaster(Master):
    """Per-component step multiples (module docstring)."""

    def initialize(self) -> None:
        super().initialize()
        ex = self.system.experiment
        mult = {n: self.system.components[n].step_multiple for n in self.instances}
        self._groups = [(m, [i for i in self.instances.values() if mult[i.name] == m])
                        for m in sorted(set(mult.values()), reverse=True)]
        self._Ya = self.Y.copy()                      # each output at its source's last step start
        self._Ta = np.full(len(self.Y), ex.start_time)
        self._Tb = np.full(len(self.Y), ex.start_time)  # time of the value in Y
        self._k = 0
        self._t_stop = ex.stop_time
        self._Yrec = np.empty_like(self.Y)
        self.stats = {"steps": {n: 0 for n in self.instances}, "step_multiple": mult}

    def _mr_gather(self, inst: _Instance, t: float, H: float):
        if not inst.n_in:
            return
        S = inst.in_src
        yb, ya, ta, tb = self.Y[S], self._Ya[S], self._Ta[S], self._Tb[S]
        span = tb - ta
        eps = 1e-12 * max(1.0, abs(t))
        ahead = tb > t + eps
        tau = np.where(ahead, np.minimum(t + 0.5 * H, tb), t + 0.5 * H)
        use = (ahead | inst.in_extrap) & (span > 0)
        w = np.where(use, (tau - tb) / np.where(span > 0, span, 1.0), 0.0)
        inst.in_buf[:] = yb + (yb - ya) * w

    def do_step(self, t: float, h: float) -> None:
        k = self._k
        for m, group in self._groups:
            if k % m:
                continue
            H = min(m * h, self._t_stop - t)
            for inst in group:
                self._mr_gather(inst, t, H)
            for inst in group:
                sl = inst.out_slice
                self._Ya[sl] = self.Y[sl]
                try:
                    self._push_and_step(inst, t, H)
                except FMICallException:
                    raise MasterError(f"{inst.name} failed at t = {t:.6g} s: {self._fmu_message(inst)}") from None
                self._Ta[sl] = t
                self._Tb[sl] = t + H
                self.stats["steps"][inst.name] += 1
        self._k = k + 1
        if not np.isfinite(self.Y).all():
            bad = self.out_names[int(np.flatnonzero(~np.isfinite(self.Y))[0])]
            raise MasterError(f"{bad} is not finite at t = {t + h:.6g} s")

    def _recorded(self, t: float) -> np.ndarray:
        """Outputs at t: a slow component's interpolant between its points."""
        span = self._Tb - self._Ta
        w = np.where((self._Tb > t) & (span > 0), (t - self._Tb) / np.where(span > 0, span, 1.0), 0.0)
        np.multiply(self.Y - self._Ya, w, out=self._Yrec)
        self._Yrec += self.Y
        return self._Yrec

    def _loop(self, result: Result) -> None:
        ex = self.system.experiment
        h = ex.step_size
        n_steps = int(round((ex.stop_time - ex.start_time) / h))
        rec_every = 1 if ex.record_interval is None else max(1, int(round(ex.record_interval / h)))
        for k in range(n_steps):
            t = ex.start_time + k * h
            self.do_step(t, h)
            result.macro_steps = k + 1
            if (k + 1) % rec_every == 0:
                result.record(t + h, self._recorded(t + h))
