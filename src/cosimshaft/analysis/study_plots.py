"""PNG figures of the study: one per concern and case, and the cross-case comparisons.

All plots use the steady window of :func:`cosimshaft.analysis.case.case_details`
(crank angle counted from the window start, degrees).
"""
from __future__ import annotations


import numpy as np

from . import metrics
from .figures import pyplot as _plt, save as _save


def _crank_deg(sec):
    return 360.0 * sec["f0"] * (sec["t_u"] - sec["t_u"][0])


def plot_torque(det, path, title):
    """Coupling torque at both ends and their difference, positive area shaded (lag rate)."""
    plt = _plt()
    sec = det["section"]
    ca = _crank_deg(sec)
    keep = ca <= 720.0          # two revolutions are readable; the metrics use the whole window
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    a1.plot(ca[keep], sec["T_motor"][keep] / 1e3, label="motor end")
    a1.plot(ca[keep], sec["T_crank"][keep] / 1e3, label="crankshaft end")
    a1.set_ylabel("coupling torque [kN·m]")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    d = sec["dT"][keep]
    a2.plot(ca[keep], d, color="k", lw=1)
    a2.fill_between(ca[keep], d, 0, where=d > 0, color="tab:red", alpha=0.35, label="area above 0")
    a2.fill_between(ca[keep], d, 0, where=d < 0, color="tab:blue", alpha=0.25, label="area below 0")
    a2.axhline(0, color="0.4", lw=0.8)
    a2.set_ylabel("motor − crank end [N·m]")
    a2.set_xlabel("crank angle in the steady window [deg]")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    a1.set_title(f"{title}: lag rate {100 * sec['lag_rate']:.1f} % (over {sec['n_rev']} rev)")
    return _save(fig, path)


def plot_phase(det, path, title):
    """Phase trajectory of the coupling–crankshaft section (vibration angle vs speed)."""
    plt = _plt()
    sec = det["section"]
    fig, ax = plt.subplots(figsize=(6.5, 5))
    ax.plot(np.degrees(sec["angle_v"]), sec["omega_u"], lw=0.7)
    ax.plot(np.degrees(sec["angle_v"][0]), sec["omega_u"][0], "go", ms=5, label="window start")
    ax.plot(np.degrees(sec["angle_v"][-1]), sec["omega_u"][-1], "rs", ms=5, label="window end")
    cl = sec["closure"]
    gap = ", ".join(f"{g:.3f}" for g in cl.gaps)
    ax.set_title(f"{title}: {cl.verdict} (closure gaps {gap}; tol {cl.tol:g})", fontsize=9)
    ax.set_xlabel("torsional vibration angle [deg]")
    ax.set_ylabel("crankshaft speed [rad/s]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_spectra(det, result, path, title, max_order=12):
    """Order spectra of the crank-end torque and of the vibration angle."""
    plt = _plt()
    sec, pre = det["section"], det["prefix"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6))
    o, A = metrics.order_spectrum(result.time, result[f"{pre}.T_crank_end"], sec["f0"], sec["n_rev"],
                                  t_u=sec["t_u"])
    k = (o > 0.5) & (o <= max_order + 0.5)
    a1.bar(o[k], A[k], width=0.15)
    a1.set_ylabel("crank-end torque [N·m]")
    N = len(sec["angle_v"])
    Y = np.abs(np.fft.rfft(sec["angle_v"])) / N
    Y[1:] *= 2
    oa = np.arange(len(Y)) / sec["n_rev"]
    ka = (oa > 0.5) & (oa <= max_order + 0.5)
    a2.bar(oa[ka], np.degrees(Y[ka]), width=0.15, color="tab:orange")
    a2.set_ylabel("vibration angle [deg]")
    a2.set_xlabel(f"order of f0 = {sec['f0']:.2f} Hz")
    for a in (a1, a2):
        a.set_xticks(range(1, max_order + 1))
        a.grid(alpha=0.3)
    a1.set_title(f"{title}: amplitude spectra in orders (peak values)")
    return _save(fig, path)


def plot_piston(det, result, path, title):
    """Piston x, v, a errors against the ideal joint, throw of the largest a error."""
    plt = _plt()
    sec, pre, p = det["section"], det["prefix"], det["piston"]
    i = p["throw_of_max_a_err"] or 1
    mask = sec["mask"]
    t = result.time[mask]
    ca = 360.0 * sec["f0"] * (t - t[0])
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, (q, unit, sc) in zip(axs, (("x", "mm", 1e3), ("v", "m/s", 1.0), ("a", "m/s²", 1.0))):
        ax.plot(ca, sc * result[f"{pre}.{q}_err_{i}"][mask], lw=0.8)
        ax.set_ylabel(f"{q} error [{unit}]")
        ax.grid(alpha=0.3)
    axs[-1].set_xlabel("crank angle in the steady window [deg]")
    axs[0].set_title(f"{title}: piston {i} motion minus the ideal joint")
    return _save(fig, path)


def plot_orbits(det, result, path, title):
    """Journal orbits with the clearance circle (bearing frame, µm)."""
    plt = _plt()
    pre, jr, mask = det["prefix"], det["journal"], det["section"]["mask"]
    js = sorted(jr["journals"])
    fig, axs = plt.subplots(1, len(js), figsize=(3.2 * len(js), 3.6), squeeze=False)
    th = np.linspace(0, 2 * np.pi, 361)
    for ax, j in zip(axs[0], js):
        x = 1e6 * result[f"{pre}.xj_{j}"][mask]
        y = 1e6 * result[f"{pre}.yj_{j}"][mask]
        c = 1e6 * (jr["journals"][j]["clearance"] or 0.0)
        ax.plot(x, y, lw=0.7)
        if c:
            ax.plot(c * np.cos(th), c * np.sin(th), "k--", lw=0.8, label="clearance")
        ax.set_aspect("equal")
        ax.set_title(f"journal {j}: rub {1e6 * jr['journals'][j].get('max_rub', 0):.1f} µm", fontsize=9)
        ax.set_xlabel("x [µm]")
        ax.grid(alpha=0.3)
    axs[0][0].set_ylabel("y [µm]")
    fig.suptitle(f"{title}: main-journal orbits (bearing frame)", fontsize=10)
    return _save(fig, path)


def plot_stress_bars(details: dict, path):
    """Peak equivalent stress per fillet and case."""
    plt = _plt()
    cases = [c for c, d in details.items() if d["stress"]["fillets"]]
    if not cases:
        return None
    names = list(details[cases[0]]["stress"]["fillets"])
    x = np.arange(len(names))
    w = 0.8 / len(cases)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for k, c in enumerate(cases):
        v = [details[c]["stress"]["fillets"][n]["peak_eq"] / 1e6 for n in names]
        ax.bar(x + (k - (len(cases) - 1) / 2) * w, v, w, label=c)
    ax.set_xticks(x, names, rotation=30)
    ax.set_ylabel("peak equivalent stress estimate [MPa]")
    st = details[cases[0]]["stress"]
    ax.set_title(f"Fillet stress estimate (K_b = {st['kt_bending']:g}, K_t = {st['kt_torsion']:g})")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    return _save(fig, path)


def plot_comparison(rows: list[dict], path):
    """Ours / paper for every numeric comparison row (1 = agreement)."""
    plt = _plt()
    rows = [r for r in rows if r.get("ours") is not None and r.get("paper")]
    if not rows:
        return None
    ratio = [r["ours"] / r["paper"] for r in rows]
    labels = [f"{r['label']} ({r['case']}, {r['where']})" for r in rows]
    fig, ax = plt.subplots(figsize=(8, 0.32 * len(rows) + 1.5))
    y = np.arange(len(rows))
    colours = ["tab:green" if r["agrees"] else "tab:red" for r in rows]
    ax.barh(y, ratio, color=colours)
    ax.axvline(1.0, color="k", lw=1)
    tol = rows[0]["tol"]
    ax.axvspan(1 - tol, 1 + tol, color="tab:green", alpha=0.12)
    ax.set_yticks(y, labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("ours / paper (green band: agreement tolerance)")
    ax.grid(alpha=0.3, axis="x")
    return _save(fig, path)


def plot_paper_vs_ours(rows: list[dict], display: dict, path):
    """One panel per metric: the paper's value and ours side by side for each cited case."""
    plt = _plt()
    rows = [r for r in rows if r.get("ours") is not None]
    keys = list(dict.fromkeys(r["metric"] for r in rows))
    if not keys:
        return None
    nc = 3
    nr = -(-len(keys) // nc)
    fig, axs = plt.subplots(nr, nc, figsize=(4.2 * nc, 3.0 * nr), squeeze=False)
    for ax, key in zip(axs.flat, keys):
        rs = [r for r in rows if r["metric"] == key]
        label, unit, sc, _ = display[key]
        x = np.arange(len(rs))
        ax.bar(x - 0.2, [sc * r["paper"] for r in rs], 0.4, label="paper", color="0.6")
        ax.bar(x + 0.2, [sc * r["ours"] for r in rs], 0.4, label="ours",
               color=["tab:green" if r["agrees"] else "tab:red" for r in rs])
        ax.set_xticks(x, [f"{r['case']}\n{r['where'].split(',')[0]}" for r in rs], fontsize=7)
        ax.set_title(f"{label} [{unit}]", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    for ax in list(axs.flat)[len(keys):]:
        ax.axis("off")
    axs[0][0].legend(fontsize=7)
    fig.suptitle("The paper's values (grey) and ours (green: agrees, red: disagrees)", fontsize=10)
    return _save(fig, path)
