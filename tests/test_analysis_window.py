"""The analysis window (analysis/window.py): steady-state criterion, window, warnings, units.

References: synthetic records with a start-up transient of closed-form decay, whose
settle time t_s = τ·ln(A / tol) is known before any code runs; the criterion's tolerances
probed at 0.9× and 1.1× (a revolution just inside and just outside); the old window rule
(the last 10 whole revolutions of metrics.steady_window, computed here directly) on the
same 1 s default run; a 0.5 s default run, whose start-up (measured: motor-end peak 8–12 %
high at 0.16–0.28 s) lies inside its last 10 revolutions.
"""
import json
import math

import numpy as np
import pytest

from cosimshaft.analysis import metrics, window as W
from cosimshaft.analysis.summary import UNITS, run_facts, summarize
from cosimshaft.cli import load_system, main

F0 = 1486 / 60.0                 # Hz
OM = 2 * np.pi * F0              # rad/s
T0 = 1.0 / F0
DT = 2e-4                        # s, the recorded grid of the embedded scenarios


class Record:
    """Result-like: ``time``, ``rec[name]``, ``name in rec``."""

    def __init__(self, t, cols):
        self.time, self._c = t, cols
        self.wall_time_s, self.macro_steps, self.fmu_seconds, self.fmu_warnings = 0.0, len(t), {}, []

    def __getitem__(self, k):
        return self._c[k]

    def __contains__(self, k):
        return k in self._c


def _record(t_end=3.0, A=0.4, tau=0.1, B=0.0, tau_w=0.05, ripple=0.01, scale=None):
    """Periodic coupling torques (peak mid-revolution) × (1 + A e^(−t/τ)), the speed
    Ω(1 + B e^(−t/τ_w) + ripple·cos 4Ωt), the angle its integral. ``scale(t)`` multiplies
    the torques (to shape single revolutions)."""
    t = np.arange(0.0, t_end + DT / 2, DT)
    om = OM * (1 + B * np.exp(-t / tau_w) + ripple * np.cos(4 * OM * t))
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (om[1:] + om[:-1]) * DT)])
    phase = theta
    env = 1 + A * np.exp(-t / tau)
    if scale is not None:
        env = env * scale(t)
    cols = {"crank.T_motor_end": (2000 + 1500 * np.sin(phase)) * env,
            "crank.T_crank_end": (2000 + 1400 * np.sin(phase - 0.1) + 150 * np.sin(6 * phase)) * env,
            "crank.omegaj_1": om, "crank.theta_1": theta}
    return Record(t, cols)


def _settle(rec):
    return W.settle(rec.time, rec["crank.theta_1"], rec["crank.omegaj_1"],
                    {n: rec[n] for n in ("crank.T_motor_end", "crank.T_crank_end")})


# ---- the criterion on synthetic records --------------------------------------------------------
@pytest.mark.parametrize("A, tau", [(0.4, 0.1), (0.15, 0.2), (1.0, 0.05)])
def test_settled_start_of_a_decaying_torque_transient_is_within_a_revolution(A, tau):
    t_s = tau * math.log(A / W.SETTLE_TOL)         # the peak's excess falls to the tolerance
    s = _settle(_record(A=A, tau=tau))
    assert s.settled_at_s is not None
    assert abs(s.settled_at_s - t_s) <= T0, (s.settled_at_s, t_s)


def test_settled_start_of_a_speed_transient_is_within_a_revolution():
    # speed 0.5 % high decaying with 0.3 s, torques steady: the speed alone decides;
    # a revolution's mean speed excess ≈ Ω·B·e^(−t/τ_w), tolerance SPEED_TOL × ripple 2·(0.01·Ω)
    B, tau_w, ripple = 0.005, 0.3, 0.01
    t_s = tau_w * math.log(B / (W.SPEED_TOL * 2 * ripple))
    s = _settle(_record(A=0.0, B=B, tau_w=tau_w, ripple=ripple))
    assert abs(s.settled_at_s - t_s) <= T0, (s.settled_at_s, t_s)


@pytest.mark.parametrize("factor, settled_after", [(0.9, False), (1.1, True)])
def test_the_tolerance_separates_a_revolution_just_inside_from_one_just_outside(factor, settled_after):
    k = 3                                   # one revolution's torques scaled by 1 + factor·tol
    a, b = k * T0 + 2 * DT, (k + 1) * T0 - 2 * DT
    rec = _record(A=0.0, scale=lambda t: np.where((t >= a) & (t <= b), 1 + factor * W.SETTLE_TOL, 1.0))
    s = _settle(rec)
    assert s.settled_at_s == pytest.approx((k + 1) * T0 if settled_after else 0.0, abs=2 * DT)


def test_chaos_sized_scatter_is_settled_and_a_drifting_end_is_not():
    # per-revolution scatter as measured with pin clearance (σ 0.6 %, at most 1.9 %)
    rng = np.random.default_rng(17)
    n = int(3.0 / T0) + 2
    f = np.clip(rng.normal(0.0, 0.006, n), -0.019, 0.019)
    rec = _record(A=0.0, scale=lambda t: 1 + f[(t / T0).astype(int)])
    assert _settle(rec).settled_at_s == 0.0
    # the worst event measured on settled clearance runs: one revolution 1.5 % high while
    # the five reference revolutions happen to be 0.5 % low (2.0 % apart): still settled
    last5 = (math.floor(3.0 / T0) - 5) * T0             # start of the last five whole revolutions
    rec = _record(A=0.0, scale=lambda t: np.where((t > 10 * T0) & (t < 11 * T0), 1.015,
                                                  np.where(t >= last5, 0.995, 1.0)))
    assert _settle(rec).settled_at_s == 0.0
    # a run still in its transient at the end: the reference revolutions disagree
    s = _settle(_record(t_end=0.3, A=0.4, tau=0.1))
    assert s.settled_at_s is None and "off the mean of the last" in s.reason


def test_window_never_starts_before_the_settled_start_and_says_so():
    rec = _record(t_end=0.8, A=0.4, tau=0.1)          # settles at ≈ 0.30 s; last 10 rev from 0.40 s
    w = W.analysis_window(rec)
    assert w.settled_at_s < w.start_s and not w.warnings
    rec = _record(t_end=0.3, A=0.4, tau=0.1)          # not settled: the last N_REF revolutions
    w = W.analysis_window(rec)
    assert w.settled_at_s is None and w.revolutions == W.N_REF and w.end_s == rec.time[-1]
    assert any("overlaps the start-up" in x for x in w.warnings)
    rec = _record(t_end=0.6, A=0.4, tau=0.1)          # last 10 rev would start at 0.196 s
    w = W.analysis_window(rec)
    assert w.shortened and w.start_s >= w.settled_at_s and w.revolutions < 10
    assert w.end_s == rec.time[-1] and w.start_s == pytest.approx(w.end_s - w.revolutions * T0, rel=1e-3)
    assert any("not the last 10" in x for x in w.warnings)
    # an explicit start before the settled point: all whole revolutions from it, with a warning
    w = W.analysis_window(rec, analysis_start=0.1)
    assert w.start_s == 0.1 and w.revolutions == math.floor((0.6 - 0.1) / T0)
    assert any("starts before the run settled" in x for x in w.warnings)


def test_a_start_that_leaves_no_revolution_is_refused():
    rec = _record(t_end=1.0, A=0.0)
    for bad in (-0.01, 1.0, 1.5, 1.0 - 0.5 * T0, float("nan")):
        with pytest.raises(W.WindowError):
            summarize(rec, "synthetic", analysis_start=bad)


# ---- real runs ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def default_1s(fmu_dir):
    from cosimshaft.cosim.master import Master
    s = load_system("default")
    s.experiment.stop_time = 1.0
    return s, Master(s, fmu_dir, progress=False).run()


def test_default_1s_summary_equals_the_last_ten_revolutions_rule(default_1s):
    system, r = default_1s
    s = summarize(r, "default", system=system)
    t, om = r.time, r["crank.omegaj_1"]
    t_u, f0, mask = metrics.steady_window(t, om, 10)          # the rule before the window module
    old = {"f0_hz": f0, "window_revolutions": 10, "omega_mean": float(np.mean(om[mask])),
           "omega_min": float(np.min(om[mask])), "omega_max": float(np.max(om[mask])),
           "zeta": metrics.nonuniformity(om[mask]),
           "peak_T_motor_end": float(np.max(np.abs(r["crank.T_motor_end"][mask]))),
           "peak_T_crank_end": float(np.max(np.abs(r["crank.T_crank_end"][mask]))),
           "mean_T_crank_end": float(np.mean(r["crank.T_crank_end"][mask])),
           "harmonics": {str(k): v for k, v in metrics.harmonics(t, r["crank.T_crank_end"], f0, 10, 10,
                                                                  t_u=t_u).items()}}
    assert {k: s[k] for k in old} == old                     # bit for bit
    assert s["window"]["start_s"] == t_u[0] and s["window"]["revolutions"] == 10
    assert s["window"]["settled_at_s"] is not None and s["window"]["settled_at_s"] < t_u[0]
    assert not any("start-up" in w for w in s["warnings"])
    # the default train has pin clearance: ζ over 10 revolutions is flagged
    assert any("zeta over 10 revolutions" in w for w in s["warnings"])


def test_units_cover_every_numeric_key(default_1s):
    system, r = default_1s
    for s in (summarize(r, "default", system=system), run_facts(r, "default")):
        units = s["units"]
        for k, v in s.items():
            if isinstance(v, dict) and k != "units":
                for sub, x in v.items():
                    if isinstance(x, (int, float)) and not isinstance(x, bool) or x is None:
                        assert k in units or f"{k}.{sub}" in units, f"{k}.{sub}"
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                assert k in units, k
        for k in units:                                      # and names no key that is not there
            top, _, sub = k.partition(".")
            assert top in s and (not sub or sub in s[top]), k
    u = summarize(r, "default")["units"]
    assert (u["f0_hz"], u["omega_mean"], u["peak_T_motor_end"], u["zeta"], u["window.start_s"]) == \
        ("Hz", "rad/s", "N·m", "-", "s")


def test_analysis_start_moves_the_window_in_summary_and_case_details(default_1s):
    from cosimshaft.analysis.case import case_details, case_metrics
    system, r = default_1s
    T = 0.5
    s = summarize(r, "default", analysis_start=T, system=system)
    n = s["window"]["revolutions"]
    assert abs(s["window"]["start_s"] - T) <= DT and n == math.floor((1.0 - T) * s["f0_hz"])
    assert s["window_revolutions"] == n
    det = case_details(r, system, analysis_start=T, with_resonance=False)
    # the same window and the same window warnings (summary.json also has the FMUs')
    assert det["window"] == s["window"] and det["warnings"]
    assert s["warnings"][len(s["warnings"]) - len(det["warnings"]):] == det["warnings"]
    assert det["section"]["t_u"][0] == T and det["section"]["n_rev"] == n
    # the metrics follow the window: ζ over [T, T + n·T0] of the raw samples
    om, t = r["crank.omegaj_1"], r.time
    m = (t >= T - 1e-12) & (t <= s["window"]["end_s"] + 1e-12)
    assert det["metrics"]["zeta"] == pytest.approx(metrics.nonuniformity(om[m]), rel=1e-12)
    flat = case_metrics(r, system, analysis_start=T)
    assert all(isinstance(v, float) for v in flat.values()) and flat["zeta"] == det["metrics"]["zeta"]


def test_short_default_run_warns_that_the_window_overlaps_the_start_up(fmu_dir, tmp_path, capsys):
    assert main(["run", "--fmus", str(fmu_dir), "--out", str(tmp_path), "--stop-time", "0.5", "--no-plots"]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["window"]["settled_at_s"] is None
    # not settled: the window is cut to the last 5 revolutions (from ≈ 0.30 s, still before
    # the ≈ 0.40 s the default train settles at in longer runs) and says so
    assert s["window"]["revolutions"] == W.N_REF
    assert s["window"]["start_s"] == pytest.approx(0.5 - W.N_REF / s["f0_hz"], abs=DT)
    over = [w for w in s["warnings"] if "overlaps the start-up" in w]
    assert len(over) == 1 and "cut to the last 5 revolutions" in over[0]
    assert "  warning: " + over[0] in capsys.readouterr().out


def test_cli_analysis_start_moves_the_window(fmu_dir, tmp_path):
    assert main(["run", "--fmus", str(fmu_dir), "--out", str(tmp_path), "--stop-time", "0.5", "--no-plots",
                 "--analysis-start", "0.25"]) == 0
    w = json.loads((tmp_path / "summary.json").read_text())["window"]
    assert abs(w["start_s"] - 0.25) <= DT and w["revolutions"] == math.floor(0.25 * F0 * (1 + 1e-3))


@pytest.mark.parametrize("cmd", [["run"], ["study", "--cases", "ideal"],
                                 ["sweep", "--scenario", "ideal", "--pd", "2.5", "--workers", "0"]])
@pytest.mark.parametrize("start, says", [("-0.1", "must be >= 0"), ("0.3", "before the stop time"),
                                         ("0.29", "less than one revolution")])
def test_bad_analysis_start_is_one_line_and_status_2_before_any_run(cmd, start, says, fmu_dir, tmp_path,
                                                                     capsys):
    argv = [*cmd, "--fmus", str(fmu_dir), "--out", str(tmp_path / "o"), "--stop-time", "0.3",
            "--analysis-start", start]
    assert main(argv) == 2
    out = capsys.readouterr()
    err = out.err.strip()
    assert err.count("\n") == 0 and "error: --analysis-start" in err and says in err, err
    assert "Traceback" not in out.err + out.out
    assert not (tmp_path / "o").exists()                    # refused before anything ran


def test_study_and_sweep_print_the_window_warnings(fmu_dir, tmp_path, capsys):
    assert main(["study", "--cases", "cpc", "--fmus", str(fmu_dir), "--out", str(tmp_path), "--stop-time", "0.3",
                 "--no-csv"]) == 0
    out = capsys.readouterr().out
    doc = json.loads((tmp_path / "study" / "study.json").read_text())
    ws = doc["cases"]["cpc"]["warnings"]
    assert any("overlaps the start-up" in w for w in ws) and any("zeta over" in w for w in ws)
    for w in ws:
        assert f"warning: cpc: {w}\n" in out
    assert main(["sweep", "--scenario", "cpc", "--pd", "2.5", "--workers", "0", "--fmus", str(fmu_dir),
                 "--out", str(tmp_path), "--stop-time", "0.3", "--no-plots"]) == 0
    out = capsys.readouterr().out
    (case,) = (tmp_path / "sweep" / "cases").glob("*.json")
    rec = json.loads(case.read_text())
    assert any("overlaps the start-up" in w for w in rec["warnings"]) and rec["analysis_start"] is None
    for w in rec["warnings"]:
        assert f"warning: {{'pd': 2.5}}: {w}\n" in out


def test_a_stored_case_analysed_from_another_start_runs_again():
    from cosimshaft.cosim.sweep_run import reusable
    rec = {"status": "ok"}                               # written before --analysis-start existed
    assert reusable(rec) and not reusable(rec, analysis_start=0.5)
    rec = {"status": "failed", "analysis_start": 0.5}
    assert reusable(rec, analysis_start=0.5) and not reusable(rec, retry_failed=True, analysis_start=0.5)
    assert not reusable(rec) and not reusable(None)


def test_clearance_is_read_from_the_crank_train_parameters():
    assert W.has_clearance(load_system("cpc")) and W.has_clearance(load_system("default"))
    assert not W.has_clearance(load_system("ideal")) and not W.has_clearance(load_system("sbc"))
    d = W.analysis_window(_record(t_end=1.0)).as_dict()
    assert set(W.WINDOW_UNITS) == {k for k, v in d.items() if not isinstance(v, str)}
    assert {f"window.{k}" for k in W.WINDOW_UNITS} <= set(UNITS)
