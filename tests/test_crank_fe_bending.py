"""The FE crankshaft's bending in the crank train (``shaft_model = "fe"``): the journals'
lateral DOFs on the Craig–Bampton-reduced shaft.

References, computed here with numpy from the *full* (unreduced) FE model of
:class:`crankshaft_fe.CrankshaftGeometry` — not through ``craig_bampton`` nor the
stepper: (1) the static journal reactions of the statically indeterminate shaft on
journal springs (and on rigid supports) under one crank-pin force, the pin force itself
from the slider-crank's closed form (massless rod: a two-force member along the rod);
(2) the lowest natural frequencies of the full shaft on journal springs. The stepper's
answers come from its own right-hand side (CasADi Jacobian of the generated function).
"""
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sl

from cosimshaft.physics import crank_train as ct
from cosimshaft.physics import crankshaft_fe as fe

NB = len(ct.BEARING_PORTS)
POS = [i for j in range(ct.N_FE_JOURNALS) for i in ct.idx_journal(j)[:2]] + \
    [ct.idx_bmode(m)[0] for m in range(ct.N_BMODES)]
VEL = [i for j in range(ct.N_FE_JOURNALS) for i in ct.idx_journal(j)[2:]] + \
    [ct.idx_bmode(m)[1] for m in range(ct.N_BMODES)]


@pytest.fixture(scope="module")
def full():
    """Full FE model with the lateral block's supports: coupling angle and journal 1
    axially held."""
    m = fe.CrankshaftGeometry.default().build()
    held = [m.dof("coupling", "rz"), m.dof("journal_1", "uz")]
    keep = np.setdiff1d(np.arange(m.ndof), held)
    jdof = [m.dof(f"journal_{j + 1}", d) for j in range(5) for d in ("ux", "uy")]
    return m, keep, jdof


def at_rest(**kw):
    return replace(ct.CrankTrainParams(), shaft_model="fe", journal_support="film", omega0=0.0, g=0.0,
                   m_rec=(0.0,) * 4, **kw)


def film_inputs(k):
    """u with bearing j's film a pure spring k[j]·I (no force offset, no damping)."""
    u = np.zeros(ct.NU)
    for j in range(ct.N_JOURNALS):
        b0 = 2 + ct.N_THROWS + NB * j
        u[b0 + 2] = u[b0 + 5] = k[j]
    return u


def jacobian(model, u):
    x = ca.SX.sym("x", ct.NX)
    rhs = model.f(x, u, model.pvec)
    A = ca.Function("A", [x], [ca.jacobian(rhs, x)])(model.x).full()
    return A, np.asarray(model.f(model.x, u, model.pvec)).ravel()


def pin_force(p, i, F):
    """Force of the rod on crank pin i at rest (φ = 0), bearing frame: F_gas/u_x · u with
    u the unit vector pin → crosshead (massless rod, m_rec = 0)."""
    th = np.radians(p.crank_phase_deg[i] - p.cylinder_angle_deg[i])
    s = p.r * np.cos(th) + np.sqrt(p.l ** 2 - (p.r * np.sin(th)) ** 2)
    e = np.array([s - p.r * np.cos(th), -p.r * np.sin(th)]) / p.l
    d = np.radians(p.cylinder_angle_deg[i])
    R = np.array([[np.cos(d), -np.sin(d)], [np.sin(d), np.cos(d)]])
    return R @ (F / e[0] * e)


def stepper_reactions(p, throw, F, k):
    """Static journal reactions (film spring forces on the shaft, 5 × 2) of the stepper's
    lateral block under gas force F on one throw: one Newton step on the accelerations
    (the block is linear away from the rub)."""
    model = ct.CrankTrain(p)
    u = film_inputs(k)
    u[2 + throw] = F
    A, f0 = jacobian(model, u)
    J = A[np.ix_(VEL, POS)]
    act = np.flatnonzero(np.any(J != 0, axis=1))      # lumped: journal 5 and the modes are inert
    d = np.zeros(len(POS))
    d[act] = np.linalg.solve(J[np.ix_(act, act)], -f0[VEL][act])
    kk = np.repeat([*k, k[-1]], 2)                     # journal 5 on bearing 4's film
    return (-kk * d[:ct.N_LAT]).reshape(5, 2)


def full_reactions(full, F_pin, pin, k=None):
    """Journal reactions of the full FE model (numpy): springs k (5) or rigid (None)."""
    m, keep, jdof = full
    f = np.zeros(m.ndof)
    f[[m.dof(f"pin_{pin}", "ux"), m.dof(f"pin_{pin}", "uy")]] = F_pin
    K = m.K.copy()
    if k is None:
        free = np.setdiff1d(keep, jdof)
        u = np.zeros(m.ndof)
        u[free] = np.linalg.solve(K[np.ix_(free, free)], f[free])
        return (m.K @ u - f)[jdof].reshape(5, 2)
    K[jdof, jdof] += np.repeat(k, 2)
    u = np.zeros(m.ndof)
    u[keep] = np.linalg.solve(K[np.ix_(keep, keep)], f[keep])
    return (-np.repeat(k, 2) * u[jdof]).reshape(5, 2)


@pytest.mark.parametrize("throw", [0, 2, 3])
def test_pin_load_reactions_are_the_full_models_statically_indeterminate_ones(full, throw):
    """Throw 1 at θ = 0 (radial load), throws 3 and 4 at θ = 90° (tangential + radial).
    Different film springs per bearing, so journal 5 must take bearing 4's."""
    p = at_rest()
    k = np.array([1.0, 1.5, 2.0, 2.5]) * 1e11
    F = 2.0e4
    Fp = pin_force(p, throw, F)
    got = stepper_reactions(p, throw, F, k)
    want = full_reactions(full, Fp, throw + 1, k=np.array([*k, k[-1]]))
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * F)
    np.testing.assert_allclose(got.sum(axis=0), -Fp, rtol=1e-9, atol=1e-6)
    # shared through the shaft: the journals either side of the throw both carry > 25 %
    # (statically indeterminate), unlike the lumped model's journal j = throw j
    share = np.linalg.norm(got, axis=1) / np.linalg.norm(Fp)
    assert share[throw] > 0.25 and share[throw + 1] > 0.25, share
    # stiff springs → the rigid-support reactions of the full model (within k_shaft/k)
    rigid = full_reactions(full, Fp, throw + 1)
    np.testing.assert_allclose(got, rigid, atol=0.01 * F)
    lumped = stepper_reactions(replace(p, shaft_model="lumped"), throw, F, k)
    np.testing.assert_allclose(lumped[throw], -Fp, rtol=1e-12)
    assert np.abs(np.delete(lumped, throw, axis=0)).max() == 0.0


@pytest.mark.parametrize("k_s", [1.0e7, 3.0e7])
def test_lowest_bending_frequencies_on_journal_springs_match_the_full_model(full, k_s):
    """The stepper's lateral block (CasADi Jacobian, films = springs k_s, no damping)
    against the full FE model on the same springs: the four lowest bending frequencies
    (shaft bounce and rocking on the springs; the full model's torsion-dominated modes,
    coupling held, are skipped) within 1 %."""
    p = replace(at_rest(), c_crank_input=0.0, c_crank=(0.0,) * 3)
    model = ct.CrankTrain(p)
    A, _ = jacobian(model, film_inputs([k_s] * 4))
    idx = POS + VEL
    others = np.setdiff1d(np.arange(ct.NX), idx)
    assert np.all(A[np.ix_(idx, others)] == 0)             # the block is closed at rest
    ev = np.linalg.eigvals(A[np.ix_(idx, idx)])
    f_sim = np.sort(np.abs(ev.imag))[::2] / (2 * np.pi)
    m, keep, jdof = full
    K = m.K.copy()
    K[jdof, jdof] += k_s
    kk = np.ix_(keep, keep)
    w2, phi = sl.eigh(K[kk], m.M[kk], subset_by_index=[0, 7])
    # torsion-dominated modes (strain energy, crankshaft_fe.ROLE_CATEGORIES) live in the
    # torsional block, not in this one
    tors = [phi[:, i] @ m.K_parts["torsion"][kk] @ phi[:, i] / (phi[:, i] @ K[kk] @ phi[:, i]) for i in range(8)]
    f_ref = np.sqrt(w2[np.array(tors) < 0.5]) / (2 * np.pi)
    np.testing.assert_allclose(f_sim[:4], f_ref[:4], rtol=0.01)
    # the lumped journals (40 kg each on k_s, uncoupled) are not this
    assert abs(np.sqrt(k_s / 40.0) / (2 * np.pi) / f_ref[0] - 1) > 0.05


def test_substeps_use_the_lateral_blocks_own_top_eigenvalue():
    """|λ|max that sets the fe substeps (films only: rub off) is the top eigenvalue of the
    stepper's own Jacobian over the lateral block with those films; h·|λ| ≤ 1."""
    p = replace(at_rest(), K_rub=1e-9, C_rub=0.0)
    model = ct.CrankTrain(p)
    u = film_inputs([2e8, 3e8, 2.5e8, 1.5e8])
    for j in range(ct.N_JOURNALS):                     # cross-coupled K, damping C
        b0 = 2 + ct.N_THROWS + NB * j
        u[b0 + 3], u[b0 + 4] = 5e7, -3e7
        u[b0 + 6:b0 + 10] = [4e5, 1e4, 1e4, 6e5]
    A, _ = jacobian(model, u)
    idx = POS + VEL
    lam_jac = np.abs(np.linalg.eigvals(A[np.ix_(idx, idx)])).max()
    assert model._fe_bending_lambda(u) == pytest.approx(lam_jac, rel=1e-6)
    dt = 1e-4
    n = model.substeps(dt, u)
    assert dt / n * lam_jac <= 1.0
    # and it is what decides here (torsion, contacts and max_substep would allow fewer)
    assert n == int(np.ceil(dt * ct.FE_LAMBDA_MARGIN * lam_jac))
    # recomputed when the film stiffness moves beyond FE_LAMBDA_RTOL, not for force changes
    u2 = u.copy()
    u2[2 + ct.N_THROWS:2 + ct.N_THROWS + NB * ct.N_JOURNALS:NB] = 5e3      # Fx only
    assert model.substeps(dt, u2) == n
    u3 = u.copy()
    u3[2 + ct.N_THROWS + NB * np.arange(ct.N_JOURNALS) + 6] *= 4.0          # Cxx ×4
    assert model.substeps(dt, u3) > n


def test_lateral_block_with_lumped_matrices_is_the_lumped_stepper_bit_for_bit():
    """Reference: the lumped journals' own function (m_j·q̈ = R_j + F_film + F_rub − m_j·g·ŷ,
    no lateral block). The lateral-block variant fed the lumped matrices (A diagonal, G = I,
    K = 0) must give the same outputs exactly, over 60 steps on films with pin clearance."""
    p = replace(ct.CrankTrainParams(), clearance=(1e-4, 0.0, 1e-4, 0.0))
    model = ct.CrankTrain(p)
    u = film_inputs([2e8, 3e8, 2.5e8, 1.5e8])
    for j in range(ct.N_JOURNALS):
        u[2 + ct.N_THROWS + NB * j:2 + ct.N_THROWS + NB * j + 2] = [300.0 * j, 1344.0]
        u[2 + ct.N_THROWS + NB * j + 6:2 + ct.N_THROWS + NB * (j + 1)] = [4e5, 1e4, 1e4, 6e5]
    plain, lateral = ct.functions(False), ct.functions(True)
    assert lateral[2].n_instructions() > plain[2].n_instructions()
    xa = xb = model.x.copy()
    for k in range(60):
        u[0], u[1] = p.omega0 * k * 1e-4, p.omega0
        u[2:6] = 2e4 * np.sin(np.arange(4) + 155 * k * 1e-4)
        for _ in range(4):
            xa = np.asarray(plain[2](xa, u, model.pvec, 2.5e-5)).ravel()
            xb = np.asarray(lateral[2](xb, u, model.pvec, 2.5e-5)).ravel()
        ya, yb = (np.asarray(fn[1](x, u, model.pvec)).ravel() for fn, x in ((plain, xa), (lateral, xb)))
        np.testing.assert_array_equal(ya, yb)
    np.testing.assert_array_equal(xa, xb)
    assert np.ptp(xa[[ct.idx_journal(j)[0] for j in range(4)]]) > 0     # the journals moved
