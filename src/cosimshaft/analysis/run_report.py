"""The run report: one self-contained HTML page (``report.html``) of a finished run.

:func:`write_run_report` takes the run's :class:`~cosimshaft.cosim.results.Result`, its
summary (:func:`~cosimshaft.analysis.summary.summarize`) and the scenario it ran (a
``System`` or ``System.to_dict()``), draws the figures into the results folder (the
torsional PNGs of :mod:`.plots`, the lateral ones of :mod:`.lateral_plots`) and writes
the page with every figure embedded as a base64 PNG data URI: no file beside it is
needed to read it, and it loads nothing from the network. Sections:

* **Summary**: every value in display units (rpm, kN·m, µm, MPa, bar) with the window it
  is taken over (start–end time [s], revolutions); the crank-end torque orders; the
  lateral, pressure and stress extremes the record allows; the run's warnings.
* **Torsional**: coupling torque over time and over crank angle, order spectra as stems
  with API 618's ±10 % bands around the torsional natural frequencies of the CrankTrain's
  linear torsional chain (the model the run integrates; milliseconds, where the full
  train of :mod:`cosimshaft.physics.modal` takes 1–3 s) and their API 618 verdicts,
  crank speed in rpm.
* **Lateral** (what was recorded): journal orbits with the clearance circle, rub depth,
  pin contact force and penetration, piston motion errors.
* **Scenario**: name, description, experiment settings, every component's FMU and
  parameters, the connections.

The page holds no time stamp or timing: the same run gives the same page.
"""
from __future__ import annotations

import base64
import html
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from . import lateral_plots, plots, stress
from .summary import OMEGA

#: the report's file name in the results folder
REPORT_NAME = "report.html"
#: the CrankTrain outputs' prefix the summary reads (``crank.omegaj_1``)
PREFIX = OMEGA.split(".")[0]
RPM = plots.RPM
_esc = html.escape


def write_run_report(result, summary: dict, system, out, path=None, with_modes: bool = True) -> Path:
    """Draw the run's figures into ``out`` and write the HTML report.

    Parameters
    ----------
    result : Result
        The run (a Result of the Master, or ``Result.from_csv`` of its results.csv);
        SI units.
    summary : dict
        Its summary (summary.json): needs ``f0_hz`` [Hz], ``window_revolutions``,
        ``zeta`` and the torque and speed keys of :func:`summarize`.
    system : System or dict
        The scenario that ran, or its ``System.to_dict()`` (scenario.json).
    out : str or Path
        The results folder: the PNGs are written there (created).
    path : str or Path, optional
        The report file (default ``out/report.html``).
    with_modes : bool
        Compute the torsional natural frequencies for the spectra's API 618 bands.

    Returns
    -------
    Path
        The written report.
    """
    out = Path(out)
    data, source = scenario_data(system)
    view = system_view(data)
    w = plots.analysis_window(result, summary)
    spec, rpm, crank_note = train_spec(view)
    crank = spec.crank if spec else None
    clear = {j: float(c) for j, c in enumerate(crank.c_bearing, 1)} if crank else {}
    lateral, lat_notes = lateral_plots.lateral_plots(result, clear, w, out, PREFIX)
    modes = torsional_modes(spec, rpm, modal_case(view)) if with_modes and spec else \
        {"freqs": [], "api618": [], "note": "not computed" + (f" ({crank_note})" if crank_note else "")}
    torsional = plots.run_plots(result, summary, out, modes=modes["freqs"])
    forced = _forced_response_html(data, crank, rpm, out) if with_modes and crank is not None else ""
    body = [f"<h1>Run report: {_esc(str(summary.get('scenario', data['scenario']['name'])))}</h1>",
            _intro_html(data, source, result, summary),
            _summary_html(result, summary, w, crank, view),
            _torsional_html(torsional, modes, w) + forced,
            _lateral_html(lateral, lat_notes + ([crank_note] if crank_note else [])),
            _scenario_html(data, source)]
    path = Path(path) if path else out / REPORT_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    title = f"cosimshaft run report: {data['scenario']['name']}"
    path.write_text(_page(title, "\n".join(body)), encoding="utf-8")
    return path


# ---- the scenario, from a System or its dict ----------------------------------------------
#: the embedded scenarios' folder: a source there is shown by its name, not this machine's path
EMBEDDED = Path(__file__).resolve().parents[1] / "data"


def scenario_data(system) -> tuple[dict, str]:
    """``(System.to_dict(), source)`` of a System, or ``(the dict, its "source" or "")``;
    an embedded scenario's source reads ``embedded scenario <name>``."""
    if hasattr(system, "to_dict"):
        data, source = system.to_dict(), str(getattr(system, "source", "") or "")
    else:
        data, source = dict(system), str(system.get("source", "") or "")
    if source and Path(source).resolve().parent == EMBEDDED:
        source = f"embedded scenario {Path(source).stem}"
    return data, source


def system_view(data: dict):
    """A read-only stand-in for the System of scenario data: ``name``, ``components``
    (name → object with ``fmu``, ``parameters``), enough for :mod:`physics.modal`."""
    comps = {n: SimpleNamespace(name=n, fmu=str(c["fmu"]), parameters=dict(c.get("parameters", {})))
             for n, c in data.get("components", {}).items()}
    return SimpleNamespace(name=data.get("scenario", {}).get("name", "system"), components=comps)


def train_spec(view):
    """``(TrainSpec, rpm, note)`` of the scenario's CrankTrain and motor:
    :func:`modal.spec_from_system` of its CrankTrain and MotorDrive components alone (the
    crank parameters, motor inertia and ``rpm_set`` are the same; no bearing tables are
    loaded). ``(None, nan, why)`` without a single valid CrankTrain."""
    from cosimshaft.physics import modal

    keep = {n: c for n, c in view.components.items() if c.fmu in ("CrankTrain", "MotorDrive")}
    try:
        spec, rpm = modal.spec_from_system(SimpleNamespace(name=view.name, components=keep))
    except modal.ModalError as exc:
        return None, float("nan"), f"no crank parameters (no clearance circle, stress or modes): {exc}"
    return spec, rpm, ""


def modal_case(view) -> str:
    """The paper's case of the scenario (:func:`modal.default_case`)."""
    from cosimshaft.physics import modal
    return modal.default_case(view)


def torsional_modes(spec, rpm: float, case: str = "SBC") -> dict:
    """Torsional natural frequencies of the model the run integrates, and their API 618
    verdicts at ``rpm``: for ``shaft_model`` fe the spinning FE body linearised at ``rpm``
    (:class:`body_modal.BodyTrainBuilder`, case ``case``: its modes labelled torsion or
    bending-torsion); for the lumped shaft its linear torsional chain
    (:func:`crank_train.torsional_matrices`: throws at their mean effective inertia). The
    motor rotor is held when its speed is prescribed.

    Parameters
    ----------
    spec : TrainSpec
        From :func:`train_spec` (``crank``, ``motor_inertia`` [kg·m²] or None).
    rpm : float
        Running speed [rpm] of the verdicts (the motor's ``rpm_set``).
    case : str
        CPC, SBC, MC or rigid (:func:`modal_case`); used by the fe body.

    Returns
    -------
    dict
        ``freqs`` (natural frequencies [Hz] above 0.5 Hz, ascending), ``rpm``, ``source``,
        ``api618`` (:func:`campbell.api618` rows) and ``note`` (why none, or "").
    """
    from . import campbell as cp

    fe = spec.crank.shaft_model == "fe"
    source = (f"the spinning FE body linearised at {rpm:g} rpm, case {case}" if fe
              else f"the CrankTrain's linear torsional chain ({spec.crank.shaft_model} shaft)")
    out = {"freqs": [], "rpm": rpm, "api618": [], "note": "", "source": source}
    try:
        f = cp.torsional_frequencies(spec, rpm, case)
    except Exception as exc:          # a failed eigenproblem must not lose the report
        out["note"] = f"not computed: {type(exc).__name__}: {exc}"
        return out
    out["freqs"] = [float(x) for x in f if x > 0.5]
    out["api618"] = cp.api618([(x, "torsion") for x in out["freqs"]], rpm)
    return out


# ---- HTML pieces ------------------------------------------------------------------------------
_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 auto; max-width: 1020px;
       padding: 1em 1.5em 3em; color: #1d232a; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccd; padding-bottom: 0.2em;
     margin-top: 1.8em; } h3 { margin-bottom: 0.3em; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.92em; }
th, td { border: 1px solid #ccd; padding: 0.25em 0.6em; vertical-align: top; text-align: left; }
th { background: #eef1f6; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
td.nowrap { white-space: nowrap; } tr.group th { background: #dde3ec; }
figure { margin: 1em 0 1.6em; } figure img { max-width: 100%; height: auto; border: 1px solid #e3e6ea; }
figcaption { font-size: 0.9em; color: #4a5561; } .note { color: #4a5561; font-size: 0.92em; }
.warn { color: #8a4b00; } nav a { margin-right: 1em; } code { font-size: 0.92em; }
"""


def _page(title: str, body: str) -> str:
    nav = "".join(f'<a href="#{a}">{t}</a>' for a, t in (("summary", "Summary"), ("torsional", "Torsional"),
                                                          ("lateral", "Lateral"), ("scenario", "Scenario")))
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{_esc(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
            f"<nav>{nav}</nav>\n{body}\n</body>\n</html>\n")


def _figure(path, title: str, caption: str = "") -> str:
    """``<figure>`` with the PNG at ``path`` as a base64 data URI."""
    b64 = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    cap = f"<figcaption>{_esc(title)}{': ' + _esc(caption) if caption else ''}</figcaption>"
    return (f'<figure id="fig-{Path(path).stem}"><img alt="{_esc(title)}" '
            f'src="data:image/png;base64,{b64}">{cap}</figure>')


def _table(header, rows, table_id: str = "", num_cols=(), nowrap_cols=()) -> str:
    """An HTML table; cells are escaped text, columns ``num_cols`` right-aligned, columns
    ``nowrap_cols`` not wrapped; a row that is a string is a group heading across the table."""
    head = "".join(f"<th>{_esc(str(h))}</th>" for h in header)

    def cls(k):
        c = " ".join(n for n, cols in (("num", num_cols), ("nowrap", nowrap_cols)) if k in cols)
        return f' class="{c}"' if c else ""
    body = "".join(f'<tr class=group><th colspan={len(header)}>{_esc(r)}</th></tr>\n' if isinstance(r, str) else
                   "<tr>" + "".join(f"<td{cls(k)}>{_esc(str(c))}</td>" for k, c in enumerate(r)) + "</tr>\n"
                   for r in rows)
    ident = f' id="{table_id}"' if table_id else ""
    return f"<table{ident}>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}</tbody>\n</table>"


def _intro_html(data: dict, source: str, result, summary: dict) -> str:
    sc = data["scenario"]
    t = result.time
    L = [f"<p>{_esc(sc.get('description') or '(no description)')}</p>",
         f"<p class=note>Scenario <b>{_esc(sc['name'])}</b>"
         + (f" (<code>{_esc(source)}</code>)" if source else "")
         + f"; {t[-1] - t[0]:.4g} s simulated ({t[0]:.4g}–{t[-1]:.4g} s), "
         f"{summary.get('macro_steps', '—')} macro steps, {len(t)} recorded samples. Units: speeds in rpm, "
         "torques in kN·m, journal and pin displacements and rub in µm, stress in MPa, pressures in bar.</p>"]
    return "\n".join(L)


# ---- summary ----------------------------------------------------------------------------------
#: summary keys shown by :func:`summary_rows` itself (any other key is listed as it is)
_SHOWN = {"scenario", "f0_hz", "window_revolutions", "omega_mean", "omega_min", "omega_max", "zeta",
          "peak_T_motor_end", "peak_T_crank_end", "mean_T_crank_end", "harmonics", "sim_time_s",
          "wall_time_s", "macro_steps", "fmu_seconds", "warnings", "window", "units"}


def _windows(result, summary: dict, w: dict) -> dict:
    """(start–end [s], revolutions) cells of the steady window, the record's last half
    (f0) and the whole run."""
    t, f0 = result.time, float(summary["f0_hz"])

    def cells(a, b, revs=None):
        return (f"{a:.4f}–{b:.4f}", f"{revs}" if revs is not None else f"{(b - a) * f0:.1f}")
    return {"steady": cells(w["t0"], w["t1"], w["n_rev"]), "half": cells(w["t_half"], float(t[-1])),
            "whole": cells(float(t[0]), float(t[-1]))}


def summary_rows(result, summary: dict, w: dict) -> list[tuple]:
    """Rows (quantity, value, unit, window [s], revolutions) of the summary's values in
    display units: speeds rpm, torques kN·m; keys the report does not know as they are."""
    win = _windows(result, summary, w)
    s = summary
    rows = [(f"fundamental f0 = {s['f0_hz']:.3f} Hz (mean crank speed of the record's last half)",
             f"{60.0 * s['f0_hz']:.1f}", "rpm", *win["half"])]
    for key, label in (("omega_mean", "mean crank speed (journal 1)"), ("omega_min", "min crank speed"),
                       ("omega_max", "max crank speed")):
        rows.append((label, f"{s[key] * RPM:.1f}", "rpm", *win["steady"]))
    rows.append(("non-uniformity ζ = (ω_max − ω_min)/ω_mean", f"{s['zeta']:.4f}", "-", *win["steady"]))
    for key, label in (("peak_T_motor_end", "peak |coupling torque|, motor end"),
                       ("peak_T_crank_end", "peak |coupling torque|, crankshaft end"),
                       ("mean_T_crank_end", "mean coupling torque, crankshaft end")):
        rows.append((label, f"{s[key] / 1e3:.3f}", "kN·m", *win["steady"]))
    rows += [("simulated time", f"{s['sim_time_s']:.4g}", "s", *win["whole"]),
             ("wall time of the run", f"{s['wall_time_s']:.2f}", "s", *win["whole"]),
             ("macro steps", f"{s['macro_steps']}", "-", *win["whole"])]
    if s.get("fmu_seconds"):
        each = ", ".join(f"{k} {v:.2f}" for k, v in s["fmu_seconds"].items())
        rows.append((f"time inside the FMUs ({each})", f"{sum(s['fmu_seconds'].values()):.2f}", "s",
                     *win["whole"]))
    units = s.get("units", {})
    for key, v in s.items():
        if key not in _SHOWN:
            rows.append((key, f"{v:.6g}" if isinstance(v, (int, float)) else str(v), units.get(key, "(SI)"),
                         "—", "—"))
    return rows


def record_rows(result, w: dict, crank, view, steady: tuple) -> list[tuple]:
    """Rows of the extremes over the analysis window that the record allows (journals,
    pins, piston errors, films, cylinder pressures, fillet stress), display units."""
    from . import journal, piston

    mask, rows = w["mask"], []
    clear = {j: float(c) for j, c in enumerate(crank.c_bearing, 1)} if crank else {}
    jr = journal.journal_analysis(result, clear, mask, PREFIX)
    for j, st in jr["journals"].items():
        rows.append((f"journal {j}: max eccentricity (clearance {1e6 * (st['clearance'] or 0):.0f} µm)",
                     f"{1e6 * st['max_ecc']:.2f}", "µm", *steady))
    if jr["journals"]:
        rows.append((f"max rub depth (journal {jr['journal_of_max_rub']})", f"{1e6 * jr['max_rub']:.2f}", "µm",
                     *steady))
    pe = piston.piston_errors(result, mask, PREFIX)
    if pe["throws"]:
        for q, scale, unit, fmt in (("x", 1e6, "µm", "{:.2f}"), ("v", 1.0, "m/s", "{:.3f}"),
                                    ("a", 1.0, "m/s²", "{:.1f}")):
            rows.append((f"max |piston {dict(x='displacement', v='velocity', a='acceleration')[q]} error| "
                         f"(throw {pe[f'throw_of_max_{q}_err'] or '—'})",
                         fmt.format(scale * pe[f"max_{q}_err"]), unit, *steady))
    rows += _pin_rows(result, mask, steady) + _component_rows(result, mask, view, steady)
    if crank is not None:
        st = stress.stress_analysis(result, crank, mask, PREFIX)
        if st["fillets"]:
            how = ("the FE body's elastic field" if st.get("source") == "FE body" else "section forces")
            rows.append((f"peak equivalent stress{' estimate' if st.get('source') != 'FE body' else ''} "
                         f"({st['fillet_of_peak']} fillet; {how} × K_b {st['kt_bending']:g}, "
                         f"K_t {st['kt_torsion']:g})",
                         f"{st['peak_stress'] / 1e6:.1f}", "MPa", *steady))
        fat = st.get("fatigue")
        if fat:
            life = ("no damage: every cycle below the endurance limit" if fat["damage_per_hour"] == 0
                    else f"{fat['fillet']} fillet, crack initiation after {fat['hours_to_initiation']:.3g} h")
            rows.append((f"fatigue damage per hour of this running (Miner, rainflow; S_e "
                         f"{fat['S_e'] / 1e6:.0f} MPa; {life})", f"{fat['damage_per_hour']:.3g}", "1/h", *steady))
    return rows


def _extreme(result, names, mask, fn=np.max):
    """(value, index of the name) of fn over the window of the recorded columns ``names``."""
    vals = [float(fn(result[n][mask])) for n in names]
    k = int(np.argmax(vals) if fn is np.max else np.argmin(vals))
    return vals[k], k


def _pin_rows(result, mask, steady) -> list[tuple]:
    throws = lateral_plots.numbered(result, "F_contact", PREFIX)
    rows = []
    if throws:
        v, k = _extreme(result, [f"{PREFIX}.F_contact_{i}" for i in throws], mask)
        rows.append((f"peak crosshead-pin contact force (throw {throws[k]})", f"{v / 1e3:.2f}", "kN", *steady))
    pens = lateral_plots.numbered(result, "pen", PREFIX)
    if pens:
        v, k = _extreme(result, [f"{PREFIX}.pen_{i}" for i in pens], mask)
        rows.append((f"max pin penetration (throw {pens[k]})", f"{1e6 * v:.3f}", "µm", *steady))
    return rows


def _component_rows(result, mask, view, steady) -> list[tuple]:
    """Smallest oil-film thickness over the bearings; peak cylinder pressures [bar]."""
    rows = []
    films = [n for n, c in view.components.items() if c.fmu == "OilFilmBearing" and f"{n}.h_min" in result]
    if films:
        v, k = _extreme(result, [f"{n}.h_min" for n in films], mask, np.min)
        rows.append((f"min oil-film thickness ({films[k]})", f"{1e6 * v:.2f}", "µm", *steady))
    for name, c in view.components.items():
        if c.fmu != "GasForce":
            continue
        for end, label in (("he", "head end"), ("ce", "crank end")):
            cyl = lateral_plots.numbered(result, f"p_{end}", name)
            if cyl:
                v, k = _extreme(result, [f"{name}.p_{end}_{i}" for i in cyl], mask)
                rows.append((f"peak cylinder pressure, {label} (cylinder {cyl[k]})", f"{v / 1e5:.2f}", "bar (abs.)",
                             *steady))
    return rows


def _settled_text(w: dict) -> str:
    if not w.get("criterion"):
        return ""
    return (f"The run settled at {w['settled_at_s']:.4f} s." if w.get("settled_at_s") is not None
            else "The run has not settled by the end of the record.")


def _summary_html(result, summary: dict, w: dict, crank, view) -> str:
    win = _windows(result, summary, w)
    head = ("quantity", "value", "unit", "window [s]", "revolutions")
    L = ['<h2 id="summary">Summary</h2>',
         f"<p class=note>Analysis window: {w['t0']:.4f}–{w['t1']:.4f} s, {w['n_rev']} whole revolutions "
         f"of f0, shaded on every plot over time. {_esc(_settled_text(w))}</p>",
         _table(head, ["the run's summary (summary.json)"] + summary_rows(result, summary, w) +
                ["extremes of the record over the analysis window"] +
                record_rows(result, w, crank, view, win["steady"]),
                "summary-table", num_cols=(1, 4), nowrap_cols=(2, 3))]
    if w.get("criterion"):
        L.append(f"<p class=note>Settling criterion: {_esc(w['criterion'])}.</p>")
    h = summary.get("harmonics", {})
    if h:
        ks = sorted(h, key=int)
        L.append(f"<h3>Crank-end coupling torque by order of f0 (amplitude, window {win['steady'][0]} s, "
                 f"{w['n_rev']} rev)</h3>")
        L.append(_table(["order"] + ks, [["amplitude [kN·m]"] + [f"{h[k] / 1e3:.3f}" for k in ks]], "orders",
                        num_cols=range(1, len(ks) + 1)))
    if summary.get("warnings"):
        L.append("<h3>Warnings (the FMUs' and the analysis window's)</h3><ul class=warn>" +
                 "".join(f"<li>{_esc(str(x))}</li>" for x in summary["warnings"]) + "</ul>")
    return "\n".join(L)


# ---- figures ----------------------------------------------------------------------------------
_TORSIONAL = (("Coupling torque over time", "both ends of the elastic coupling; shaded: the analysis window"),
              ("Coupling torque over crank angle", "every revolution of the analysis window, throw 1's angle"),
              ("Order spectra of the coupling torque", ""),
              ("Crank speed", "journal 1 and the motor rotor, rpm; shaded: the analysis window"))


def _modes_caption(modes: dict, f0: float) -> str:
    """The spectrum's caption: what the stems and the bands are."""
    stems = "stems: amplitude at each order bin of the analysis window"
    if not modes["freqs"]:
        return f"{stems}; no API 618 bands: {modes['note']}"
    hi = plots.ORDER_RANGE[1]
    inside = [f for f in modes["freqs"] if f * (1 - plots.API618_BAND) / f0 <= hi]
    above = [f for f in modes["freqs"] if f not in inside]
    text = (f"{stems}; shaded: API 618's ±{100 * plots.API618_BAND:g} % separation band around each torsional "
            f"natural frequency of {modes['source']}: "
            + ", ".join(f"{f:.1f} Hz (order {f / f0:.2f})" for f in inside))
    if above:
        text += f"; above order {hi:g}: " + ", ".join(f"{f:.1f} Hz" for f in above)
    return text + " (table below)"


def _modes_table(modes: dict, f0: float) -> str:
    if not modes["api618"]:
        return ""
    rows = [(a["mode"], f"{a['f_hz']:.2f}", f"{a['f_hz'] / f0:.2f}", "pass" if a["passed"] else "FAIL",
             f"{a['order']}×", f"{100 * a['margin']:.1f}", f"{100 * a['required']:g}") for a in modes["api618"]]
    return ("<h3>Torsional natural frequencies and API 618 (≥ 10 % from 1×, ≥ 5 % from 2×…10×)</h3>\n" +
            _table(("mode", "f [Hz]", "order of f0", "API 618", "tightest order", "margin [%]", "required [%]"),
                   rows, "modes", num_cols=(0, 1, 2, 5, 6)))


def _torsional_html(paths, modes: dict, w: dict) -> str:
    L = ['<h2 id="torsional">Torsional</h2>']
    for p, (title, cap) in zip(paths, _TORSIONAL):
        L.append(_figure(p, title, _modes_caption(modes, w["f0"]) if p.name == "torque_spectrum.png" else cap))
    L.append(_modes_table(modes, w["f0"]))
    return "\n".join(L)


#: the run report's forced response: ±12 % of the running speed by 1 %
FORCED_SPAN, FORCED_STEP = 0.12, 0.01


def _forced_response_html(data: dict, crank, rpm: float, out: Path) -> str:
    """The forced response over the speed range (:func:`speed_sweep.speed_sweep` over
    ±12 % of the running speed, ``forced_response.png``) for the lumped shaft (≈ 1 s);
    for the fe body a pointer to ``cosimshaft speed-sweep`` (≈ 0.7 s a speed)."""
    from . import speed_sweep as ss

    head = '<h3 id="forced-response">Forced response over the speed range</h3>'
    if crank.shaft_model == "fe":
        return head + ('<p class="note">The spinning FE body: run <code>cosimshaft speed-sweep</code> on this '
                       "scenario (≈ 0.7 s a speed).</p>")
    rpms = rpm * (1.0 + np.arange(-FORCED_SPAN, FORCED_SPAN + 1e-9, FORCED_STEP))
    try:
        sw = ss.speed_sweep(system_view(data), rpms)      # components and parameters are all it reads
    except Exception as exc:          # a sweep that cannot be made must not lose the report
        return head + f'<p class="note">Not computed: {_esc(f"{type(exc).__name__}: {exc}")}</p>'
    png = ss.plot_sweep(sw, out / "forced_response.png", "Forced response over the speed range (ideal pins)")
    cap = ("the steady crank-end torque of the linearised train per order and its dynamic peak (Hill's method "
           "on the crank train's Jacobian, ideal pins; right axis: the coupling-side journal fillet's torsional "
           "shear); shaded: API 618's ±10 % of the running speed; dotted: order × mode crossings"
           + "".join(f"; {n}" for n in sw.notes))
    return head + _figure(png, "forced response", cap)


_LATERAL_CAPTIONS = {
    "main-journal orbits": "bearing frame (x along the cylinders, y up), over the analysis window; dashed: "
                           "the radial clearance c_bearing_j",
    "rub depth": "δ = max(e − c, 0) of each main journal and the rub friction moment; shaded: the analysis "
                 "window",
    "crosshead-pin contact": "contact force and penetration of each throw's pin; shaded: the analysis window",
    "piston motion errors": "piston motion minus the ideal joint's at the same crank motion; shaded: the "
                            "analysis window",
}


def _lateral_html(figs: dict, notes: list[str]) -> str:
    L = ['<h2 id="lateral">Lateral</h2>']
    for title, p in figs.items():
        L.append(_figure(p, title[0].upper() + title[1:], _LATERAL_CAPTIONS.get(title, "")))
    if not figs:
        L.append("<p class=note>No lateral outputs to draw.</p>")
    if notes:
        L.append("<ul class=note>" + "".join(f"<li>{_esc(n)}</li>" for n in notes) + "</ul>")
    return "\n".join(L)


# ---- scenario ---------------------------------------------------------------------------------
_EXPERIMENT_UNITS = {"start_time": "s", "stop_time": "s", "step_size": "s", "record_interval": "s",
                     "step_min": "s", "step_max": "s", "tolerance": "- (relative)", "abs_tolerance": "-"}


def _value(v) -> str:
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:.6g}"
    return str(v).lower() if isinstance(v, bool) else str(v)


def _scenario_html(data: dict, source: str) -> str:
    sc = data["scenario"]
    L = ['<h2 id="scenario">Scenario</h2>',
         _table(("name", "description", "file"), [(sc["name"], sc.get("description", ""), source or "—")],
                "scenario-table"),
         "<h3>Experiment</h3>",
         _table(("setting", "value", "unit"), [(k, _value(v), _EXPERIMENT_UNITS.get(k, ""))
                                               for k, v in data.get("experiment", {}).items()], "experiment")]
    rows = []
    for name, c in data.get("components", {}).items():
        pars = c.get("parameters", {})
        text = "; ".join(f"{k} = {_value(v)}" for k, v in pars.items()) or "(the FMU's defaults)"
        extra = f" (step_multiple {c['step_multiple']})" if c.get("step_multiple", 1) != 1 else ""
        rows.append((name, str(c["fmu"]) + extra, text))
    L += ["<h3>Components</h3>",
          "<p class=note>Parameters as the scenario gives them, in the FMUs' (SI) units; every other "
          "parameter is the FMU's default.</p>",
          _table(("component", "FMU", "parameters"), rows, "components")]
    conns = data.get("connections", [])
    crow = [(c["from"], c["to"], c.get("extrapolation", "")) for c in conns]
    L.append(f"<details><summary>{len(conns)} connections</summary>\n" +
             _table(("from (output)", "to (input)", "extrapolation"), crow, "connections") + "</details>")
    if data.get("power_bonds"):
        L.append("<h3>Power bonds</h3>" + _table(("name", "effort", "flow"), [
            (b.get("name", ""), b["effort"], b["flow"]) for b in data["power_bonds"]], "power-bonds"))
    return "\n".join(L)
