"""The rub contact's friction acts on the journal's spin, not only on its centre.

Reference: Coulomb friction at the contact point R·n from the journal centre, F_t =
μ·F_n·tanh(v_slide/v_ref) against the slip v_slide = ω·R + v·t; its moment on the spin
is −F_t·R, and the power it takes out of the train is M·ω — plus, where the train's
energy holds the journal's own motion (the FE body), the force's −F_t·(v·t) (closed
forms, evaluated here from the parameters and the journal's velocity and spin, not from
the model's forces).
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from cosimshaft.physics import crank_train as ct

V_REF = 1e-2          # m/s: the tanh smoothing speed of the rub friction (model.py)


def _rubbing_state(p, j: int, depth: float, v_normal: float, v_tangent: float):
    """The initial state with journal j pushed ``depth`` beyond its clearance along +x."""
    x = ct.CrankTrain(p).initial_state()
    ix, iy, ivx, ivy = ct.idx_journal(j)
    x[ix], x[iy] = p.c_bearing[j] + depth, 0.0
    x[ivx], x[ivy] = v_normal, v_tangent          # n = +x, t = +y
    u = np.zeros(ct.NU)
    u[0], u[1] = x[ct.idx_angle(0)], x[ct.idx_speed(0)]
    return x, u


def _closed_form_moment(p, j, depth, v_normal, v_tangent, omega):
    Fn = p.K_rub * depth + p.C_rub * v_normal
    v_slide = omega * ct.JOURNAL_RADIUS + v_tangent
    return -p.mu_rub * Fn * np.tanh(v_slide / V_REF) * ct.JOURNAL_RADIUS


@pytest.mark.parametrize("shaft_model", ["lumped", "fe"])
@pytest.mark.parametrize("j", [0, 2])
def test_rub_moment_output_and_its_power_on_the_chain(shaft_model, j):
    p = ct.CrankTrainParams(journal_support="film", shaft_model=shaft_model)
    lateral = ct.uses_lateral_block(p)
    f, g, _ = ct.functions(lateral)
    depth, vn, vt = 4e-6, 0.02, -0.05
    x, u = _rubbing_state(p, j, depth, vn, vt)
    omega = x[ct.idx_speed(2 + j)]
    M_ref = _closed_form_moment(p, j, depth, vn, vt, omega)
    assert M_ref < -10.0                                    # a real load (56 N·m), opposing the spin

    P1 = ct.param_vector(p)
    P0 = ct.param_vector(dataclasses.replace(p, mu_rub=0.0))
    y = np.asarray(g(x, u, P1)).ravel()
    assert y[ct.OUTPUT_NAMES.index(f"M_rub_{j + 1}")] == pytest.approx(M_ref, rel=1e-12)
    assert y[ct.OUTPUT_NAMES.index(f"M_rub_{(j + 1) % 4 + 1}")] == 0.0   # off the bush: none

    # the energy rate changes by exactly the friction's power between μ and μ = 0 at the
    # same state: M·ω_j on the spin; on the FE body also the force on the moving centre
    # (the body frame turns: the journal's velocity in the bearing frame is an output)
    omega_j = y[ct.OUTPUT_NAMES.index(f"omegaj_{j + 1}")]
    V = np.array([y[ct.OUTPUT_NAMES.index(f"{q}_{j + 1}")] for q in ("vxj", "vyj")])
    F_t = p.mu_rub * (p.K_rub * depth + p.C_rub * V[0]) * np.tanh((omega_j * ct.JOURNAL_RADIUS + V[1]) / V_REF)
    power = -F_t * ct.JOURNAL_RADIUS * omega_j + (-F_t * V[1] if shaft_model == "fe" else 0.0)
    X = ca.SX.sym("x", ct.NX)
    E = g(X, u, P1)[ct.OUTPUT_NAMES.index("energy")]
    grad_E = np.asarray(ca.Function("gE", [X], [ca.gradient(E, X)])(x)).ravel()
    d_power = grad_E @ (np.asarray(f(x, u, P1)).ravel() - np.asarray(f(x, u, P0)).ravel())
    assert d_power == pytest.approx(power, rel=1e-8)
    if shaft_model == "lumped":
        assert power == pytest.approx(M_ref * omega, rel=1e-12)
