"""Piston errors and journal orbits/rub on synthetic records with a known answer."""
import numpy as np
import pytest

from cosimshaft.analysis import journal, piston
from cosimshaft.cosim.results import Result


def _result(cols: dict, t):
    names = list(cols)
    r = Result("synthetic", names, [""] * len(names), len(t))
    data = np.column_stack([cols[n] for n in names])
    for k, tk in enumerate(t):
        r.record(tk, data[k])
    return r


def test_circle_orbit_rub_depth_is_radius_minus_clearance():
    th = np.linspace(0, 2 * np.pi, 721)
    c, R = 100e-6, 107.7e-6               # radius beyond the clearance by 7.7 µm (paper's MC rub)
    x, y = R * np.cos(th), R * np.sin(th)
    st = journal.orbit_stats(x, y, c)
    assert st["max_ecc"] == pytest.approx(R, rel=1e-12)
    assert st["max_rub"] == pytest.approx(R - c, rel=1e-9)
    assert st["x_range"] == pytest.approx(2 * R, rel=1e-9)
    # a circle inside the clearance never rubs
    assert journal.orbit_stats(0.5 * x, 0.5 * y, c)["max_rub"] == 0.0
    # an offset circle: centre (a, b), radius ρ reaches e = √(a² + b²) + ρ
    a, b, rho = 60e-6, -30e-6, 50e-6
    st2 = journal.orbit_stats(a + rho * np.cos(th), b + rho * np.sin(th), c)
    assert st2["max_rub"] == pytest.approx(np.hypot(a, b) + rho - c, rel=1e-5)
    with pytest.raises(ValueError, match="clearance"):
        journal.rub_depth(x, y, 0.0)


def test_journal_analysis_per_journal_and_missing_journals():
    t = np.linspace(0, 0.1, 401)
    th = 2 * np.pi * 24.77 * t
    c = 100e-6
    cols = {}
    for j, R in ((1, 80e-6), (2, 105e-6)):
        cols[f"crank.xj_{j}"] = R * np.cos(th)
        cols[f"crank.yj_{j}"] = R * np.sin(th)
    r = _result(cols, t)
    out = journal.journal_analysis(r, {1: c, 2: c})
    assert set(out["journals"]) == {1, 2}
    assert out["journal_of_max_rub"] == 2
    assert out["max_rub"] == pytest.approx(5e-6, rel=1e-3)
    # a recorded rub_j is taken as recorded (the FMU's own clearance)
    cols["crank.rub_1"] = np.full_like(t, 9e-6)
    out2 = journal.journal_analysis(_result(cols, t), {1: c, 2: c})
    assert out2["journal_of_max_rub"] == 1 and out2["max_rub"] == pytest.approx(9e-6)
    none = journal.journal_analysis(_result({"crank.T_crank_end": 0 * t}, t), {})
    assert none["max_rub"] == 0.0 and "no journal" in none["reason"]


def test_piston_errors_signed_peaks_and_max_over_throws():
    t = np.linspace(0, 1, 1001)
    cols = {}
    for i, (xe, ve, ae) in enumerate(((-0.098e-3, 0.29, -1693.14), (0.05e-3, -0.4, 747.8)), 1):
        s = np.sin(2 * np.pi * 3 * t)
        cols[f"crank.x_{i}"] = 0.0889 * (1 + s) / 2
        cols[f"crank.x_err_{i}"] = xe * s ** 2      # peak exactly xe at s = ±1
        cols[f"crank.v_err_{i}"] = ve * s ** 2
        cols[f"crank.a_err_{i}"] = ae * s ** 2
    p = piston.piston_errors(_result(cols, t))
    assert p["throws"][1]["x_err"] == pytest.approx(-0.098e-3)
    assert p["throws"][1]["a_err"] == pytest.approx(-1693.14)
    assert p["max_x_err"] == pytest.approx(0.098e-3) and p["throw_of_max_x_err"] == 1
    assert p["max_v_err"] == pytest.approx(0.4) and p["throw_of_max_v_err"] == 2
    assert p["max_a_err"] == pytest.approx(1693.14)
    assert p["throws"][1]["x_range"] == pytest.approx((0.0, 0.0889), abs=1e-6)
    # a window mask keeps only its samples: errors ramped in time peak at the window's end
    r = _result({"crank.x_err_1": 1e-3 * t, "crank.v_err_1": 0 * t, "crank.a_err_1": 0 * t}, t)
    assert piston.piston_errors(r, t <= 0.25)["max_x_err"] == pytest.approx(0.25e-3)
    empty = piston.piston_errors(_result({"crank.T_crank_end": 0 * t}, t))
    assert empty["throws"] == {} and empty["max_a_err"] == 0.0
