"""Short-bearing (Ocvirk) physics against independent references.

References used (none of them shares code with cosimshaft.physics.bearing_short):
* brute-force quadrature (scipy.integrate.quad) of the short-bearing pressure
  p = 6 μ G (z² - L²/4)/h³ clipped at p ≥ 0, written directly in the fixed frame;
* its central finite differences for K and C;
* hand-derived limits: pure squeeze at the centre, ε → 0 asymptotes of K̄, C̄;
* the textbook load and attitude expressions re-typed here and solved with brentq.
"""
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from cosimshaft.physics import bearing_short as bs

L, D, C_R, MU, OM = 0.0482, 0.089, 0.10e-3, 0.018, 155.6   # paper Table 2 bearing
R = D / 2


def quad_force(x, y, vx, vy, omega, L=L, D=D, c=C_R, mu=MU):
    """Film force by quadrature over θ of the axially integrated, cavitated pressure."""
    R = D / 2

    def P(th):  # ∫ p dz over the land, p ≥ 0 (π-film)
        h = c - x * math.cos(th) - y * math.sin(th)
        G = 0.5 * omega * (x * math.sin(th) - y * math.cos(th)) - vx * math.cos(th) - vy * math.sin(th)
        return max(0.0, -mu * L**3 * G / h**3)

    # split at the film boundaries G = 0 (kinks of the clipped integrand)
    A, B = 0.5 * omega * x - vy, -0.5 * omega * y - vx
    beta = math.atan2(B, A)
    kinks = sorted({(-beta) % (2 * math.pi), (math.pi - beta) % (2 * math.pi)})
    opts = dict(limit=400, epsabs=1e-9, epsrel=1e-12, points=kinks)
    fx = -R * quad(lambda t: P(t) * math.cos(t), 0, 2 * math.pi, **opts)[0]
    fy = -R * quad(lambda t: P(t) * math.sin(t), 0, 2 * math.pi, **opts)[0]
    return np.array([fx, fy])


def textbook_load(eps):  # Ocvirk load, re-typed (e.g. Childs 1993, ch. 3)
    return MU * OM * R * L**3 / (4 * C_R**2) * eps * math.sqrt(math.pi**2 * (1 - eps**2) + 16 * eps**2) / (1 - eps**2) ** 2


@pytest.mark.parametrize("eps", [0.05, 0.3, 0.6, 0.85])
def test_load_capacity_matches_quadrature(eps):
    phi = math.atan(math.pi * math.sqrt(1 - eps**2) / (4 * eps))
    x, y = eps * C_R * math.sin(phi), -eps * C_R * math.cos(phi)
    F = quad_force(x, y, 0, 0, OM)
    W = bs.load_capacity(eps, L, D, C_R, MU, OM)
    assert F[0] == pytest.approx(0.0, abs=1e-8 * W)          # equilibrium: no side force
    assert F[1] == pytest.approx(W, rel=1e-8)
    assert W == pytest.approx(textbook_load(eps), rel=1e-12)
    assert bs.attitude_angle(eps) == pytest.approx(phi, rel=1e-12)


@pytest.mark.parametrize("eps", [1e-3, 0.2, 0.6, 0.9, 0.98])
def test_load_eccentricity_round_trip(eps):
    W = textbook_load(eps)
    assert bs.eccentricity_from_load(W, L, D, C_R, MU, OM) == pytest.approx(eps, rel=1e-12)
    ref = brentq(lambda e: textbook_load(e) - W, 1e-9, 1 - 1e-12, xtol=1e-15)
    assert bs.eccentricity_from_load(W, L, D, C_R, MU, OM) == pytest.approx(ref, rel=1e-10)
    S = bs.sommerfeld_number(W, L, D, C_R, MU, OM)
    # S = μ N L D (R/c)²/W computed by hand
    assert S == pytest.approx(MU * OM / (2 * math.pi) * L * D * (R / C_R) ** 2 / W, rel=1e-12)
    assert S == pytest.approx((D / L) ** 2 / (math.pi * bs.load_number(eps)), rel=1e-12)


def test_unloaded_bearing_floor():
    assert bs.eccentricity_from_load(0.0, L, D, C_R, MU, OM) == bs.EPS_FLOOR
    K, C = bs.dynamic_coefficients(0.0, L, D, C_R, MU, OM)
    assert np.all(np.isfinite(K)) and np.all(np.isfinite(C))


@pytest.mark.parametrize("W", [50.0, 1776.0, 5000.0, 20000.0])
def test_equilibrium_force_balance(W):
    eq = bs.equilibrium(W, L, D, C_R, MU, OM)
    assert eq.x > 0 and eq.y < 0            # bottom, shifted in the direction of rotation
    F = bs.film_force(eq.x, eq.y, 0, 0, OM, L, D, C_R, MU)
    assert F[0] == pytest.approx(0.0, abs=1e-9 * W)
    assert F[1] == pytest.approx(W, rel=1e-10)
    np.testing.assert_allclose(quad_force(eq.x, eq.y, 0, 0, OM), [0, W], rtol=1e-8, atol=1e-8 * W)


@pytest.mark.parametrize("q", [(2e-5, -6e-5, 0.01, -0.02), (-5e-5, 8e-5, -0.03, 0.01),
                               (1e-5, 1e-5, 0.0, 0.05), (0.0, -9e-5, 0.2, 0.0)])
def test_dynamic_force_matches_quadrature(q):
    """Squeeze + rotation, cavitation boundary moved by the squeeze."""
    np.testing.assert_allclose(bs.film_force(*q, OM, L, D, C_R, MU), quad_force(*q, OM),
                               rtol=1e-7, atol=1e-7 * 1776)


def test_pure_squeeze_at_centre():
    # hand result: P = μL³ v cosθ/c³ on cosθ > 0, Fx = -π μ R L³ v/(2 c³)
    v = 1e-3
    F = bs.film_force(0.0, 0.0, v, 0.0, 0.0, L, D, C_R, MU)
    assert F[0] == pytest.approx(-math.pi * MU * R * L**3 * v / (2 * C_R**3), rel=1e-8)
    assert abs(F[1]) < 1e-9 * abs(F[0])


def _fd_coefficients(eps):
    """K̄, C̄ by central differences of the quadrature force (independent reference)."""
    W = textbook_load(eps)
    phi = math.atan(math.pi * math.sqrt(1 - eps**2) / (4 * eps))
    q0 = np.array([eps * C_R * math.sin(phi), -eps * C_R * math.cos(phi), 0.0, 0.0])
    J = np.zeros((2, 4))
    for j, h in enumerate([1e-4 * C_R, 1e-4 * C_R, 1e-4 * C_R * OM, 1e-4 * C_R * OM]):
        dq = np.zeros(4)
        dq[j] = h
        J[:, j] = (quad_force(*(q0 + dq), OM) - quad_force(*(q0 - dq), OM)) / (2 * h)
    return -J[:, :2] * C_R / W, -J[:, 2:] * C_R * OM / W


@pytest.mark.parametrize("eps", [0.1, 0.4, 0.6, 0.8])
def test_coefficients_match_fd_of_quadrature(eps):
    Kb, Cb = bs.dimensionless_coefficients(eps)
    Kfd, Cfd = _fd_coefficients(eps)
    scale = np.abs(Kb).max()
    np.testing.assert_allclose(Kb, Kfd, rtol=1e-5, atol=1e-6 * scale)
    np.testing.assert_allclose(Cb, Cfd, rtol=1e-5, atol=1e-6 * np.abs(Cb).max())


def test_coefficients_small_eps_limits():
    # hand-derived ε → 0 asymptotes: F ≈ (π/4) μωRL³/c² ε in the tangential direction
    eps = 1e-4
    Kb, Cb = bs.dimensionless_coefficients(eps)
    assert Kb[0, 0] == pytest.approx(8 / math.pi, rel=1e-6)
    assert Kb[1, 1] == pytest.approx(4 / math.pi, rel=1e-6)
    assert Kb[0, 1] * eps == pytest.approx(1.0, rel=1e-6)
    assert Kb[1, 0] * eps == pytest.approx(-1.0, rel=1e-6)
    assert Cb[0, 0] * eps == pytest.approx(2.0, rel=1e-6)
    assert Cb[1, 1] * eps == pytest.approx(2.0, rel=1e-6)
    assert Cb[0, 1] == pytest.approx(-8 / math.pi, rel=1e-6)
    assert Cb[1, 0] == Cb[0, 1]


def test_dimensional_coefficients_scaling():
    W = 1776.0
    K, C = bs.dynamic_coefficients(W, L, D, C_R, MU, OM)
    Kb, Cb = bs.dimensionless_coefficients(bs.eccentricity_from_load(W, L, D, C_R, MU, OM))
    np.testing.assert_allclose(K, Kb * W / C_R, rtol=1e-12)
    np.testing.assert_allclose(C, Cb * W / (C_R * OM), rtol=1e-12)


def test_numpy_and_casadi_agree():
    f = bs.casadi_functions()
    p = [L, D, C_R, MU]
    rng = np.random.default_rng(1)
    for _ in range(50):
        r, a = 0.95 * C_R * rng.random(), 2 * math.pi * rng.random()
        q = [r * math.cos(a), r * math.sin(a), *(0.05 * rng.standard_normal(2))]
        om = OM * rng.uniform(-1.5, 1.5)
        np.testing.assert_allclose(np.array(f["force"](q, om, p)).ravel(),
                                   bs.film_force(*q, om, L, D, C_R, MU), rtol=1e-12, atol=1e-9)
    for W in (10.0, 1776.0, 8000.0):
        eps, phi, x0, y0, Kb, Cb, W_eff = (np.array(v).ravel() for v in f["equilibrium"](W, OM, p))
        eq = bs.equilibrium(W, L, D, C_R, MU, OM)
        assert eps[0] == pytest.approx(eq.eps, rel=1e-13) and phi[0] == pytest.approx(eq.attitude, rel=1e-13)
        assert (x0[0], y0[0]) == pytest.approx((eq.x, eq.y), rel=1e-12)
        Kn, Cn = bs.dimensionless_coefficients(eq.eps)
        np.testing.assert_allclose(Kb, Kn.ravel(), rtol=1e-12)
        np.testing.assert_allclose(Cb, Cn.ravel(), rtol=1e-12)
        # AD of the CasADi force = closed-form coefficients (two derivations, one answer)
        F, K, C = (np.array(v).ravel() for v in f["force_jac"]([eq.x, eq.y, 0, 0], OM, p))
        Kd, Cd = bs.dynamic_coefficients(W, L, D, C_R, MU, OM)
        np.testing.assert_allclose(F, [0, W], atol=1e-9 * W)
        np.testing.assert_allclose(K, Kd.ravel(), rtol=1e-8)
        np.testing.assert_allclose(C, Cd.ravel(), rtol=1e-8)


def test_casadi_jacobian_finite_at_centre():
    f = bs.casadi_functions()
    out = f["force_jac"]([0, 0, 0, 0], OM, [L, D, C_R, MU])
    assert all(np.all(np.isfinite(np.array(v))) for v in out)
