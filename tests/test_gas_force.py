"""Gas-force physics: indicator cycle, work, symmetry, periodic spline table, validation."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosimshaft.physics.gas_force import (CylinderGas, GasParameterError, GasTable,
                                          IndicatorCycle, analytic_cycle_work, gas_force,
                                          indicated_power, indicated_work, slider_crank,
                                          torque_from_gas)

TWO_PI = 2 * math.pi
CONROD = 0.30  # [m] reference connecting rod for standalone kinematics


# ---- indicator cycle: work ------------------------------------------------------------
def test_default_work_matches_closed_form():
    # Reference: the closed-form p-V area of the four processes (analytic_cycle_work), an
    # independent derivation from the pointwise pressure law integrated numerically here.
    cyl = CylinderGas()
    num = indicated_work(cyl, n=20001, conrod=CONROD)
    ana = analytic_cycle_work(cyl)
    for a, b in ((num.he, ana.he), (num.ce, ana.ce), (num.total, ana.total)):
        assert a > 0
        assert abs(a - b) / b < 5e-3


def test_closed_form_matches_textbook_formula():
    # Reference: the textbook indicated-work expression per end,
    # W = n/(n-1) p1 V1 [r^((n-1)/n) - 1] - m/(m-1) p1 V4 [r^((m-1)/m) - 1]
    # with V4 = V0 r^(1/m), written here from scratch with hand-computed volumes.
    cyl = CylinderGas()
    p1 = 1.0e6 * 0.97
    p2 = 2.5e6 * 1.04
    r = p2 / p1
    A_he = math.pi * 0.145 ** 2 / 4
    A_ce = A_he - math.pi * 0.045 ** 2 / 4
    n, m = 1.30, 1.25
    for area, c, got in ((A_he, 0.15, analytic_cycle_work(cyl).he),
                         (A_ce, 0.18, analytic_cycle_work(cyl).ce)):
        Vs = area * 0.0889
        V0, V1 = c * Vs, (1 + c) * Vs
        V4 = V0 * r ** (1 / m)
        W = n / (n - 1) * p1 * V1 * (r ** ((n - 1) / n) - 1) - m / (m - 1) * p1 * V4 * (r ** ((m - 1) / m) - 1)
        assert got == pytest.approx(W, rel=1e-12)


def test_indicated_power_default_machine():
    # Reference: 4 cylinders x closed-form work per revolution x 1486/60 rev/s, computed here.
    cyls = [CylinderGas()] * 4
    P = indicated_power(cyls, 1486.0)
    assert P == pytest.approx(4 * analytic_cycle_work(CylinderGas()).total * 1486 / 60, rel=1e-12)
    assert 150e3 < P < 400e3  # order of magnitude of a ~250 kW process compressor


@settings(max_examples=40, deadline=None)
@given(bore=st.floats(0.05, 0.4), rod_frac=st.floats(0.0, 0.5), stroke=st.floats(0.05, 0.3),
       Ps=st.floats(1e5, 5e6), ratio=st.floats(1.2, 3.5), c_he=st.floats(0.05, 0.3),
       c_ce=st.floats(0.05, 0.3), nc=st.floats(1.1, 1.4), ne=st.floats(1.05, 1.4),
       ls=st.floats(0.0, 0.1), ld=st.floats(0.0, 0.1))
def test_work_matches_closed_form_random(bore, rod_frac, stroke, Ps, ratio, c_he, c_ce, nc, ne, ls, ld):
    # Reference: closed-form cycle area, for random delivering machines.
    cyl = CylinderGas(bore=bore, d_rod=rod_frac * bore, stroke=stroke, Ps=Ps, Pd=ratio * Ps,
                      clearance_he=c_he, clearance_ce=c_ce, n_compression=nc, n_expansion=ne,
                      loss_suction=ls, loss_discharge=ld)
    if cyl.problems():
        return  # non-delivering combination, rejected by validation (tested elsewhere)
    num = indicated_work(cyl, n=20001, conrod=3 * stroke)
    ana = analytic_cycle_work(cyl)
    assert abs(num.he - ana.he) / ana.he < 5e-3
    assert abs(num.ce - ana.ce) / ana.ce < 5e-3


def test_mean_gas_torque_is_minus_work_over_two_pi():
    # Reference: energy balance -- the mean of F dx/dtheta over a revolution equals the
    # work done by the gas per revolution / 2 pi = -W_indicated / (2 pi).
    cyl = CylinderGas()
    th = np.linspace(0, TWO_PI, 40001)
    x, dx = slider_crank(th, cyl.stroke, CONROD)
    F, _, _ = IndicatorCycle(cyl).force(th, x)
    T = torque_from_gas(F, dx)
    mean = np.trapezoid(T, th) / TWO_PI
    assert mean == pytest.approx(-analytic_cycle_work(cyl).total / TWO_PI, rel=5e-3)


# ---- indicator cycle: pressure shape ---------------------------------------------------
def test_pressures_bounded_by_suction_and_discharge_lines():
    # Reference: the suction line Ps(1 - ds) and the discharge line Pd(1 + dd), from the
    # parameters; also for x slightly outside [0, stroke] (joint clearance).
    cyl = CylinderGas()
    th = np.linspace(-3 * TWO_PI, 3 * TWO_PI, 30001)
    x, _ = slider_crank(th, cyl.stroke, CONROD)
    x = x + 2e-4 * np.sin(7 * th)  # spill past the dead centres
    p_he, p_ce = IndicatorCycle(cyl).pressures(th, x)
    lo, hi = 1.0e6 * 0.97, 2.5e6 * 1.04
    for p in (p_he, p_ce):
        assert np.all(p >= lo * (1 - 1e-12)) and np.all(p <= hi * (1 + 1e-12))
        assert p.min() == pytest.approx(lo) and p.max() == pytest.approx(hi)


def test_dead_centre_values_and_stroke_direction():
    # Reference: at head-end dead centre (theta = 0, x = stroke) the head end has just
    # discharged (p_hi) and the crank end sits at the end of suction (p_lo); at theta = pi
    # the reverse. Mid-stroke, the compressing branch is above the expanding branch.
    cyl = CylinderGas()
    cyc = IndicatorCycle(cyl)
    lo, hi = cyl.p_lo, cyl.p_hi
    p_he, p_ce = cyc.pressures(np.array([0.0, math.pi, TWO_PI, 5 * math.pi]),
                               np.array([cyl.stroke, 0.0, cyl.stroke, 0.0]))
    np.testing.assert_allclose(p_he, [hi, lo, hi, lo], rtol=1e-12)
    np.testing.assert_allclose(p_ce, [lo, hi, lo, hi], rtol=1e-12)
    xm = 0.5 * cyl.stroke
    he_exp, ce_comp = cyc.pressures(math.pi / 2, xm)      # he expanding, ce compressing
    he_comp, ce_exp = cyc.pressures(3 * math.pi / 2, xm)  # he compressing, ce expanding
    assert he_comp > he_exp and ce_comp > ce_exp


def test_discharge_valve_opens_at_hand_computed_volume():
    # Reference: polytropic compression reaches p_hi at V2 = V1 (p_lo/p_hi)^(1/n_c),
    # i.e. at x2 = stroke - (V2 - V0)/A_he, computed here by hand.
    cyl = CylinderGas()
    A = math.pi * 0.145 ** 2 / 4
    V0, V1 = 0.15 * A * 0.0889, 1.15 * A * 0.0889
    V2 = V1 * (0.97e6 / 2.6e6) ** (1 / 1.30)
    x2 = 0.0889 - (V2 - V0) / A
    cyc = IndicatorCycle(cyl)
    before, _ = cyc.pressures(1.5 * math.pi, x2 - 1e-5)
    at, _ = cyc.pressures(1.5 * math.pi, x2)
    after, _ = cyc.pressures(1.5 * math.pi, x2 + 1e-5)
    assert before < 2.6e6 * (1 - 1e-4)
    assert at == pytest.approx(2.6e6, rel=1e-9)
    assert after == pytest.approx(2.6e6, rel=1e-12)


def test_head_and_crank_end_shifted_by_pi():
    # Reference: with a rodless, symmetric cylinder and harmonic kinematics the crank
    # end at theta + pi sees exactly the head end's volume and stroke direction at theta.
    cyl = CylinderGas(d_rod=0.0, clearance_he=0.16, clearance_ce=0.16)
    cyc = IndicatorCycle(cyl)
    th = np.linspace(0, TWO_PI, 7201)
    x, _ = slider_crank(th, cyl.stroke, None)
    x_pi, _ = slider_crank(th + math.pi, cyl.stroke, None)
    p_he, _ = cyc.pressures(th, x)
    _, p_ce_shift = cyc.pressures(th + math.pi, x_pi)
    np.testing.assert_allclose(p_ce_shift, p_he, rtol=1e-9)
    # and the force is antisymmetric: F(theta + pi) = -F(theta) for equal areas
    F, _, _ = cyc.force(th, x)
    F_pi, _, _ = cyc.force(th + math.pi, x_pi)
    np.testing.assert_allclose(F_pi, -F, atol=1e-9 * np.abs(F).max())


def test_force_is_eq10_and_vectorised_over_cylinders():
    # Reference: eq. (10) evaluated by hand from the returned pressures and the areas;
    # per-cylinder results equal single-cylinder evaluations.
    cyls = [CylinderGas(), CylinderGas(bore=0.16, Pd=3e6), CylinderGas(Ps=0.8e6),
            CylinderGas(d_rod=0.0)]
    cyc = IndicatorCycle(cyls)
    th = np.array([[0.3, 2.0, 3.5, 5.0], [4.0, 1.0, 6.0, 12.0]])
    x = np.array([[0.08, 0.03, 0.01, 0.06], [0.02, 0.07, 0.085, 0.04]])
    F, p_he, p_ce = cyc.force(th, x)
    for k, c in enumerate(cyls):
        A_he = math.pi * c.bore ** 2 / 4
        A_ce = A_he - math.pi * c.d_rod ** 2 / 4
        np.testing.assert_allclose(F[:, k], p_ce[:, k] * A_ce - p_he[:, k] * A_he, rtol=1e-12)
        F1, he1, ce1 = IndicatorCycle(c).force(th[:, k], x[:, k])
        np.testing.assert_allclose(F[:, k], F1, rtol=1e-12)
    assert gas_force(2.0, 3.0, 5.0, 7.0) == pytest.approx(3.0 * 7.0 - 2.0 * 5.0)


# ---- validation -------------------------------------------------------------------------
@pytest.mark.parametrize("kw, name", [
    (dict(Pd=0.9e6), "Pd"),
    (dict(Ps=0.0), "Ps"),
    (dict(Ps=-1.0, Pd=1.0), "Ps"),
    (dict(d_rod=0.2), "d_rod"),
    (dict(d_rod=-0.01), "d_rod"),
    (dict(bore=0.0), "bore"),
    (dict(stroke=0.0), "stroke"),
    (dict(loss_suction=1.0), "loss_suction"),
    (dict(loss_discharge=-0.1), "loss_discharge"),
    (dict(clearance_he=0.0), "clearance_he"),
    (dict(clearance_ce=-0.1), "clearance_ce"),
    (dict(n_compression=1.0), "n_compression"),
    (dict(n_expansion=0.9), "n_expansion"),
    (dict(clearance_he=2.0), "clearance_he"),       # delivers no gas at this ratio
    (dict(Pd=float("nan")), "Pd"),
])
def test_bad_parameters_named(kw, name):
    cyl = CylinderGas(**kw)
    with pytest.raises(GasParameterError) as err:
        cyl.check()
    assert err.value.name == name and str(err.value).startswith(name)
    with pytest.raises(GasParameterError):
        IndicatorCycle(cyl)
    with pytest.raises(GasParameterError):
        analytic_cycle_work(cyl)


def test_cylinder_index_in_multi_cylinder_error():
    with pytest.raises(GasParameterError) as err:
        IndicatorCycle([CylinderGas(), CylinderGas(), CylinderGas(Pd=0.5e6)])
    assert err.value.name == "Pd_3"


# ---- measured table ---------------------------------------------------------------------
def _table_points(k=2, n=72):
    th = np.arange(n) * 360.0 / n
    rad = np.radians(th)
    he = np.column_stack([1.6e6 + 0.8e6 * np.sin(rad + 0.3 * j) + 0.1e6 * np.cos(3 * rad) for j in range(k)])
    ce = np.column_stack([1.5e6 - 0.6e6 * np.sin(rad + 0.2 * j) for j in range(k)])
    return th, he, ce


def test_table_reproduces_points_and_is_periodic():
    th, he, ce = _table_points()
    tab = GasTable(th, he, ce)
    rad = np.radians(th)
    # reproduces every table point (cylinder j at its own angle) -- reference: the data
    p_he, p_ce = tab.pressures(np.column_stack([rad, rad]))
    np.testing.assert_allclose(p_he, he, rtol=1e-12)
    np.testing.assert_allclose(p_ce, ce, rtol=1e-12)
    # unwrapped angles: theta + 2 pi k gives the same pressure
    q = np.array([[0.1, 2.0], [5.5, 6.2]])
    a = tab.pressures(q)
    b = tab.pressures(q + 4 * TWO_PI)
    c = tab.pressures(q - TWO_PI)
    np.testing.assert_allclose(a, b, rtol=1e-12)
    np.testing.assert_allclose(a, c, rtol=1e-12)
    # continuous value and slope across the wrap (one-sided finite differences and the
    # spline derivative just before / after 360 deg)
    eps = 1e-6
    below = tab.derivative(TWO_PI - eps)
    above = tab.derivative(0.0 + eps)
    np.testing.assert_allclose(below, above, rtol=1e-4, atol=1e-3 * np.abs(below).max())
    # values extrapolated to the wrap from either side agree (jump-free)
    v_below = tab.derivative(TWO_PI - eps, 0) + eps * below
    v_above = tab.derivative(eps, 0) - eps * above
    np.testing.assert_allclose(v_below, v_above, rtol=1e-9)
    # curvature is continuous too (periodic boundary condition of the cubic spline)
    np.testing.assert_allclose(tab.derivative(TWO_PI - eps, 2), tab.derivative(eps, 2),
                               rtol=1e-3, atol=1e-3 * np.abs(tab.derivative(eps, 2)).max())


def test_table_spline_approximates_smooth_signal():
    # Reference: the analytic signal the table was sampled from, and its derivative.
    th, he, ce = _table_points(k=1, n=72)
    tab = GasTable(th, he[:, 0], ce[:, 0])
    q = np.linspace(0, TWO_PI, 1001)
    p_he, _ = tab.pressures(q)
    exact = 1.6e6 + 0.8e6 * np.sin(q) + 0.1e6 * np.cos(3 * q)
    assert np.max(np.abs(p_he - exact)) < 1e-3 * 1.6e6
    slope = tab.derivative(q)[:, 0]
    exact_slope = 0.8e6 * np.cos(q) - 0.3e6 * np.sin(3 * q)
    assert np.max(np.abs(slope - exact_slope)) < 1e-2 * 0.8e6


def _write_table(path, th, he, ce, unit="Pa", closing=False, comment=True):
    k = he.shape[1]
    head = ["theta_deg"] + [f"p_{e}_{i} [{unit}]" for i in range(1, k + 1) for e in ("he", "ce")]
    f = {"Pa": 1, "bar": 1e-5}[unit]
    lines = ["# measured indicator diagrams", ",".join(head)] if comment else [",".join(head)]
    rows = list(range(th.size)) + ([0] if closing else [])
    for j, r in enumerate(rows):
        angle = th[r] + (360.0 if j == th.size else 0.0)
        cells = [f"{angle:.10g}"] + [f"{a[r, i] * f:.15g}" for i in range(k) for a in (he, ce)]
        lines.append(",".join(cells))
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("unit, closing", [("Pa", False), ("bar", True)])
def test_table_csv_roundtrip(tmp_path, unit, closing):
    th, he, ce = _table_points(k=4, n=36)
    p = tmp_path / "gas.csv"
    _write_table(p, th, he, ce, unit=unit, closing=closing)
    tab = GasTable.from_csv(p, n_cylinders=4)
    rad = np.radians(th)
    p_he, p_ce = tab.pressures(np.column_stack([rad] * 4))
    np.testing.assert_allclose(p_he, he, rtol=1e-9)
    np.testing.assert_allclose(p_ce, ce, rtol=1e-9)


@pytest.mark.parametrize("mutate, line, words", [
    (lambda L: L.__setitem__(4, L[4].replace(L[4].split(",")[1], "abc", 1)), 5, "non-numeric"),
    (lambda L: L.__setitem__(5, ",".join(L[5].split(",")[:-1])), 6, "too few columns"),
    (lambda L: L.__setitem__(6, L[3]), 7, "not greater"),
    (lambda L: L.__setitem__(1, L[1].replace("p_ce_4", "p_xx_4")), 2, "p_ce_4 is missing"),
    (lambda L: L.__setitem__(1, L[1].replace("p_he_1 [Pa]", "p_he_1 [psi]")), 2, "unit"),
    (lambda L: L.__setitem__(3, L[3].replace(L[3].split(",")[2], "-5", 1)), 4, "positive"),
    (lambda L: L.__setitem__(slice(3, None), L[3:4]), 4, "at least 3"),
])
def test_table_bad_file_names_file_and_line(tmp_path, mutate, line, words):
    th, he, ce = _table_points(k=4, n=12)
    p = tmp_path / "bad_gas.csv"
    _write_table(p, th, he, ce)
    L = p.read_text().splitlines()
    mutate(L)
    p.write_text("\n".join(L) + "\n")
    with pytest.raises(ValueError) as err:
        GasTable.from_csv(p, n_cylinders=4)
    msg = str(err.value)
    assert "bad_gas.csv" in msg and f"line {line}:" in msg and words in msg, msg


def test_table_over_one_revolution_and_missing_file(tmp_path):
    th = np.array([0.0, 120.0, 240.0, 400.0])
    he = np.full((4, 1), 1e6)
    p = tmp_path / "long.csv"
    _write_table(p, th, he, he)
    with pytest.raises(ValueError, match=r"long\.csv, line 6: .*360"):
        GasTable.from_csv(p)
    with pytest.raises(ValueError, match=r"nowhere\.csv"):
        GasTable.from_csv(tmp_path / "nowhere.csv")


@settings(max_examples=60, deadline=None)
@given(th=st.lists(st.floats(-50.0, 50.0), min_size=4, max_size=4),
       xf=st.lists(st.floats(-0.05, 1.05), min_size=4, max_size=4))
def test_scalar_path_matches_vectorised(th, xf):
    # Reference: the vectorised numpy evaluation (the FMU steps with the scalar path).
    cyls = [CylinderGas(), CylinderGas(bore=0.16, Pd=3e6), CylinderGas(Ps=0.8e6, d_rod=0.0),
            CylinderGas(clearance_ce=0.25, n_expansion=1.15)]
    cyc = IndicatorCycle(cyls)
    th = th[:3] + [math.pi]  # include a dead centre exactly
    x = [f * c.stroke for f, c in zip(xf, cyls)]
    F, he, ce = cyc.force(np.array(th), np.array(x))
    Fs, hes, ces = cyc.force_scalar(th, x)
    np.testing.assert_allclose(hes, he, rtol=1e-12)
    np.testing.assert_allclose(ces, ce, rtol=1e-12)
    np.testing.assert_allclose(Fs, F, rtol=1e-9, atol=1e-6)


def test_force_slope_matches_central_differences():
    """dF/dx of the indicator cycle (the gas-spring stiffness handed to the crank train)
    against central differences of the force itself, away from the valve kinks."""
    cyc = IndicatorCycle([CylinderGas(bore=0.165)] * 4)
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(400):
        th, x = [rng.uniform(0, 2 * np.pi)] * 4, [rng.uniform(0.001, 0.0879)] * 4
        F, _, _, S = cyc.force_slope_scalar(th, x)
        assert F == pytest.approx(cyc.force_scalar(th, x)[0], rel=1e-14)
        h = 1e-8
        Fp = cyc.force_scalar(th, [x[0] + h] * 4)[0][0]
        Fm = cyc.force_scalar(th, [x[0] - h] * 4)[0][0]
        if abs((Fp - F[0]) - (F[0] - Fm)) > 1e-6 * abs(F[0]) + 1e-3:
            continue                                  # a valve kink inside ±h
        assert S[0] == pytest.approx((Fp - Fm) / (2 * h), rel=1e-5, abs=1e2)
        checked += 1
    assert checked > 300
