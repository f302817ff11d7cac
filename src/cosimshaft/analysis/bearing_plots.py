"""Bearing plots: pressure field, coefficients vs ε, journal-centre locus (PNG, Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cosimshaft.physics import bearing_short as bs
from cosimshaft.physics import reynolds_sor as rs
from .figures import pyplot as _plt, save as _save

FRAME_NOTE = "bearing frame: x horizontal, y up, load on the journal in -y, rotation x→y"


def plot_pressure_field(film: rs.Film, path: Path, title: str = "") -> Path:
    """Contours of the dimensionless pressure P(θ, λ) and its mid-plane profile."""
    plt = _plt()
    g = film.grid
    th = np.degrees(np.r_[g.theta, 2 * np.pi])
    P = np.c_[film.P, film.P[:, :1]]
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    cs = a.contourf(th, g.lam, P, levels=30, cmap="viridis")
    fig.colorbar(cs, ax=a, label="P = p c² / (2 μ ω R²)")
    a.contour(th, g.lam, (P > 0).astype(float), levels=[0.5], colors="w", linewidths=0.8)
    a.set_ylabel("λ = 2z/L")
    a.set_title(title or f"Reynolds-BC pressure, ε = {film.eps:.3g}, L/D = {g.ld:.3g}, "
                f"grid {g.s.m}×{g.s.n}")
    mid = g.s.n // 2
    b.plot(th, P[mid], "k-")
    b.set_xlabel("θ from the line of centres (minimum film at 0°), deg, in the rotation direction")
    b.set_ylabel("P at λ = 0")
    b.grid(True, alpha=0.3)
    return _save(fig, path)


def plot_coefficients(tables, ld: float, path: Path) -> Path:
    """K̄ = Kc/W and C̄ = Ccω/W vs ε at one L/D (tables) with the short-bearing closed form."""
    plt = _plt()
    eps = np.linspace(tables.eps_coef[0], tables.eps_coef[-1], 120)
    fd = [tables.coefficients_at(ld, e) for e in eps]
    es = np.linspace(0.05, 0.95, 120)
    sh = [bs.dimensionless_coefficients(e) for e in es]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    names = ("xx", "xy", "yx", "yy")
    for ax, key, idx, lab in ((axes[0], "Kbar", 0, "K̄ = K c / W"), (axes[1], "Cbar", 1, "C̄ = C c ω / W")):
        for k, n in enumerate(names):
            line, = ax.plot(eps, [d[key].ravel()[k] for d in fd], label=f"{n} FD")
            ax.plot(es, [s[idx].ravel()[k] for s in sh], "--", color=line.get_color(), lw=0.8)
        ax.set_xlabel("ε")
        ax.set_ylabel(lab)
        ax.set_ylim(-15, 25)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
    fig.suptitle(f"Dynamic coefficients, L/D = {ld:.3g} (solid: FD/SOR tables, dashed: short bearing)\n"
                 + FRAME_NOTE, fontsize=9)
    return _save(fig, path)


def plot_locus(tables, path: Path, lds=None) -> Path:
    """Static journal-centre locus (x/c, y/c) as the load grows, for several L/D."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.8, 5.8))
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(t), np.sin(t), "k-", lw=0.6)
    for i, ld in enumerate(tables.ld if lds is None else lds):
        i = int(np.argmin(np.abs(tables.ld - ld)))
        e, a = tables.eps_coef, tables.attitude[i]
        ax.plot(e * np.sin(a), -e * np.cos(a), label=f"L/D = {tables.ld[i]:.3g}")
    es = np.linspace(0.01, 0.99, 100)
    a = bs.attitude_angle(es)
    ax.plot(es * np.sin(a), -es * np.cos(a), "k--", label="short bearing")
    ax.set_aspect("equal")
    ax.set_xlim(-1.05, 1.05)
    ax.set_ylim(-1.05, 0.3)
    ax.set_xlabel("x / c")
    ax.set_ylabel("y / c")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Journal-centre locus (static load in -y)\n" + FRAME_NOTE, fontsize=8)
    return _save(fig, path)


def bearing_plots(tables, out: Path, ld: float, eps: float = 0.6) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    film = rs.solve_film(eps, ld, settings=tables.spec.settings())
    return [plot_pressure_field(film, out / "bearing_pressure.png"),
            plot_coefficients(tables, ld, out / "bearing_coefficients.png"),
            plot_locus(tables, out / "bearing_locus.png")]
