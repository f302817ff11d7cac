"""The crank train on the spinning FE body (``shaft_model = "fe"``): the stepper's own
right-hand side (CasADi Jacobian of the generated function) against references computed
here with numpy from the *full* (unreduced) FE model of
:class:`crankshaft_fe.CrankshaftGeometry` — not through ``craig_bampton`` nor the stepper:
(1) the static journal reactions of the statically indeterminate shaft on journal springs
(and on rigid supports) under one crank-pin force, the pin force from the slider-crank's
closed form (massless rod: a two-force member along the rod); (2) the natural frequencies
of the whole train at rest — motor shaft, coupling, hubs, the full shaft with the conrods'
rotating masses at its pins — on journal springs; (3) the substep bound against the
Jacobian's own top eigenvalue."""
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sl

from cosimshaft.physics import crank_train as ct
from cosimshaft.physics import crankshaft_fe as fe
from cosimshaft.physics import fillet_stress as fs

NB = len(ct.BEARING_PORTS)
_SLOTS = ct.coordinate_slots()
POS = [ct.idx_angle(0), ct.idx_angle(1)] + [s for s, _ in _SLOTS]
VEL = [ct.idx_speed(0), ct.idx_speed(1)] + [r for _, r in _SLOTS]
JOURNALS = [k for k, c in enumerate(ct.fe_body().coords) if c.startswith("journal_")]   # in body order


@pytest.fixture(scope="module")
def full():
    """Full FE model, journal 1 axially held."""
    m = fe.CrankshaftGeometry.default().build()
    keep = np.setdiff1d(np.arange(m.ndof), [m.dof("journal_1", "uz")])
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
    """Static journal reactions (film spring forces on the shaft, 5 × 2) of the stepper
    under gas force F on one throw: one Newton step on the accelerations (linear away from
    the rub; at θ = 0 the body frame is the bearing frame)."""
    model = ct.CrankTrain(p)
    u = film_inputs(k)
    u[2 + throw] = F
    A, f0 = jacobian(model, u)
    J = A[np.ix_(VEL, POS)]
    d = np.linalg.solve(J, -f0[VEL])
    kk = np.repeat([*k, k[-1]], 2)                     # journal 5 on bearing 4's film
    return (-kk * d[2:][JOURNALS]).reshape(5, 2)


def full_reactions(full, F_pin, pin, k=None):
    """Journal reactions of the full FE model (numpy), coupling angle held (it reacts the
    torque): springs k (5) or rigid (None)."""
    m, keep, jdof = full
    keep = np.setdiff1d(keep, [m.dof("coupling", "rz")])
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
    Different film springs per bearing, so journal 5 must take bearing 4's. The coupling and
    motor shaft stiff (the full model holds the coupling angle): the frame turns by T/k, and
    with it the rods' direction on the pins (with the default k: 0.1 % in the reactions)."""
    p = at_rest(k_coupling=1e12, k_motor_shaft=1e12)
    k = np.array([1.0, 1.5, 2.0, 2.5]) * 1e11
    F = 2.0e4
    Fp = pin_force(p, throw, F)
    got = stepper_reactions(p, throw, F, k)
    want = full_reactions(full, Fp, throw + 1, k=np.array([*k, k[-1]]))
    # the stepper's rod follows the pin as the shaft deflects (exact slider-crank), the
    # full model's force is fixed: a difference quadratic in the load (7e-6 of it at 20 kN;
    # 1e-7 at a hundredth of it), not a linear one of the reduction
    small = stepper_reactions(p, throw, F / 100, k)
    err, err_small = np.abs(got - want).max(), np.abs(small - want / 100).max()
    assert err_small <= 1e-6 * F / 100
    assert err_small == pytest.approx(err / 1e4, rel=0.05)
    np.testing.assert_allclose(small.sum(axis=0), -Fp / 100, atol=1e-6 * F / 100)    # the balance
    # shared through the shaft: the journals either side of the throw both carry > 25 %
    # (statically indeterminate), unlike the lumped model's journal j = throw j
    share = np.linalg.norm(got, axis=1) / np.linalg.norm(Fp)
    assert share[throw] > 0.25 and share[throw + 1] > 0.25, share
    # stiff springs → the rigid-support reactions of the full model (within k_shaft/k)
    rigid = full_reactions(full, Fp, throw + 1)
    np.testing.assert_allclose(got, rigid, atol=0.01 * F)


def full_train(full, p, k_s):
    """M, K of the whole train at rest on the full FE model: motor rotor held,
    k_motor_shaft → hub_m (J_hub_motor) → k_coupling → the coupling node, J_hub_crank on its
    rotation, m_rot at each crank pin (x, y), journals on springs k_s, journal 1 axially
    held. DOF 0 is hub_m."""
    m, keep, jdof = full
    n = m.ndof + 1
    M, K = np.zeros((n, n)), np.zeros((n, n))
    M[1:, 1:], K[1:, 1:] = m.M, m.K
    c = 1 + m.dof("coupling", "rz")
    M[0, 0] = p.J_hub_motor
    M[c, c] += p.J_hub_crank
    K[0, 0] += p.k_motor_shaft
    K[np.ix_([0, c], [0, c])] += p.k_coupling * np.array([[1.0, -1.0], [-1.0, 1.0]])
    for i in range(4):
        for d in ("ux", "uy"):
            M[1 + m.dof(f"pin_{i + 1}", d)] [1 + m.dof(f"pin_{i + 1}", d)] += p.m_rot[i]
    if k_s is None:                                       # rigid journals: held
        keep = np.setdiff1d(keep, jdof)
    else:
        for dof in jdof:
            K[1 + dof, 1 + dof] += k_s
    idx = np.r_[0, 1 + keep]
    return M[np.ix_(idx, idx)], K[np.ix_(idx, idx)]


@pytest.mark.parametrize("k_s", [1.0e7, 3.0e8, None])
def test_natural_frequencies_at_rest_match_the_full_fe_train(full, k_s):
    """The stepper at rest (CasADi Jacobian, films = springs k_s, no damping; None: the
    rigid-journal variant) against the full FE train on the same supports: on springs the
    10 lowest natural frequencies — torsion, bounce and rocking on the springs, bending —
    within 0.5 %; on rigid journals those below 600 Hz (24× the running speed) within
    0.5 %, the 10 lowest within 3 % (measured: 0.63 % at 675 Hz, 2.7 % at 1004 Hz with 12
    fixed-interface modes; 24 would give 0.66 % there)."""
    p = replace(at_rest(), c_crank_input=0.0, c_crank=(0.0,) * 3, c_coupling=0.0, c_motor_shaft=0.0,
                c_abs=(0.0,) * 4, journal_support="film" if k_s else "rigid")
    model = ct.CrankTrain(p)
    A, _ = jacobian(model, film_inputs([k_s or 0.0] * 4))
    idx = POS + VEL
    others = np.setdiff1d(np.arange(ct.NX), idx)
    assert np.all(A[np.ix_(idx, others)] == 0)             # the body is closed at rest
    ev = np.linalg.eigvals(A[np.ix_(idx, idx)])
    f_sim = np.sort(np.abs(ev.imag[ev.imag > 1e-6])) / (2 * np.pi)
    M, K = full_train(full, p, k_s)
    f_ref = np.sqrt(sl.eigh(K, M, eigvals_only=True, subset_by_index=[0, 9])) / (2 * np.pi)
    low = f_ref < 600.0 if k_s is None else np.ones(10, bool)
    assert low.sum() >= 5
    np.testing.assert_allclose(f_sim[:10][low], f_ref[low], rtol=5e-3)
    np.testing.assert_allclose(f_sim[:10], f_ref, rtol=3e-2)


def _rk4_left_disc_radius() -> float:
    """The radius of the largest half-disc about 0 in the left half-plane on which RK4's
    amplification |1 + z + z²/2 + z³/6 + z⁴/24| ≤ 1 (≈ 2.6157)."""
    r = np.linspace(1e-3, 4.0, 40001)
    radius = np.inf
    for a in np.linspace(np.pi / 2, np.pi, 361):
        z = r * np.exp(1j * a)
        grow = np.abs(1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24) > 1 + 1e-9
        radius = min(radius, r[np.argmax(grow)])
    return float(radius)


def test_substeps_bound_the_bodys_top_eigenvalue():
    """The bound that sets the fe substeps is at or above the top |λ| of the stepper's own
    Jacobian on cross-coupled, damped films with the rub off, and within 2.5× of it;
    h·|λ| ≤ FE_H_LAMBDA, which lies inside the largest left half-disc of RK4's stability
    region (|R(z)| ≤ 1 with R the RK4 amplification polynomial, searched here)."""
    p = replace(at_rest(), K_rub=1e-9, C_rub=0.0, fe_stepper="rk4")
    model = ct.CrankTrain(p)
    u = film_inputs([2e8, 3e8, 2.5e8, 1.5e8])
    for j in range(ct.N_JOURNALS):                     # cross-coupled K, damping C
        b0 = 2 + ct.N_THROWS + NB * j
        u[b0 + 3], u[b0 + 4] = 5e7, -3e7
        u[b0 + 6:b0 + 10] = [4e5, 1e4, 1e4, 6e5]
    A, _ = jacobian(model, u)
    idx = POS + VEL
    lam_jac = np.abs(np.linalg.eigvals(A[np.ix_(idx, idx)])).max()
    bound = ct.body_lambda(ct._unpack(model.pvec), u)
    assert lam_jac <= bound <= 2.5 * lam_jac
    dt = 1e-4
    n = model.substeps(dt, u)
    assert dt / n * lam_jac <= ct.FE_H_LAMBDA <= _rk4_left_disc_radius()
    assert n == int(np.ceil(dt * bound / ct.FE_H_LAMBDA))      # the body decides here


def test_fillet_stresses_of_the_pre_twisted_body_are_the_closed_form_torsion():
    """At rest pre-twisted by T_initial, reacted equally at the four pins: journal j's fillet
    carries the torque of the throws beyond it, T·(5 − j)/4, so τ = K_t·16·T_j/(πd³)
    (journal 5, beyond the last throw: 0); the pins' torsion and the bending come from the
    pins' tangential forces. The lumped shaft has no such outputs (0)."""
    T = 5000.0
    p = replace(at_rest(), T_initial=T)
    model = ct.CrankTrain(p)
    u = np.zeros(ct.NU)
    model.set_reference(u)
    y = dict(zip(ct.OUTPUT_NAMES, model.outputs(u)))
    d = fe.CrankshaftGeometry.default().journals[0].d
    for j in range(1, 6):
        want = fs.KT_TORSION * 16.0 * T * (5 - j) / 4 / (np.pi * d ** 3)
        assert y[f"tau_jf_{j}"] == pytest.approx(want, rel=1e-6, abs=1e-6 * fs.KT_TORSION * 16 * T / (np.pi * d ** 3))
    assert all(y[f"sigma_pf_{k}"] > 1e6 for k in range(1, 5))
    lumped = ct.CrankTrain(replace(p, shaft_model="lumped"))
    yl = dict(zip(ct.OUTPUT_NAMES, lumped.outputs(u)))
    assert all(yl[n] == 0.0 for n in yl if n.startswith(("sigma_", "tau_")))


def test_a_film_force_reaches_the_torsion_through_the_spinning_body():
    """On the FE body a film force at a journal accelerates the crank angle: the
    spin–elastic inertia coupling b = s + G·q puts the journal's acceleration into the
    frame's, ∂θ̈/∂F = (A⁻¹)_θ,j with A the body's mass matrix over (θ, q) plus the hub and
    the conrods' rotating masses (assembled here from the body and the joints' masses; at
    rest, journals centred). On the lumped chain the same force reaches no angle."""
    p = replace(at_rest(), m_rec=(0.0,) * 4)
    body = ct.fe_body()
    n = body.n
    A = body.mass_matrix(np.zeros(n))
    A[0, 0] += p.J_hub_crank
    for i in range(4):
        x0 = body.pin_x0[f"pin_{i + 1}"]
        idx = [0, 1 + body.index(f"pin_{i + 1}.ux"), 1 + body.index(f"pin_{i + 1}.uy")]
        E = np.array([[-x0[1], 1.0, 0.0], [x0[0], 0.0, 1.0]])
        A[np.ix_(idx, idx)] += p.m_rot[i] * E.T @ E
    Ainv = np.linalg.inv(A)
    u0 = film_inputs([1e8] * 4)
    couplings = []
    for shaft in ("fe", "lumped"):
        model = ct.CrankTrain(replace(p, shaft_model=shaft))
        U = ca.SX.sym("u", ct.NU)
        acc = model.f(model.x, U, model.pvec)[ct.idx_speed(1)]
        dacc = np.array(ca.Function("d", [U], [ca.jacobian(acc, U)])(u0)).ravel()
        for j in range(4):
            b0 = 2 + ct.N_THROWS + NB * j
            got = dacc[b0:b0 + 2]                          # ∂θ̈_hub_c / ∂(Fx, Fy) of bearing j
            if shaft == "lumped":
                assert np.all(got == 0.0)
                continue
            want = [Ainv[0, 1 + body.index(f"journal_{j + 1}.{d}")] for d in ("ux", "uy")]
            if j == 3:                                     # journal 5 takes bearing 4's film too
                want = [w + Ainv[0, 1 + body.index(f"journal_5.{d}")] for w, d in zip(want, ("ux", "uy"))]
            np.testing.assert_allclose(got, want, rtol=1e-9)
            couplings.append(np.abs(got).max())
    assert max(couplings) > 1e-4          # rad/s² per N: 20 kN of film force ≈ 4 rad/s²
