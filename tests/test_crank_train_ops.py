"""The crank train's parameter vector, torsional chain and the FE body's substep bound as
the native CrankTrain FMU evaluates them (its CasADi functions, the FMU parameters as
symbols) and as numpy does: one ops-generic formula each in
cosimshaft.physics.crank_train.matrices, so both backends are checked against references
assembled here independently — the closed forms of the lumped chain (a spring chain's
stiffness DᵀkD, the pin's Hertz stiffness, x'(θ) of the slider crank written out), the
Craig–Bampton-reduced FE shaft's torsion (M_bb − M_bm·M_mb), the FE body's journal
flexibility (the inverse of its mass matrix) and the bound's terms written out."""
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cosimshaft.fmubuild.native import load_definition
from cosimshaft.physics import craig_bampton as cb
from cosimshaft.physics import crank_train as ct
from cosimshaft.physics import pin_contact as pc
from cosimshaft.physics import spinning_body as sb

DEF = load_definition(Path(__file__).resolve().parents[1] / "fmus" / "crank_train" / "model.py")
R_FE, PHASES_FE = ct.fe_shaft_geometry()
FE = {"shaft_model": "fe", "r": R_FE, "crank_phase_deg": tuple(PHASES_FE)}
CASES = {
    "default": {},
    "lumped, clearance, rigid, uneven chain": {
        "clearance": (1e-4, 0.0, 2e-4, 1e-4), "contact_model": ("ln", "efm", "hybrid", "ln"),
        "journal_support": "rigid", "k_crank": (1.1e6, 1.7e6, 1.3e6), "c_crank": (20.0, 35.0, 50.0),
        "J_throw": (0.3, 0.4, 0.5, 0.6), "m_rec": (25.0, 30.0, 35.0, 40.0), "m_journal": (30.0, 40.0, 50.0, 60.0)},
    "fe shaft, clearance": {**FE, "clearance": (1e-4,) * 4, "c_crank": (30.0, 45.0, 30.0)},
}


@pytest.fixture(scope="module")
def fmu():
    """The FMU definition's parameter names and its CasADi function preparing the model
    data (parameter vector, torsional M, K, …) and the lateral state matrices."""
    m = DEF.make_model()
    fns = {f.name(): f for f in m.extra_functions}
    return m.param_names(), fns["CrankTrain_pvec"], fns["CrankTrain_body"]


def fmu_values(p: ct.CrankTrainParams, names) -> np.ndarray:
    """The FMU parameter vector P of p (Strings as their index among the choices)."""
    choices = {"journal_support": ct.JOURNAL_SUPPORTS, "shaft_model": ct.SHAFT_MODELS, "fe_stepper": ct.FE_STEPPERS}
    out = []
    for n in names:
        base, _, i = n.rpartition("_")
        if n in choices:
            out.append(choices[n].index(getattr(p, n)))
        elif base == "contact_model":
            out.append(pc.MODELS.index(p.contact_model[int(i) - 1]))
        elif i.isdigit() and isinstance(getattr(p, base, None), tuple):
            out.append(getattr(p, base)[int(i) - 1])
        else:
            out.append(getattr(p, n))
    return np.array(out, dtype=float)


def mean_xp2(r, l):
    """Mean over 720 crank angles of x'(θ)² = (r·sinθ·(1 + r·cosθ / √(l² − r²sin²θ)))²."""
    th = np.arange(720) * (2 * np.pi / 720)
    s, c = np.sin(th), np.cos(th)
    return float(np.mean((r * s * (1 + r * c / np.sqrt(l * l - (r * s) ** 2))) ** 2))


def chain(values):
    """Stiffness of a spring chain over 5 DOFs: Dᵀ·diag(k)·D, D the 4 × 5 differences."""
    D = np.diff(np.eye(ct.N_SHAFT), axis=0)
    return D.T @ np.diag(values) @ D


@pytest.fixture(scope="module")
def fe_reference():
    ts = cb.torsional_interface(n_modes=ct.N_MODES)
    return ts, sb.build(n_modes=ct.N_BODY_MODES)


def body_constants(body):
    """The FE body's journal flexibility (A0⁻¹ at the journals, A0 its mass over (θ, q))
    and (λmax(A0⁻¹K), λmax(A0⁻¹M_c), ρ(A0⁻¹(G − Gᵀ))), by dense eigen-solves."""
    n = body.n
    A0 = body.mass_matrix(np.zeros(n))
    pad = lambda X: np.pad(X, ((1, 0), (1, 0)))
    jn = [1 + body.coords.index(f"journal_{j + 1}.{d}") for j in range(5) for d in ("ux", "uy")]
    Ai = np.linalg.inv(A0)
    top = lambda X: np.abs(np.linalg.eigvals(Ai @ pad(X))).max()
    return Ai[np.ix_(jn, jn)], [top(body.K), top(body.Mc), top(body.G - body.G.T)]


def reference_vector(p, fe_reference) -> dict:
    """The parameter vector by name, assembled from the parameters' meaning."""
    E_eff = 1.0 / ((1 - p.nu_pin ** 2) / p.E_pin + (1 - p.nu_bush ** 2) / p.E_bush)
    ref = {n: [getattr(p, n)] for n in ct._PSCALARS if hasattr(p, n)}
    ref["E_eff"], ref["film"] = [E_eff], [1.0 if p.journal_support == "film" else 0.0]
    ref.update({n: list(getattr(p, n)) for n in ("m_rec", "m_rot", "c_abs", "m_journal", "c_bearing", "clearance",
                                                  "restitution", "m_small_end")})
    ref["crank_phase"], ref["cyl_angle"] = np.deg2rad(p.crank_phase_deg), np.deg2rad(p.cylinder_angle_deg)
    ref["model"] = [pc.MODELS.index(m) for m in p.contact_model]
    ref["K_ln"] = [4 / 3 * E_eff * math.sqrt(p.R_pin * (p.R_pin + c) / c) if c > 0 else 0.0 for c in p.clearance]
    nb, nl = ct.N_SHAFT, ct.N_LAT
    if p.shaft_model == "fe":
        ts, body = fe_reference
        beta = (p.c_crank_input + sum(p.c_crank)) / (p.k_crank_input + sum(p.k_crank))
        M, K = ts.M, 0.5 * (ts.K + ts.K.T)
        ref.update(shaft_S=M[:nb, :nb] - M[:nb, nb:] @ M[nb:, :nb], shaft_Mbm=M[:nb, nb:], shaft_K=K[:nb, :nb],
                   shaft_C=beta * K[:nb, :nb], shaft_w2=np.diag(K)[nb:], shaft_cm=beta * np.diag(K)[nb:])
        flex, mu = body_constants(body)
        ref.update(body_on=[1.0 if p.journal_support == "film" else 2.0], body_beta=[beta], body_flex=flex,
                   body_mu=mu)
    else:
        ref.update(shaft_S=np.diag([0.0, *p.J_throw]), shaft_Mbm=np.zeros((nb, ct.N_MODES)),
                   shaft_K=chain([p.k_crank_input, *p.k_crank]), shaft_C=chain([p.c_crank_input, *p.c_crank]),
                   shaft_w2=np.zeros(ct.N_MODES), shaft_cm=np.zeros(ct.N_MODES), body_on=[0.0], body_beta=[0.0],
                   body_flex=np.zeros((nl, nl)), body_mu=np.zeros(3))
    return {k: np.ravel(np.asarray(v, dtype=float)) for k, v in ref.items()}


@pytest.mark.parametrize("case", list(CASES))
def test_crank_train_parameter_vector_of_fmu_and_numpy_is_the_assembled_one(fmu, fe_reference, case):
    names, prepare, _ = fmu
    p = ct.CrankTrainParams(**CASES[case])
    got_fmu = np.array(prepare(fmu_values(p, names))[0]).ravel()
    got_np = ct.param_vector(p)
    assert got_fmu.shape == got_np.shape == (ct.NP,)
    ref = reference_vector(p, fe_reference)
    for name in [*ct._PSCALARS, *(n for n, _ in ct._PARRAYS)]:
        i = ct.param_index(name)
        n = 1 if name in ct._PSCALARS else dict(ct._PARRAYS)[name]
        # the body's eigenvalue bounds: a dense eigen-solve here, a generalised one there
        tol = (1e-9 if name == "body_mu" else 1e-12) * max(np.abs(ref[name]).max(), 1e-300)
        np.testing.assert_allclose(got_np[i:i + n], ref[name], rtol=0, atol=tol, err_msg=name)
    # the two backends of the one formula agree to the bit
    assert got_fmu.tobytes() == got_np.tobytes()


@pytest.mark.parametrize("case", list(CASES))
def test_crank_train_fmu_torsion_matrices_are_the_assembled_chain(fmu, fe_reference, case):
    """The FMU's torsional M, K (motor rotor held, N_MODES mode DOFs, inert when lumped)
    against the chain assembled here: lumped, the closed-form spring chain; fe, the
    reduced shaft's M, K with the hubs, coupling and throws' effective inertia added."""
    names, prepare, _ = fmu
    p = ct.CrankTrainParams(**CASES[case])
    res = prepare(fmu_values(p, names))
    M, K = np.array(res[1]), np.array(res[2])
    n, nb = 1 + ct.N_SHAFT + ct.N_MODES, ct.N_SHAFT
    Mr, Kr = np.zeros((n, n)), np.zeros((n, n))
    Mr[0, 0] = p.J_hub_motor
    if p.shaft_model == "fe":
        ts = fe_reference[0]
        Mr[1:, 1:], Kr[1:, 1:] = ts.M, ts.K
    else:
        Mr[1:1 + nb, 1:1 + nb] = np.diag([0.0, *p.J_throw])
        Kr[1:1 + nb, 1:1 + nb] = chain([p.k_crank_input, *p.k_crank])
        Mr[1 + nb:, 1 + nb:] = np.eye(ct.N_MODES)
    Mr[1, 1] += p.J_hub_crank
    for i in range(ct.N_THROWS):
        Mr[2 + i, 2 + i] += p.m_rot[i] * p.r ** 2 + p.m_rec[i] * mean_xp2(p.r, p.l)
    Kr[:2, :2] += p.k_coupling * np.array([[1.0, -1.0], [-1.0, 1.0]])
    Kr[0, 0] += p.k_motor_shaft
    np.testing.assert_allclose(M, Mr, rtol=0, atol=1e-12 * np.abs(Mr).max())
    np.testing.assert_allclose(K, Kr, rtol=0, atol=1e-9 * np.abs(Kr).max())   # the reduction's K_bm ≈ 0
    # numpy's torsional_matrices: the same chain (without the inert modes when lumped; its
    # mean of x'² is np.mean's, the FMU's a sum in order)
    Mn, Kn = ct.torsional_matrices(p)
    keep = np.ix_(np.arange(len(Mn)), np.arange(len(Mn)))
    np.testing.assert_allclose(Mn, M[keep], rtol=1e-14, atol=0)
    np.testing.assert_array_equal(Kn, K[keep])


def test_crank_train_two_inertia_chain_closed_form(fmu):
    """hub_m and the crank side (hub_c, throws) rigidly tied: one torsional mode of the
    2-inertia chain on k_coupling, held by k_motor_shaft: ω² from its 2 × 2 closed form."""
    names, prepare, _ = fmu
    stiff = 1e12
    p = replace(ct.CrankTrainParams(), m_rec=(0.0,) * 4, m_rot=(0.0,) * 4, k_crank_input=stiff, k_crank=(stiff,) * 3)
    res = prepare(fmu_values(p, names))
    M, K = np.array(res[1]), np.array(res[2])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    J1, J2, k1, k2 = p.J_hub_motor, p.J_hub_crank + sum(p.J_throw), p.k_motor_shaft, p.k_coupling
    # det([[k1 + k2 − J1 ω², −k2], [−k2, k2 − J2 ω²]]) = 0
    a, b, c = J1 * J2, -(J1 * k2 + J2 * (k1 + k2)), k1 * k2
    lo, hi = sorted(np.roots([a, b, c]).real)
    modes = w2[w2 > 1.0]                                  # the lumped modes' inert 0s aside
    assert modes[0] == pytest.approx(lo, rel=1e-5) and modes[1] == pytest.approx(hi, rel=1e-5)


def test_crank_train_fmu_body_bound_is_the_assembled_one(fmu):
    """The FMU's terms of the FE body's substep bound on the films of u (cross-coupled K, C)
    against the bound written out here: S_K = D^½·F·D^½ with D the journals' ‖K_j‖₂ +
    K_rub (journal 5 on bearing 4), k0 = μ_K + ω²μ_c, c0 = β·μ_K + |ω|·μ_G, and S_C of the
    rub alone (the implicit–explicit substep's); numpy's backend of the same formula gives
    the same numbers."""
    names, prepare, body_fn = fmu
    p = ct.CrankTrainParams(**FE, c_crank=(30.0, 45.0, 30.0))
    pv = np.array(prepare(fmu_values(p, names))[0]).ravel()
    u = np.zeros(ct.NU)
    for j in range(ct.N_JOURNALS):
        b = 6 + 10 * j
        u[b:b + 10] = [-500.0, 1200.0, 2e9 * (1 + j), 1e8, -1e8, 3e9, 2e5, 1e3, -1e3, 3e5 * (1 + j)]
    u[ct._U_FRAME + 1] = 150.0
    S_K, S_C, k0, c0, S_C0 = (np.array(v) for v in body_fn(pv, u))
    par = ct._unpack(pv)
    F = np.reshape(par["body_flex"], (10, 10))
    mu = par["body_mu"]
    kj = [np.linalg.norm(np.reshape(u[6 + 10 * min(j, 3) + 2:6 + 10 * min(j, 3) + 6], (2, 2)), 2) + p.K_rub
          for j in range(5)]
    cj = [np.linalg.norm(np.reshape(u[6 + 10 * min(j, 3) + 6:6 + 10 * min(j, 3) + 10], (2, 2)), 2) + p.C_rub
          for j in range(5)]
    dk, dc = np.sqrt(np.repeat(kj, 2)), np.sqrt(np.repeat(cj, 2))
    np.testing.assert_allclose(S_K, dk[:, None] * F * dk[None, :], rtol=1e-12)
    np.testing.assert_allclose(S_C, dc[:, None] * F * dc[None, :], rtol=1e-12)
    np.testing.assert_allclose(S_C0, p.C_rub * F, rtol=1e-12)
    beta = (p.c_crank_input + sum(p.c_crank)) / (p.k_crank_input + sum(p.k_crank))
    assert k0.item() == pytest.approx(mu[0] + 150.0 ** 2 * mu[1], rel=1e-14)
    assert c0.item() == pytest.approx(beta * mu[0] + 150.0 * mu[2], rel=1e-14)
    nK, nC, nk0, nc0 = ct.body_bound_terms(par, u)
    np.testing.assert_allclose(np.reshape(nK, (10, 10)), S_K, rtol=1e-14)
    np.testing.assert_allclose(np.reshape(nC, (10, 10)), S_C, rtol=1e-14)
