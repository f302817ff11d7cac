r"""Campbell diagram, resonance table and the API 618 torsional margin check.

Resonance table (the paper's Fig. 17 reading): every natural frequency f (a horizontal
line, the value at the running speed) crosses the order line f = n·N/60 at
N = 60 f / n rpm; the crossing is *in band* when |N − N0| ≤ band·N0 (inclusive), for any
mode and order. The paper counts the in-band crossings of the torsional modes
("resonance points"). The two checks differ: with band = 0.10 a torsional crossing of
order n ≥ 2 between 5 % and 10 % from N0 is in band and still passes API 618 — the text
report says which is which.

API 618 (torsional natural frequencies): a torsional mode passes when it is
more than 10 % away from running speed, |f − f0|/f0 > 0.10, and more than 5 % away from
every multiple n = 2…orders, |f − n f0|/(n f0) > 0.05. Torsional modes are those whose
label contains "torsion" (torsion, bending-torsion).
"""
from __future__ import annotations

import math

import numpy as np

from .figures import pyplot, save

SEP_RUNNING = 0.10
SEP_ORDERS = 0.05


class CampbellInputError(ValueError):
    pass


def parse_frequencies(text: str):
    """``"f1:label,f2:label,…"`` (Hz) → [(f, label)]; a missing label means "torsion".

    Parameters
    ----------
    text : str
        Comma-separated ``f_hz:label`` items (the ``--frequencies`` option); empty
        items are skipped, whitespace around the label is stripped.

    Returns
    -------
    list of (float, str)
        Frequency [Hz] and label of each item, in the given order.

    Raises
    ------
    CampbellInputError
        An item's frequency is not a number or not finite and > 0, or no item is given.
    """
    out = []
    for k, item in enumerate(t for t in text.split(",") if t.strip()):
        f, _, lab = item.partition(":")
        try:
            fv = float(f)
        except ValueError:
            raise CampbellInputError(f"--frequencies item {k + 1} {item.strip()!r}: {f.strip()!r} is not a "
                                     "number (expected f_hz:label)") from None
        if not (math.isfinite(fv) and fv > 0):
            raise CampbellInputError(f"--frequencies item {k + 1} {item.strip()!r}: frequency must be > 0 Hz")
        out.append((fv, lab.strip() or "torsion"))
    if not out:
        raise CampbellInputError("--frequencies: no frequency given (expected f1:label,f2:label,…)")
    return out


def is_torsional(label: str) -> bool:
    """Whether a mode label counts as torsional (it contains "torsion", any case).

    Parameters
    ----------
    label : str
        Mode label (``torsion``, ``bending-torsion``, ``bending`` …).

    Returns
    -------
    bool
        True for ``torsion`` and ``bending-torsion``.
    """
    return "torsion" in label.lower()


def torsional_frequencies(spec, rpm: float, case: str = "SBC", n: int = 20) -> np.ndarray:
    """Torsional natural frequencies [Hz] of the model a scenario's crank train integrates,
    ascending: for ``shaft_model`` fe the spinning FE body linearised at ``rpm``
    (:class:`body_modal.BodyTrainBuilder`, ``case``; its modes labelled torsion or
    bending-torsion among the ``n`` lowest), else the lumped linear torsional chain
    (:func:`crank_train.torsional_matrices`: throws at their mean effective inertia; the
    motor rotor held when ``spec.motor_inertia`` is None).

    Parameters
    ----------
    spec : modal.TrainSpec
        The scenario's crank parameters, bearings, film coefficients and motor.
    rpm : float
        Running speed [rpm] (the body's spin and films).
    case : str
        CPC, SBC, MC or rigid (the fe body only).
    n : int
        Undamped modes searched (the fe body only).
    """
    if spec.crank.shaft_model == "fe":
        from cosimshaft.physics import body_modal, modal
        modes = modal.undamped_modes(body_modal.BodyTrainBuilder(spec).train(case, rpm), n)
        return np.array([m.f_hz for m in modes if m.label in modal.TORSIONAL_LABELS])
    from cosimshaft.physics import crank_train as ct
    M, K = ct.torsional_matrices(spec.crank, spec.motor_inertia)
    w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
    return np.sort(np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * np.pi))


def _check_args(rpm, band, orders):
    if not (math.isfinite(rpm) and rpm > 0):
        raise CampbellInputError(f"rpm = {rpm!r}: must be > 0")
    if not (0 <= band < 1):
        raise CampbellInputError(f"band = {band!r}: must be in [0, 1)")
    if int(orders) != orders or orders < 1:
        raise CampbellInputError(f"orders = {orders!r}: must be an integer >= 1")


def resonance_table(modes, rpm: float, band: float = 0.10, orders: int = 10):
    """Rows {mode, f_hz, label, order, rpm, in_band} for every mode and order 1…orders.

    Parameters
    ----------
    modes : sequence of (float, str)
        Natural frequency [Hz] and mode label of each mode.
    rpm : float
        Running speed N0 [rpm], finite and > 0.
    band : float
        Half-width of the band around N0 as a fraction of N0 [-], in [0, 1).
    orders : int
        Highest excitation order (>= 1).

    Returns
    -------
    list of dict
        Mode by mode, order by order: ``mode`` (1-based index in ``modes``), ``f_hz``
        [Hz], ``label``, ``order`` n, ``rpm`` the crossing speed N = 60 f / n [rpm] and
        ``in_band`` (|N − N0| ≤ band·N0, inclusive).

    Raises
    ------
    CampbellInputError
        ``rpm``, ``band`` or ``orders`` out of range.
    """
    _check_args(rpm, band, orders)
    rows = []
    for i, (f, lab) in enumerate(modes, 1):
        for n in range(1, int(orders) + 1):
            N = 60.0 * f / n
            rows.append({"mode": i, "f_hz": float(f), "label": lab, "order": n, "rpm": N,
                         "in_band": bool(abs(N - rpm) <= band * rpm * (1 + 1e-12))})
    return rows


def api618(modes, rpm: float, orders: int = 10, sep_running=SEP_RUNNING, sep_orders=SEP_ORDERS):
    """Verdict per torsional mode: {mode, f_hz, label, passed, order, margin, required}
    with the order whose margin is tightest relative to its requirement.

    Parameters
    ----------
    modes : sequence of (float, str)
        Natural frequency [Hz] and mode label of each mode.
        Only the torsional ones (:func:`is_torsional`) are judged.
    rpm : float
        Running speed [rpm], finite and > 0 (f0 = rpm/60 Hz).
    orders : int
        Highest multiple of f0 checked (>= 1).
    sep_running : float
        Required relative separation from 1× [-] (default :data:`SEP_RUNNING`).
    sep_orders : float
        Required relative separation from 2×…orders× [-] (default :data:`SEP_ORDERS`).

    Returns
    -------
    list of dict
        One per torsional mode: ``mode`` (1-based index in ``modes``), ``f_hz`` [Hz],
        ``label``, ``passed`` (margin > required), ``order`` n of the tightest margin,
        ``margin`` |f − n f0|/(n f0) [-] and its ``required`` value [-].

    Raises
    ------
    CampbellInputError
        ``rpm`` or ``orders`` out of range.
    """
    _check_args(rpm, 0.0, orders)
    f0 = rpm / 60.0
    out = []
    for i, (f, lab) in enumerate(modes, 1):
        if not is_torsional(lab):
            continue
        worst = None
        for n in range(1, int(orders) + 1):
            req = sep_running if n == 1 else sep_orders
            m = abs(f - n * f0) / (n * f0)
            if worst is None or m / req < worst[1] / worst[2]:
                worst = (n, m, req)
        n, m, req = worst
        out.append({"mode": i, "f_hz": float(f), "label": lab, "passed": bool(m > req), "order": n,
                    "margin": m, "required": req})
    return out


def plot_campbell(path, rpm, band, orders, modes, sweep=None, title="Campbell diagram"):
    """PNG: natural frequencies (swept curves if ``sweep`` = (rpms, F) else horizontal lines),
    order lines 1…orders, the ±band around running speed shaded, in-band crossings marked.

    Parameters
    ----------
    path : str or Path
        The PNG file (its folder is created).
    rpm : float
        Running speed [rpm]; the speed axis spans 0 … 2·rpm.
    band : float
        Half-width of the shaded band as a fraction of ``rpm`` [-].
    orders : int
        Order lines drawn, 1…orders.
    modes : sequence of (float, str)
        Natural frequency [Hz] and mode label of each mode.
        Non-empty (the frequency axis spans 0 … 1.15 × the highest).
    sweep : (ndarray, ndarray), optional
        (rpms [rpm], shape (k,); F [Hz], shape (k, len(modes))) as from
        :func:`modal.campbell_sweep`; None: each mode as a horizontal line.
    title : str
        Figure title (the marker legend is appended).

    Returns
    -------
    Path
        The written PNG.

    Raises
    ------
    CampbellInputError
        ``rpm``, ``band`` or ``orders`` out of range (from :func:`resonance_table`,
        after the figure was started).
    """
    plt = pyplot()

    n_max = 2.0 * rpm
    fig, ax = plt.subplots(figsize=(8, 5.5))
    ax.axvspan(rpm * (1 - band), rpm * (1 + band), color="tab:orange", alpha=0.18,
               label=f"±{100 * band:g} % of {rpm:g} rpm")
    ax.axvline(rpm, color="tab:orange", lw=1)
    f_top = 1.15 * max(f for f, _ in modes)
    N = np.array([0.0, n_max])
    for n in range(1, int(orders) + 1):
        ax.plot(N, n * N / 60.0, color="0.55", lw=0.8)
        x_lab = min(n_max, 60.0 * f_top / n)
        ax.text(x_lab, n * x_lab / 60.0, f" {n}×", fontsize=7, color="0.35", va="bottom")
    colours = {"torsion": "tab:red", "bending-torsion": "tab:purple", "bending": "tab:blue",
               "tension-compression": "tab:green"}
    seen = set()
    for i, (f, lab) in enumerate(modes):
        c = colours.get(lab, "tab:red" if is_torsional(lab) else "tab:gray")
        kw = {"label": lab} if lab not in seen else {}
        seen.add(lab)
        if sweep is not None:
            ax.plot(sweep[0], sweep[1][:, i], color=c, lw=1.4, **kw)
        else:
            ax.axhline(f, color=c, lw=1.4, **kw)
    for r in resonance_table(modes, rpm, band, orders):
        if r["in_band"]:
            mk = "o" if is_torsional(r["label"]) else "x"
            ax.plot(r["rpm"], r["f_hz"], mk, color="k", ms=5, mfc="none" if mk == "o" else None)
    ax.set_xlim(0, n_max)
    ax.set_ylim(0, f_top)
    ax.set_xlabel("speed [rpm]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(title + " (o: torsional crossing in band, x: other)")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    return save(fig, path, dpi=120)


def report(modes, rpm, band=0.10, orders=10, extra=None):
    """The JSON object of the CLI: modes, resonances, api618 (+ ``extra`` keys).

    Parameters
    ----------
    modes : sequence of tuple
        ``(f_hz, label)`` or ``(f_hz, label, more)`` per mode, frequency in Hz; ``more``
        (a dict, e.g. ``{"fractions": …}``, or None) is merged into that mode's entry.
    rpm : float
        Running speed [rpm], finite and > 0.
    band : float
        Half-width of the resonance band as a fraction of ``rpm`` [-], in [0, 1).
    orders : int
        Highest excitation order (>= 1).
    extra : dict, optional
        Further keys of the object (``case``, ``damped_modes``, ``source`` …); they
        replace computed keys of the same name.

    Returns
    -------
    dict
        ``rpm``, ``band``, ``orders``, ``modes`` (list of dicts ``f_hz``, ``label`` and the
        ``more`` keys), ``resonances`` (:func:`resonance_table`), ``api618``
        (:func:`api618`), ``resonance_points`` (in-band crossings of torsional modes)
        and the ``extra`` keys.

    Raises
    ------
    CampbellInputError
        ``rpm``, ``band`` or ``orders`` out of range.
    """
    mode_dicts = []
    for f, lab, *more in modes:
        d = {"f_hz": float(f), "label": lab}
        if more and more[0]:
            d.update(more[0])
        mode_dicts.append(d)
    fl = [(f, lab) for f, lab, *_ in modes]
    out = {"rpm": rpm, "band": band, "orders": int(orders), "modes": mode_dicts,
           "resonances": resonance_table(fl, rpm, band, orders), "api618": api618(fl, rpm, orders)}
    out["resonance_points"] = sum(1 for r in out["resonances"] if r["in_band"] and is_torsional(r["label"]))
    out.update(extra or {})
    return out


def format_text(rep) -> str:
    """The CLI's text report of a :func:`report` object.

    Parameters
    ----------
    rep : dict
        As :func:`report` returns it; used if present: ``case``, per-mode
        ``fractions`` (keys torsion, bending, axial), ``damped_modes`` (dicts with
        ``f_hz``, ``f_damped_hz``, ``zeta``, ``label``) and ``png``.

    Returns
    -------
    str
        Multi-line text: natural frequencies, damped modes, the resonance crossings up
        to 2 × running speed, the resonance points and the API 618 verdicts.
    """
    rpm, band = rep["rpm"], rep["band"]
    L = [f"running speed {rpm:g} rpm ({rpm / 60:.2f} Hz), band ±{100 * band:g} % "
         f"({rpm * (1 - band):.1f}…{rpm * (1 + band):.1f} rpm), orders 1…{rep['orders']}"]
    if rep.get("case"):
        L[0] = f"case {rep['case']}: " + L[0]
    L.append("")
    L.append("natural frequencies")
    has_fr = any("fractions" in m for m in rep["modes"])
    hdr = "  mode    f [Hz]  label              "
    if has_fr:
        hdr += " torsion bending axial"
    L.append(hdr)
    for i, m in enumerate(rep["modes"], 1):
        s = f"  {i:4d} {m['f_hz']:9.2f}  {m['label']:<19s}"
        if has_fr and "fractions" in m:
            fr = m["fractions"]
            s += f"  {fr['torsion']:6.2f}  {fr['bending']:6.2f} {fr['axial']:5.2f}"
        L.append(s)
    if rep.get("damped_modes"):
        L.append("")
        L.append("damped modes (full film K, C): f_n = |λ|/2π, f_d = Im λ/2π, ζ = −Re λ/|λ|")
        L.append("  mode  f_n [Hz]  f_d [Hz]     zeta  label")
        for i, m in enumerate(rep["damped_modes"], 1):
            L.append(f"  {i:4d} {m['f_hz']:9.2f} {m['f_damped_hz']:9.2f} {m['zeta']:8.4f}  {m['label']}")
    L.append("")
    lim = 2.0 * rpm
    rows = [r for r in rep["resonances"] if r["rpm"] <= lim]
    pct = f"±{100 * band:g} %"
    L.append(f"resonances: crossing speed N = 60 f / n (crossings above {lim:g} rpm omitted here, all in --json)")
    L.append(f"  mode    f [Hz]  label                order   N [rpm]  N within {pct} of {rpm:g} rpm")
    for r in rows:
        L.append(f"  {r['mode']:4d} {r['f_hz']:9.2f}  {r['label']:<19s} {r['order']:5d} {r['rpm']:9.1f}  "
                 f"{'YES' if r['in_band'] else 'no'}")
    L.append(f"resonance points (crossings of torsional modes with N within {pct} of running speed): "
             f"{rep['resonance_points']}")
    L.append(f"  (the band is a speed window for every mode and order; API 618 below judges torsional "
             f"modes only, by their distance from each order: {100 * SEP_RUNNING:g} % from 1×, "
             f"{100 * SEP_ORDERS:g} % from 2×…{rep['orders']}×, so a crossing in the band can still pass)")
    L.append("")
    L.append(f"API 618 at {rpm:g} rpm: each torsional mode must lie more than {100 * SEP_RUNNING:g} % from "
             f"1× ({rpm / 60:.2f} Hz) and more than {100 * SEP_ORDERS:g} % from every multiple 2×…{rep['orders']}×")
    if not rep["api618"]:
        L.append("  (no torsional mode)")
    for a in rep["api618"]:
        L.append(f"  mode {a['mode']:3d} {a['f_hz']:9.2f} Hz  {a['label']:<16s} "
                 f"{'pass' if a['passed'] else 'FAIL'}: tightest {a['order']}× "
                 f"({a['order'] * rpm / 60:.2f} Hz), margin {100 * a['margin']:.1f} % "
                 f"(required > {100 * a['required']:g} %)")
    n_fail = sum(not a["passed"] for a in rep["api618"])
    if not rep["api618"]:
        verdict = "PASS (no torsional mode to judge)"
    elif n_fail == 0:
        verdict = (f"PASS: no order 1×…{rep['orders']}× of {rpm:g} rpm lies within its separation margin "
                   f"of a torsional mode ({100 * SEP_RUNNING:g} % for 1×, {100 * SEP_ORDERS:g} % for the "
                   "others); checked at this running speed only, not over a speed range")
    else:
        verdict = (f"FAIL: {n_fail} torsional mode(s) within the separation margin of an order "
                   f"({100 * SEP_RUNNING:g} % for 1×, {100 * SEP_ORDERS:g} % for 2×…{rep['orders']}×)")
    L.append(f"  verdict: {verdict}")
    if rep.get("png"):
        L.append("")
        L.append(f"Campbell diagram: {rep['png']}")
    return "\n".join(L)
