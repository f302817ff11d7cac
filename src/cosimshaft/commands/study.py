"""``cosimshaft study [--out DIR] [--fmus DIR] [--stop-time S] [--cases LIST] [--shaft-model
lumped|fe] [--analysis-start S]``: run the paper's four cases (ideal, cpc, sbc, mc; embedded
scenarios) one after the other in this process and write DIR/study/report.md (the paper's
figures next to ours), study.json (all metrics) and the PNGs, plus each case's results.csv.

``--shaft-model fe`` runs every case on the FE crankshaft as one Craig–Bampton body
spinning with the crank angle (torsion and bending coupled, the joints at the deformed
pins, the films at the journals; the paper's §2.2/§4 flexible-body model) instead of the
scenarios' lumped chain.

A case that fails is reported (report and study.json) and the others still run. Each
case's analysis-window warnings (the window overlaps the start-up, holds too few
revolutions for ζ with pin clearance) are in study.json and printed, one line each.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

from cosimshaft.commands import add_analysis_start, analysis_start_problem, error

CASES = ("ideal", "cpc", "sbc", "mc")
MIN_REVS = 3          # the steady window needs whole revolutions after the first


def register(subparsers) -> None:
    p = subparsers.add_parser("study", help="run ideal/CPC/SBC/MC and write the report against the paper",
                              description=__doc__.split("\n\n", 1)[0].split(":", 1)[1].strip())
    p.add_argument("--out", default="out", help="output folder; files go to OUT/study/ (default out)")
    p.add_argument("--fmus", default=str(Path("build") / "fmus"), help="folder of built FMUs (default build/fmus)")
    p.add_argument("--stop-time", type=float, default=None,
                   help="simulated time per case [s] (default: the scenarios' 1 s)")
    p.add_argument("--cases", default=",".join(CASES), help=f"comma-separated subset of {','.join(CASES)}")
    p.add_argument("--no-csv", action="store_true", help="do not keep each case's results.csv")
    p.add_argument("--shaft-model", choices=("scenario", "lumped", "fe"), default="scenario",
                   help="crankshaft model of every case: the scenarios' own (lumped), lumped, or fe "
                        "(the FE crankshaft as one reduced body spinning with the crank: torsion, bending, "
                        "films and pins coupled)")
    add_analysis_start(p)
    p.set_defaults(fn=run)


_err = partial(error, command="study")


def _json_default(o):
    if hasattr(o, "item"):
        return o.item()
    if hasattr(o, "__dict__"):
        return o.__dict__
    return str(o)


def _summary_of(det) -> dict:
    """The JSON-able breakdown of one case (no arrays)."""
    sec = det["section"]
    cl = sec["closure"]
    return {
        "metrics": det["metrics"],
        "reasons": det["reasons"],
        "f0_hz": sec["f0"], "window_revolutions": sec["n_rev"], "window": det["window"],
        "warnings": det["warnings"],
        "closure": {"periodic": cl.periodic, "period_revs": cl.period_revs, "gaps": cl.gaps, "tol": cl.tol},
        "harmonics_T_crank_end": {str(k): v for k, v in det["harmonics_T_crank"].items()},
        "piston": {str(k): v for k, v in det["piston"]["throws"].items()},
        "journals": {str(k): v for k, v in det["journal"]["journals"].items()},
        "stress": {k: v for k, v in det["stress"].items() if k != "fillets"} |
                  {"fillets": det["stress"]["fillets"]},
        "resonance": det["resonance"],
    }


def _write_json(out: Path, doc: dict) -> None:
    (out / "study.json").write_text(json.dumps(doc, indent=1, default=_json_default) + "\n")


def _stop_time_problem(stop_time: float, s) -> str | None:
    """Why ``stop_time`` is too short for system ``s`` (fewer than :data:`MIN_REVS`
    revolutions at its set speed), None when it is long enough."""
    rpm = float(next((k.parameters.get("rpm_set", 1486.0) for k in s.components.values()
                      if k.fmu == "MotorDrive"), 1486.0))
    need = MIN_REVS * 60.0 / rpm
    if not (math.isfinite(stop_time) and stop_time >= need):
        return (f"--stop-time {stop_time!r}: at least {need:.3f} s needed "
                f"({MIN_REVS} revolutions at {rpm:g} rpm)")
    return None


def _set_shaft_model(s, shaft_model: str) -> None:
    """Every CrankTrain of ``s`` on ``shaft_model`` (unless it is "scenario": as is)."""
    if shaft_model != "scenario":
        for name, comp in s.components.items():
            if comp.fmu == "CrankTrain":
                s.set(f"{name}.shaft_model", shaft_model)


@dataclass
class _Outcome:
    """What the cases of a study gave, each dict by case (a failed case only in ``errors``,
    where a failed plot of a case that ran also goes)."""
    metrics: dict = field(default_factory=dict)
    details: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)      # {title: PNG path relative to the output}
    errors: dict = field(default_factory=dict)
    reasons: dict = field(default_factory=dict)
    summaries: dict = field(default_factory=dict)    # the JSON-able breakdown (_summary_of)
    wall: dict = field(default_factory=dict)         # s, wall time of each case run


def _plot_case(c: str, det: dict, result, out: Path, errors: dict) -> dict:
    """The figures of case ``c`` (title -> path relative to ``out``); a plot failure is
    recorded in ``errors`` and keeps the figures drawn before it."""
    from cosimshaft.analysis import study_plots as sp

    fig = {}
    try:
        fig["coupling torque"] = sp.plot_torque(det, out / c / "torque.png", c)
        fig["phase trajectory"] = sp.plot_phase(det, out / c / "phase.png", c)
        fig["spectra in orders"] = sp.plot_spectra(det, result, out / c / "spectra.png", c)
        if det["piston"]["max_a_err"] > 0:
            fig["piston errors"] = sp.plot_piston(det, result, out / c / "piston.png", c)
        if det["journal"]["max_rub"] > 0 or not det["journal"]["reason"]:
            if det["journal"]["journals"]:
                fig["journal orbits"] = sp.plot_orbits(det, result, out / c / "orbits.png", c)
    except Exception as exc:       # a plot failure must not lose the metrics
        errors[f"{c} (plots)"] = f"{type(exc).__name__}: {exc}"
    return {k: str(Path(v).relative_to(out)) for k, v in fig.items() if v}


def _run_case(c: str, s, fmu_dir: Path, out: Path, no_csv: bool, got: _Outcome,
              analysis_start: float | None = None) -> None:
    """Run case ``c`` (system ``s``), analyse and plot it into ``got``, then rewrite
    study.json; a failed run only goes into ``got.errors`` (and is said on the bar)."""
    from tqdm import tqdm

    from cosimshaft.analysis import case as case_mod
    from cosimshaft.analysis.window import WindowError
    from cosimshaft.cosim.master import Master, MasterError
    from cosimshaft.cosim.system import ScenarioError

    t0 = time.perf_counter()
    try:
        csv = None if no_csv else out / c / "results.csv"
        result = Master(s, s.fmu_dir if getattr(s, "fmu_dir", None) else fmu_dir).run(csv)
        det = case_mod.case_details(result, s, analysis_start=analysis_start)
    except (MasterError, ScenarioError, case_mod.CaseError, WindowError) as exc:
        got.errors[c] = str(exc)
        tqdm.write(f"study: case {c} failed: {exc}")
        return
    got.wall[c] = time.perf_counter() - t0
    got.metrics[c], got.details[c], got.reasons[c] = det["metrics"], det, det["reasons"]
    got.summaries[c] = _summary_of(det) | {"wall_time_s": got.wall[c], "sim_time_s": float(result.time[-1])}
    got.figures[c] = _plot_case(c, det, result, out, got.errors)
    # written after every case: an interrupted study keeps what it has
    _write_json(out, {"cases": got.summaries, "errors": got.errors})


def _study_figures(out: Path, metrics: dict, details: dict) -> dict:
    """The figures over all cases (title -> path relative to ``out``): the paper's figures
    and ours, ours / the paper's, and the fillet stress by case."""
    from cosimshaft.analysis import report
    from cosimshaft.analysis import study_plots as sp

    study_figs = {}
    if details:
        p = sp.plot_stress_bars(details, out / "stress_bars.png")
        if p:
            study_figs["fillet stress by case"] = str(p.relative_to(out))
    rows = report.compare(metrics)
    first = {}
    for title, fn, name in (("paper and ours", lambda q: sp.plot_paper_vs_ours(rows, report.DISPLAY, q),
                             "paper_vs_ours.png"),
                            ("ours / paper", lambda q: sp.plot_comparison(rows, q), "comparison.png")):
        p = fn(out / name)
        if p:
            first[title] = str(p.relative_to(out))
    return first | study_figs


def _meta(a, got: _Outcome, total: float) -> dict:
    """The report's line of run facts: simulated time, crankshaft model, wall times."""
    summaries = got.summaries
    return {"simulated per case": f"{next(iter(summaries.values()))['sim_time_s']:.3g} s" if summaries else "—",
            "crankshaft model": {"scenario": "the scenarios' (lumped chain)", "lumped": "lumped chain",
                                 "fe": "FE body spinning with the crank (torsion, bending, films and pins coupled)"}[a.shaft_model],
            "wall time": f"{total:.1f} s (" + ", ".join(f"{c} {w:.1f} s" for c, w in got.wall.items()) + ")"}


#: files of a case folder the report links when they are there, with their link text: the
#: study's figures, a run report and the run's figures (``cosimshaft run --out <case
#: folder>``, ``cosimshaft report``), the record
CASE_FILES = (("torque.png", "coupling torque"), ("phase.png", "phase trajectory"),
              ("spectra.png", "spectra"), ("piston.png", "piston errors"), ("orbits.png", "journal orbits"),
              ("report.html", "run report"), ("torque_time.png", "torque over time"),
              ("torque_angle.png", "torque over crank angle"), ("torque_spectrum.png", "torque orders"),
              ("crank_speed.png", "crank speed"), ("journal_orbits.png", "run orbits"), ("rub.png", "rub depth"),
              ("pin_contact.png", "pin contact"), ("piston_errors.png", "run piston errors"),
              ("results.csv", "results.csv"))


def _case_links(out: Path, cases) -> list[str]:
    """The report's section "Case folders": per case, links to the files of
    :data:`CASE_FILES` its folder holds (relative to ``out``)."""
    L = []
    for c in cases:
        links = [f"[{text}]({c}/{name})" for name, text in CASE_FILES if (out / c / name).is_file()]
        if links:
            L.append(f"* `{c}`: " + " · ".join(links))
    return ["", "## Case folders", ""] + L if L else []


def run(a) -> int:
    from tqdm import tqdm

    from cosimshaft.analysis import report
    from cosimshaft.cosim.scenarios import load_system

    cases = [c.strip() for c in a.cases.split(",") if c.strip()]
    unknown = [c for c in cases if c not in CASES]
    if unknown or not cases:
        return _err(f"--cases {a.cases!r}: unknown case(s) {', '.join(unknown) or '(none given)'}; "
                    f"allowed: {', '.join(CASES)}")
    fmu_dir = Path(a.fmus)
    if not fmu_dir.is_dir() or not any(fmu_dir.glob("*.fmu")):
        return _err(f"--fmus {fmu_dir}: no built FMUs there (run `cosimshaft build --out {fmu_dir}`)")
    systems = {}
    for c in cases:
        s = load_system(c)
        _set_shaft_model(s, a.shaft_model)
        if a.stop_time is not None:
            problem = _stop_time_problem(a.stop_time, s)
            if problem:
                return _err(problem)
            s.experiment.stop_time = a.stop_time
        problem = analysis_start_problem(a, s)
        if problem:
            return _err(problem)
        systems[c] = s
    out = Path(a.out) / "study"
    out.mkdir(parents=True, exist_ok=True)
    got = _Outcome()
    t_all = time.perf_counter()
    bar = tqdm(cases, desc="study", unit="case")
    for c in bar:
        bar.set_postfix_str(c)
        _run_case(c, systems[c], fmu_dir, out, a.no_csv, got, getattr(a, "analysis_start", None))
    total = time.perf_counter() - t_all
    study_figs = _study_figures(out, got.metrics, got.details)
    figures = got.figures
    if study_figs:
        figures = {"study": study_figs} | figures
    path, rows, chk = report.write_report(out / "report.md", got.metrics, got.details, figures, got.errors,
                                          _meta(a, got, total), got.reasons)
    with open(path, "a", encoding="utf-8") as fh:       # links to every case's files
        fh.write("".join(line + "\n" for line in _case_links(out, cases)))
    _write_json(out, {"cases": got.summaries, "errors": got.errors, "comparison": rows, "checks": chk,
                      "wall_time_s": total, "wall_time_per_case_s": got.wall})
    n_dis = sum(not r["agrees"] for r in rows)
    print(f"study: {len(got.metrics)}/{len(cases)} cases in {total:.1f} s; {len(rows) - n_dis} of {len(rows)} "
          f"paper figures agree within ±{100 * report.TOL:g} %")
    for c, det in got.details.items():
        for w in det["warnings"]:
            print(f"warning: {c}: {w}")
    print(f"report: {path}")
    return 0 if not got.errors else 1
