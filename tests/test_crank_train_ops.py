"""The crank train's parameter vector, torsional chain and FE lateral state matrices as the
native CrankTrain FMU evaluates them (its CasADi functions, the FMU parameters as
symbols) and as numpy does: one ops-generic formula each in
cosimshaft.physics.crank_train.matrices, so both backends are checked against references
assembled here independently — the closed forms of the lumped chain (a spring chain's
stiffness DᵀkD, the pin's Hertz stiffness, x'(θ) of the slider crank written out), the
Craig–Bampton-reduced FE shaft (M_bb − M_bm·M_mb, a Cholesky-based LDLᵀ) and the numpy
stepper's own |λ|max of the lateral block (CrankTrain._fe_bending_lambda)."""
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cosimshaft.fmubuild.native import load_definition
from cosimshaft.physics import craig_bampton as cb
from cosimshaft.physics import crank_train as ct
from cosimshaft.physics import pin_contact as pc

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
    return m.param_names(), fns["CrankTrain_pvec"], fns["CrankTrain_lateral"]


def fmu_values(p: ct.CrankTrainParams, names) -> np.ndarray:
    """The FMU parameter vector P of p (Strings as their index among the choices)."""
    choices = {"journal_support": ct.JOURNAL_SUPPORTS, "shaft_model": ct.SHAFT_MODELS}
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
    lat, G = cb.lateral_interface(n_modes=ct.N_BMODES)
    return ts, lat, G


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
        ts, lat, G = fe_reference
        beta = (p.c_crank_input + sum(p.c_crank)) / (p.k_crank_input + sum(p.k_crank))
        M, K = ts.M, 0.5 * (ts.K + ts.K.T)
        ref.update(shaft_S=M[:nb, :nb] - M[:nb, nb:] @ M[nb:, :nb], shaft_Mbm=M[:nb, nb:], shaft_K=K[:nb, :nb],
                   shaft_C=beta * K[:nb, :nb], shaft_w2=np.diag(K)[nb:], shaft_cm=beta * np.diag(K)[nb:])
        M, K = lat.M, 0.5 * (lat.K + lat.K.T)
        Lc = np.linalg.cholesky(M[:nl, :nl] - M[:nl, nl:] @ M[nl:, :nl])
        ref.update(journal_on=np.ones(5), bend_L=Lc / np.diag(Lc), bend_D=np.diag(Lc) ** 2, bend_Mbm=M[:nl, nl:],
                   bend_K=K[:nl, :nl], bend_beta=[beta], bend_w2=np.diag(K)[nl:], bend_cm=beta * np.diag(K)[nl:],
                   bend_G=G)
    else:
        G = np.zeros((ct.N_BEND, 8))
        G[:8] = np.eye(8)
        ref.update(shaft_S=np.diag([0.0, *p.J_throw]), shaft_Mbm=np.zeros((nb, ct.N_MODES)),
                   shaft_K=chain([p.k_crank_input, *p.k_crank]), shaft_C=chain([p.c_crank_input, *p.c_crank]),
                   shaft_w2=np.zeros(ct.N_MODES), shaft_cm=np.zeros(ct.N_MODES), journal_on=[1, 1, 1, 1, 0],
                   bend_L=np.eye(nl), bend_D=np.repeat([*p.m_journal, 1.0], 2), bend_Mbm=np.zeros((nl, ct.N_BMODES)),
                   bend_K=np.zeros((nl, nl)), bend_beta=[0.0], bend_w2=np.zeros(ct.N_BMODES),
                   bend_cm=np.zeros(ct.N_BMODES), bend_G=G)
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
        tol = 1e-12 * max(np.abs(ref[name]).max(), 1e-300)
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


def test_crank_train_fmu_lateral_state_matrices_carry_the_stepper_bound(fmu):
    """The FMU's FE lateral state matrices (films of u, with and without the rub) have the
    spectral radius the numpy stepper computes with its own assembly."""
    names, prepare, lateral = fmu
    p = ct.CrankTrainParams(**FE, c_crank=(30.0, 45.0, 30.0))
    pv = np.array(prepare(fmu_values(p, names))[0]).ravel()
    u = np.zeros(ct.NU)
    for j in range(ct.N_JOURNALS):
        b = 6 + 10 * j
        u[b:b + 10] = [-500.0, 1200.0, 2e9 * (1 + j), 1e8, -1e8, 3e9, 2e5, 1e3, -1e3, 3e5 * (1 + j)]
    S = [np.array(s) for s in lateral(pv, u)]
    lam = max(float(np.max(np.abs(np.linalg.eigvals(s)))) for s in S)
    assert lam == pytest.approx(ct.CrankTrain(p)._fe_bending_lambda(u), rel=1e-9)
    # numpy's backend of the same formula
    beta = pv[ct.param_index("bend_beta")]
    for s, sn in zip(S, ct.lateral_state_matrices(beta, p.K_rub, p.C_rub, u)):
        np.testing.assert_allclose(sn, s, rtol=0, atol=1e-12 * np.abs(s).max())
