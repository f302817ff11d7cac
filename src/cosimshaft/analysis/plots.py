"""Report plots of a run (PNG)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import metrics
from .summary import OMEGA, T_CRANK, T_MOTOR
from .figures import pyplot as _plt, save as _save


def run_plots(result, summary: dict, out: Path) -> list[Path]:
    """Coupling torque vs time and vs crank angle, torque order spectrum, crank speed."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t = result.time
    f0 = summary["f0_hz"]
    t_u, _, mask = metrics.steady_window(t, result[OMEGA], summary["window_revolutions"])
    files = []

    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t, result[T_MOTOR] / 1e3, lw=0.8, label="motor end")
    ax.plot(t, result[T_CRANK] / 1e3, lw=0.8, label="crankshaft end")
    ax.axvspan(t[mask][0], t[-1], color="0.9", zorder=0, label="analysis window")
    ax.set(xlabel="time [s]", ylabel="coupling torque [kN·m]", title="Coupling torque")
    ax.grid(alpha=0.3)
    ax.legend()
    files.append(_save(fig, out / "torque_time.png"))

    theta = "crank.theta_1"
    fig, ax = plt.subplots(figsize=(9, 4))
    ang = np.mod(np.degrees(result[theta][mask]), 360.0)
    wrap = np.flatnonzero(np.diff(ang) < 0) + 1          # break the line at each revolution
    for name, label, col in ((T_MOTOR, "motor end", "C0"), (T_CRANK, "crankshaft end", "C1")):
        y = result[name][mask] / 1e3
        for k, seg in enumerate(np.split(np.arange(len(ang)), wrap)):
            ax.plot(ang[seg], y[seg], lw=0.7, color=col, alpha=0.6, label=label if k == 0 else None)
    ax.set(xlabel="crank angle of throw 1 [deg]", ylabel="coupling torque [kN·m]", xlim=(0, 360),
           xticks=range(0, 361, 45), title="Coupling torque vs crank angle (every revolution of the window)")
    ax.grid(alpha=0.3)
    ax.legend()
    files.append(_save(fig, out / "torque_angle.png"))

    n = summary["window_revolutions"]
    fig, ax = plt.subplots(figsize=(9, 4))
    for name, label in ((T_MOTOR, "motor end"), (T_CRANK, "crankshaft end")):
        orders, amp = metrics.order_spectrum(t, result[name], f0, n, t_u=t_u)
        keep = (orders > 0.25) & (orders <= 12.5)
        ax.plot(orders[keep], amp[keep], lw=1.0, label=label)
    ax.set(xlabel=f"order of f0 = {f0:.2f} Hz", ylabel="amplitude [N·m]", title="Coupling torque spectrum",
           xticks=range(1, 13))
    ax.grid(alpha=0.3)
    ax.legend()
    files.append(_save(fig, out / "torque_spectrum.png"))

    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t, result[OMEGA], lw=0.8, label="crankshaft (journal 1)")
    if "motor.omega" in result:
        ax.plot(t, result["motor.omega"], lw=0.8, label="motor rotor")
    ax.set(xlabel="time [s]", ylabel="speed [rad/s]",
           title=f"Crank speed, ζ = {summary['zeta']:.4f} (analysis window)")
    ax.grid(alpha=0.3)
    ax.legend()
    files.append(_save(fig, out / "crank_speed.png"))
    return files


