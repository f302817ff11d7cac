r"""The study report: the paper's reported figures next to ours (Markdown).

The paper's numbers are taken from its text (section, figure or table cited per row).
Its §3 model (ADAMS, rigid-flexible, crosshead-pin clearance only, rigid supports) is our
``cpc`` case "with clearance" and ``ideal`` "without clearance"; its §4 FE model gives
the CPC / SBC / MC comparison. A numeric row *agrees* when |ours − paper| ≤ ``tol``·|paper|
(default 15 %) — for the lag rate, a share whose no-lag value is 50 %, within
``TOL_ABS["lag_rate"]`` = 2 percentage points instead; otherwise the report says
DISAGREES with the ratio.
"""
from __future__ import annotations

import math
from pathlib import Path

TOL = 0.15
#: absolute tolerances (SI) replacing the relative one for these metrics
TOL_ABS = {"lag_rate": 0.02, "lag_rate_rev2": 0.02}

#: display of each metric: label, unit, scale from SI, format
DISPLAY = {
    "peak_T_motor_end": ("peak torque, motor end", "N·m", 1.0, "{:.0f}"),
    "peak_T_crank_end": ("peak torque, crankshaft end", "N·m", 1.0, "{:.0f}"),
    "lag_rate": ("lag rate (steady state)", "%", 100.0, "{:.1f}"),
    "lag_rate_rev2": ("lag rate over revolution 2 (start-up, the paper's window)", "%", 100.0, "{:.1f}"),
    "zeta": ("non-uniformity ζ", "-", 1.0, "{:.4f}"),
    "angular_amplitude": ("angular displacement amplitude", "deg", 180.0 / math.pi, "{:.3f}"),
    "max_x_err": ("max piston displacement error", "mm", 1e3, "{:.3f}"),
    "max_v_err": ("max piston velocity error", "m/s", 1.0, "{:.2f}"),
    "max_a_err": ("max piston acceleration error", "m/s²", 1.0, "{:.0f}"),
    "max_rub": ("max rub depth", "µm", 1e6, "{:.1f}"),
    "peak_stress": ("peak stress", "MPa", 1e-6, "{:.1f}"),
    "resonance_count": ("resonance points", "-", 1.0, "{:.0f}"),
}

#: (metric, case, value in SI, where in the paper, note)
PAPER = [
    ("peak_T_crank_end", "ideal", 3579.03 / 1.0588, "§3.2.2, Fig. 7(a)",
     "derived: 3579.03 N·m is +5.88 % over the no-clearance peak"),
    ("peak_T_crank_end", "cpc", 3579.03, "§3.2.2, Fig. 7(a)", "with clearance"),
    ("peak_T_motor_end", "mc", 3674.22, "§5.2, Fig. 20", "simulated max amplitude, motor shaft–coupling section"),
    ("lag_rate", "ideal", 0.545, "§3.2.2, Fig. 7(c)", "the paper's second period against our steady state"),
    ("lag_rate", "cpc", 0.584, "§3.2.2, Fig. 7(c)", "greater with clearance"),
    ("lag_rate_rev2", "ideal", 0.545, "§3.2.2, Fig. 7(c)", "the same window: a start-up figure"),
    ("lag_rate_rev2", "cpc", 0.584, "§3.2.2, Fig. 7(c)", "the same window: a start-up figure"),
    ("zeta", "ideal", 0.0089, "§3.2.3, eq. 13", "ω 154.80–156.19 rad/s"),
    ("zeta", "cpc", 0.0144, "§3.2.3, eq. 13", "ω 154.39–156.63 rad/s"),
    ("angular_amplitude", "ideal", math.radians(0.164), "§3.2.3, Fig. 8(a)", "shaft section, §3 model"),
    ("angular_amplitude", "cpc", math.radians(0.174), "§3.2.3, Fig. 8(b)", "+6.10 %, §3 model"),
    ("angular_amplitude", "cpc", math.radians(0.09), "§4.3.3, Fig. 15", "input end, §4 FE model"),
    ("angular_amplitude", "sbc", math.radians(0.107), "§4.3.3, Fig. 15", "input end, §4 FE model"),
    ("angular_amplitude", "mc", math.radians(0.09 * 1.2382), "§4.3.3, Fig. 15", "derived: 23.82 % above CPC"),
    ("max_x_err", "cpc", 0.098e-3, "§3.2.1, Fig. 6(a)", "−0.098 mm at ≈552°"),
    ("max_v_err", "cpc", 0.29, "§3.2.1, Fig. 6(b)", "peaks −0.21 and 0.29 m/s"),
    ("max_a_err", "cpc", 1693.14, "§3.2.1, Fig. 6(c)", "peaks 747.8 and −1693.14 m/s²"),
    ("max_rub", "sbc", 5.6e-6, "§4.3.1, Fig. 13", "fourth journal"),
    ("max_rub", "mc", 7.7e-6, "§4.3.1, Fig. 13", "fourth journal"),
    ("peak_stress", "cpc", 216.26e6, "§4.3.2, Fig. 14", "max equivalent stress, 2nd journal"),
    ("peak_stress", "sbc", 137.69e6, "§4.3.2, Fig. 14", ""),
    ("peak_stress", "mc", 182.72e6, "§4.3.2, Fig. 14", ""),
    ("resonance_count", "cpc", 8, "§4.4, Fig. 17(a)", ""),
    ("resonance_count", "sbc", 3, "§4.4, Fig. 17(b)", ""),
    ("resonance_count", "mc", 4, "§4.4, Fig. 17(c)", "1367.8, 1423.4, 1563.3, 1606.4 rpm"),
]

CASES = ("ideal", "cpc", "sbc", "mc")


def fmt(key: str, v) -> str:
    if v is None:
        return "—"
    _, _, sc, f = DISPLAY[key]
    return f.format(v * sc)


def compare(metrics_by_case: dict, tol: float = TOL) -> list[dict]:
    """One row per paper figure whose case we ran: label, case, paper, ours, agrees, text."""
    rows = []
    for key, case, pv, where, note in PAPER:
        if case not in metrics_by_case:
            continue
        ours = metrics_by_case[case].get(key)
        label, unit, sc, _ = DISPLAY[key]
        if ours is None:
            agrees, verdict = False, "not computed"
        else:
            rel = (ours - pv) / abs(pv)
            agrees = (abs(ours - pv) <= TOL_ABS[key]) if key in TOL_ABS else abs(rel) <= tol
            verdict = (f"agrees ({100 * rel:+.0f} %)" if agrees else
                       f"**DISAGREES**: ours {ours / pv:.2f}× the paper's ({100 * rel:+.0f} %)")
        rows.append({"metric": key, "label": label, "unit": unit, "case": case, "paper": pv, "ours": ours,
                     "where": where, "note": note, "agrees": agrees, "verdict": verdict, "tol": tol})
    return rows


def _change(m, a, b, key):
    if a in m and b in m and m[a].get(key):
        return m[b][key] / m[a][key] - 1.0
    return None


def ranking(values: dict, rel: float = 0.005) -> str:
    """``"CPC > MC = SBC"``: cases by decreasing value, '=' where two differ by ≤ rel."""
    cs = sorted(values, key=lambda c: -values[c])
    out = cs[0].upper()
    for a, b in zip(cs, cs[1:]):
        same = abs(values[a] - values[b]) <= rel * max(abs(values[a]), abs(values[b]), 1e-300)
        out += (" = " if same else " > ") + b.upper()
    return out


TORSIONAL = ("peak_T_motor_end", "peak_T_crank_end", "lag_rate", "zeta", "angular_amplitude")


def identical_torsion(metrics_by_case: dict, rel: float = 1e-4) -> list[tuple[str, str]]:
    """Pairs (film case, rigid case) whose torsional metrics agree within ``rel``."""
    out = []
    for a, b in (("sbc", "ideal"), ("mc", "cpc")):
        if a in metrics_by_case and b in metrics_by_case:
            ma, mb = metrics_by_case[a], metrics_by_case[b]
            if all(abs(ma[k] - mb[k]) <= rel * max(abs(mb[k]), 1e-300) for k in TORSIONAL):
                out.append((a, b))
    return out


def checks(metrics_by_case: dict, details: dict | None = None) -> list[dict]:
    """The paper's qualitative findings, each as {claim, where, paper, ours, holds}."""
    m = metrics_by_case
    out = []

    def add(claim, where, paper, ours, holds):
        out.append({"claim": claim, "where": where, "paper": paper, "ours": ours, "holds": holds})

    ch = _change(m, "ideal", "cpc", "peak_T_crank_end")
    if ch is not None:
        add("pin clearance raises the peak crank-end torque", "§3.2.2; Conclusion 1", "+5.88 %",
            f"{100 * ch:+.2f} %", ch > 0)
    for key, when in (("lag_rate_rev2", "revolution 2, the paper's window"), ("lag_rate", "steady state")):
        if _change(m, "ideal", "cpc", key) is None:
            continue
        add(f"pin clearance raises the lag rate ({when})", "§3.2.2", "54.5 % → 58.4 %",
            f"{100 * m['ideal'][key]:.1f} % → {100 * m['cpc'][key]:.1f} %",
            m["cpc"][key] > m["ideal"][key])
        add(f"the crank-end torque lags (lag rate above 50 %, {when})", "§3.2.2", "54.5 %, 58.4 %",
            f"{100 * m['ideal'][key]:.1f} %, {100 * m['cpc'][key]:.1f} %",
            min(m["ideal"][key], m["cpc"][key]) > 0.5 + 1e-3)
    ch = _change(m, "ideal", "cpc", "angular_amplitude")
    if ch is not None:
        add("pin clearance raises the angular displacement amplitude", "§3.2.3", "+6.10 %",
            f"{100 * ch:+.2f} %", ch > 0)
    if "ideal" in m and "cpc" in m:
        add("ζ within the 0.0125 limit without clearance, beyond it with", "§3.2.3", "0.0089 / 0.0144",
            f"{m['ideal']['zeta']:.4f} / {m['cpc']['zeta']:.4f}",
            m["ideal"]["zeta"] <= 0.0125 < m["cpc"]["zeta"])
    if details:
        cl = {c: d["section"]["closure"] for c, d in details.items()}
        if "ideal" in cl and "cpc" in cl:
            add("phase trajectory closes without clearance, quasi-periodic with", "§3.2.3, Fig. 8",
                "periodic / quasi-periodic", f"{cl['ideal'].verdict} / {cl['cpc'].verdict}",
                cl["ideal"].periodic and not cl["cpc"].periodic)
        for c in ("ideal", "cpc"):
            if c in details:
                h = details[c]["harmonics_T_crank"]
                top = sorted(h, key=lambda k: -h[k])[:2]
                add(f"strongest crank-end torque orders 1× and 4× ({c})", "§3.2.2, Fig. 7(b)", "1×, 4×",
                    ", ".join(f"{k}×" for k in top), set(top) == {1, 4})
    if all(c in m for c in ("cpc", "sbc", "mc")):
        s = {c: m[c]["peak_stress"] for c in ("cpc", "sbc", "mc")}
        order = ranking(s)
        add("stress ranking CPC > MC > SBC", "§4.3.2, Fig. 14", "CPC > MC > SBC",
            f"{order} ({', '.join(f'{c.upper()} {v / 1e6:.1f}' for c, v in s.items())} MPa)",
            s["cpc"] > s["mc"] > s["sbc"])
        r = {c: m[c]["resonance_count"] for c in ("cpc", "sbc", "mc")}
        add("resonance points CPC > MC > SBC", "§4.4, Fig. 17", "8 > 4 > 3",
            f"{ranking(r)} (CPC {r['cpc']:.0f}, MC {r['mc']:.0f}, SBC {r['sbc']:.0f})", r["cpc"] > r["mc"] > r["sbc"])
        rb = {c: m[c]["max_rub"] for c in ("sbc", "mc")}
        add("rub deeper with mixed clearance than with bearing clearance only", "§4.3.1, Fig. 13",
            "MC 7.7 µm > SBC 5.6 µm", f"MC {1e6 * rb['mc']:.1f} µm, SBC {1e6 * rb['sbc']:.1f} µm",
            rb["mc"] > rb["sbc"])
    return out


def _intro_lines(tol: float, errors: dict | None, meta: dict) -> list[str]:
    """Title, the cases, the run facts of ``meta``, the agreement rule and the failed runs."""
    L = ["# Study: the paper's four cases, its figures and ours", ""]
    L.append("Cases: `ideal` (no clearance), `cpc` (crosshead-pin clearance 0.10 mm, rigid journals), "
             "`sbc` (oil-film journals, nonlinear finite-difference film, ideal pins), `mc` (both). "
             "The paper's §3 model "
             "(pin clearance, rigid supports) is compared with `ideal`/`cpc`, its §4 FE model with "
             "`cpc`/`sbc`/`mc`.")
    if meta:
        L.append("")
        L.append(", ".join(f"{k}: {v}" for k, v in meta.items()))
    L += ["", f"A value *agrees* when it is within ±{100 * tol:g} % of the paper's (the lag rate: within "
          f"±{100 * TOL_ABS['lag_rate']:g} percentage points).", ""]
    if errors:
        L += ["## Failed runs", ""] + [f"* `{c}`: {e}" for c, e in errors.items()] + [""]
    return L


def _where_lines(details: dict, cases: list[str]) -> list[str]:
    """The table of where per case: fillet of the peak stress, journal of the max rub,
    phase trajectory."""
    L = ["", "| where | " + " | ".join(cases) + " |", "|---|" + "---|" * len(cases)]
    L.append("| fillet of the peak stress | " + " | ".join(
        details[c]["stress"]["fillet_of_peak"] or "—" if c in details else "—" for c in cases) + " |")
    L.append("| journal of the max rub | " + " | ".join(
        (str(details[c]["journal"]["journal_of_max_rub"]) if c in details and
         details[c]["metrics"]["max_rub"] > 0 else "—") for c in cases) + " |")
    L.append("| phase trajectory | " + " | ".join(
        details[c]["section"]["closure"].verdict if c in details else "—" for c in cases) + " |")
    return L


def _metrics_lines(metrics_by_case: dict, cases: list[str], details: dict | None,
                   reasons: dict | None) -> list[str]:
    """The section "Our metrics": the metrics table, the where table and the reasons given."""
    L = ["## Our metrics", "", "| metric | unit | " + " | ".join(cases) + " |",
         "|---|---|" + "---|" * len(cases)]
    for key, (label, unit, _, _) in DISPLAY.items():
        L.append(f"| {label} (`{key}`) | {unit} | " +
                 " | ".join(fmt(key, metrics_by_case[c].get(key)) for c in cases) + " |")
    if details:
        L += _where_lines(details, cases)
    if reasons:
        # a reason explains a zero, or qualifies a value that is not zero (e.g. a caveat)
        notes = [f"* `{c}` {k} = 0: {why}" if not metrics_by_case.get(c, {}).get(k) else f"* `{c}` {k}: {why}"
                 for c, r in reasons.items() for k, why in r.items()]
        if notes:
            L += ["", "Zeros and caveats explained:", ""] + notes
    return L


def _paper_lines(rows: list[dict], chk: list[dict]) -> list[str]:
    """The paper's figures next to ours (``rows``), then its findings (``chk``)."""
    L = ["", "## The paper's figures and ours", "",
         "| figure | case | paper | ours | unit | where | verdict |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        note = f" ({r['note']})" if r["note"] else ""
        L.append(f"| {r['label']} | {r['case']} | {fmt(r['metric'], r['paper'])} | {fmt(r['metric'], r['ours'])} "
                 f"| {r['unit']} | {r['where']}{note} | {r['verdict']} |")
    n_dis = sum(not r["agrees"] for r in rows)
    L += ["", f"{len(rows) - n_dis} of {len(rows)} figures agree, {n_dis} disagree.", ""]
    L += ["## The paper's findings", "", "| finding | where | paper | ours | holds |", "|---|---|---|---|---|"]
    for c in chk:
        L.append(f"| {c['claim']} | {c['where']} | {c['paper']} | {c['ours']} | "
                 f"{'yes' if c['holds'] else '**NO**'} |")
    bad = [c for c in chk if not c["holds"]]
    if bad:
        L += ["", "Where our model does not reproduce the paper: " +
              "; ".join(c["claim"] for c in bad) + ". See *Notes*."]
    return L


def _notes_lines(metrics_by_case: dict) -> list[str]:
    """The section "Notes": cases identical in torsion, and what each metric means here."""
    L = ["", "## Notes", ""]
    for a, b in identical_torsion(metrics_by_case):
        L.append(f"* **`{a}` = `{b}` in torsion**: every torsional metric of `{a}` equals `{b}`'s within "
                 "0.01 %: in our crank train the journals' lateral motion on the film is driven by the "
                 "throws and acts back on the torsional chain only through the rub contact's friction "
                 "moment; journals that do not rub leave the torque, ζ and angle as they are. The "
                 "paper's FE model couples them fully; this is a limit of our model, not a finding.")
    L += [
        "* **Angular displacement**: the torsional vibration angle of throw 1 (crank angle minus "
        "the uniform rotation at the mean speed), half peak-to-peak. The paper's two models give "
        "0.174° (§3, CPC) and 0.09° (§4, CPC) for the same case; we compare with both.",
        "* **Lag rate**: share of the area of T_motor_end − T_crank_end above zero over whole "
        "revolutions. Between the two sections sit only the coupling hubs, so the difference is "
        "their inertia torque J_hub_motor·α_m + J_hub_crank·α_c, whose integral over whole revolutions "
        "is the change of their angular momentum — zero in a steady periodic state. A lag rate "
        "above 50 % needs a mean torque lost between the sections (or a run not yet steady); our "
        "coupling has no such loss, so it gives 50 %.",
        "* **Stress**: lumped shaft: a section-force estimate at the fillets (torque through the "
        "section, bending of each throw simply supported at its bearing centres, stated "
        "stress-concentration factors K_b, K_t; `cosimshaft.analysis.stress`); FE shaft (`--shaft-model "
        "fe`): the fillet stresses of the spinning FE body itself, recovered from its elastic field on "
        "its films with the same K_b, K_t. Neither is the paper's 3-D FE stress field.",
        "* **Resonance points**: torsional Campbell crossings within ±10 % of 1486 rpm of the "
        "linearised train of the case (`cosimshaft campbell`): the beam FE train of "
        "`cosimshaft.physics.modal`, or with `--shaft-model fe` the spinning FE body "
        "(`cosimshaft.physics.body_modal`).",
        "* **Piston errors**: max over the four throws of |motion − ideal joint| in the steady window.",
        "* **Rub depth**: eccentricity beyond the 0.10 mm radial clearance, max over the journals.",
    ]
    return L


def _figure_lines(figures: dict) -> list[str]:
    """The section "Figures": one heading per group, its images below."""
    L = ["", "## Figures", ""]
    for group, figs in figures.items():
        L.append(f"### {group}")
        L.append("")
        for title, rel in figs.items():
            L.append(f"![{title}]({rel})")
            L.append("")
    return L


def write_report(path, metrics_by_case: dict, details: dict | None = None, figures: dict | None = None,
                 errors: dict | None = None, meta: dict | None = None, reasons: dict | None = None,
                 tol: float = TOL) -> tuple[Path, list[dict], list[dict]]:
    """Write the Markdown report; returns (path, comparison rows, qualitative checks).

    ``metrics_by_case``: {case: case_metrics dict}; ``figures``: {case or "study": {title:
    relative PNG path}}; ``errors``: {case: message} for runs that failed; ``reasons``:
    {case: {metric: why it is 0}}; ``meta``: stop time, wall times."""
    path = Path(path)
    rows = compare(metrics_by_case, tol)
    chk = checks(metrics_by_case, details)
    meta = meta or {}
    cases = [c for c in CASES if c in metrics_by_case] + [c for c in metrics_by_case if c not in CASES]
    L = _intro_lines(tol, errors, meta)
    L += _metrics_lines(metrics_by_case, cases, details, reasons)
    L += _paper_lines(rows, chk)
    L += _notes_lines(metrics_by_case)
    if figures:
        L += _figure_lines(figures)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(L) + "\n")
    return path, rows, chk
