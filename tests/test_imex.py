"""The FE body's implicit–explicit substep (physics.crank_train.imex): the method's own
conditions (order, stability: computed here from the tableau, not taken from the module),
its split of the stepper's Jacobian, and its accuracy against classical RK4 with fine
substeps on the body — on smooth films (order 4) and on films of C = 2e7 N·s/m (where
RK4 would need 100 substeps per 1e-4 s)."""
import itertools
from dataclasses import replace

import numpy as np
import pytest

from cosimshaft.physics import crank_train as ct
from cosimshaft.physics.crank_train import imex
from cosimshaft.physics.crank_train.equations import _damping_model

E, I, B = imex.A_EXPLICIT, imex.A_IMPLICIT, imex.WEIGHTS
O = ct.OUTPUT_NAMES


def amplification(z_e, z_i):
    """The method's R on ẏ = (λ_E + λ_I)·y, λ_E explicit, λ_I implicit (z = hλ)."""
    Y = np.linalg.solve(np.eye(len(B)) - z_e * E - z_i * I, np.ones(len(B)))
    return 1.0 + (z_e + z_i) * (B @ Y)


def test_the_tableau_meets_the_order_conditions_to_fourth_order_with_coupling():
    # Kennedy & Carpenter's ARK: one b, one c for both parts; the coloured trees to order 4
    c = E.sum(axis=1)
    assert np.abs(c - I.sum(axis=1)).max() < 1e-14
    assert np.all(np.triu(E) == 0) and np.all(np.triu(I, 1) == 0)      # explicit; diagonally implicit
    assert np.all(np.diag(I)[1:] == imex.GAMMA) and I[0, 0] == 0       # ESDIRK, explicit first stage
    res = [B.sum() - 1, B @ c - 1 / 2, B @ c ** 2 - 1 / 3, B @ c ** 3 - 1 / 4]
    for A in (E, I):
        res += [B @ A @ c - 1 / 6, B @ (c * (A @ c)) - 1 / 8, B @ A @ c ** 2 - 1 / 12]
    res += [B @ A1 @ A2 @ c - 1 / 24 for A1, A2 in itertools.product((E, I), repeat=2)]
    assert np.abs(res).max() < 1e-12
    assert np.allclose(I[-1], B)                                       # stiffly accurate


def test_the_explicit_part_is_stable_on_the_left_half_disc_the_rule_uses():
    """|R(z_E, z_I)| ≤ 1 for z_E on the left half-disc of radius IMEX_H_LAMBDA, with the
    implicit part idle or damping at any rate, and R(0, −∞) → 0 (L-stable)."""
    for z_i in (0.0, -0.5, -5.0, -1e2, -1e4, -1e8):
        for r in np.linspace(0.0, imex.IMEX_H_LAMBDA, 37):
            for a in np.linspace(np.pi / 2, np.pi, 37):
                assert abs(amplification(r * np.exp(1j * a), z_i)) <= 1 + 1e-9, (r, a, z_i)
    # ... and the radius is near the method's limit: a little beyond it, RK grows
    assert max(abs(amplification(1.05 * imex.IMEX_H_LAMBDA * np.exp(1j * a), 0.0))
               for a in np.linspace(np.pi / 2, np.pi, 181)) > 1
    assert abs(amplification(0.0, -1e12)) < 1e-3


def _films(u, m, K, C, F=(0.0, -3e3)):
    """A linear bearing at every port, F − K·q − C·v at the journals' present state (as the
    OilFilmBearing FMU hands its force with K, C)."""
    y = m.outputs(u)
    for j in range(ct.N_JOURNALS):
        q = np.array([y[O.index(f"xj_{j + 1}")], y[O.index(f"yj_{j + 1}")]])
        v = np.array([y[O.index(f"vxj_{j + 1}")], y[O.index(f"vyj_{j + 1}")]])
        b0 = 2 + ct.N_THROWS + len(ct.BEARING_PORTS) * j
        u[b0:b0 + 2] = np.asarray(F) - K @ q - C @ v
        u[b0 + 2:b0 + 6], u[b0 + 6:b0 + 10] = K.ravel(), C.ravel()


def _run(lib, p, x0, k0, steps, n, use_imex, C, dt=1e-4):
    """Steps of the train from x0 (step index k0) with n substeps each (RK4 or IMEX);
    returns the outputs after each step."""
    m = ct.CrankTrain(p, library=lib)
    m.x = x0.copy()
    K = np.array([[5e9, 1e9], [-1e9, 5e9]])
    Cm = np.array([[C, 0.05 * C], [0.05 * C, C]])
    u = np.zeros(ct.NU)
    u[1] = p.omega0
    ys = []
    for k in range(k0, k0 + steps):
        u[0] = p.omega0 * k * dt
        m.set_reference(u)
        _films(u, m, K, Cm)
        x = m.x.copy()
        x[ct.IDX_TAU] = 0.0
        m.x = lib.step(x, u, m.pvec, dt / n, n, use_imex)
        m.u = u.copy()
        ys.append(m.outputs(u))
    return np.array(ys), m


@pytest.fixture(scope="module")
def body():
    return ct.CrankTrainParams(shaft_model="fe", journal_support="film")


def _errors(ct_lib, p, C, n_ref, ns):
    """The crank-end torque's and journal 3's y error of IMEX at each n against RK4 at
    n_ref substeps, over 40 steps after 40 settling ones (of the reference)."""
    _, m = _run(ct_lib, p, ct.CrankTrain(p).x, 0, 40, n_ref, False, C)
    ref, _ = _run(ct_lib, p, m.x, 40, 40, n_ref, False, C)
    iT, iy = O.index("T_crank_end"), O.index("yj_3")
    out = []
    for n in ns:
        y, _ = _run(ct_lib, p, m.x, 40, 40, n, True, C)
        out.append((np.abs(y[:, iT] - ref[:, iT]).max() / np.abs(ref[:, iT]).max(),
                    np.abs(y[:, iy] - ref[:, iy]).max() / np.ptp(ref[:, iy])))
    return out


def test_on_smooth_films_the_substep_converges_at_fourth_order(ct_lib, body):
    # C = 2e5 N·s/m: nothing stiff; halving h cuts the error ≈ 16× (measured 14.8× from 3 to
    # 6 substeps, 15.3× from 6 to 12; the torque's error 3.3e-7 of its largest value at 3)
    (t3, y3), (t6, y6) = _errors(ct_lib, body, 2e5, 48, (3, 6))
    assert t3 / t6 > 10 and y3 / y6 > 10


def test_on_stiff_films_it_keeps_the_accuracy_the_rk4_rule_keeps(ct_lib, body):
    """C = 2e7 N·s/m on the journals' 9–17 kg: RK4 needs 100 substeps per 1e-4 s, the
    implicit–explicit substep 3 (its rule). Against RK4 at 300, its crank-end torque stays
    within 2e-4 of the largest value and journal 3 within 3.5e-4 of its range — the accuracy
    the fe RK4 rule itself accepts on rigid journals (1.9e-4 and 3.5e-4 against 26 substeps,
    FE_H_LAMBDA's comment). Measured 4.6e-5 and 1.1e-5 at 3 substeps, 6.3e-6 and 4.2e-7 at 12
    (order ≈ 1.4 here: the stiff part's order reduction)."""
    m = ct.CrankTrain(replace(body, fe_stepper="auto"))
    u = np.zeros(ct.NU)
    u[1] = body.omega0
    _films(u, m, np.array([[5e9, 1e9], [-1e9, 5e9]]), np.array([[2e7, 1e6], [1e6, 2e7]]))
    m.set_reference(u)
    n, use_imex = m.plan(1e-4, u)
    assert use_imex and n <= 4
    assert ct.CrankTrain(replace(body, fe_stepper="rk4")).plan(1e-4, u)[0] >= 50
    (t_n, y_n), (t12, y12) = _errors(ct_lib, body, 2e7, 300, (n, 12))
    assert t_n < 2e-4 and y_n < 3.5e-4
    assert t12 < t_n                       # and it converges


def test_the_explicit_part_bound_covers_what_the_split_leaves_explicit(body):
    """J − L (L = −M_J·C_J·E, the implicit part, from the stepper's damping block) has its
    top |λ| at or below the bound without the films' damping, while J's own |λ| lies far
    above it (the films' damping is what the split takes out)."""
    import casadi as cas
    p = replace(body, K_rub=1e-9, C_rub=0.0)
    m = ct.CrankTrain(p)
    u = np.zeros(ct.NU)
    u[1] = p.omega0
    K, C = np.array([[5e9, 1e9], [-1e9, 5e9]]), np.array([[2e7, 1e6], [1e6, 2e7]])
    _films(u, m, K, C)
    m.set_reference(u)
    x = cas.SX.sym("x", ct.NX)
    J = cas.Function("J", [x], [cas.jacobian(m.f(x, u, m.pvec), x)])(m.x).full()
    _, M_J, C_J = (np.asarray(v) for v in _damping_model()(m.x, u, m.pvec))
    L = np.zeros_like(J)
    L[:, ct.journal_rate_slots()] = -M_J @ C_J
    slots = ct.coordinate_slots()
    idx = [ct.idx_angle(0), ct.idx_angle(1)] + [s for s, _ in slots] + [ct.idx_speed(0), ct.idx_speed(1)] + \
        [r for _, r in slots]
    lam_split = np.abs(np.linalg.eigvals((J - L)[np.ix_(idx, idx)])).max()
    lam_full = np.abs(np.linalg.eigvals(J[np.ix_(idx, idx)])).max()
    bound = ct.body_lambda(ct._unpack(m.pvec), u, film_damping=False)
    assert lam_split <= bound <= 2.5 * lam_split
    assert lam_full > 5 * bound


def test_the_sbc_co_simulation_on_the_fe_body_is_the_rk4_one(fmu_dir):
    """The paper's SBC case (nonlinear finite-difference films) on the FE body, 0.3 s:
    fe_stepper = auto (the implicit–explicit substep wherever it is cheaper: every step
    here) against rk4 everywhere. The crank-end torque and the journals' orbits agree within
    1e-3 of their ranges (measured over 1 s: 1.4e-4 and 8.5e-5; 2.2 s against 8.9 s wall)."""
    from cosimshaft.cosim.master import Master
    from cosimshaft.cosim.scenarios import load_system

    runs = {}
    for stepper in ("auto", "rk4"):
        s = load_system("sbc")
        s.set("crank.shaft_model", "fe")
        s.set("crank.fe_stepper", stepper)
        s.experiment.stop_time = 0.3
        runs[stepper] = Master(s, fmu_dir, progress=False).run()
    a, b = runs["auto"], runs["rk4"]
    for name in ("crank.T_crank_end", "crank.T_motor_end", "crank.xj_3", "crank.yj_2", "crank.tau_jf_2"):
        assert np.abs(a[name] - b[name]).max() <= 1e-3 * np.ptp(b[name]), name
    assert np.ptp(b["crank.yj_2"]) > 1e-5                       # the journals moved (m)
