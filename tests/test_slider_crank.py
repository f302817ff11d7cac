"""Slider-crank kinematics against an independent reference.

Reference: the crosshead position found numerically from the loop-closure equation
|pin − crosshead| = l (law of cosines, solved with brentq — no use of our formula),
differentiated by central finite differences; plus the textbook dead-centre values
a = ∓ω²·r·(1 ± r/l).
"""
import numpy as np
import pytest
from scipy.optimize import brentq

from cosimshaft.physics import slider_crank as sc

R, L = 0.04445, 0.210


def x_loop_closure(theta):
    """Solve l² = |s·e − r·(cos θ, sin θ)|² for s ∈ [l−r, l+r], return s − (l − r)."""
    px, py = R * np.cos(theta), R * np.sin(theta)
    f = lambda s: (s - px) ** 2 + py ** 2 - L ** 2
    s = brentq(f, px, px + L + 1e-12, xtol=1e-15)
    return s - (L - R)


THETAS = np.linspace(0.0, 2 * np.pi, 37)[:-1] + 0.013


@pytest.mark.parametrize("theta", THETAS)
def test_displacement_matches_loop_closure(theta):
    assert sc.displacement(theta, R, L) == pytest.approx(x_loop_closure(theta), abs=1e-12)


@pytest.mark.parametrize("theta", THETAS)
def test_velocity_and_acceleration_match_finite_differences(theta):
    omega, alpha = 155.6, 12.0
    h = 1e-4
    xp_fd = (x_loop_closure(theta + h) - x_loop_closure(theta - h)) / (2 * h)
    xpp_fd = (x_loop_closure(theta + h) - 2 * x_loop_closure(theta) + x_loop_closure(theta - h)) / h ** 2
    assert sc.velocity(theta, omega, R, L) == pytest.approx(xp_fd * omega, rel=1e-6, abs=1e-9)
    a_ref = xpp_fd * omega ** 2 + xp_fd * alpha
    # second difference of a 1e-15-accurate root: error ~ 1e-15/h² ≈ 1e-7 m
    assert sc.acceleration(theta, omega, alpha, R, L) == pytest.approx(a_ref, rel=1e-4, abs=1e-2)


def test_dead_centre_values_and_ranges():
    omega = 1486 * np.pi / 30
    lam = R / L
    # head-end dead centre θ = 0: x = stroke, a = −ω² r (1 + λ) (toward the crank)
    assert sc.displacement(0.0, R, L) == pytest.approx(2 * R, abs=1e-15)
    assert sc.acceleration(0.0, omega, 0.0, R, L) == pytest.approx(-omega ** 2 * R * (1 + lam), rel=1e-12)
    assert sc.acceleration(np.pi, omega, 0.0, R, L) == pytest.approx(omega ** 2 * R * (1 - lam), rel=1e-12)
    th = np.linspace(0, 2 * np.pi, 20001)
    v = sc.velocity(th, omega, R, L)
    # the default machine reproduces the paper's piston velocity range ±7.07 m/s
    assert np.max(np.abs(v)) == pytest.approx(7.07, abs=0.02)
