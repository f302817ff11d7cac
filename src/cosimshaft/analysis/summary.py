"""The run summary (summary.json) and its short human-readable form."""
from __future__ import annotations

import numpy as np

from . import metrics

#: variables the summary is computed from
OMEGA = "crank.omegaj_1"        # crankshaft speed at the coupling-side journal
T_MOTOR = "crank.T_motor_end"
T_CRANK = "crank.T_crank_end"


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
            "warnings": list(getattr(result, "fmu_warnings", []))}


def summarize(result, scenario: str, n_rev: int = 10, max_order: int = 10) -> dict:
    t = result.time
    om = result[OMEGA]
    t_u, f0, mask = metrics.steady_window(t, om, n_rev)
    n = int(round((t_u[-1] - t_u[0]) * f0)) or 1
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
    facts = run_facts(result, scenario)
    return {"scenario": facts.pop("scenario"), **out, **facts}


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
        *warning_lines(s),
    ])


def warning_lines(s: dict) -> list[str]:
    """The summary's warnings, one line each, for the console."""
    return [f"  warning: {w}" for w in s.get("warnings", [])]
