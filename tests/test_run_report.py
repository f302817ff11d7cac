"""The run report without a browser: `cosimshaft report DIR` rebuilds the report a run
wrote (byte for byte, from results.csv, summary.json and scenario.json), and refuses a
folder that lacks them with one line and exit status 2.

The record is synthetic (no FMU runs): 12 revolutions of a periodic crank train at
1486 rpm with journal orbits that leave the 0.10 mm clearance, pin contact and piston
errors, every value rounded to 10 significant digits so that results.csv (12 digits)
reads back exactly what was in memory.
"""
import json
import re
import shutil

import numpy as np
import pytest

from cosimshaft.analysis.run_report import write_run_report
from cosimshaft.analysis.summary import summarize
from cosimshaft.cli import main
from cosimshaft.commands.report import read_folder, write_scenario
from cosimshaft.cosim.results import Result
from cosimshaft.cosim.scenarios import load_system

F0 = 1486.0 / 60.0


def _exact(a):
    return np.array([float(f"{v:.10g}") for v in np.ravel(a)]).reshape(np.shape(a))


def synthetic_record() -> Result:
    om = 2 * np.pi * F0
    t = _exact(np.arange(0.0, 12.0 / F0, 1.0 / (F0 * 200)))
    A = np.radians(0.15)
    cols = {"crank.T_motor_end": 2000 + 1500 * np.sin(om * t),
            "crank.T_crank_end": 2000 + 1400 * np.sin(om * t - 0.1) + 300 * np.sin(4 * om * t),
            "crank.theta_1": om * t + A * np.sin(4 * om * t),
            "crank.omegaj_1": om * (1 + 4 * A * np.cos(4 * om * t)),
            "motor.omega": np.full_like(t, om)}
    for k in range(1, 5):
        ph = k * np.pi / 2
        if k > 1:                                    # the stress estimate wants every throw
            cols[f"crank.theta_{k}"] = cols["crank.theta_1"] + np.radians(0.01 * k) * np.sin(om * t)
            cols[f"crank.omegaj_{k}"] = cols["crank.omegaj_1"]
        cols[f"crank.xj_{k}"] = 105e-6 * np.cos(om * t + ph)         # beyond c = 100 µm in x
        cols[f"crank.yj_{k}"] = 60e-6 * np.sin(om * t + ph)
        cols[f"crank.F_contact_{k}"] = 2e4 * np.abs(np.sin(om * t + ph))
        cols[f"crank.pen_{k}"] = 5e-6 * np.abs(np.sin(om * t + ph)) ** 1.5
        cols[f"crank.x_err_{k}"] = 90e-6 * np.sign(np.sin(om * t + ph))
        cols[f"crank.v_err_{k}"] = 0.2 * np.sin(3 * om * t + ph)
        cols[f"crank.a_err_{k}"] = 900.0 * np.sin(5 * om * t + ph)
        cols[f"gas.p_he_{k}"] = 1e5 * (6 + 20 * np.maximum(np.sin(om * t + ph), 0))
        cols[f"bearing{k}.h_min"] = 40e-6 + 10e-6 * np.cos(om * t)
    names = list(cols)
    units = ["" for _ in names]
    r = Result("synthetic", names, units, len(t))
    data = _exact(np.column_stack([cols[n] for n in names]))
    for i in range(len(t)):
        r.record(t[i], data[i])
    return r


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """What `cosimshaft run` leaves: results.csv, summary.json, scenario.json, report.html."""
    out = tmp_path_factory.mktemp("run")
    result = synthetic_record()
    system = load_system("mc")
    result.to_csv(out / "results.csv")
    summary = summarize(result, system.name)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_scenario(system, out)
    return out, write_run_report(result, summary, system, out), system


def test_results_csv_reads_back_exactly(run_folder):
    out, _, _ = run_folder
    r, s, system = read_folder(out)
    ref = synthetic_record()
    assert np.array_equal(r.time, ref.time) and np.array_equal(r.data, ref.data)
    assert system.to_dict() == load_system("mc").to_dict() and system.source == str(load_system("mc").source)


def test_report_command_rebuilds_the_same_report(run_folder, tmp_path, capsys):
    out, first, _ = run_folder
    again = tmp_path / "copy"
    again.mkdir()
    for name in ("results.csv", "summary.json", "scenario.json"):
        shutil.copy(out / name, again / name)
    assert main(["report", str(again)]) == 0
    assert capsys.readouterr().out.strip() == f"report: {again / 'report.html'}"
    text = (again / "report.html").read_text(encoding="utf-8")
    assert text == first.read_text(encoding="utf-8")          # figures and all, byte for byte
    # self-contained: every figure a PNG data URI, nothing loaded from elsewhere
    srcs = re.findall(r'<img [^>]*src="([^"]*)"', text)
    assert len(srcs) == 9 and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert not re.search(r'(src|href)="(?!data:|#)', text)
    for png in ("torque_time.png", "torque_angle.png", "torque_spectrum.png", "crank_speed.png",
                "forced_response.png", "journal_orbits.png", "rub.png", "pin_contact.png", "piston_errors.png"):
        assert (again / png).stat().st_size > 10_000, png


def test_report_summary_in_display_units_with_windows(run_folder):
    _, path, _ = run_folder
    text = path.read_text(encoding="utf-8")
    s = json.loads((path.parent / "summary.json").read_text())
    w = s["window"] if "window" in s else None
    row = re.search(r"<td>mean crank speed \(journal 1\)</td><td class=\"num\">([\d.]+)</td>"
                    r"<td class=\"nowrap\">rpm</td><td class=\"nowrap\">([\d.]+)–([\d.]+)</td>"
                    r"<td class=\"num\">(\d+)</td>", text)
    assert row, "mean crank speed row"
    assert float(row[1]) == pytest.approx(s["omega_mean"] * 30 / np.pi, abs=0.051)
    assert int(row[4]) == s["window_revolutions"] == 10
    if w:
        assert float(row[2]) == pytest.approx(w["start_s"], abs=6e-5)
        assert float(row[3]) == pytest.approx(w["end_s"], abs=6e-5)
    for label, unit in (("peak |coupling torque|, motor end", "kN·m"), ("max rub depth", "µm"),
                        ("max |piston displacement error|", "µm"), ("max pin penetration", "µm"),
                        ("peak cylinder pressure, head end", "bar (abs.)"),
                        ("peak equivalent stress estimate", "MPa"), ("min oil-film thickness", "µm")):
        assert re.search(re.escape(label) + r"[^<]*</td><td class=\"num\">[\d.]+</td><td class=\"nowrap\">"
                         + re.escape(unit) + "<", text), label
    # 105 µm in x against the 100 µm clearance: a 5 µm rub
    rub = re.search(r"max rub depth \(journal \d\)</td><td class=\"num\">([\d.]+)<", text)
    assert float(rub[1]) == pytest.approx(5.0, abs=0.05)
    # the scenario: every component with its FMU, the experiment, the API 618 table
    for comp, fmu in (("crank", "CrankTrain"), ("bearing4", "OilFilmBearing"), ("gas", "GasForce")):
        assert f"<td>{comp}</td><td>{fmu}</td>" in text
    assert "<td>step_size</td><td>0.0001</td><td>s</td>" in text
    assert 'id="modes"' in text and "API 618" in text


@pytest.mark.parametrize("missing", ["results.csv", "summary.json", "scenario.json"])
def test_report_command_refuses_a_folder_without_its_files(run_folder, tmp_path, capsys, missing):
    out, _, _ = run_folder
    for name in ("results.csv", "summary.json", "scenario.json"):
        if name != missing:
            shutil.copy(out / name, tmp_path / name)
    assert main(["report", str(tmp_path)]) == 2
    cap = capsys.readouterr()
    err = cap.err.strip()
    assert "\n" not in err and err.startswith("cosimshaft report: error: ") and f"no {missing}" in err
    assert str(tmp_path) in err and not (tmp_path / "report.html").exists() and not cap.out


def test_report_command_refuses_a_missing_folder_and_bad_json(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "no such results folder" in err
    synthetic_record().to_csv(tmp_path / "results.csv")
    (tmp_path / "summary.json").write_text("{not json")
    (tmp_path / "scenario.json").write_text("{}")
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "summary.json: not readable JSON" in err


def test_run_writes_the_scenario_it_ran(fmu_dir, tmp_path, capsys):
    """`cosimshaft run` saves scenario.json (with --no-plots too, then no report): the
    System it ran, --stop-time included."""
    out = tmp_path / "run"
    assert main(["run", "mc", "--fmus", str(fmu_dir), "--out", str(out), "--stop-time", "0.02", "--no-plots"]) == 0
    assert not (out / "report.html").exists()
    assert "scenario.json" in capsys.readouterr().out
    *_, system = read_folder(out)
    expected = load_system("mc")
    expected.experiment.stop_time = 0.02
    assert system.to_dict() == expected.to_dict()


def test_study_report_links_each_case_folders_files(tmp_path):
    """The study's report.md ends with "Case folders": links to the files each case's
    folder holds (its figures, a run report and run figures when there, results.csv)."""
    from cosimshaft.commands.study import _case_links

    for c, names in (("ideal", ("torque.png", "phase.png", "results.csv")),
                     ("mc", ("torque.png", "report.html", "torque_time.png")), ("cpc", ())):
        (tmp_path / c).mkdir()
        for n in names:
            (tmp_path / c / n).write_bytes(b"x")
    lines = _case_links(tmp_path, ["ideal", "cpc", "mc"])
    assert lines[:3] == ["", "## Case folders", ""]
    assert lines[3] == ("* `ideal`: [coupling torque](ideal/torque.png) · [phase trajectory](ideal/phase.png) · "
                        "[results.csv](ideal/results.csv)")
    assert lines[4] == ("* `mc`: [coupling torque](mc/torque.png) · [run report](mc/report.html) · "
                        "[torque over time](mc/torque_time.png)")
    assert len(lines) == 5 and _case_links(tmp_path, ["cpc"]) == []


def test_report_of_an_older_summary_without_window(run_folder, tmp_path):
    """A summary.json without ``window`` (before the analysis window was saved): the
    window is the last ``window_revolutions`` whole revolutions ending at the record's end."""
    out, _, system = run_folder
    s = json.loads((out / "summary.json").read_text())
    for k in ("window", "units"):
        s.pop(k, None)
    s["window_revolutions"] = 4
    text = write_run_report(synthetic_record(), s, system.to_dict(), tmp_path).read_text(encoding="utf-8")
    t_end = 12.0 / F0 - 1.0 / (F0 * 200)
    assert f"Analysis window: {t_end - 4 / F0:.4f}–{t_end:.4f} s, 4 whole revolutions" in text
