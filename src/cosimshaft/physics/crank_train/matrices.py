"""The linear blocks of the crank train as numbers: the shaft block (hub_c, throws, modes,
:func:`shaft_matrices`), the journals' lateral block (:func:`bending_matrices`), both from
the lumped chain or the Craig–Bampton-reduced FE crankshaft; the linear torsional chain
(:func:`torsional_matrices`) and the parameter vector that carries them into the stepper
(:func:`param_vector`)."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .. import pin_contact as pc
from .. import slider_crank as sc
from .layout import (_PARRAYS, _PSCALARS, N_BEND, N_BMODES, N_FE_JOURNALS, N_JOURNALS, N_LAT, N_MODES,
                     N_SHAFT, N_THROWS)
from .params import SHAFT_MODELS

if TYPE_CHECKING:
    from .params import CrankTrainParams

# ---- the reduced FE crankshaft ------------------------------------------------------------
_FE = {}


def fe_shaft():
    """The reduced FE crankshaft of the default geometry (torsional interface with
    N_MODES fixed-interface modes), built once per process."""
    if "ts" not in _FE:
        from .. import craig_bampton
        _FE["ts"] = craig_bampton.torsional_interface(n_modes=N_MODES)
    return _FE["ts"]


def fe_lateral():
    """(reduced shaft, pin-load matrix G) of the default FE crankshaft's bending
    (:func:`cosimshaft.physics.craig_bampton.lateral_interface`, N_BMODES modes), built once."""
    if "lat" not in _FE:
        from .. import craig_bampton
        _FE["lat"] = craig_bampton.lateral_interface(n_modes=N_BMODES)
    return _FE["lat"]


def _reduced_block(reduced, nb: int, n_modes: int, what: str = ""):
    """The parts of a Craig–Bampton-reduced shaft (``M``, ``K`` over nb boundary DOFs, then
    n_modes fixed-interface modes) the stepper takes, after checking what it relies on:
    mass-normalised modes and no boundary–mode stiffness coupling (``what`` names the
    modes in the message). Returns (M_bb, M_bm, K_bb symmetrised, modal stiffness ω_m²)."""
    M, K = reduced.M, reduced.K
    Mbm = M[:nb, nb:]
    if not np.allclose(M[nb:, nb:], np.eye(n_modes), atol=1e-9):
        raise ValueError(f"reduced shaft: {what}fixed-interface modes are not mass-normalised")
    if np.abs(K[:nb, nb:]).max() > 1e-9 * np.abs(K).max():     # Craig–Bampton: K_bm = 0
        raise ValueError("reduced shaft: boundary-mode stiffness coupling is not zero")
    Kb = 0.5 * (K[:nb, :nb] + K[:nb, :nb].T)
    w2 = np.diag(K)[nb:].copy()
    return M[:nb, :nb], Mbm, Kb, w2


def _fe_damping_ratio(p: CrankTrainParams) -> float:
    """β of the FE shaft's stiffness-proportional damping C = β·K: the lumped chain's
    damping over its stiffness, (c_crank_input + Σc_crank)/(k_crank_input + Σk_crank)."""
    return (p.c_crank_input + sum(p.c_crank)) / (p.k_crank_input + sum(p.k_crank))


def _bad_shaft_model(p: CrankTrainParams) -> ValueError:
    return ValueError(f"shaft_model = {p.shaft_model!r}: allowed: {', '.join(SHAFT_MODELS)}")


# ---- the shaft block (hub_c, throws, modes) -------------------------------------------------
def shaft_matrices(p: CrankTrainParams) -> dict:
    """The shaft block as the stepper takes it (numpy), over q_b = (hub_c, throws) and η:

    ``S`` = M_bb − M_bm·M_mb (5×5, without J_hub_crank), ``Mbm`` (5×N_MODES), ``K``, ``C``
    (5×5, boundary part), ``w2``, ``cm`` (N_MODES: modal stiffness ω_m² and damping; the
    modes are mass-normalised, K and C have no boundary–mode coupling)."""
    nb = N_SHAFT
    out = {"Mbm": np.zeros((nb, N_MODES)), "w2": np.zeros(N_MODES), "cm": np.zeros(N_MODES)}
    if p.shaft_model == "fe":
        Mbb, Mbm, Kb, w2 = _reduced_block(fe_shaft(), nb, N_MODES)
        beta = _fe_damping_ratio(p)
        out.update(S=Mbb - Mbm @ Mbm.T, Mbm=Mbm.copy(), K=Kb, C=beta * Kb, w2=w2, cm=beta * w2)
    elif p.shaft_model == "lumped":
        S = np.diag([0.0, *p.J_throw])
        K, C = np.zeros((nb, nb)), np.zeros((nb, nb))
        for i, (k, c) in enumerate(zip([p.k_crank_input, *p.k_crank], [p.c_crank_input, *p.c_crank])):
            K[i:i + 2, i:i + 2] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
            C[i:i + 2, i:i + 2] += c * np.array([[1.0, -1.0], [-1.0, 1.0]])
        out.update(S=S, K=K, C=C)
    else:
        raise _bad_shaft_model(p)
    return out


# ---- the journals' lateral block (journals' x, y and bending modes) ------------------------
def _ldl(A):
    """Unit lower-triangular L and diagonal D with A = L·diag(D)·Lᵀ (A symmetric positive
    definite, no pivoting); a diagonal A gives L = I, D = diag(A) exactly."""
    n = len(A)
    L, D = np.eye(n), np.zeros(n)
    for j in range(n):
        D[j] = A[j, j] - np.dot(L[j, :j] ** 2, D[:j])
        if not D[j] > 0:
            raise ValueError("reduced shaft: bending mass matrix is not positive definite")
        for i in range(j + 1, n):
            L[i, j] = (A[i, j] - np.dot(L[i, :j] * L[j, :j], D[:j])) / D[j]
    return L, D


def bending_matrices(p: CrankTrainParams) -> dict:
    """The journals' lateral block as the stepper takes it (numpy), over the lateral DOFs
    q_b = (x_1, y_1, …, x_5, y_5) of the journals (bearing frame, m) and ζ (N_BMODES):

    ``L``, ``D``: LDLᵀ factors of A = M_bb − M_bm·M_mb (N_LAT²); ``Mbm``; ``K``, ``C`` (the
    shaft's boundary stiffness and damping C = β·K, ``beta``: the stepper forms K·(q + β·q̇));
    ``w2``, ``cm`` (modal stiffness, damping);
    ``G`` (N_BEND × 8): generalised forces of the pin forces (pin_1 x, y, pin_2 x, …);
    ``on`` (N_FE_JOURNALS): 1 where a journal exists.

    lumped: journal j carries m_journal_j and throw j's force only (G = I on its rows), the
    5th journal is absent; everything else zero — the stepper's arithmetic then reduces
    exactly to m·q̈ = R_j + F_film + F_rub − m·g·ŷ."""
    out = {"Mbm": np.zeros((N_LAT, N_BMODES)), "w2": np.zeros(N_BMODES), "cm": np.zeros(N_BMODES),
           "K": np.zeros((N_LAT, N_LAT)), "C": np.zeros((N_LAT, N_LAT)), "beta": 0.0,
           "G": np.zeros((N_BEND, 2 * N_THROWS))}
    if p.shaft_model == "fe":
        lateral, G = fe_lateral()
        Mbb, Mbm, Kb, w2 = _reduced_block(lateral, N_LAT, N_BMODES, "bending ")
        beta = _fe_damping_ratio(p)
        L, D = _ldl(Mbb - Mbm @ Mbm.T)
        out.update(L=L, D=D, Mbm=Mbm.copy(), K=Kb, C=beta * Kb, beta=beta, w2=w2, cm=beta * w2, G=G.copy(),
                   on=np.ones(N_FE_JOURNALS))
    elif p.shaft_model == "lumped":
        m = [*p.m_journal, 1.0]                      # the absent 5th journal: any mass, held
        out.update(L=np.eye(N_LAT), D=np.repeat(np.asarray(m, float), 2),
                   on=np.array([1.0] * N_JOURNALS + [0.0]))
        out["G"][:2 * N_THROWS, :] = np.eye(2 * N_THROWS)
    else:
        raise _bad_shaft_model(p)
    return out


# ---- the linear torsional chain --------------------------------------------------------------
def torsional_matrices(p: CrankTrainParams, motor_inertia: float | None = None):
    """Linear M, K of the torsional chain (throws at mean effective inertia).

    DOFs: hub_m, hub_c, throw 1…4 and, with ``shaft_model = "fe"``, the reduced shaft's
    modes 1…N_MODES. ``motor_inertia`` None: motor rotor fixed (prescribed speed);
    otherwise the rotor is a free first DOF of that inertia. The mean of m_rec·x'² over
    a revolution is used.
    """
    th = np.linspace(0.0, 2 * np.pi, 721)[:-1]
    sm = shaft_matrices(p)
    ns, nm = N_SHAFT, (N_MODES if p.shaft_model == "fe" else 0)
    n = 1 + ns + nm
    M, K = np.zeros((n, n)), np.zeros((n, n))
    M[0, 0] = p.J_hub_motor
    Mb = sm["S"] + sm["Mbm"] @ sm["Mbm"].T
    Mb[0, 0] += p.J_hub_crank
    xp = sc.dx_dtheta(th, p.r, p.l)
    for i in range(N_THROWS):
        Mb[1 + i, 1 + i] += p.m_rot[i] * p.r ** 2 + p.m_rec[i] * float(np.mean(xp ** 2))
    M[1:1 + ns, 1:1 + ns] = Mb
    K[1:1 + ns, 1:1 + ns] = sm["K"]
    if nm:
        M[1:1 + ns, 1 + ns:] = sm["Mbm"]
        M[1 + ns:, 1:1 + ns] = sm["Mbm"].T
        M[1 + ns:, 1 + ns:] = np.eye(nm)
        K[1 + ns:, 1 + ns:] = np.diag(sm["w2"])
    K[0:2, 0:2] += p.k_coupling * np.array([[1, -1], [-1, 1]])
    if motor_inertia is None:
        K[0, 0] += p.k_motor_shaft      # rotor held by the prescribed motion
        return M, K
    Mf, Kf = np.zeros((n + 1, n + 1)), np.zeros((n + 1, n + 1))
    Mf[0, 0] = motor_inertia
    Mf[1:, 1:], Kf[1:, 1:] = M, K
    Kf[0:2, 0:2] += p.k_motor_shaft * np.array([[1, -1], [-1, 1]])
    return Mf, Kf


# ---- the parameter vector the generated code takes at run time ------------------------------
def param_vector(p: CrankTrainParams) -> np.ndarray:
    """Pack the parameters into the vector the stepper takes (angles in rad; layout
    :data:`~.layout._PSCALARS`, :data:`~.layout._PARRAYS`)."""
    E_eff = pc.effective_modulus(p.E_pin, p.nu_pin, p.E_bush, p.nu_bush)
    vals = {n: getattr(p, n) for n in _PSCALARS if hasattr(p, n)}
    vals["E_eff"] = E_eff
    vals["film"] = 1.0 if p.journal_support == "film" else 0.0
    out = [float(vals[n]) for n in _PSCALARS]
    sm = shaft_matrices(p)
    arr = {
        "m_rec": p.m_rec, "m_rot": p.m_rot,
        "crank_phase": [math.radians(v) for v in p.crank_phase_deg],
        "cyl_angle": [math.radians(v) for v in p.cylinder_angle_deg],
        "c_abs": p.c_abs, "m_journal": p.m_journal,
        "c_bearing": p.c_bearing, "clearance": p.clearance,
        "model": [pc.MODEL_CODE[m] for m in p.contact_model], "restitution": p.restitution,
        "m_small_end": p.m_small_end,
        "K_ln": [pc.ln_stiffness(p.R_pin, c, E_eff) if c > 0 else 0.0 for c in p.clearance],
        "shaft_S": sm["S"].ravel(), "shaft_Mbm": sm["Mbm"].ravel(), "shaft_K": sm["K"].ravel(),
        "shaft_C": sm["C"].ravel(), "shaft_w2": sm["w2"], "shaft_cm": sm["cm"],
    }
    bm = bending_matrices(p)
    arr.update({"journal_on": bm["on"], "bend_L": bm["L"].ravel(), "bend_D": bm["D"],
                "bend_Mbm": bm["Mbm"].ravel(), "bend_K": bm["K"].ravel(), "bend_beta": [bm["beta"]],
                "bend_w2": bm["w2"], "bend_cm": bm["cm"], "bend_G": bm["G"].ravel()})
    for name, n in _PARRAYS:
        out += [float(v) for v in arr[name]]
    return np.array(out)
