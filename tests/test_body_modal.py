"""Modal analysis on the spinning FE body (physics.body_modal) against two independent
references: (1) at rest, the whole train assembled here with numpy on the *full*
(unreduced) FE crankshaft — the reciprocating masses' mean tensor from a finite-difference
gradient of the slider-crank's closed form, the crossheads on their contact springs — for
the paper's cases; (2) at running speed, the crank train stepper's own CasADi Jacobian
(the fe variant that runs in the co-simulation) on isotropic films, where the revolution
average is exact: the gyroscopic, centrifugal and film transport terms must agree."""
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sl

from cosimshaft.physics import body_modal as bm
from cosimshaft.physics import crank_train as ct
from cosimshaft.physics import crankshaft_fe as fe
from cosimshaft.physics import modal

RPM = 1486.0
K_FILM = 3.0e8          # N/m, a journal spring of the films' order


def springs(k, kc=0.0, c=0.0):
    """A film coefficient source of constant isotropic K = [[k, kc], [−kc, k]], C = c·I."""
    return lambda W, L, D, cl, mu, om: (np.array([[k, kc], [-kc, k]]), c * np.eye(2))


def slider_gradient_mean(r, l, n=720, h=1e-7):
    """⟨g gᵀ⟩ of g = ∂s/∂P, s = P_x + √(l² − P_y²), over a revolution, in the pin's radial
    and tangential axes: central differences of the closed form."""
    s = lambda P: P[0] + np.sqrt(l ** 2 - P[1] ** 2)
    H = np.zeros((2, 2))
    for phi in np.linspace(0.0, 2 * np.pi, n + 1)[:-1]:
        P = r * np.array([np.cos(phi), np.sin(phi)])
        g = np.array([(s(P + h * e) - s(P - h * e)) / (2 * h) for e in np.eye(2)])
        local = np.array([[np.cos(phi), np.sin(phi)], [-np.sin(phi), np.cos(phi)]]) @ g
        H += np.outer(local, local) / n
    return H


def full_train(p, support_k, contact):
    """M, K of the train at rest on the full FE model: rotor held, k_motor_shaft → hub_m →
    k_coupling → coupling.rz (with J_hub_crank), at each pin m_rot·I plus the reciprocating
    mass's mean tensor (its tangential part on a crosshead under contact), journals on
    springs (None: held), journal 1 axially held."""
    m = fe.CrankshaftGeometry.default().build()
    H = slider_gradient_mean(p.r, p.l)
    nx = 4 if contact else 0
    n = 1 + m.ndof + nx
    M, K = np.zeros((n, n)), np.zeros((n, n))
    M[1:1 + m.ndof, 1:1 + m.ndof], K[1:1 + m.ndof, 1:1 + m.ndof] = m.M, m.K
    d = lambda node, dof: 1 + m.dof(node, dof)
    c = d("coupling", "rz")
    M[0, 0], M[c, c] = p.J_hub_motor, M[c, c] + p.J_hub_crank
    K[0, 0] += p.k_motor_shaft
    K[np.ix_([0, c], [0, c])] += p.k_coupling * np.array([[1.0, -1.0], [-1.0, 1.0]])
    for i in range(4):
        pin = [d(f"pin_{i + 1}", "ux"), d(f"pin_{i + 1}", "uy")]
        x0 = m.x[m.nodes[f"pin_{i + 1}"], :2]
        e_r = x0 / np.linalg.norm(x0)
        e_t = np.array([-e_r[1], e_r[0]])
        Mt = p.m_rot[i] * np.eye(2) + p.m_rec[i] * H[0, 0] * np.outer(e_r, e_r)
        if contact:
            k_pin = modal.PinContact.from_crank(p, i).stiffness()
            v = np.zeros(n)
            v[1 + m.ndof + i] = 1.0
            v[pin] = -np.sqrt(H[1, 1]) * e_t
            M[1 + m.ndof + i, 1 + m.ndof + i] = p.m_rec[i]
            K += k_pin * np.outer(v, v)
        else:
            Mt = Mt + p.m_rec[i] * H[1, 1] * np.outer(e_t, e_t)
        M[np.ix_(pin, pin)] += Mt
    held = [d("journal_1", "uz")]
    for j in range(5):
        jj = [d(f"journal_{j + 1}", "ux"), d(f"journal_{j + 1}", "uy")]
        if support_k is None:
            held += jj
        else:
            K[jj, jj] += support_k
    keep = np.setdiff1d(np.arange(n), held)
    return M[np.ix_(keep, keep)], K[np.ix_(keep, keep)]


@pytest.fixture(scope="module")
def builder():
    spec = modal.TrainSpec(coefficients=springs(K_FILM))
    return bm.BodyTrainBuilder(spec)


@pytest.mark.parametrize("case", ["rigid", "CPC", "SBC", "MC"])
def test_frequencies_at_rest_match_the_full_fe_train(builder, case):
    """The 10 lowest natural frequencies of the body train at rest (its 36 fixed-interface
    modes) against the full FE train on the same supports, within 0.5 % for each case."""
    support, contact = modal.CASES[case]
    got = [m.f_hz for m in modal.undamped_modes(builder.train(case, 0.0), 10)]
    M, K = full_train(builder.spec.crank, K_FILM if support == "film" else None, contact)
    ref = np.sqrt(sl.eigh(K, M, eigvals_only=True, subset_by_index=[0, 9])) / (2 * np.pi)
    np.testing.assert_allclose(got, ref, rtol=5e-3)


def stepper_at(p, k, kc, c, q0):
    """The stepper's Jacobian over (hub_m, θ, q; their speeds), and its accelerations of q,
    at the rigid rotation with the body deflected by q0 (by name), on isotropic films
    K = [[k, kc], [−kc, k]], C = c·I about the centred journal, the drive line twisted so
    that θ̈ = 0 (it carries the throws' drag and the films' moment)."""
    model = ct.CrankTrain(p)
    u = np.zeros(ct.NU)
    u[1] = p.omega0
    nb = len(ct.BEARING_PORTS)
    for j in range(ct.N_JOURNALS):
        b0 = 2 + ct.N_THROWS + nb * j
        u[b0 + 2], u[b0 + 3], u[b0 + 4], u[b0 + 5] = k, kc, -kc, k
        u[b0 + 6], u[b0 + 9] = c, c
    slots = ct.coordinate_slots()
    x = np.array(model.x, float)
    for (s, _), name in zip(slots, ct.fe_body().coords):
        x[s] = q0[name]
    f = lambda x: np.asarray(model.f(x, u, model.pvec)).ravel()
    th, hub = ct.idx_angle(1), ct.idx_angle(0)
    x1 = x.copy()
    x1[hub] += 1e-6
    twist = -f(x)[ct.idx_speed(1)] / ((f(x1) - f(x))[ct.idx_speed(1)] / 1e-6)
    x[hub] = x[th] + twist
    u[0] = x[hub] + p.k_coupling * twist / p.k_motor_shaft
    xs = ca.SX.sym("x", ct.NX)
    A = ca.Function("A", [xs], [ca.jacobian(model.f(xs, u, model.pvec), xs)])(x).full()
    pos = [hub, th] + [s for s, _ in slots]
    vel = [ct.idx_speed(0), ct.idx_speed(1)] + [r for _, r in slots]
    idx = pos + vel
    return A[np.ix_(idx, idx)], f(x)[vel]


def state_matrix(tr):
    n = tr.M.shape[0]
    Minv = np.linalg.inv(tr.M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ tr.K, -Minv @ tr.C]])


def test_running_linearisation_is_the_steppers_own_jacobian():
    """At 1486 rpm on isotropic films with cross-coupled stiffness and damping (the
    average over a revolution is exact there), no reciprocating mass, no gravity, no gas:
    the body's centrifugal deflection q0 is the stepper's equilibrium (its accelerations
    there ≤ 1e-9 of those at q = 0), and the state matrix of the body train equals the
    stepper's Jacobian there to 1e-9 of its largest entry — gyroscopic (a, G − Gᵀ),
    centrifugal (M_c), film transport (ΩCĴ), the films' moment of the deflected journals,
    drag and βK terms included; so do the eigenvalues (1e-9 of the largest)."""
    omega = RPM * np.pi / 30.0
    k, kc, c = 2.0e8, 6.0e7, 2.0e5
    p = replace(ct.CrankTrainParams(), shaft_model="fe", journal_support="film", omega0=omega, g=0.0,
                m_rec=(0.0,) * 4, T_initial=0.0)
    spec = modal.TrainSpec(crank=p, coefficients=springs(k, kc, c))
    b = bm.BodyTrainBuilder(spec, body=ct.fe_body())
    tr = b.train("SBC", RPM)
    q0 = b.running_deflection("SBC", RPM)
    A_step, acc = stepper_at(p, k, kc, c, q0)
    _, acc_undeflected = stepper_at(p, k, kc, c, dict.fromkeys(q0, 0.0))
    assert np.abs(acc[2:]).max() <= 1e-9 * np.abs(acc_undeflected[2:]).max()
    # the stepper orders (hub_m, θ, q); the train (θ, q, hub_m)
    order = [tr.dofs.index("hub_motor.rz"), tr.dofs.index("frame.rz")] + list(range(1, 1 + ct.fe_body().n))
    n = len(order)
    perm = order + [n + o for o in order]
    A_train = state_matrix(tr)[np.ix_(perm, perm)]
    assert np.abs(A_train - A_step).max() <= 1e-9 * np.abs(A_step).max()
    lam_t, lam_s = np.linalg.eigvals(A_train), np.linalg.eigvals(A_step)
    scale = np.abs(lam_s).max()
    assert max(np.abs(lam_t - lam).min() for lam in lam_s) <= 1e-9 * scale


def test_campbell_of_an_fe_scenario_is_the_spinning_bodys(tmp_path, capsys):
    """``cosimshaft campbell fe`` analyses the body the fe crank train integrates: its
    torsional modes are the body train's at the running speed (not the beam train's), and
    the beam train's prestress option is refused with one line."""
    import json

    from cosimshaft.cli import main
    from cosimshaft.cosim.scenarios import load_system

    assert main(["campbell", "fe", "--json", "--out", str(tmp_path)]) == 0
    rep = json.loads(capsys.readouterr().out)
    spec, rpm = modal.spec_from_system(load_system("fe"))
    want = [m.f_hz for m in modal.undamped_modes(bm.BodyTrainBuilder(spec).train(rep["case"], rpm), 10)]
    beam = [m.f_hz for m in modal.undamped_modes(modal.TrainBuilder(spec).train(rep["case"], rpm), 10)]
    assert rep["model"] == "body"
    np.testing.assert_allclose([m["f_hz"] for m in rep["modes"]], want, rtol=1e-12)
    assert not np.allclose(want, beam, rtol=1e-2)
    assert main(["campbell", "fe", "--prestress", "--out", str(tmp_path)]) == 2
    assert "--prestress" in capsys.readouterr().err
