"""Plots of a sweep: each ranking criterion over a 2-D grid as a heat map (e.g. CPC × SBC,
the paper's Table 6 / Fig. 22a), or against the swept value for a 1-D grid."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _value(rec: dict, key: str, scale: float) -> float:
    v = rec.get("metrics", {}).get(key) if rec.get("status") == "ok" else None
    try:
        return float(v) * scale
    except (TypeError, ValueError):
        return float("nan")


def plot_sweep(result, criteria, path: str | Path) -> Path | None:
    """Write ``path`` (PNG): one panel per criterion ``(key, label, unit, scale)``. A 2-D
    grid gives heat maps (first axis down, second across; failed cases hatched), a 1-D grid
    lines; other grids give no plot (returns None)."""
    from .figures import pyplot

    plt = pyplot()

    axes = result.axes
    if len(axes) not in (1, 2) or not criteria:
        return None
    n = len(criteria)
    fig, panels = plt.subplots(1, n, figsize=(3.9 * n, 3.6), squeeze=False)
    index = {tuple(c.params[a.name] for a in axes): r for c, r in zip(result.cases, result.records)}
    for ax, (key, label, unit, scale) in zip(panels[0], criteria):
        title = f"{label} [{unit}]" if unit else label
        if len(axes) == 1:
            x = np.array(axes[0].values)
            y = np.array([_value(index[(v,)], key, scale) for v in axes[0].values])
            ax.plot(x, y, "o-")
            bad = ~np.isfinite(y)
            for xv in x[bad]:
                ax.axvline(xv, color="0.6", ls=":", lw=1)
            ax.set_xlabel(axes[0].label)
            ax.grid(True, alpha=0.3)
        else:
            rows, cols = axes[0].values, axes[1].values
            Z = np.array([[_value(index[(r, c)], key, scale) for c in cols] for r in rows])
            masked = np.ma.masked_invalid(Z)
            im = ax.imshow(masked, origin="lower", cmap="viridis", aspect="auto")
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
            for i in range(len(rows)):
                for j in range(len(cols)):
                    if np.isfinite(Z[i, j]):
                        ax.text(j, i, f"{Z[i, j]:.3g}", ha="center", va="center", fontsize=8,
                                color="w" if im.norm(Z[i, j]) < 0.5 else "k")
                    else:
                        ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="xx",
                                                   color="0.5"))
                        failed = index[(rows[i], cols[j])].get("status") != "ok"
                        ax.text(j, i, "failed" if failed else "n/a", ha="center", va="center",
                                fontsize=8, color="0.3")
            ax.set_xticks(range(len(cols)), [f"{v:g}" for v in cols])
            ax.set_yticks(range(len(rows)), [f"{v:g}" for v in rows])
            ax.set_xlabel(axes[1].label)
            ax.set_ylabel(axes[0].label)
        ax.set_title(title, fontsize=10)
    fig.suptitle("sweep: ranking criteria (lower is better)", fontsize=11)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
