"""Report plots of a run (PNG): coupling torque over time and over crank angle, its order
spectra (stems, with the API 618 separation bands around the torsional natural
frequencies when they are given) and the crank speed in rpm. The analysis window of the
summary is shaded on every plot over time.

File names (in the results folder): ``torque_time.png``, ``torque_angle.png``,
``torque_spectrum.png``, ``crank_speed.png``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import metrics
from . import window as _window
from .summary import OMEGA, T_CRANK, T_MOTOR
from .figures import pyplot as _plt, save as _save

#: rad/s → rpm
RPM = 30.0 / np.pi
#: API 618's separation of a torsional natural frequency from running speed (±10 %)
API618_BAND = 0.10
#: the orders drawn in the spectra
ORDER_RANGE = (0.25, 12.5)
ENDS = ((T_MOTOR, "motor end", "C0"), (T_CRANK, "crankshaft end", "C1"))


def analysis_window(result, summary: dict, samples_per_rev: int = 256) -> dict:
    """The window the summary's values are taken over.

    The summary's ``window`` (``start_s``, ``end_s`` [s], ``revolutions``:
    :func:`cosimshaft.analysis.window.analysis_window`); a summary without one (an older
    summary.json): the last ``window_revolutions`` whole revolutions of f0 ending at the
    record's end, as :func:`metrics.steady_window` takes them.

    Parameters
    ----------
    result : Result
        The run (its ``time`` [s]).
    summary : dict
        The run summary (``f0_hz`` [Hz], ``window`` or ``window_revolutions``).
    samples_per_rev : int
        Samples per revolution of the uniform grid ``t_u``.

    Returns
    -------
    dict
        ``t0``, ``t1`` [s] (start, end), ``n_rev``, ``f0`` [Hz], ``mask`` (the raw samples
        inside), ``t_u`` (uniform grid over the window [s]), ``t_half`` [s] (start of the
        record's last half, over which f0 is taken) and ``settled_at_s`` [s] (None: not
        settled or not known).
    """
    t = result.time
    f0 = float(summary["f0_hz"])
    win = summary.get("window")
    if not isinstance(win, dict):
        n = int(summary["window_revolutions"])
        win = {"start_s": float(t[-1]) - n / f0, "end_s": float(t[-1]), "revolutions": n}
    t_u, mask = _window.from_dict(t, win, f0, samples_per_rev)
    return {"t0": float(win["start_s"]), "t1": float(win["end_s"]), "n_rev": int(win["revolutions"]),
            "f0": f0, "mask": mask, "t_u": t_u, "t_half": float(t[0] + 0.5 * (t[-1] - t[0])),
            "settled_at_s": win.get("settled_at_s"), "criterion": win.get("criterion", "")}


def shade_window(ax, window: dict) -> None:
    """Shade the analysis window ``window["t0"]`` … ``window["t1"]`` [s] on a time axis."""
    ax.axvspan(window["t0"], window["t1"], color="0.9", zorder=0,
               label=f"analysis window ({window['n_rev']} rev)")


def run_plots(result, summary: dict, out: Path, modes=None) -> list[Path]:
    """The four torsional PNGs of a run, written into ``out``.

    Parameters
    ----------
    result : Result
        The run (coupling torques [N·m], throw-1 angle [rad], speeds [rad/s]).
    summary : dict
        Its summary (:func:`~cosimshaft.analysis.summary.summarize`).
    out : Path
        The folder (created).
    modes : sequence of float, optional
        Torsional natural frequencies [Hz]: the spectra show API 618's ±10 % band around
        each; None or empty: no bands.

    Returns
    -------
    list of Path
        ``torque_time.png``, ``torque_angle.png``, ``torque_spectrum.png``,
        ``crank_speed.png``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    w = analysis_window(result, summary)
    return [plot_torque_time(result, w, out / "torque_time.png"),
            plot_torque_angle(result, w, out / "torque_angle.png"),
            plot_torque_spectrum(result, w, out / "torque_spectrum.png", modes),
            plot_crank_speed(result, summary, w, out / "crank_speed.png")]


def plot_torque_time(result, window: dict, path) -> Path:
    """Coupling torque [kN·m] at both ends over time [s], the window shaded."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    for name, label, col in ENDS:
        ax.plot(result.time, result[name] / 1e3, lw=0.8, color=col, label=label)
    shade_window(ax, window)
    ax.set(xlabel="time [s]", ylabel="coupling torque [kN·m]", title="Coupling torque")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def plot_torque_angle(result, window: dict, path, theta: str = "crank.theta_1") -> Path:
    """Coupling torque [kN·m] at both ends over the crank angle of throw 1 [deg], every
    revolution of the window."""
    plt = _plt()
    mask = window["mask"]
    fig, ax = plt.subplots(figsize=(9, 4))
    ang = np.mod(np.degrees(result[theta][mask]), 360.0)
    wrap = np.flatnonzero(np.diff(ang) < 0) + 1          # break the line at each revolution
    for name, label, col in ENDS:
        y = result[name][mask] / 1e3
        for k, seg in enumerate(np.split(np.arange(len(ang)), wrap)):
            ax.plot(ang[seg], y[seg], lw=0.7, color=col, alpha=0.6, label=label if k == 0 else None)
    ax.set(xlabel="crank angle of throw 1 [deg]", ylabel="coupling torque [kN·m]", xlim=(0, 360),
           xticks=range(0, 361, 45),
           title=f"Coupling torque vs crank angle (every revolution of the window, {window['n_rev']} rev)")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def plot_torque_spectrum(result, window: dict, path, modes=None) -> Path:
    """Order spectra [kN·m] of the coupling torque at both ends over the window, as stems,
    one panel per end; API 618's ±10 % band around each torsional natural frequency
    ``modes`` [Hz] (in orders of f0) shaded."""
    plt = _plt()
    f0, n = window["f0"], window["n_rev"]
    lo, hi = ORDER_RANGE
    fig, axs = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for ax, (name, label, col) in zip(axs, ENDS):
        orders, amp = metrics.order_spectrum(result.time, result[name], f0, n, t_u=window["t_u"])
        keep = (orders > lo) & (orders <= hi)
        st = ax.stem(orders[keep], amp[keep] / 1e3, linefmt=col, markerfmt="o", basefmt="0.6")
        st.markerline.set(markersize=3, color=col)
        st.stemlines.set_linewidth(1.0)
        _api618_bands(ax, modes or (), f0, with_labels=ax is axs[0])
        ax.set(ylabel="amplitude [kN·m]", title=f"{label}: coupling torque, orders of f0 over {n} rev")
        ax.grid(alpha=0.3)
        if ax is axs[0] and modes:
            ax.legend(fontsize=8, loc="upper right")
    axs[-1].set(xlabel=f"order of f0 = {f0:.2f} Hz", xticks=range(1, 13), xlim=(0, hi + 0.25))
    return _save(fig, path)


def _api618_bands(ax, modes, f0: float, with_labels: bool) -> None:
    """Shade f·(1 ± :data:`API618_BAND`) of each frequency f [Hz] in orders of f0 [Hz]."""
    lo, hi = ORDER_RANGE
    for k, f in enumerate(modes):
        a, b = f * (1 - API618_BAND) / f0, f * (1 + API618_BAND) / f0
        if b < lo or a > hi:
            continue
        lab = f"torsional mode {f:.1f} Hz ± {100 * API618_BAND:g} % (API 618)" if with_labels else None
        ax.axvspan(a, b, color="tab:red", alpha=0.12, zorder=0, label=lab)
        ax.axvline(f / f0, color="tab:red", lw=0.8, ls="--", zorder=0)


def plot_crank_speed(result, summary: dict, window: dict, path) -> Path:
    """Crank speed (journal 1) and motor rotor speed [rpm] over time [s], the window
    shaded."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(result.time, result[OMEGA] * RPM, lw=0.8, label="crankshaft (journal 1)")
    if "motor.omega" in result:
        ax.plot(result.time, result["motor.omega"] * RPM, lw=0.8, label="motor rotor")
    shade_window(ax, window)
    ax.set(xlabel="time [s]", ylabel="speed [rpm]",
           title=f"Crank speed, ζ = {summary['zeta']:.4f} over the analysis window")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)
