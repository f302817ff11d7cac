"""One figure of chosen variables of a run (``cosimshaft plot``): against time or crank
angle, one panel per unit, the analysis window shaded (time) or alone (angle)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import pyplot, save

#: x-axis labels of the two kinds of plot
X_LABELS = {"time": "time [s]", "angle": "crank angle of throw 1 [deg]"}


def plot_variables(path, x, series, vs: str = "time", window=None, title: str = "") -> Path:
    """Write ``path`` (PNG): each series against ``x``, one panel per unit (in order of
    first appearance), sharing the x axis.

    Parameters
    ----------
    path : str or Path
        The PNG file (its folder is created).
    x : ndarray, shape (n,)
        Time [s] (``vs="time"``) or crank angle in [0, 360) deg (``vs="angle"``: the line
        is broken where the angle wraps, one trace per revolution).
    series : sequence of (str, str, ndarray)
        ``(name, unit label, values)`` per variable, values of shape (n,) already in the
        unit of the label ("" when it has none).
    vs : {"time", "angle"}
        What ``x`` is.
    window : (float, float), optional
        ``(t_start, t_end)`` [s] of the analysis window, shaded on a time plot (for an
        angle plot pass the window's samples only; the title says so).
    title : str
        Figure title.

    Returns
    -------
    Path
        The written PNG.

    Raises
    ------
    ValueError
        ``vs`` is neither "time" nor "angle", or no series is given.
    """
    if vs not in X_LABELS:
        raise ValueError(f"vs = {vs!r}: time or angle")
    if not series:
        raise ValueError("no variable to plot")
    plt = pyplot()
    units: list[str] = []
    for _, unit, _ in series:
        if unit not in units:
            units.append(unit)
    fig, axes = plt.subplots(len(units), 1, figsize=(9, 1.2 + 2.6 * len(units)), sharex=True, squeeze=False)
    axes = axes[:, 0]
    x = np.asarray(x, dtype=float)
    breaks = np.flatnonzero(np.diff(x) < 0) + 1 if vs == "angle" else np.array([], dtype=int)
    segments = np.split(np.arange(len(x)), breaks)
    for k, (name, unit, y) in enumerate(series):
        ax = axes[units.index(unit)]
        colour = f"C{k % 10}"
        y = np.asarray(y, dtype=float)
        for j, seg in enumerate(segments):
            ax.plot(x[seg], y[seg], lw=0.8, color=colour, alpha=0.7 if vs == "angle" else 1.0,
                    label=name if j == 0 else None)
    for unit, ax in zip(units, axes):
        ax.set_ylabel(f"[{unit}]" if unit else "[-]")
        ax.grid(alpha=0.3)
        if window is not None and vs == "time":
            ax.axvspan(window[0], window[1], color="0.9", zorder=0, label="analysis window")
        ax.legend(fontsize=8, loc="best")
    if vs == "angle":
        axes[-1].set(xlim=(0, 360), xticks=range(0, 361, 45))
    axes[-1].set_xlabel(X_LABELS[vs])
    if title:
        axes[0].set_title(title)
    return save(fig, path)
