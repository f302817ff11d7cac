"""Lateral figures of a run (PNG), each drawn only when its outputs were recorded and are
not identically zero:

* ``journal_orbits.png``: main-journal orbits over the analysis window with the radial clearance
  circle (bearing frame, x horizontal along the cylinders, y up; µm);
* ``rub.png``: rub depth δ = max(e − c, 0) of every journal over time (µm), and the rub
  friction moment (N·m) when recorded (not drawn when no journal rubs);
* ``pin_contact.png``: crosshead-pin contact force (kN) and penetration (µm) over time;
* ``piston_errors.png``: piston displacement (µm), velocity (m/s) and acceleration (m/s²)
  minus the ideal joint's, over time.

The analysis window is shaded on every plot over time. Outputs are read as
``<prefix>.<name>_<i>`` (``crank.xj_1`` …), SI units.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import pyplot as _plt, save as _save
from .plots import shade_window


def numbered(result, name: str, prefix: str = "crank") -> list[int]:
    """The numbers i = 1, 2, … for which ``<prefix>.<name>_<i>`` is recorded (stops at the
    first gap)."""
    out, i = [], 1
    while f"{prefix}.{name}_{i}" in result:
        out.append(i)
        i += 1
    return out


def _nonzero(result, names) -> bool:
    return any(np.any(result[n] != 0.0) for n in names)


def lateral_plots(result, clearances: dict, window: dict, out, prefix: str = "crank"):
    """Every lateral figure the run's record allows, written into ``out``.

    Parameters
    ----------
    result : Result
        The run.
    clearances : dict of int to float
        Radial clearance [m] of each main journal j (the CrankTrain's ``c_bearing_j``).
    window : dict
        The analysis window (:func:`cosimshaft.analysis.plots.analysis_window`).
    out : Path
        The folder (created).
    prefix : str
        The CrankTrain component's name.

    Returns
    -------
    figures : dict of str to Path
        Title → PNG, in the order above.
    notes : list of str
        Why a figure was not drawn (outputs not recorded, or identically zero).
    """
    out = Path(out)
    figs, notes = {}, []
    js = [j for j in numbered(result, "xj", prefix) if f"{prefix}.yj_{j}" in result]
    jnames = [f"{prefix}.{q}_{j}" for j in js for q in ("xj", "yj")]
    if not js:
        notes.append(f"journal orbits: no journal centres ({prefix}.xj_j, {prefix}.yj_j) recorded")
    elif not _nonzero(result, jnames):
        notes.append("journal orbits and rub: the journals are held centred (rigid support)")
    else:
        figs["main-journal orbits"] = plot_orbits(result, js, clearances, window, out / "journal_orbits.png", prefix)
        if any(np.any(_rub(result, j, clearances, prefix) > 0.0) for j in js):
            figs["rub depth"] = plot_rub(result, js, clearances, window, out / "rub.png", prefix)
        else:
            notes.append("rub depth: identically zero (every journal stays inside its clearance)")
    for title, fn, need, path in (("crosshead-pin contact", plot_pin_contact, ("F_contact", "pen"),
                                   "pin_contact.png"),
                                  ("piston motion errors", plot_piston_errors, ("x_err", "v_err", "a_err"),
                                   "piston_errors.png")):
        throws = [i for i in numbered(result, need[0], prefix)
                  if all(f"{prefix}.{q}_{i}" in result for q in need)]
        names = [f"{prefix}.{q}_{i}" for i in throws for q in need]
        if not throws:
            notes.append(f"{title}: {', '.join(f'{prefix}.{q}_i' for q in need)} not recorded")
        elif not _nonzero(result, names):
            notes.append(f"{title}: identically zero (ideal crosshead pins)")
        else:
            figs[title] = fn(result, throws, window, out / path, prefix)
    return figs, notes


def _journal_xy(result, j: int, mask, prefix: str):
    return 1e6 * result[f"{prefix}.xj_{j}"][mask], 1e6 * result[f"{prefix}.yj_{j}"][mask]


def plot_orbits(result, journals, clearances: dict, window: dict, path, prefix: str = "crank") -> Path:
    """Orbits [µm] of the journals over the analysis window, one panel each, with the
    clearance circle of radius ``clearances[j]`` [m] and the largest eccentricity."""
    plt = _plt()
    n = len(journals)
    fig, axs = plt.subplots(1, n, figsize=(min(3.0 * n, 12.0), 3.6), squeeze=False)
    th = np.linspace(0.0, 2.0 * np.pi, 361)
    for ax, j in zip(axs[0], journals):
        x, y = _journal_xy(result, j, window["mask"], prefix)
        c = 1e6 * float(clearances.get(j) or 0.0)
        ax.plot(x, y, lw=0.7, color="C0")
        if c > 0:
            ax.plot(c * np.cos(th), c * np.sin(th), "k--", lw=0.8, label=f"clearance {c:.0f} µm")
            ax.legend(fontsize=7, loc="lower right")
        e = float(np.max(np.hypot(x, y))) if len(x) else 0.0
        ax.set_title(f"journal {j}: e max {e:.1f} µm", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [µm]")
        ax.grid(alpha=0.3)
    axs[0][0].set_ylabel("y [µm]")
    fig.suptitle(f"Main-journal orbits over the analysis window ({window['t0']:.3f}–{window['t1']:.3f} s, "
                 "bearing frame)", fontsize=10)
    return _save(fig, path)


def _rub(result, j: int, clearances: dict, prefix: str):
    """Rub depth [m] of journal j: the recorded ``rub_j``, else from the orbit."""
    if f"{prefix}.rub_{j}" in result:
        return result[f"{prefix}.rub_{j}"]
    c = float(clearances.get(j) or 0.0)
    e = np.hypot(result[f"{prefix}.xj_{j}"], result[f"{prefix}.yj_{j}"])
    return np.maximum(e - c, 0.0) if c > 0 else np.zeros_like(e)


def plot_rub(result, journals, clearances: dict, window: dict, path, prefix: str = "crank") -> Path:
    """Rub depth [µm] of every journal over time [s]; below it the rub friction moment
    ``M_rub_j`` [N·m] when recorded; the window shaded."""
    plt = _plt()
    has_m = all(f"{prefix}.M_rub_{j}" in result for j in journals)
    fig, axs = plt.subplots(2 if has_m else 1, 1, figsize=(9, 5.5 if has_m else 3.6), sharex=True,
                            squeeze=False)
    t = result.time
    for j in journals:
        axs[0][0].plot(t, 1e6 * _rub(result, j, clearances, prefix), lw=0.8, label=f"journal {j}")
        if has_m:
            axs[1][0].plot(t, result[f"{prefix}.M_rub_{j}"], lw=0.8, label=f"journal {j}")
    axs[0][0].set(ylabel="rub depth [µm]", title="Rub depth (eccentricity beyond the radial clearance)")
    if has_m:
        axs[1][0].set(ylabel="rub friction moment [N·m]")
    for (ax,) in axs:
        shade_window(ax, window)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=5, loc="upper left")
    axs[-1][0].set_xlabel("time [s]")
    return _save(fig, path)


def plot_pin_contact(result, throws, window: dict, path, prefix: str = "crank") -> Path:
    """Crosshead-pin contact force [kN] and penetration [µm] of every throw over time [s],
    the window shaded."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    t = result.time
    for i in throws:
        a1.plot(t, result[f"{prefix}.F_contact_{i}"] / 1e3, lw=0.7, label=f"throw {i}")
        a2.plot(t, 1e6 * result[f"{prefix}.pen_{i}"], lw=0.7, label=f"throw {i}")
    a1.set(ylabel="contact force [kN]", title="Crosshead-pin contact")
    a2.set(ylabel="penetration [µm]", xlabel="time [s]")
    for ax in (a1, a2):
        shade_window(ax, window)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=5, loc="upper left")
    return _save(fig, path)


def plot_piston_errors(result, throws, window: dict, path, prefix: str = "crank") -> Path:
    """Piston displacement [µm], velocity [m/s] and acceleration [m/s²] errors against the
    ideal joint, every throw, over time [s], the window shaded."""
    plt = _plt()
    fig, axs = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    t = result.time
    rows = (("x_err", 1e6, "displacement error [µm]"), ("v_err", 1.0, "velocity error [m/s]"),
            ("a_err", 1.0, "acceleration error [m/s²]"))
    for ax, (q, scale, label) in zip(axs, rows):
        for i in throws:
            ax.plot(t, scale * result[f"{prefix}.{q}_{i}"], lw=0.7, label=f"throw {i}")
        ax.set_ylabel(label)
        shade_window(ax, window)
        ax.grid(alpha=0.3)
    axs[0].set_title("Piston motion minus the ideal joint's")
    axs[0].legend(fontsize=7, ncol=5, loc="upper left")
    axs[-1].set_xlabel("time [s]")
    return _save(fig, path)
