"""The run summary (summary.json) and its short human-readable form."""
from __future__ import annotations

import numpy as np

from . import metrics, window

#: variables the summary is computed from
OMEGA = "crank.omegaj_1"        # crankshaft speed at the coupling-side journal
T_MOTOR = "crank.T_motor_end"
T_CRANK = "crank.T_crank_end"

#: units of the summary's numeric keys (summary.json ``units``); a key holding a dict of
#: numbers (``harmonics``, ``fmu_seconds``) gives the unit of each of its values, a dotted
#: key (``window.start_s``) one value of a nested dict
UNITS = {
    "f0_hz": "Hz", "window_revolutions": "-", "omega_mean": "rad/s", "omega_min": "rad/s",
    "omega_max": "rad/s", "zeta": "-", "peak_T_motor_end": "N·m", "peak_T_crank_end": "N·m",
    "mean_T_crank_end": "N·m", "harmonics": "N·m",
    **{f"window.{k}": u for k, u in window.WINDOW_UNITS.items()},
}
#: units of :func:`run_facts`' numeric keys
FACT_UNITS = {"sim_time_s": "s", "wall_time_s": "s", "macro_steps": "-", "fmu_seconds": "s"}


def has_train(result) -> bool:
    """Whether the result holds the crank train's signals the summary is made of."""
    return all(n in result for n in (OMEGA, T_MOTOR, T_CRANK))


def run_facts(result, scenario: str) -> dict:
    """What every run has: its name, the simulated and wall time, steps, time per FMU, and
    the warnings its FMUs logged."""
    t = result.time
    return {"scenario": scenario, "sim_time_s": float(t[-1] - t[0]), "wall_time_s": float(result.wall_time_s),
            "macro_steps": int(result.macro_steps),
            "fmu_seconds": {k: float(v) for k, v in result.fmu_seconds.items()},
            "warnings": list(getattr(result, "fmu_warnings", [])), "units": dict(FACT_UNITS)}


def summarize(result, scenario: str, n_rev: int = 10, max_order: int = 10,
              analysis_start: float | None = None, system=None) -> dict:
    """The run's summary (summary.json) over its analysis window
    (:func:`cosimshaft.analysis.window.analysis_window`): the last ``n_rev`` whole
    revolutions, never before the run settled (a run that has not settled: its last 5);
    with ``analysis_start`` [s] all whole revolutions from it. ``system`` (the System that ran) says whether the train has pin
    clearance (then ζ wants >= 100 revolutions). Keys: the metrics, ``window``, the run
    facts, ``warnings`` (the FMUs' and the window's) and ``units``.

    Raises
    ------
    cosimshaft.analysis.window.WindowError
        ``analysis_start`` leaves no whole revolution.
    """
    t = result.time
    om = result[OMEGA]
    clearance = window.has_clearance(system) if system is not None else False
    win = window.analysis_window(result, "crank", n_rev, analysis_start, clearance=clearance)
    t_u, f0, mask = win.t_u, win.f0, win.mask
    n = win.revolutions
    om_w = om[mask]
    out = {
        "f0_hz": f0,
        "window_revolutions": n,
        "omega_mean": float(np.mean(om_w)),
        "omega_min": float(np.min(om_w)),
        "omega_max": float(np.max(om_w)),
        "zeta": metrics.nonuniformity(om_w),
        "peak_T_motor_end": float(np.max(np.abs(result[T_MOTOR][mask]))),
        "peak_T_crank_end": float(np.max(np.abs(result[T_CRANK][mask]))),
        "mean_T_crank_end": float(np.mean(result[T_CRANK][mask])),
        "harmonics": {str(k): v for k, v in
                      metrics.harmonics(t, result[T_CRANK], f0, n, max_order, t_u=t_u).items()},
    }
    out["window"] = win.as_dict()
    facts = run_facts(result, scenario)
    facts["warnings"] += win.warnings
    units = UNITS | facts.pop("units")
    return {"scenario": facts.pop("scenario"), **out, **facts, "units": units}


def human(s: dict) -> str:
    h = s["harmonics"]
    top = sorted(h.items(), key=lambda kv: -kv[1])[:3]
    rpm = s["omega_mean"] * 30 / np.pi
    return "\n".join([
        f"scenario {s['scenario']}: {s['sim_time_s']:.3g} s simulated in {s['wall_time_s']:.2f} s "
        f"({s['macro_steps']} steps)",
        f"  f0 = {s['f0_hz']:.3f} Hz ({rpm:.1f} rpm), omega {s['omega_min']:.2f} … {s['omega_max']:.2f} rad/s, "
        f"zeta = {s['zeta']:.4f}",
        f"  peak coupling torque: motor end {s['peak_T_motor_end'] / 1e3:.3f} kN·m, "
        f"crank end {s['peak_T_crank_end'] / 1e3:.3f} kN·m (mean {s['mean_T_crank_end'] / 1e3:.3f} kN·m)",
        "  strongest crank-end torque orders: " + ", ".join(f"{k}× {v:.0f} N·m" for k, v in top),
        *window_lines(s),
        *warning_lines(s),
    ])


def window_lines(s: dict) -> list[str]:
    """The analysis window of the summary's values, one line (none without ``window``)."""
    w = s.get("window")
    if not w:
        return []
    settled = "has not settled" if w["settled_at_s"] is None else f"settled at {w['settled_at_s']:.3f} s"
    return [f"  analysis window {w['start_s']:.3f} … {w['end_s']:.3f} s: {w['revolutions']} revolutions "
            f"(the run {settled})"]


def warning_lines(s: dict) -> list[str]:
    """The summary's warnings, one line each, for the console."""
    return [f"  warning: {w}" for w in s.get("warnings", [])]
