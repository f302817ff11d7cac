"""The study: report writer on a metrics dict, and `cosimshaft study` end to end."""
import json
import math
import re

import pytest

from cosimshaft.analysis import report
from cosimshaft.cli import main

KEYS = ("peak_T_motor_end", "peak_T_crank_end", "lag_rate", "zeta", "angular_amplitude", "max_x_err",
        "max_v_err", "max_a_err", "max_rub", "peak_stress", "resonance_count")


def _metrics(**over):
    m = {k: 1.0 for k in KEYS}
    m.update(over)
    return m


def test_report_writer_paper_column_and_disagreement(tmp_path):
    # cpc: ζ equal to the paper's 0.0144 (§3.2.3) → agrees; stress 120 MPa against 216.26 → disagrees
    m = {"cpc": _metrics(zeta=0.0144, peak_stress=120e6, resonance_count=8.0, lag_rate=0.50),
         "sbc": _metrics(peak_stress=130e6), "mc": _metrics(peak_stress=125e6)}
    path, rows, chk = report.write_report(tmp_path / "r.md", m)
    text = path.read_text()
    by = {(r["metric"], r["case"]): r for r in rows}
    assert by[("zeta", "cpc")]["agrees"] and by[("zeta", "cpc")]["paper"] == 0.0144
    assert not by[("peak_stress", "cpc")]["agrees"]
    assert by[("resonance_count", "cpc")]["agrees"]
    # lag rate: 50 % (no lag) against the paper's 58.4 % is −14 % relative but 8.4 points off
    # the ±2-point band of a share → flagged
    assert not by[("lag_rate", "cpc")]["agrees"]
    line = next(ln for ln in text.splitlines() if ln.startswith("| peak stress | cpc |"))
    assert "| 216.3 | 120.0 |" in line and "DISAGREES" in line and "§4.3.2" in line
    zl = next(ln for ln in text.splitlines() if ln.startswith("| non-uniformity ζ | cpc |"))
    assert "| 0.0144 | 0.0144 |" in zl and "agrees" in zl and "DISAGREES" not in zl
    # the paper's stress ranking CPC > MC > SBC: ours SBC > MC > CPC → flagged NO
    rank = next(c for c in chk if c["claim"].startswith("stress ranking"))
    assert not rank["holds"] and rank["ours"].startswith("SBC > MC > CPC")
    assert "| stress ranking CPC > MC > SBC |" in text and "**NO**" in text
    # cases we did not run have no rows (the ideal-case torque row is absent)
    assert ("peak_T_crank_end", "ideal") not in by


def test_ranking_marks_ties():
    assert report.ranking({"cpc": 2.0, "mc": 2.0, "sbc": 1.0}) == "CPC = MC > SBC"


def test_study_rejects_bad_input_before_running(tmp_path, capsys):
    assert main(["study", "--out", str(tmp_path), "--fmus", str(tmp_path), "--stop-time", "0.3"]) == 2
    assert "no built FMUs" in capsys.readouterr().err
    (tmp_path / "x.fmu").write_text("")
    assert main(["study", "--out", str(tmp_path), "--fmus", str(tmp_path), "--stop-time", "0.05"]) == 2
    assert "--stop-time 0.05" in capsys.readouterr().err
    assert main(["study", "--out", str(tmp_path), "--fmus", str(tmp_path), "--cases", "ideal,xyz"]) == 2
    assert "xyz" in capsys.readouterr().err
    assert not (tmp_path / "study").exists()


def _table_row(text, key):
    line = next(ln for ln in text.splitlines() if f"(`{key}`)" in ln)
    return [c.strip() for c in line.strip("|").split("|")][2:]


def test_study_end_to_end_short(tmp_path, fmu_dir):
    rc = main(["study", "--out", str(tmp_path), "--fmus", str(fmu_dir), "--stop-time", "0.2", "--no-csv"])
    assert rc == 0
    out = tmp_path / "study"
    doc = json.loads((out / "study.json").read_text())
    assert set(doc["cases"]) == {"ideal", "cpc", "sbc", "mc"} and not doc["errors"]
    for c in ("ideal", "cpc", "sbc", "mc"):
        for name in ("torque.png", "phase.png", "spectra.png"):
            assert (out / c / name).stat().st_size > 1000
    assert (out / "cpc" / "piston.png").exists() and (out / "mc" / "orbits.png").exists()
    assert (out / "stress_bars.png").exists() and (out / "comparison.png").exists()
    assert (out / "paper_vs_ours.png").stat().st_size > 1000 and "paper_vs_ours.png" in (out / "report.md").read_text()
    text = (out / "report.md").read_text()
    # the metrics table holds the four cases' numbers of study.json, in display units
    scale = {k: v[2] for k, v in report.DISPLAY.items()}
    for key in KEYS:
        cells = _table_row(text, key)
        assert len(cells) == 4
        for c, cell in zip(("ideal", "cpc", "sbc", "mc"), cells):
            v = doc["cases"][c]["metrics"][key] * scale[key]
            decimals = len(cell.split(".")[1]) if "." in cell else 0
            assert float(cell) == pytest.approx(v, abs=0.51 * 10 ** -decimals), (key, c, cell, v)
    # physics the short run must already show: ideal pins have no piston error, rigid journals
    # no rub, film journals do move; clearance raises ζ
    m = {c: doc["cases"][c]["metrics"] for c in doc["cases"]}
    assert m["ideal"]["max_a_err"] == 0.0 and m["cpc"]["max_a_err"] > 100.0
    assert m["cpc"]["max_rub"] == 0.0 and "rigid" in doc["cases"]["cpc"]["reasons"]["max_rub"]
    assert m["cpc"]["zeta"] > m["ideal"]["zeta"]
    assert all(math.isfinite(v) for c in m.values() for v in c.values())
    # the paper column: one row per cited figure, with its section
    assert re.search(r"\| resonance points \| mc \| 4 \| \d+ \|", text)
    assert "§4.3.2" in text and "## The paper's findings" in text


def _synthetic_run(cols, t):
    from cosimshaft.cosim.results import Result
    names = list(cols)
    r = Result("synthetic", names, [""] * len(names), len(t))
    for k in range(len(t)):
        r.record(t[k], [cols[n][k] for n in names])
    return r


def test_case_metrics_on_a_known_record_with_missing_outputs():
    import numpy as np
    from cosimshaft.analysis.case import METRIC_UNITS, CaseError, case_details, case_metrics
    from cosimshaft.cli import load_system

    f0 = 1486 / 60
    Om = 2 * np.pi * f0
    t = np.arange(0, 12 / f0, 1 / (f0 * 200))
    A = np.radians(0.15)
    cols = {"crank.T_motor_end": 2000 + 1500 * np.sin(Om * t),            # peak 3500
            "crank.T_crank_end": 2000 + 1400 * np.sin(Om * t - 0.1),      # peak 3400
            "crank.theta_1": Om * t + A * np.sin(4 * Om * t),
            "crank.omegaj_1": Om * (1 + 4 * A * np.cos(4 * Om * t))}       # ζ = 8A
    system = load_system("ideal")
    det = case_details(_synthetic_run(cols, t), system)
    m = det["metrics"]
    assert set(m) == set(METRIC_UNITS) and all(isinstance(v, float) for v in m.values())
    assert m["peak_T_motor_end"] == pytest.approx(3500, rel=1e-3)
    assert m["peak_T_crank_end"] == pytest.approx(3400, rel=1e-3)
    assert m["zeta"] == pytest.approx(8 * A, rel=2e-3)
    assert m["angular_amplitude"] == pytest.approx(A, rel=2e-3)
    assert det["section"]["closure"].periodic
    # no piston, journal or pin outputs recorded: zeros, each with its reason
    for k in ("max_x_err", "max_rub", "peak_stress"):
        assert m[k] == 0.0 and det["reasons"][k]
    assert m["resonance_count"] == det["resonance"]["count"] >= 0
    del cols["crank.theta_1"]
    with pytest.raises(CaseError, match="crank.theta_1"):
        case_metrics(_synthetic_run(cols, t), system)


def test_study_on_the_fe_shaft_shares_the_throw_loads(tmp_path, fmu_dir):
    """--shaft-model fe runs the case on the spinning FE body: its journals share each
    throw's load through the shaft, so the journal orbits differ from the lumped case's,
    where every throw loads one journal (1 s measured: x orbits of journals 2 and 4 87/106
    µm on fe against 175 µm lumped). The report names the model."""
    def orbit(model):
        out = tmp_path / model
        rc = main(["study", "--out", str(out), "--fmus", str(fmu_dir), "--stop-time", "0.2", "--no-csv",
                   "--cases", "sbc", "--shaft-model", model])
        assert rc == 0
        doc = json.loads((out / "study" / "study.json").read_text())
        return doc["cases"]["sbc"]["journals"], (out / "study" / "report.md").read_text()
    fe, fe_text = orbit("fe")
    lumped, lumped_text = orbit("lumped")
    assert "FE body spinning with the crank" in fe_text and "lumped chain" in lumped_text
    # journal 2 sits between opposed throws: on the FE shaft their loads partly cancel there
    assert fe["2"]["x_range"] < 0.75 * lumped["2"]["x_range"], (fe["2"], lumped["2"])
