"""Modal analysis of the linearised train: labels on shafts with known modes, the three
cases, damped vs undamped, prestress, coefficient sources and reported failures."""
import math

import numpy as np
import pytest

from cosimshaft.physics import bearing_short, crankshaft_fe as fe, modal

MAT = fe.Material()


def shaft_train(model, held=()):
    keep = np.setdiff1d(np.arange(model.ndof), np.asarray(held, int))
    s = np.ix_(keep, keep)
    z = np.zeros_like(model.M[s])
    return modal.Train(model.M[s], model.K[s], model.K[s], z, {c: A[s] for c, A in model.K_parts.items()},
                       list(range(len(keep))), "test", 0.0)


def test_labels_free_free_shaft():
    """Uniform free-free shaft: the modes at the analytic bending, torsion and axial
    frequencies carry those labels; the six rigid-body modes are labelled as such."""
    L, d = 1.0, 0.05
    m = fe.straight_shaft(L, d, 30)
    modes = modal.undamped_modes(shaft_train(m), n=40, include_rigid=True)
    assert [x.label for x in modes[:6]] == ["rigid-body"] * 6
    A, I = math.pi * d**2 / 4, math.pi * d**4 / 64
    f_b1 = 4.730040745**2 * math.sqrt(MAT.E * I / (MAT.rho * A)) / (2 * math.pi * L**2)
    ct, ca = math.sqrt(MAT.G / MAT.rho), math.sqrt(MAT.E / MAT.rho)
    expect = {f_b1: "bending", ct / (2 * L): "torsion", ct / L: "torsion", ca / (2 * L): "tension-compression"}
    for f, lab in expect.items():
        best = min(modes[6:], key=lambda x: abs(x.f_hz / f - 1))
        assert abs(best.f_hz / f - 1) < 0.01, (f, best.f_hz)
        assert best.label == lab, (f, best)
        assert max(best.fractions.values()) > 0.99


def test_label_rule():
    assert modal.label_from_fractions({"torsion": 0.7, "bending": 0.3, "axial": 0.0}) == "bending-torsion"
    assert modal.label_from_fractions({"torsion": 0.8, "bending": 0.2, "axial": 0.0}) == "torsion"
    assert modal.label_from_fractions({"torsion": 0.1, "bending": 0.3, "axial": 0.6}) == "tension-compression"
    assert modal.label_from_fractions({"torsion": 0.0, "bending": 1.0, "axial": 0.0}) == "bending"


@pytest.fixture(scope="module")
def builder():
    return modal.TrainBuilder()


@pytest.fixture(scope="module")
def results(builder):
    return {c: modal.analyse(c, 1486.0, 10, builder=builder) for c in ("CPC", "SBC", "MC", "rigid")}


def test_cases_like_the_paper(results):
    """The paper's ordering: oil films lower the first natural frequency and bring
    bending and bending-torsion modes; pin contact lowers the torsional ones slightly."""
    cpc, sbc, mc = (results[c][0] for c in ("CPC", "SBC", "MC"))
    assert sbc[0].f_hz < cpc[0].f_hz
    assert sum(m.label == "torsion" for m in cpc) >= 3
    assert any(m.label == "bending-torsion" for m in sbc)
    tors = lambda ms: [m.f_hz for m in ms if m.label in modal.TORSIONAL_LABELS]
    assert all(a <= b * (1 + 1e-9) for a, b in zip(tors(mc), tors(sbc)))
    assert all(a <= b * (1 + 1e-9) for a, b in zip(tors(cpc), tors(results["rigid"][0])))


def test_coupling_mode_against_two_disk_estimate(results):
    """Rigid journals, held rotor: the first mode is the coupling mode; the crankshaft
    side acts as one inertia (≈ hub + shaft + conrod/reciprocating share)."""
    p = modal.TrainSpec().crank
    f1 = results["rigid"][0][0]
    assert f1.label == "torsion"
    J_c = p.J_hub_crank + fe.CrankshaftGeometry.default().build().inertia_about_axis() \
        + sum(p.m_rot[k] * p.r**2 + p.m_rec[k] * modal.mean_xp2(p) for k in range(4))
    # held rotor → hub_m on k_motor_shaft, coupling k_c, crank inertia J_c (3-DOF lumped chain)
    M = np.diag([p.J_hub_motor, J_c])
    K = np.array([[p.k_motor_shaft + p.k_coupling, -p.k_coupling], [-p.k_coupling, p.k_coupling]])
    f_est = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real))[0] / (2 * math.pi)
    assert f1.f_hz == pytest.approx(f_est, rel=0.03)


def test_damped_modes(results, builder):
    und, dam = results["SBC"]
    assert all(np.isfinite(m.zeta) for m in dam)
    # the lightly damped torsional modes sit where the undamped ones are
    for m in (x for x in dam if x.label == "torsion" and x.zeta < 0.05):
        assert min(abs(m.f_hz / u.f_hz - 1) for u in und) < 0.02 or m.f_hz > und[-1].f_hz
    cpc_d = results["CPC"][1]
    assert cpc_d[0].label == "torsion" and 0 < cpc_d[0].zeta < 0.1


def test_prestress_is_small_but_present(builder):
    base = modal.analyse("SBC", builder=builder, damped=False)[0]
    pre = modal.analyse("SBC", spec=modal.TrainSpec(prestress=True, mean_torque=2.1e3,
                                                   pin_forces=((0, 0, 5e4),) * 4), damped=False)[0]
    d = [abs(a.f_hz / b.f_hz - 1) for a, b in zip(pre, base)]
    assert 0 < max(d) < 0.01


def test_coefficient_source_is_a_parameter(builder):
    calls = []

    def stiff(W, L, D, c, mu, omega):
        calls.append(omega)
        K, C = bearing_short.dynamic_coefficients(W, L, D, c, mu, omega)
        return 10 * K, C

    b2 = modal.TrainBuilder(modal.TrainSpec(coefficients=stiff), shaft=builder.shaft)
    first_bending = lambda ms: min(m.f_hz for m in ms if m.label == "bending")
    f_soft = first_bending(modal.undamped_modes(builder.train("SBC"), 4))
    f_stiff = first_bending(modal.undamped_modes(b2.train("SBC"), 4))
    assert calls and f_stiff > f_soft * 1.2


def test_fd_table_adapter_reproduces_its_source():
    """fd_table_coefficients on a table made from the short-bearing closed form gives back
    the closed-form K, C."""
    class Tab:
        eps_coef = np.linspace(0.05, 0.95, 181)

        def coefficients_at(self, ld, eps):
            L, D, c, mu, w = 0.0482, 0.089, 1e-4, 0.018, 155.6
            R = D / 2
            W = float(bearing_short.load_capacity(eps, L, D, c, mu, w))
            Kb, Cb = bearing_short.dimensionless_coefficients(eps)
            return {"Wbar": W * c**2 / (mu * w * R**3 * L), "Kbar": Kb, "Cbar": Cb}

    K, C = modal.fd_table_coefficients(Tab())(1800.0, 0.0482, 0.089, 1e-4, 0.018, 155.6)
    K0, C0 = bearing_short.dynamic_coefficients(1800.0, 0.0482, 0.089, 1e-4, 0.018, 155.6)
    np.testing.assert_allclose(K, K0, rtol=1e-6)
    np.testing.assert_allclose(C, C0, rtol=1e-6)


def test_failures_are_reported(builder):
    with pytest.raises(modal.ModalError, match="case"):
        builder.train("XYZ")
    with pytest.raises(modal.ModalError, match="bearings"):
        modal.TrainBuilder(modal.TrainSpec(bearings=(modal.Bearing(),) * 3), shaft=builder.shaft)
    bad = modal.TrainBuilder(modal.TrainSpec(coefficients=lambda *a: (np.full((2, 2), np.nan), np.zeros((2, 2)))),
                             shaft=builder.shaft)
    with pytest.raises(modal.ModalError, match="non-finite"):
        bad.train("SBC")
    tr = builder.train("rigid")
    tr.M[0, 0] = -1.0
    with pytest.raises(modal.ModalError, match="positive definite"):
        modal.undamped_modes(tr)
    tr = builder.train("rigid")
    tr.K_sym[0, 0] -= 1e15
    with pytest.raises(modal.ModalError, match="negative eigenvalue"):
        modal.undamped_modes(tr)
