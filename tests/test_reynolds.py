"""Finite-bearing Reynolds solver (FD + projected SOR), perturbation coefficients, tables.

Independent references used here:
* the infinitely-short bearing closed form (bearing_short, itself checked against
  quadrature) for small L/D;
* the infinitely-long full-film (Sommerfeld) solution, re-typed here: the limit of this
  ungrooved 360° film with p = 0 only at the bearing ends as L/D grows;
* Friswell, Penny, Garvey & Lees, *Dynamics of Rotating Machines*, CUP 2010,
  Example 5.5.1 (short bearing: D 100 mm, L 30 mm, c 0.1 mm, η 0.1 Pa·s, 1500 rpm, 525 N);
* central finite differences of the discrete film force (for the perturbation solution);
* the paper's Table 2 damping values.
"""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from cosimshaft.commands import bearing as cli_bearing
from cosimshaft.physics import bearing_short as bs
from cosimshaft.physics import bearing_tables as bt
from cosimshaft.physics import reynolds_perturbation as rp
from cosimshaft.physics import reynolds_sor as rs

LD_PAPER = 48.2 / 89.0


@pytest.fixture(scope="module")
def paper60():
    return rp.coefficients(0.6, LD_PAPER)


def test_backends_agree_and_complementarity():
    st_c = rs.Settings(m=24, n=12, tol=1e-10, backend="c")
    st_n = rs.Settings(m=24, n=12, tol=1e-10, backend="numpy")
    fc, fn = rs.solve_film(0.5, 0.7, settings=st_c), rs.solve_film(0.5, 0.7, settings=st_n)
    assert fc.info.converged and fn.info.converged and fn.info.backend == "numpy"
    assert np.max(np.abs(fc.P - fn.P)) < 1e-7 * fc.P.max()
    # complementarity of the discrete problem: P >= 0, equation on the film, and on the
    # cavitated nodes the equation's Gauss-Seidel value would be negative
    r = fc.op.apply(fc.P) - rs.rhs(fc.grid, 0.5, 0.0)
    inner = np.zeros_like(fc.P, bool)
    inner[1:-1] = True
    film, cav = inner & (fc.P > 0), inner & (fc.P == 0)
    assert fc.P.min() >= 0 and cav.any() and film.any()
    scale = np.abs(rs.rhs(fc.grid, 0.5, 0.0)).max()
    assert np.max(np.abs(r[film])) < 1e-6 * scale
    assert np.all(r[cav] <= 1e-9 * scale)


def test_sor_converges_with_eq18_criterion():
    st = rs.Settings(tol=1e-6)
    f = rs.solve_film(0.6, LD_PAPER, settings=st)
    assert f.info.converged and f.info.residual <= 1e-6
    assert 20 < f.info.iterations < 1000


def test_grid_convergence(paper60, capsys):
    fine = rp.coefficients(0.6, LD_PAPER, rs.Settings(m=120, n=80, tol=1e-9))
    dW = abs(paper60.Wbar / fine.Wbar - 1)
    datt = abs(math.degrees(paper60.attitude - fine.attitude))
    dK = np.max(np.abs(paper60.Kbar - fine.Kbar)) / np.max(np.abs(fine.Kbar))
    dC = np.max(np.abs(paper60.Cbar - fine.Cbar)) / np.max(np.abs(fine.Cbar))
    with capsys.disabled():
        print(f"\ngrid 60x40 vs 120x80 at eps 0.6, L/D {LD_PAPER:.4f}: W {100 * dW:.3f} %, "
              f"attitude {datt:.3f} deg, K {100 * dK:.2f} %, C {100 * dC:.2f} % of the largest entry")
    assert dW < 1e-3 and datt < 0.05
    assert dK < 0.03 and dC < 0.03


def test_short_bearing_limit():
    """L/D -> 0: the FD solution tends to the closed form (load, attitude, coefficients)."""
    errs = []
    for ld in (0.25, 0.1):
        sp = rs.steady(0.6, ld)
        w_short = (2 * ld) ** 2 * bs.load_number(0.6) / 4      # W̄ of the short bearing
        errs.append(abs(sp.Wbar / w_short - 1))
    assert errs[1] < errs[0] and errs[1] < 0.02
    c = rp.coefficients(0.6, 0.1)
    Ks, Cs = bs.dimensionless_coefficients(0.6)
    assert np.max(np.abs(c.Kbar - Ks)) < 0.03 * np.max(np.abs(Ks))
    assert np.max(np.abs(c.Cbar - Cs)) < 0.03 * np.max(np.abs(Cs))
    assert c.attitude == pytest.approx(float(bs.attitude_angle(0.6)), abs=math.radians(0.5))


def test_long_bearing_limit():
    """L/D -> ∞: with p = 0 only at the ends (no supply groove) the film recovers the
    negative loop of the long-bearing full-film (Sommerfeld) solution by an axially
    parabolic lift, so load and attitude tend to 12πε/((2+ε²)√(1-ε²)) and 90°."""
    eps = 0.6
    w_long = 12 * math.pi * eps / ((2 + eps**2) * math.sqrt(1 - eps**2))
    st = rs.Settings(m=120, n=80)
    errs, att = [], []
    for ld in (4.0, 8.0, 16.0):
        sp = rs.steady(eps, ld, st)
        errs.append(abs(sp.Wbar / w_long - 1))
        att.append(math.degrees(sp.attitude))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 0.15
    assert att[0] < att[1] < att[2] < 90.0 and att[2] > 80.0


def test_textbook_short_bearing_example():
    """Friswell et al. (2010) Example 5.5.1: K and C of the short bearing (their values,
    MN/m and kN·s/m, in the same frame and sign convention)."""
    r = cli_bearing.compute(L=0.030, D=0.100, c=0.1e-3, mu=0.1, rpm=1500, load=525.0, method="short")
    K_book = np.array([[12.81, 16.39], [-25.06, 8.815]]) * 1e6
    C_book = np.array([[232.9, -81.92], [-81.92, 294.9]]) * 1e3
    np.testing.assert_allclose(r["K"], K_book, rtol=1e-3)
    np.testing.assert_allclose(r["C"], C_book, rtol=1e-3)


def test_perturbation_equals_finite_differences():
    """eqs. 20-22 against central differences of the discrete film force."""
    st = rs.Settings(m=48, n=24, tol=1e-13)
    e, ld, h = 0.5, 0.8, 1e-5
    c = rp.coefficients(e, ld, st)

    def F(eps=e, s=None, k=0.0):
        f = rs.solve_film(eps, ld, s=s, k=k, settings=st)
        return np.array([f.Fr, f.Ft])

    K_r = -(F(eps=e + h) - F(eps=e - h)) / (2 * h)             # radial displacement
    C_r = -(F(k=-2 * h) - F(k=2 * h)) / (2 * h)                # ṙ: k = -2 ṙ
    C_t = -(F(s=e - 2 * h) - F(s=e + 2 * h)) / (2 * h)         # ṫ: s = ε - 2 ṫ
    np.testing.assert_allclose(c.K_loc[:, 0], K_r, rtol=1e-4)
    np.testing.assert_allclose(c.C_loc[:, 0], C_r, rtol=1e-4)
    np.testing.assert_allclose(c.C_loc[:, 1], C_t, rtol=1e-4)


@pytest.mark.parametrize("ld", [0.5, 1.0])
@pytest.mark.parametrize("eps", [0.2, 0.5, 0.8])
def test_damping_symmetry(ld, eps):
    c = rp.coefficients(eps, ld)
    assert abs(c.Cbar[0, 1] - c.Cbar[1, 0]) < 0.01 * np.max(np.abs(c.Cbar))


def test_paper_table2_damping(paper60, capsys):
    """Table 2 (ε 0.6, L/D 48.2/89): the damping agrees within 5 % once the axes are
    read as the paper's figure draws them (x reversed: rotation from y to x)."""
    K, C = rp.frames(paper60)["xy_mirror"]
    ours = dict(zip(("Cxx", "Cxy", "Cyx", "Cyy"), C.ravel()))
    with capsys.disabled():
        print("\nTable 2 damping: " + ", ".join(
            f"{k} {rp.PAPER_TABLE2[k]:.3f} vs {v:.3f} ({100 * (v / rp.PAPER_TABLE2[k] - 1):+.1f} %)"
            for k, v in ours.items()))
    for k, v in ours.items():
        assert v == pytest.approx(rp.PAPER_TABLE2[k], rel=0.05), k


def test_paper_table2_stiffness_is_not_a_frame_change(paper60):
    """What the report says: no rotation or reflection of the axes maps the FD stiffness
    on Table 2, because its invariants differ (trace, skew part, determinant)."""
    p = rp.PAPER_TABLE2
    Kp = np.array([[p["Kxx"], p["Kxy"]], [p["Kyx"], p["Kyy"]]])
    K = paper60.Kbar
    assert abs(np.trace(K) / np.trace(Kp) - 1) > 0.05
    assert abs(np.linalg.det(K) / np.linalg.det(Kp) - 1) > 0.05
    # ...while the damping invariants agree to 2 %
    Cp = np.array([[p["Cxx"], p["Cxy"]], [p["Cyx"], p["Cyy"]]])
    assert abs(np.trace(paper60.Cbar) / np.trace(Cp) - 1) < 0.02


def test_equilibrium_for_load_round_trip():
    L, D, c, mu, om = 0.0482, 0.089, 1e-4, 0.018, 155.6
    sp = rs.eccentricity_for_load(1800.0, L, D, c, mu, om)
    film = rs.solve_film(sp.eps, L / D)
    W = math.hypot(film.Fr, film.Ft) * rs.force_scale(L, D, c, mu, om)
    assert W == pytest.approx(1800.0, rel=1e-6)
    assert sp.S == pytest.approx(rs.sommerfeld_number(1800.0, L, D, c, mu, om), rel=1e-6)
    with pytest.raises(ValueError, match="eccentricity ratio above"):
        rs.eccentricity_for_load(1e9, L, D, c, mu, om)
    with pytest.raises(ValueError, match="c = -1"):
        rs.eccentricity_for_load(100.0, L, D, -1.0, mu, om)


def test_homogeneity_behind_the_force_table():
    """The Reynolds-BC film is positively homogeneous in the velocity (a, b): doubling
    it doubles the pressure (the force table's premise)."""
    st = rs.Settings(m=36, n=16, tol=1e-12)
    f1 = rs.solve_film(0.4, 0.6, s=0.3, k=-0.2, settings=st)
    f2 = rs.solve_film(0.4, 0.6, s=0.6, k=-0.4, settings=st)
    np.testing.assert_allclose(f2.P, 2 * f1.P, rtol=1e-8, atol=1e-10 * f2.P.max())


def test_tables_cached_and_keyed(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIMSHAFT_CACHE", str(tmp_path))
    spec = bt.TableSpec(ld=(0.4, 0.8), eps_coef=(0.2, 0.4, 0.6, 0.8), eps_force=(0.0, 0.3, 0.6, 0.9),
                        n_psi=8, m=24, n=12)
    t = bt.get_tables(spec)
    assert t.path.exists() and t.path.parent == tmp_path / "tables"
    again = bt.get_tables(spec)
    assert again.path == t.path and np.array_equal(again.Khat, t.Khat)
    other = bt.TableSpec(**{**spec.__dict__, "m": 28})
    assert bt.table_path(other) != t.path
    # the table row equals a direct solve; ψ = 0 is steady running (F̂ = F̄/ε)
    f = rs.solve_film(0.6, 0.8, settings=spec.settings())
    k = list(spec.eps_force).index(0.6)
    assert t.Fr[1, k, 0] / (1 - 0.36) ** 2 == pytest.approx(f.Fr / 0.6, rel=1e-6)
    assert t.Fr[1, k, -1] == t.Fr[1, k, 0]                    # periodic copy
    v = t.coefficients_at(0.8, 0.6)
    c = rp.coefficients(0.6, 0.8, spec.settings())
    np.testing.assert_allclose(v["Kbar"], c.Kbar, rtol=1e-9)
    with pytest.raises(ValueError, match="outside the tables"):
        t.coefficients_at(1.5, 0.5)


def test_cli_json_keys_and_bad_input():
    args = [sys.executable, "-m", "cosimshaft.cli", "bearing", "coefficients", "--L", "0.0482",
            "--D", "0.089", "--c", "1e-4", "--mu", "0.018", "--rpm", "1486"]
    out = subprocess.run(args + ["--eps", "0.6", "--json", "--grid", "30x20"], capture_output=True,
                         text=True, check=True)
    r = json.loads(out.stdout)
    assert list(r) == list(cli_bearing.KEYS)
    assert np.array(r["K"]).shape == (2, 2) and "y vertical up" in r["frame"]
    assert r["Kbar"][0][0] == pytest.approx(r["K"][0][0] * 1e-4 / r["W"])
    assert r["Cbar"][1][1] == pytest.approx(r["C"][1][1] * 1e-4 * 1486 * math.pi / 30 / r["W"])
    for bad in (["--eps", "1.0"], ["--eps", "nan"], ["--load", "-3"], ["--eps", "0.5", "--grid", "7x3"]):
        p = subprocess.run(args + bad, capture_output=True, text=True)
        assert p.returncode == 2 and "error" in p.stderr and "Traceback" not in p.stderr, bad
    p = subprocess.run([*args[:10], "0", *args[11:], "--eps", "0.5"], capture_output=True, text=True)
    assert p.returncode == 2 and "--c = 0" in p.stderr


def test_table_key_follows_code_not_docs():
    src = "def f(x):\n    'doc'\n    return x + 1\n"
    assert bt._code_fingerprint(src) == bt._code_fingerprint(src.replace("'doc'", "'other doc'  # note"))
    assert bt._code_fingerprint(src) != bt._code_fingerprint(src.replace("x + 1", "x + 2"))


def test_bearing_plots_written(tmp_path, monkeypatch):
    from cosimshaft.analysis.bearing_plots import bearing_plots
    monkeypatch.setenv("COSIMSHAFT_CACHE", str(tmp_path / "cache"))
    spec = bt.TableSpec(ld=(0.4, 0.8), eps_coef=(0.1, 0.3, 0.5, 0.7, 0.9), eps_force=(0.0, 0.5, 0.9),
                        n_psi=8, m=24, n=12)
    paths = bearing_plots(bt.get_tables(spec), tmp_path / "png", ld=0.6, eps=0.6)
    assert [p.name for p in paths] == ["bearing_pressure.png", "bearing_coefficients.png", "bearing_locus.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)
