"""Monolithic reference vs the co-simulation.

References: the physics modules themselves (gas cycle, gas table spline, motor
equations evaluated by the numpy code the FMUs run), the convergence of the fixed-step
RK4 (halving the step), and the co-simulation of the same scenario by our Master.
"""
import json

import casadi as ca
import numpy as np
import pytest

from cosimshaft import reference as mono
from cosimshaft.analysis.summary import summarize
from cosimshaft.cli import load_system, main
from cosimshaft.cosim.master import Master
from cosimshaft.physics import gas_force as gf
from cosimshaft.physics import motor as mo

STOP = 0.5                     # s, both sides
KEYS = ("peak_T_motor_end", "peak_T_crank_end", "zeta")
TOL = 0.01                     # the 1 %
CONVERGED = 0.002              # "far less than 1 %": halving the RK4 step moves nothing by more


def _system(name, stop=STOP):
    s = load_system(name)
    s.experiment.stop_time = stop
    return s


def _rel(a, b):
    return {k: a[k] / b[k] - 1.0 for k in KEYS}


# ---- the symbolic pieces against the physics modules -----------------------------------
def _cylinders():
    return [gf.CylinderGas(bore=0.165), gf.CylinderGas(Ps=0.8e6), gf.CylinderGas(),
            gf.CylinderGas(Pd=3.0e6, clearance_ce=0.1)]


def test_indicator_cycle_matches_the_gas_physics():
    cyc = gf.IndicatorCycle(_cylinders())
    th, x, G = ca.SX.sym("th", 4), ca.SX.sym("x", 4), ca.SX.sym("G", mono.N_GAS)
    F, Ph, Pc, S = mono.indicator_sx([th[i] for i in range(4)], [x[i] for i in range(4)], G)
    fn = ca.Function("gas", [th, x, G], [ca.vertcat(*F), ca.vertcat(*Ph), ca.vertcat(*Pc), ca.vertcat(*S)])
    rng = np.random.default_rng(3)
    t = rng.uniform(-20.0, 20.0, (500, 4))
    xx = rng.uniform(-0.005, 0.095, (500, 4))          # includes x outside [0, stroke]
    for k in range(len(t)):
        got = [np.asarray(v).ravel() for v in fn(t[k], xx[k], mono.indicator_vector(cyc))]
        for a, b in zip(got[:3], cyc.force(t[k], xx[k])):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-6)
        slope = cyc.force_slope_scalar(list(t[k]), list(xx[k]))[3]
        np.testing.assert_allclose(got[3], slope, rtol=1e-12, atol=1e-3)


def test_gas_table_spline_matches_the_gas_physics():
    deg = np.linspace(0.0, 355.0, 72)
    he = 1e6 * (1.5 + np.sin(np.radians(deg))[:, None] * [1.0, 0.5, 0.2, 0.3])
    ce = 1e6 * (1.2 + np.cos(2 * np.radians(deg))[:, None] * [0.4, 0.5, 0.6, 0.3])
    tab = gf.GasTable(deg, he, ce)
    A_he = np.array([c.A_he for c in _cylinders()])
    A_ce = np.array([c.A_ce for c in _cylinders()])
    th = ca.SX.sym("th", 4)
    F, Ph, Pc, _ = mono.table_sx([th[i] for i in range(4)], tab, A_he, A_ce)
    fn = ca.Function("tab", [th], [ca.vertcat(*F), ca.vertcat(*Ph), ca.vertcat(*Pc)])
    rng = np.random.default_rng(4)
    for t in rng.uniform(-20.0, 20.0, (500, 4)):
        got = [np.asarray(v).ravel() for v in fn(t)]
        for a, b in zip(got, tab.force(t, A_he, A_ce)):
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-6)


@pytest.mark.parametrize("mode", ["induction", "vfd"])
def test_motor_equations_match_the_motor_physics(mode):
    p = mo.MotorParams(mode=mode, T_max=2500.0)
    drive = mo.MotorDrive(p)
    s, T = ca.SX.sym("s", 4), ca.SX.sym("T")
    ds, _ = mono.motor_sx(s, T, mono.motor_vector(p))
    fn = ca.Function("motor", [s, T], [ds])
    rng = np.random.default_rng(5)
    for _ in range(300):
        st = [0.3, drive.omega_set * rng.uniform(0.9, 1.05), rng.uniform(-3000, 4000), rng.uniform(-1, 1)]
        load = rng.uniform(-1000, 4000)
        np.testing.assert_allclose(np.asarray(fn(st, load)).ravel(),
                                   mo.derivatives(mo.PY_OPS, np.array(st), load, drive.coefficients),
                                   rtol=1e-12, atol=1e-9)


def test_unsupported_topology_is_refused():
    s = _system("rigid")
    s.connections = [c for c in s.connections if c.dst != "crank.F_gas_2"]
    with pytest.raises(mono.ScenarioError, match="missing gas.F_gas_2 -> crank.F_gas_2"):
        mono.run_monolithic(s)
    s = _system("rigid")
    s.set("crank.no_such", 1.0)
    with pytest.raises(mono.ScenarioError, match="no_such"):
        mono.run_monolithic(s)


# ---- runs -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def runs(fmu_dir):
    out = {}
    for name in ("rigid", "default"):
        ref = mono.run_monolithic(_system(name))
        half = mono.run_monolithic(_system(name), step=ref.step / 2)
        co = Master(_system(name), fmu_dir, progress=False).run()
        out[name] = {k: summarize(r, name) for k, r in (("mono", ref), ("half", half), ("cosim", co))}
        out[name]["step"] = ref.step
    return out


def test_result_has_the_cosimulation_columns(runs, fmu_dir):
    s = runs["rigid"]
    assert set(s["mono"]) == set(s["cosim"])
    ref = mono.run_monolithic(_system("default", stop=0.01))
    co = Master(_system("default", stop=0.01), fmu_dir, progress=False).run()
    assert set(co.names) == set(ref.names)
    assert ref.time[-1] == pytest.approx(co.time[-1]) and len(ref.time) == len(co.time)


def test_monolithic_rigid_is_converged(runs):
    r = runs["rigid"]
    assert r["step"] == pytest.approx(1e-5)
    for k, v in _rel(r["half"], r["mono"]).items():
        assert abs(v) < CONVERGED, (k, v)


@pytest.mark.xfail(strict=True, reason=(
    "default scenario (pins 0.10 mm + linear films): one 10-revolution window of a chaotic "
    "motion (pin impacts, journal rub) is no convergence measure — a revolution's zeta "
    "scatters by about 4 % around its mean, so halving h moves one window's zeta by more "
    "than 0.5 %; per-revolution means over 123 revolutions are step-converged (zeta "
    "0.0159-0.0160 for h = 2.5 ... 25 us, measured; see "
    "test_cosimulation_matches_monolithic_default)"))
def test_monolithic_default_is_converged(runs):
    r = runs["default"]
    for k, v in _rel(r["half"], r["mono"]).items():
        assert abs(v) < CONVERGED, (k, v)


# The scenarios run Gauss–Seidel with the gas force's slope dF/dx coupled (the crank
# train integrates F_k + dF/dx·(x − x_k)) and the master starts consistently (init
# propagation). Under plain Jacobi, force held, start from the inputs' start values it
# was −1.6 / −4.8 / −1.6 % at 1e-4 s (motor-end peak, crank-end peak, ζ).
def test_cosimulation_matches_monolithic_rigid(runs):
    r = runs["rigid"]
    for k, v in _rel(r["cosim"], r["mono"]).items():
        assert abs(v) < TOL, (k, v)


def _revolution_stats(r, n_rev):
    """Per-revolution motor-end peak, crank-end peak and ζ of the last n_rev revolutions
    (rows, oldest first)."""
    t, w = r.time, r["crank.omegaj_1"]
    T0 = 2 * np.pi / np.mean(w[t > t[-1] / 2])
    out = []
    for k in range(n_rev):
        m = (t > t[-1] - (k + 1) * T0) & (t <= t[-1] - k * T0)
        out.append([r["crank.T_motor_end"][m].max(), r["crank.T_crank_end"][m].max(),
                    np.ptp(w[m]) / np.mean(w[m])])
    return np.array(out[::-1])


def _batch_se(x, n_batch=8):
    """Standard error of the mean of x by batch means (robust to the weak correlation of
    successive revolutions)."""
    n = len(x) // n_batch * n_batch
    b = x[len(x) - n:].reshape(n_batch, -1).mean(axis=1)
    return b.std(ddof=1) / np.sqrt(n_batch)


@pytest.mark.slow
def test_cosimulation_matches_monolithic_default(fmu_dir):
    """With crosshead-pin clearance the trajectory is chaotic, so runs are compared by
    per-revolution statistics over many revolutions: 110 (0.6 … 5 s). Measured on 6 s
    runs: a revolution's ζ scatters by 4 % (its peaks by 0.15 %), successive revolutions
    are nearly uncorrelated, so a 110-revolution mean of ζ is known to ≈ 0.4 % (one run)
    and two runs differ by ≈ 0.6 % (1σ) from the chaos alone — over 16 revolutions it
    was 1.6 %, more than the 1 % bound. Peaks: the 1 % bound. ζ: the difference must lie
    within 1 % or 3 standard errors of the difference (estimated from the two runs'
    per-revolution scatter), whichever is larger. Measured on 123 revolutions (1 … 6 s,
    initial torque varied by 1e-3 N·m): at the default 1e-4 s step the co-simulation's ζ
    is −0.8 … +1.3 % from the reference at h = 5 µs; with the former impact-velocity rule
    (ḣ⁻ at the end of the substep, first order in the 25 µs substep: see
    test_crank_clearance) it was +1.5 … +2.4 %."""
    n_rev = 110
    co = _revolution_stats(Master(_system("default", 5.0), fmu_dir, progress=False).run(), n_rev)
    ref = _revolution_stats(mono.run_monolithic(_system("default", 5.0), step=5e-6), n_rev)
    rel = co.mean(axis=0) / ref.mean(axis=0) - 1.0
    assert np.all(np.abs(rel[:2]) < TOL), rel
    se = np.hypot(_batch_se(co[:, 2]), _batch_se(ref[:, 2])) / ref[:, 2].mean()
    assert abs(rel[2]) < max(TOL, 3 * se), (rel, se)


def test_gas_force_slope_coupling_beats_holding_the_force(runs, fmu_dir):
    """The gas FMU's slope dF/dx lets the crank train follow the gas spring within a
    step. At a 2e-4 s step (ideal train) dropping those connections — the force held
    over the step — must be clearly worse against the reference than the scenario."""
    def err(drop_slope):
        s = _system("rigid")
        s.experiment.step_size = 2e-4
        if drop_slope:
            s.connections = [c for c in s.connections if not c.src.startswith("gas.dFdx")]
        co = summarize(Master(s, fmu_dir, progress=False).run(), "rigid")
        return max(abs(v) for v in _rel(co, runs["rigid"]["mono"]).values())
    with_slope, held = err(False), err(True)
    assert with_slope < TOL, with_slope
    assert held > 2 * with_slope, (held, with_slope)


@pytest.mark.parametrize("name", ["rigid", "sbc"])
def test_cosimulation_converges_to_monolithic(name, fmu_dir):
    """Same equations: the co-simulation error against the reference falls with the
    communication step, over a horizon before any rub. (With pin clearance the pins'
    first impacts after the centred start dominate the 3 ms horizon and the error no
    longer falls with the step: measured 7.9e-4 at 1e-4 s, 9.9e-4 at 2e-5 s.)"""
    stop = 0.003
    s = _system(name, stop)
    s.experiment.record_interval = 1e-4
    ref = mono.run_monolithic(s, step=1e-6)
    errs = []
    for h in (1e-4, 2e-5):
        s = _system(name, stop)
        s.experiment.step_size, s.experiment.record_interval = h, 1e-4
        co = Master(s, fmu_dir, progress=False).run()
        errs.append(max(np.max(np.abs(co[n] - ref[n])) / np.ptp(ref[n])
                        for n in ("crank.T_crank_end", "crank.T_motor_end", "crank.omegaj_1")))
    assert errs[1] < 0.35 * errs[0], errs


def test_cli_monolithic_writes_the_same_summary(tmp_path, runs):
    out = tmp_path / "mono"
    assert main(["run", "--monolithic", "rigid", "--stop-time", "0.3", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert set(s) == set(runs["rigid"]["cosim"])
    assert s["scenario"] == "rigid" and s["sim_time_s"] == pytest.approx(0.3)
    assert s["macro_steps"] == 30000 and set(s["fmu_seconds"]) == {"monolithic"}
    head = (out / "results.csv").read_text().split("\n", 1)[0]
    assert head.startswith("time [s],crank.T_motor_end [N.m],crank.T_crank_end [N.m]")
    for png in ("torque_time.png", "torque_angle.png", "torque_spectrum.png", "crank_speed.png"):
        assert (out / png).stat().st_size > 10_000
