"""Lumped torsional chain: natural frequencies against independent solutions.

References: (1) Holzer's method (residual torque at the free end, textbook
transfer method, no matrices); (2) the two-disk shaft closed form
ω² = k (J1 + J2) / (J1 J2); (3) the Jacobian of the CasADi equations of motion used
by the stepper (linear case m_rec = 0), so the simulated dynamics carry the same modes.
"""
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from cosimshaft.physics import crank_train as ct


def holzer_frequencies(J, k_ground, ks, f_max):
    """Natural frequencies [Hz] of a chain grounded by k_ground at the left, free at the right."""
    def residual(w):
        # T: torque in the spring left of the current disk, acting on it as −k·Δθ
        theta, T = 1.0, -k_ground * 1.0
        for i, Ji in enumerate(J):
            T = T + w * w * Ji * theta          # torque passed on to the next spring
            if i < len(ks):
                theta = theta - T / ks[i]
        return T
    ws = np.linspace(1.0, 2 * np.pi * f_max, 20000)
    r = np.array([residual(w) for w in ws])
    roots = [brentq(residual, ws[i], ws[i + 1]) for i in range(len(ws) - 1) if r[i] * r[i + 1] < 0]
    return np.array(roots) / (2 * np.pi)


def chain_eig_hz(M, K):
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    return np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)


def test_default_chain_matches_holzer():
    p = ct.CrankTrainParams()
    M, K = ct.torsional_matrices(p)
    J = np.diag(M)
    ks = [p.k_coupling, p.k_crank_input, *p.k_crank]
    f_holzer = holzer_frequencies(J, p.k_motor_shaft, ks, 800.0)
    f_eig = chain_eig_hz(M, K)
    assert len(f_holzer) == len(f_eig)
    np.testing.assert_allclose(f_eig, f_holzer, rtol=1e-6)


def test_two_disk_shaft_closed_form():
    p = replace(ct.CrankTrainParams(), m_rec=(0.0,) * 4, m_rot=(0.0,) * 4)
    # free rotor of inertia 6 kg·m² on the motor shaft, everything else very stiff → 2 disks
    stiff = 1e12
    p = replace(p, k_coupling=stiff, k_crank_input=stiff, k_crank=(stiff,) * 3)
    M, K = ct.torsional_matrices(p, motor_inertia=6.0)
    f = chain_eig_hz(M, K)
    J2 = p.J_hub_motor + p.J_hub_crank + sum(p.J_throw)
    w = np.sqrt(p.k_motor_shaft * (6.0 + J2) / (6.0 * J2))
    assert f[0] == pytest.approx(0.0, abs=1e-3)         # rigid-body mode
    # the "very stiff" sections are 1e12 N·m/rad: their compliance shifts f by ~k_ms/1e12
    assert f[1] == pytest.approx(w / (2 * np.pi), rel=2e-5)


def test_stepper_equations_carry_the_chain_modes():
    p = replace(ct.CrankTrainParams(), m_rec=(0.0,) * 4, journal_support="rigid",
                c_motor_shaft=0.0, c_coupling=0.0, c_crank_input=0.0, c_crank=(0.0,) * 3, c_abs=(0.0,) * 4)
    model = ct.CrankTrain(p)
    x = ca.SX.sym("x", ct.NX)
    u = np.zeros(ct.NU)
    A = ca.Function("A", [x], [ca.jacobian(model.f(x, u, model.pvec), x)])(model.x).full()
    n = 2 + ct.N_THROWS
    idx = list(range(n)) + [ct.idx_speed(k) for k in range(n)]
    ev = np.linalg.eigvals(A[np.ix_(idx, idx)])
    f_sim = np.sort(np.abs(ev.imag))[::2] / (2 * np.pi)
    M, K = ct.torsional_matrices(p)
    np.testing.assert_allclose(f_sim, chain_eig_hz(M, K), rtol=1e-9)


def test_default_modes_clear_api618_margins():
    """The reconstructed machine keeps every torsional mode ≥ 5 % away from orders 1–10
    and ≥ 10 % from running speed (the API 618 rule)."""
    M, K = ct.torsional_matrices(ct.CrankTrainParams())
    f0 = 1486 / 60
    for f in chain_eig_hz(M, K):
        assert abs(f / f0 - 1) > 0.10
        for n in range(2, 11):
            assert abs(f / (n * f0) - 1) > 0.05, (f, n)
