"""`cosimshaft plot RESULTS.csv VAR…`: a results file's variables in one PNG, in display
units, against time or crank angle, with the analysis window; unknown names refused in one
line with the close matches. The results file is made here (a synthetic run of known
signals), so the test needs no simulation; the FMUs' own display units come from the
session's FMUs."""
import math

import numpy as np
import pytest

from cosimshaft.analysis import metrics
from cosimshaft.cli import main
from cosimshaft.commands import COMMANDS
from cosimshaft.commands import plot as plot_cmd
from cosimshaft.cosim.results import Result

OMEGA = 2 * math.pi * 1486 / 60          # rad/s, 1486 rpm


@pytest.fixture
def results_csv(tmp_path):
    """0.5 s at 1486 rpm: torque [N.m], speeds [rad/s], crank angle [rad], a journal
    displacement (tens of µm) and a piston displacement (tens of mm) [m]."""
    t = np.arange(0, 0.5 + 1e-12, 2e-4)
    cols = {
        "crank.T_motor_end": ("N.m", 2000 + 1500 * np.sin(6 * OMEGA * t)),
        "crank.theta_1": ("rad", OMEGA * t),
        "crank.omegaj_1": ("rad/s", OMEGA + 2 * np.sin(OMEGA * t)),
        "motor.omega": ("rad/s", np.full_like(t, OMEGA)),
        "crank.xj_1": ("m", 80e-6 * np.cos(OMEGA * t)),
        "crank.x_1": ("m", 0.045 * (1 - np.cos(OMEGA * t))),
        "crank.contact_1": ("", (np.sin(OMEGA * t) > 0).astype(float)),
    }
    r = Result("results", list(cols), [u for u, _ in cols.values()], len(t))
    data = np.column_stack([v for _, v in cols.values()])
    for k, tk in enumerate(t):
        r.record(tk, data[k])
    return r.to_csv(tmp_path / "results.csv")


@pytest.fixture
def drawn(monkeypatch):
    """What the command hands to the figure: the keyword view of plot_variables' call."""
    import cosimshaft.analysis.variable_plots as vp
    calls = []
    real = vp.plot_variables

    def spy(path, x, series, vs="time", window=None, title=""):
        calls.append({"path": path, "x": np.asarray(x), "series": series, "vs": vs, "window": window,
                      "title": title})
        return real(path, x, series, vs, window, title)

    monkeypatch.setattr(vp, "plot_variables", spy)
    return calls


def test_plot_is_a_command():
    assert "plot" in COMMANDS
    with pytest.raises(SystemExit) as e:
        main(["plot", "--help"])
    assert e.value.code == 0


def test_default_png_beside_the_csv_in_display_units(results_csv, tmp_path, capsys, drawn):
    rc = main(["plot", str(results_csv), "crank.T_motor_end", "motor.omega", "crank.xj_1", "crank.x_1",
               "--fmus", str(tmp_path / "no_fmus")])
    out = capsys.readouterr().out.strip()
    assert rc == 0
    png = tmp_path / "results_crank.T_motor_end_motor.omega_crank.xj_1_and1more.png"
    assert out == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (call,) = drawn
    units = {name: (unit, values) for name, unit, values in call["series"]}
    assert units["crank.T_motor_end"][0] == "kN·m"
    np.testing.assert_allclose(units["crank.T_motor_end"][1].max(), 3.5, rtol=1e-3)
    assert units["motor.omega"][0] == "rpm"
    np.testing.assert_allclose(units["motor.omega"][1], 1486.0, rtol=1e-9)
    assert units["crank.xj_1"][0] == "µm"                 # a small displacement
    np.testing.assert_allclose(np.abs(units["crank.xj_1"][1]).max(), 80.0, rtol=1e-6)
    assert units["crank.x_1"][0] == "mm"                  # the piston stroke
    assert call["vs"] == "time" and call["window"] is None


def test_the_name_of_few_variables_is_results_stem_and_vars(results_csv, tmp_path, capsys):
    assert main(["plot", str(results_csv), "crank.T_motor_end"]) == 0
    assert capsys.readouterr().out.strip() == str(tmp_path / "results_crank.T_motor_end.png")


def test_si_keeps_the_csv_units(results_csv, tmp_path, capsys, drawn):
    assert main(["plot", str(results_csv), "motor.omega", "--si", "--out", str(tmp_path / "si.png")]) == 0
    (call,) = drawn
    assert call["series"][0][1] == "rad/s"
    np.testing.assert_allclose(call["series"][0][2], OMEGA)


def test_the_fmus_declared_display_unit_wins(fmu_dir):
    declared = plot_cmd.fmu_display_units(fmu_dir)
    assert declared[("omega", "rad/s")] == "rpm"              # MotorDrive
    assert declared[("T_motor_end", "N.m")] == "kN.m"         # CrankTrain
    assert declared[("xj_1", "m")] == "um"
    assert declared[("x_err_1", "m")] == "mm"                 # declared mm though small
    unit, factor = plot_cmd.display_unit("crank.x_err_1", "m", np.array([1e-5]), declared)
    assert (unit, factor) == ("mm", 1e3)
    # without the FMUs the magnitude decides
    assert plot_cmd.display_unit("crank.x_err_1", "m", np.array([1e-5]), {})[0] == "um"
    assert plot_cmd.display_unit("crank.contact_1", "", np.array([1.0]), declared) == ("", 1.0)


def test_vs_angle_is_the_crank_angle_in_degrees_modulo_360(results_csv, tmp_path, capsys, drawn):
    out = tmp_path / "angle.png"
    assert main(["plot", str(results_csv), "crank.T_motor_end", "--vs", "angle", "--out", str(out)]) == 0
    assert out.is_file()
    (call,) = drawn
    x = call["x"]
    assert call["vs"] == "angle" and x.min() >= 0 and x.max() < 360
    t = np.arange(0, 0.5 + 1e-12, 2e-4)
    np.testing.assert_allclose(x, np.mod(np.degrees(OMEGA * t), 360), atol=1e-6)


def test_window_is_the_steady_window_shaded_in_time_alone_in_angle(results_csv, tmp_path, capsys, drawn):
    r = Result.from_csv(results_csv)
    _, _, mask = metrics.steady_window(r.time, r["crank.omegaj_1"], 10)
    assert main(["plot", str(results_csv), "crank.T_motor_end", "--window", "--out", str(tmp_path / "w.png")]) == 0
    assert main(["plot", str(results_csv), "crank.T_motor_end", "--window", "--vs", "angle"]) == 0
    (time_call, angle_call) = drawn
    assert time_call["window"] == (pytest.approx(r.time[mask][0]), pytest.approx(r.time[-1]))
    assert len(time_call["x"]) == r.n                            # everything, window shaded
    assert len(angle_call["x"]) == mask.sum() < r.n              # the window's samples only
    assert "analysis window" in angle_call["title"]
    assert capsys.readouterr().out.strip().splitlines()[-1] == str(
        tmp_path / "results_crank.T_motor_end_angle_window.png")


def test_an_unknown_variable_is_one_line_with_close_matches(results_csv, tmp_path, capsys):
    rc = main(["plot", str(results_csv), "crank.T_motr_end", "--out", str(tmp_path / "x.png")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert err[0].startswith("cosimshaft plot: error: no variable 'crank.T_motr_end'")
    assert "close matches: crank.T_motor_end" in err[0]
    assert not (tmp_path / "x.png").exists()
    # a bare variable name points to the component's output
    assert main(["plot", str(results_csv), "xj_1"]) == 2
    assert "close matches: crank.xj_1" in capsys.readouterr().err


def test_angle_and_window_need_their_signals(tmp_path, capsys):
    r = Result("bare", ["a.y"], ["N"], 3)
    for k in range(3):
        r.record(k * 0.1, np.array([float(k)]))
    csv = r.to_csv(tmp_path / "bare.csv")
    assert main(["plot", str(csv), "a.y", "--vs", "angle"]) == 2
    assert "crank.theta_1" in capsys.readouterr().err
    assert main(["plot", str(csv), "a.y", "--window"]) == 2
    assert "crank.omegaj_1" in capsys.readouterr().err


def test_a_missing_results_file_is_refused(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "none.csv"), "a.b"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot read" in err[0]


def test_window_with_the_torques_is_the_run_summarys(tmp_path, capsys, drawn):
    # a record with both coupling torques: --window is the summary's settled window
    # (analysis.window): a start-up decaying with τ = 0.4 s settles only after the last 10
    # revolutions began, so the window is shorter than those
    from cosimshaft.analysis import window
    t = np.arange(0, 1.0 + 1e-12, 2e-4)
    decay = 1 + 0.3 * np.exp(-t / 0.4)
    cols = {"crank.T_motor_end": ("N.m", decay * (2000 + 1500 * np.sin(6 * OMEGA * t))),
            "crank.T_crank_end": ("N.m", decay * (2000 + 1400 * np.sin(6 * OMEGA * t + 0.2))),
            "crank.theta_1": ("rad", OMEGA * t), "crank.omegaj_1": ("rad/s", OMEGA + 2 * np.sin(OMEGA * t))}
    r = Result("results", list(cols), [u for u, _ in cols.values()], len(t))
    data = np.column_stack([v for _, v in cols.values()])
    for k, tk in enumerate(t):
        r.record(tk, data[k])
    csv = r.to_csv(tmp_path / "results.csv")
    assert main(["plot", str(csv), "crank.T_motor_end", "--window"]) == 0
    w = window.analysis_window(Result.from_csv(csv))
    assert w.start_s > t[-1] - 10 * 2 * np.pi / OMEGA + 0.01        # not the last 10 revolutions
    assert drawn[-1]["window"] == (pytest.approx(w.start_s), pytest.approx(w.end_s))
    assert f"({w.revolutions} revolutions)" in drawn[-1]["title"]
