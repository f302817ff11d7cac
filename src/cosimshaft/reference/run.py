"""Running the reference: a system integrated as one ODE and recorded like a
co-simulation (:func:`run_monolithic`), and the consistent start values it gives the
co-simulation (:func:`consistent_start`)."""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..cosim.results import Result
from ..cosim.system import System
from .compiled import CompiledModel, _VMModel
from .model import MAX_STEP, MonolithicModel

_COMPILED: dict[str, CompiledModel] = {}


def _step(model: MonolithicModel, interval: float, step: float | None, max_step: float) -> tuple[float, int]:
    """(h, steps per record interval): ``step`` rounded down to divide the interval, or
    the model's default step."""
    if step is None:
        return model.default_step(interval, max_step)
    n_sub = max(1, math.ceil(interval / step * (1 - 1e-9)))
    return interval / n_sub, n_sub


def _stepper(model: MonolithicModel, compiled: bool):
    if not compiled:
        return _VMModel(model)
    stepper = CompiledModel(model)
    _COMPILED[str(stepper.path)] = stepper      # keep the library loaded
    return stepper


def _integrate(res: Result, stepper, model: MonolithicModel, x, p, h: float, n_sub: int, n_rec: int,
               t0: float, interval: float) -> None:
    """Advance x over n_rec record intervals in chunks of ≈ 0.05 s, recording each;
    ``res.fmu_seconds["monolithic"]`` accumulates the time inside the stepper. Raises
    FloatingPointError (after recording the finite records) on a non-finite state or a
    pin penetration beyond ``blowup_factor`` × the clearance."""
    chunk = max(1, round(0.05 / interval))
    limit = model.crank.blowup_factor
    done = 0
    while done < n_rec:
        n = min(chunk, n_rec - done)
        tic = time.perf_counter()
        ys, pen, rc = stepper.run(x, p, h, n_sub, n)
        res.fmu_seconds["monolithic"] += time.perf_counter() - tic
        if rc:
            k_ok = (rc - 1) // n_sub if rc > 0 else 0
            for r in range(k_ok):
                res.record(t0 + (done + r + 1) * interval, ys[r])
            t_bad = t0 + (done * n_sub + rc) * h
            raise FloatingPointError(f"monolithic reference: the state became non-finite at "
                                     f"t = {t_bad:.6g} s (RK4 step {h:.3g} s too large for the "
                                     "contact stiffness; pass a smaller step)")
        for r in range(n):
            res.record(t0 + (done + r + 1) * interval, ys[r])
        done += n
        res.macro_steps = done * n_sub
        if pen > limit:
            raise FloatingPointError(f"monolithic reference: pin penetration reached {pen:.1f}× "
                                     f"the clearance by t = {t0 + done * interval:.6g} s "
                                     f"(limit blowup_factor = {limit:g})")


def run_monolithic(system: System, step: float | None = None, max_step: float = MAX_STEP,
                   compiled: bool = True, out_csv: str | Path | None = None) -> Result:
    """Integrate ``system`` as one ODE (:class:`MonolithicModel`) and record every output
    at the experiment's record interval (or step size) under the co-simulation's column
    names.

    Parameters
    ----------
    system : System
        A system of the standard topology; its experiment gives start, stop and the
        record interval.
    step : float, optional
        The RK4 step [s], rounded down to divide the record interval; default
        :meth:`MonolithicModel.default_step` with ``max_step``.
    max_step : float
        Upper bound of the default step [s].
    compiled : bool
        Step in compiled C (default) or in CasADi's virtual machine (slow).
    out_csv : str or Path, optional
        Where to write the result as CSV (also when the run fails part-way).

    Returns
    -------
    Result
        The recorded outputs; ``result.step`` is the RK4 step, ``result.macro_steps`` the
        number of RK4 steps, ``result.fmu_seconds`` is ``{"monolithic": seconds inside
        the integrator}``.

    Raises ScenarioError for a system the reference does not integrate, FloatingPointError
    when the state becomes non-finite or a pin penetration exceeds ``blowup_factor``.
    """
    wall0 = time.perf_counter()
    system.validate()
    ex = system.experiment
    model = MonolithicModel(system)
    interval = ex.record_interval or ex.step_size
    h, n_sub = _step(model, interval, step, max_step)
    n_rec = round((ex.stop_time - ex.start_time) / interval)
    stepper = _stepper(model, compiled)
    x = model.initial_state()
    p = np.ascontiguousarray(model.pvec, dtype=float)
    res = Result(system.name, model.out_names, model.out_units, n_rec + 1)
    y0, _ = stepper.outputs(x, p)
    res.record(ex.start_time, y0)
    res.step = h
    res.fmu_seconds = {"monolithic": 0.0}
    try:
        _integrate(res, stepper, model, x, p, h, n_sub, n_rec, ex.start_time, interval)
    finally:
        res.wall_time_s = time.perf_counter() - wall0
        if out_csv:
            res.to_csv(out_csv)
    return res


def consistent_start(system: System) -> dict[str, float]:
    """Start values for the inputs fed by crank-train outputs, equal to the crank
    train's outputs at its initial state.

    Without them the GasForce and OilFilmBearing FMUs compute their outputs at
    initialisation from their own input start values (θ = 0, x = stroke; the default
    equilibrium), and the crank train's first communication step integrates with those:
    a kick that the lightly damped torsional modes carry through a short run. Apply with
    ``for k, v in consistent_start(s).items(): s.set(k, v)``.

    Parameters
    ----------
    system : System
        A system of the standard topology.

    Returns
    -------
    dict of str to float
        ``{"gas.theta_1": …, "bearing1.x": …}``: every connected input of a component
        other than the motor fed by a crank-train output.
    """
    model = MonolithicModel(system)
    y, _ = model.out(model.initial_state(), model.pvec)
    values = dict(zip(model.out_names, np.asarray(y).ravel()))
    crank = model.top.crank
    return {c.dst: float(values[c.src]) for c in system.connections
            if c.src.split(".", 1)[0] == crank and c.src in values
            and c.dst.split(".", 1)[0] != model.top.motor}
