"""Transient runs (``[scenario] analysis = "transient"``): the resonance passages of a
speed history against their closed form, the event window, the scenario key through TOML
and SSP, and ``cosimshaft run`` of an embedded fault scenario end to end."""
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from cosimshaft.analysis import transient as tr
from cosimshaft.cosim.scenarios import load_system
from cosimshaft.cosim.system import ScenarioError, System

TRANSIENT = ("startup-dol", "startup-vfd", "short-circuit-3ph", "short-circuit-2ph", "unload-step")


def test_passages_of_a_ramp_are_where_order_times_speed_meets_the_mode():
    """A ramp 0 → 1500 rpm over 10 s past modes at 60 and 135 Hz: order k meets mode f at
    n = 60 f / k, t = n / 150 rpm/s; the ±1 % ripple of the speed about a crossing stays
    one passage."""
    t = np.linspace(0.0, 10.0, 100001)
    rpm = 150.0 * t * (1 + 0.01 * np.sin(2 * np.pi * 25 * t))
    got = tr.passages(t, rpm, [60.0, 135.0], max_order=6)
    want = sorted((60 * f / k / 150.0, str(k), m) for m, f in ((1, 60.0), (2, 135.0)) for k in range(1, 7)
                  if 60 * f / k < 1500)
    assert [(p["order"], p["mode"]) for p in got] == [(k, m) for _, k, m in want]
    for p, (t_ref, _, _) in zip(got, want):
        assert p["t"] == pytest.approx(t_ref, rel=0.015)            # within the ripple
        assert int(p["order"]) * p["rpm"] / 60 == pytest.approx(p["f_hz"], rel=1e-6)


def test_a_speed_that_turns_back_before_the_band_is_no_passage():
    """The speed rises to 1 % below the 6× crossing and falls back: no passage; a
    second rise through it: one."""
    t = np.linspace(0.0, 3.0, 3001)
    n_cross = 60 * 100.0 / 6
    rpm = np.where(t < 1, n_cross * 0.99 * t, np.where(t < 2, n_cross * 0.99, n_cross * (0.99 + 0.05 * (t - 2))))
    rpm[(t > 0.99) & (t < 1.01)] = n_cross * 1.005                   # a brief touch inside the band
    got = tr.passages(t, rpm, [100.0], max_order=6)
    assert [(p["order"], round(p["t"], 1)) for p in got] == [("6", 2.2)]


@pytest.mark.parametrize("name,start", [("startup-dol", 0.0), ("startup-vfd", 0.0), ("short-circuit-3ph", 1.0),
                                        ("short-circuit-2ph", 1.0), ("unload-step", 1.0)])
def test_the_embedded_transient_scenarios_and_their_events(name, start):
    s = load_system(name)
    assert s.analysis == "transient"
    assert tr.event_start(s) == pytest.approx(start)
    assert load_system("default").analysis == "steady" and tr.event_start(load_system("default")) is None


def test_analysis_key_is_checked_and_round_trips_through_ssp(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nextends = "default"\nanalysis = "transitory"\n')
    with pytest.raises(ScenarioError, match=r"bad.toml:3.*analysis = 'transitory'; allowed: steady, transient"):
        System.from_toml(bad)
    from cosimshaft.cosim.ssp import build_ssd, read_ssp, write_ssp  # noqa: F401
    s = load_system("short-circuit-2ph")
    fmus = os.environ.get("COSIMSHAFT_TEST_FMUS")
    if not fmus:
        pytest.skip("needs the built FMUs (COSIMSHAFT_TEST_FMUS)")
    path = write_ssp(s, tmp_path / "sc.ssp", Path(fmus))
    assert read_ssp(path).analysis == "transient"


def test_run_of_a_line_to_line_fault_summarises_the_event(tmp_path, capsys):
    """`cosimshaft run short-circuit-2ph` (to 1.3 s): the summary reads the event from the
    fault at 1.0 s, the air-gap torque peaks during the fault at a multiple of the rated
    torque, the speed dips and the plot is drawn (the fault's physics: test_induction_dq)."""
    fmus = os.environ.get("COSIMSHAFT_TEST_FMUS")
    if not fmus:
        pytest.skip("needs the built FMUs (COSIMSHAFT_TEST_FMUS)")
    from cosimshaft.cli import main
    out = tmp_path / "sc2"
    assert main(["run", "short-circuit-2ph", "--stop-time", "1.3", "--fmus", fmus, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    s = json.loads((out / "summary.json").read_text())
    assert s["analysis"] == "transient" and s["window"]["start_s"] == pytest.approx(1.0)
    assert 1.0 <= s["t_peak_T_air_gap"] <= 1.08
    assert abs(s["peak_T_air_gap"]) > 2 * 2249.0                     # a multiple of the rated torque
    assert "the event from 1 s" in printed and "peak air-gap torque" in printed
    assert (out / "transient.png").stat().st_size > 10_000
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "Transient run: short-circuit-2ph" in page
    assert "peak air-gap torque (at" in page and "data:image/png;base64," in page
    rpm = json.loads((out / "summary.json").read_text())["rpm_min"]
    assert 1000 < rpm < 1486                                          # the fault brakes; the motor recovers


@pytest.mark.slow
def test_startup_dol_runs_up_no_faster_than_its_torque_curve_allows(tmp_path, capsys):
    """The embedded 10 s DOL start: the time to 1330 rpm (95 % of the loading speed)
    lies between ∫ J dω / T(ω) of the whole train's inertia on the motor's steady curve
    (no load: a bound from below, as the DC flux only brakes) and the same with the
    throws' drag at its largest plus the 0.7 s the switch-on's DC flux costs at most
    (test_induction_dq); every passage sits where its order meets its mode."""
    from scipy.integrate import quad

    from cosimshaft.cli import main
    from cosimshaft.cosim.results import Result
    from cosimshaft.physics import crank_train as ct
    from cosimshaft.physics import induction_dq as dq
    from cosimshaft.physics import modal
    from cosimshaft.physics.motor import MotorParams

    fmus = os.environ.get("COSIMSHAFT_TEST_FMUS")
    if not fmus:
        pytest.skip("needs the built FMUs (COSIMSHAFT_TEST_FMUS)")
    out = tmp_path / "dol"
    assert main(["run", "startup-dol", "--fmus", fmus, "--out", str(out), "--no-plots"]) == 0
    s = json.loads((out / "summary.json").read_text())
    r = Result.from_csv(out / "results.csv")
    spec, _ = modal.spec_from_system(load_system("startup-dol"))
    M, _ = ct.torsional_matrices(spec.crank, spec.motor_inertia)
    J = float(np.sum(M))                                   # 1ᵀ M 1: the rigid train's inertia
    m = MotorParams()
    circ = (m.R_s, m.R_r, m.X_ls, m.X_lr, m.X_m, m.V_line, m.f_grid, m.poles)
    w_end = 0.95 * 1400 * math.pi / 30
    T = lambda w: dq.equivalent_circuit(*circ, 1 - w / m.omega_sync)[0]
    drag = sum(spec.crank.c_abs) * w_end
    fast = quad(lambda w: J / T(w), 0.0, w_end, limit=200)[0]
    slow = quad(lambda w: J / (T(w) - drag), 0.0, w_end, limit=200)[0] + 0.7
    t_sim = r.time[np.argmax(r["motor.omega"] >= w_end)]
    assert fast < t_sim < slow, (fast, t_sim, slow)
    assert s["passages"] and all(
        int(p["order"]) * p["rpm"] / 60 == pytest.approx(p["f_hz"], rel=1e-6) for p in s["passages"])
    assert s["rpm_end"] == pytest.approx(1486, rel=0.02)


@pytest.mark.slow
def test_a_fault_on_the_fe_body_reads_the_shafts_own_fillet_stresses(tmp_path, capsys):
    """short-circuit-3ph on the spinning FE body (to 1.3 s): the event's stress is the
    body's own fillet stress, its peak inside the fault, and the modes the body's."""
    from cosimshaft.cli import main

    fmus = os.environ.get("COSIMSHAFT_TEST_FMUS")
    if not fmus:
        pytest.skip("needs the built FMUs (COSIMSHAFT_TEST_FMUS)")
    toml = tmp_path / "sc-fe.toml"
    toml.write_text('[scenario]\nextends = "short-circuit-3ph"\nname = "sc-fe"\n[experiment]\nstop_time = 1.3\n'
                    '[components.crank.parameters]\nshaft_model = "fe"\n')
    out = tmp_path / "out"
    assert main(["run", str(toml), "--fmus", fmus, "--out", str(out), "--no-plots"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["stress_source"] == "FE body" and 1.0 <= s["t_peak_stress"] <= 1.1
    assert "spinning FE body" in s["modes_note"]
