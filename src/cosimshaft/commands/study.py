"""``cosimshaft study [--out DIR] [--fmus DIR] [--stop-time S] [--cases LIST] [--shaft-model
lumped|fe]``: run the paper's four cases (ideal, cpc, sbc, mc; embedded scenarios) one after
the other in this process and write DIR/study/report.md (the paper's figures next to ours),
study.json (all metrics) and the PNGs, plus each case's results.csv.

``--shaft-model fe`` runs every case on the Craig–Bampton-reduced FE crankshaft (torsion
and the journals' bending; the paper's §4 flexible-body model) instead of the scenarios'
lumped chain.

A case that fails is reported (report and study.json) and the others still run.
"""
from __future__ import annotations

import json
import math
import time
from functools import partial
from pathlib import Path

from cosimshaft.commands import error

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
                        "(reduced FE shaft: torsion and the journals' bending)")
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
        "f0_hz": sec["f0"], "window_revolutions": sec["n_rev"],
        "closure": {"periodic": cl.periodic, "period_revs": cl.period_revs, "gaps": cl.gaps, "tol": cl.tol},
        "harmonics_T_crank_end": {str(k): v for k, v in det["harmonics_T_crank"].items()},
        "piston": {str(k): v for k, v in det["piston"]["throws"].items()},
        "journals": {str(k): v for k, v in det["journal"]["journals"].items()},
        "stress": {k: v for k, v in det["stress"].items() if k != "fillets"} |
                  {"fillets": det["stress"]["fillets"]},
        "resonance": det["resonance"],
    }


def run(a) -> int:
    from tqdm import tqdm

    from cosimshaft.analysis import case as case_mod, report, study_plots as sp
    from cosimshaft.cosim.master import Master, MasterError
    from cosimshaft.cosim.system import ScenarioError, load_system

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
        if a.shaft_model != "scenario":
            for name, comp in s.components.items():
                if comp.fmu == "CrankTrain":
                    s.set(f"{name}.shaft_model", a.shaft_model)
        if a.stop_time is not None:
            rpm = float(next((k.parameters.get("rpm_set", 1486.0) for k in s.components.values()
                              if k.fmu == "MotorDrive"), 1486.0))
            need = MIN_REVS * 60.0 / rpm
            if not (math.isfinite(a.stop_time) and a.stop_time >= need):
                return _err(f"--stop-time {a.stop_time!r}: at least {need:.3f} s needed "
                            f"({MIN_REVS} revolutions at {rpm:g} rpm)")
            s.experiment.stop_time = a.stop_time
        systems[c] = s
    out = Path(a.out) / "study"
    out.mkdir(parents=True, exist_ok=True)
    metrics, details, figures, errors, reasons, summaries = {}, {}, {}, {}, {}, {}
    wall = {}
    t_all = time.perf_counter()
    bar = tqdm(cases, desc="study", unit="case")
    for c in bar:
        bar.set_postfix_str(c)
        s = systems[c]
        t0 = time.perf_counter()
        try:
            csv = None if a.no_csv else out / c / "results.csv"
            result = Master(s, s.fmu_dir if getattr(s, "fmu_dir", None) else fmu_dir).run(csv)
            det = case_mod.case_details(result, s)
        except (MasterError, ScenarioError, case_mod.CaseError) as exc:
            errors[c] = str(exc)
            tqdm.write(f"study: case {c} failed: {exc}")
            continue
        wall[c] = time.perf_counter() - t0
        metrics[c], details[c], reasons[c] = det["metrics"], det, det["reasons"]
        summaries[c] = _summary_of(det) | {"wall_time_s": wall[c], "sim_time_s": float(result.time[-1])}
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
        figures[c] = {k: str(Path(v).relative_to(out)) for k, v in fig.items() if v}
        # written after every case: an interrupted study keeps what it has
        (out / "study.json").write_text(json.dumps({"cases": summaries, "errors": errors}, indent=1,
                                                   default=_json_default) + "\n")
    total = time.perf_counter() - t_all
    study_figs = {}
    if details:
        p = sp.plot_stress_bars(details, out / "stress_bars.png")
        if p:
            study_figs["fillet stress by case"] = str(p.relative_to(out))
    meta = {"simulated per case": f"{next(iter(summaries.values()))['sim_time_s']:.3g} s" if summaries else "—",
            "crankshaft model": {"scenario": "the scenarios' (lumped chain)", "lumped": "lumped chain",
                                 "fe": "reduced FE shaft (torsion + journals' bending)"}[a.shaft_model],
            "wall time": f"{total:.1f} s (" + ", ".join(f"{c} {w:.1f} s" for c, w in wall.items()) + ")"}
    rows = report.compare(metrics)
    first = {}
    for title, fn, name in (("paper and ours", lambda q: sp.plot_paper_vs_ours(rows, report.DISPLAY, q),
                             "paper_vs_ours.png"),
                            ("ours / paper", lambda q: sp.plot_comparison(rows, q), "comparison.png")):
        p = fn(out / name)
        if p:
            first[title] = str(p.relative_to(out))
    study_figs = first | study_figs
    if study_figs:
        figures = {"study": study_figs} | figures
    path, rows, chk = report.write_report(out / "report.md", metrics, details, figures, errors, meta, reasons)
    doc = {"cases": summaries, "errors": errors, "comparison": rows, "checks": chk,
           "wall_time_s": total, "wall_time_per_case_s": wall}
    (out / "study.json").write_text(json.dumps(doc, indent=1, default=_json_default) + "\n")
    n_dis = sum(not r["agrees"] for r in rows)
    print(f"study: {len(metrics)}/{len(cases)} cases in {total:.1f} s; {len(rows) - n_dis} of {len(rows)} "
          f"paper figures agree within ±{100 * report.TOL:g} %")
    print(f"report: {path}")
    return 0 if not errors else 1
