"""The plot of a transient run (``transient.png``): speed with the resonance passages
marked, coupling and air-gap torques, and the stator current of an induction-dq motor,
over time on one axis."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import pyplot as _plt, save as _save
from .summary import T_CRANK, T_MOTOR
from .transient import MOTOR_SPEED, T_AIR_GAP, _excitation

RPM = 30.0 / np.pi


def plot_transient(result, summary: dict, path) -> Path:
    """Speed [rpm] (passages as dots, labelled order/mode), torques [kN·m] and, when
    recorded, the stator current [A] over time [s]."""
    plt = _plt()
    current = "motor.I_s" in result and np.any(result["motor.I_s"] != 0)
    fig, axes = plt.subplots(3 if current else 2, 1, figsize=(10, 8.5 if current else 6.5), sharex=True)
    from .transient import _from
    result = _from(result, result.time[0])          # without the initialisation row
    t = result.time
    ax = axes[0]
    if MOTOR_SPEED in result:
        ax.plot(t, result[MOTOR_SPEED] * RPM, lw=0.8, color="C0")
    for p in summary.get("passages", []):
        ax.plot(p["t"], p["rpm"], "o", ms=4, color="C3")
        ax.annotate(f"{_excitation(p['order'])}/m{p['mode']}", (p["t"], p["rpm"]),
                    textcoords="offset points", xytext=(3, -10), fontsize=7, color="C3")
    ax.set(ylabel="motor speed [rpm]", title=f"{summary.get('scenario', '')}: speed, torsional resonance passages "
           "(order / mode)")
    ax = axes[1]
    for name, label, col in ((T_AIR_GAP, "air gap", "C2"), (T_MOTOR, "coupling, motor end", "C0"),
                             (T_CRANK, "coupling, crank end", "C1")):
        if name in result:
            ax.plot(t, result[name] / 1e3, lw=0.6, color=col, label=label)
    for key, col in (("T_motor_end", "C0"), ("T_air_gap", "C2")):
        if f"peak_{key}" in summary:
            ax.plot(summary[f"t_peak_{key}"], summary[f"peak_{key}"] / 1e3, "v", color=col, ms=7)
    ax.set(ylabel="torque [kN·m]")
    ax.legend(loc="upper right", fontsize=8)
    if current:
        axes[2].plot(t, result["motor.I_s"], lw=0.7, color="C4")
        axes[2].set(ylabel="stator current [A rms]")
    axes[-1].set(xlabel="time [s]")
    start = summary.get("window", {}).get("start_s", t[0])
    for a in axes:
        a.grid(alpha=0.3)
        if start > t[0]:            # before the event: the model settling, not summarised
            a.axvspan(t[0], start, color="0.85", alpha=0.5, lw=0)
    return _save(fig, path)
