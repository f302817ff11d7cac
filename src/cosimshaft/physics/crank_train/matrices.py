"""The linear blocks of the crank train: the shaft block (hub_c, throws, modes,
:func:`shaft_block`) and the journals' lateral block (:func:`bending_block`), both from the
lumped chain or the Craig–Bampton-reduced FE crankshaft; the linear torsional chain
(:func:`torsional_chain_matrices`); the parameter vector that carries the blocks into the
stepper (:func:`param_entries`); the FE lateral block's state matrices
(:func:`lateral_state_matrices`).

Each formula is written once, ops-generic: ``ops`` is :data:`NUMPY_OPS` (floats and numpy
arrays; the numpy entry points :func:`shaft_matrices`, :func:`bending_matrices`,
:func:`torsional_matrices`, :func:`param_vector` take a :class:`CrankTrainParams`) or
:data:`CASADI_OPS` (CasADi MX: the native CrankTrain FMU, its parameters as symbols). The
shaft-model selector ``fe`` is a bool (only the selected model is formed) or a CasADi
condition (both are formed and selected entry by entry)."""
from __future__ import annotations

import math
from types import SimpleNamespace
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .. import pin_contact as pc
from .. import slider_crank as sc
from .layout import (_PARRAYS, _PSCALARS, BEARING_PORTS, N_BEND, N_BMODES, N_FE_JOURNALS, N_JOURNALS, N_LAT,
                     N_MODES, N_SHAFT, N_THROWS)
from .params import MATH_OPS, SHAFT_MODELS

if TYPE_CHECKING:
    from .params import CrankTrainParams

# ---- the math backends -------------------------------------------------------------------
def _ca_column(v):
    return v if isinstance(v, (ca.MX, ca.DM)) else ca.vertcat(*v)


#: numpy backend of the ops-generic formulas: :data:`~.params.MATH_OPS` for the scalars,
#: numpy for the matrices; ``matrix(v, n, m)`` an n × m matrix of the row-major entries v,
#: ``mean(f, xs)`` the mean of f(xs, np) (f vectorised: np.mean)
NUMPY_OPS = SimpleNamespace(
    **vars(MATH_OPS), zeros=lambda n, m: np.zeros((n, m)), eye=np.eye, const=np.asarray,
    diag=lambda v: np.diag(np.asarray(v, dtype=float)), matrix=lambda v, n, m: np.array(v, dtype=float).reshape(n, m),
    mtimes=np.matmul, block=np.block, mean=lambda f, xs: float(np.mean(f(np.asarray(xs), np))))

#: CasADi backend (MX) of the ops-generic formulas, the scalars' functions as
#: :data:`~.params.MATH_OPS` names them; ``mean(f, xs)`` sums f(x, casadi) in order
CASADI_OPS = SimpleNamespace(
    sin=ca.sin, cos=ca.cos, sqrt=ca.sqrt, asin=ca.asin, exp=ca.exp, fmax=ca.fmax, fabs=ca.fabs, fmod=ca.fmod,
    if_else=ca.if_else, logic_and=ca.logic_and, logic_not=ca.logic_not, solve=ca.solve,
    vector=lambda v: ca.vertcat(*v), zeros=ca.MX.zeros, eye=ca.MX.eye, const=ca.DM,
    diag=lambda v: ca.diag(_ca_column(v)), matrix=lambda v, n, m: ca.reshape(_ca_column(v), m, n).T,
    mtimes=ca.mtimes, block=lambda rows: ca.vertcat(*[ca.horzcat(*row) for row in rows]),
    mean=lambda f, xs: sum(f(float(x), ca) for x in xs) / len(xs))


def _select(fe, fe_part, lumped_part, ops) -> dict:
    """``fe_part()`` if fe else ``lumped_part()`` (dicts of entry lists): a bool forms only
    the selected part, a CasADi condition both, selected entry by entry."""
    if isinstance(fe, (bool, np.bool_)):
        return (fe_part if fe else lumped_part)()
    a, b = fe_part(), lumped_part()
    assert a.keys() == b.keys() and all(len(a[k]) == len(b[k]) for k in a)
    return {k: [ops.if_else(fe, x, y) for x, y in zip(a[k], b[k])] for k in a}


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


def _fe_damping_ratio(p) -> float:
    """β of the FE shaft's stiffness-proportional damping C = β·K: the lumped chain's
    damping over its stiffness, (c_crank_input + Σc_crank)/(k_crank_input + Σk_crank)."""
    return (p.c_crank_input + sum(p.c_crank)) / (p.k_crank_input + sum(p.k_crank))


def _bad_shaft_model(p: CrankTrainParams) -> ValueError:
    return ValueError(f"shaft_model = {p.shaft_model!r}: allowed: {', '.join(SHAFT_MODELS)}")


def _fe_selected(p: CrankTrainParams) -> bool:
    """shaft_model of the numpy parameters is fe (ValueError for an unknown model)."""
    if p.shaft_model not in SHAFT_MODELS:
        raise _bad_shaft_model(p)
    return p.shaft_model == "fe"


# ---- the shaft block (hub_c, throws, modes) -------------------------------------------------
def _sections(values) -> list:
    """Σ k·[[1, −1], [−1, 1]] over the consecutive sections k of a chain (N_SHAFT DOFs),
    row-major entries."""
    n = N_SHAFT
    M = [[0.0] * n for _ in range(n)]
    for i, k in enumerate(values):
        M[i][i] = M[i][i] + k
        M[i][i + 1] = M[i][i + 1] - k
        M[i + 1][i] = M[i + 1][i] - k
        M[i + 1][i + 1] = M[i + 1][i + 1] + k
    return [e for row in M for e in row]


def _shaft_lumped(p) -> dict:
    nb = N_SHAFT
    S = [0.0] * nb ** 2
    for i, J in enumerate(p.J_throw):
        S[(i + 1) * (nb + 1)] = J
    return {"S": S, "Mbm": [0.0] * (nb * N_MODES), "K": _sections([p.k_crank_input, *p.k_crank]),
            "C": _sections([p.c_crank_input, *p.c_crank]), "w2": [0.0] * N_MODES, "cm": [0.0] * N_MODES}


def _shaft_fe(p, beta) -> dict:
    Mbb, Mbm, Kb, w2 = _reduced_block(fe_shaft(), N_SHAFT, N_MODES)
    K = Kb.ravel()
    return {"S": (Mbb - Mbm @ Mbm.T).ravel(), "Mbm": Mbm.ravel(), "K": K, "C": [beta * k for k in K],
            "w2": w2, "cm": [beta * w for w in w2]}


def shaft_block(p, fe, ops=NUMPY_OPS) -> dict:
    """The shaft block as the stepper takes it, over q_b = (hub_c, throws) and η, as lists
    of entries (matrices row-major): ``S`` = M_bb − M_bm·M_mb (5×5, without J_hub_crank),
    ``Mbm`` (5×N_MODES), ``K``, ``C`` (5×5, boundary part), ``w2``, ``cm`` (N_MODES: modal
    stiffness ω_m² and damping; the modes are mass-normalised, K and C have no
    boundary–mode coupling).

    lumped: S = diag(0, J_throw), K, C the chain's sections (k_crank_input, k_crank, …),
    modes inert; fe: the reduced FE shaft, C = β·K (:func:`_fe_damping_ratio`).
    ``p``: CrankTrainParams' attributes (floats, or CasADi symbols with :data:`CASADI_OPS`)."""
    return _select(fe, lambda: _shaft_fe(p, _fe_damping_ratio(p)), lambda: _shaft_lumped(p), ops)


def shaft_matrices(p: CrankTrainParams) -> dict:
    """:func:`shaft_block` of the parameters as numpy arrays (``S``, ``Mbm``, ``K``, ``C``
    matrices, ``w2``, ``cm`` vectors)."""
    b, nb = shaft_block(p, _fe_selected(p)), N_SHAFT
    mat = NUMPY_OPS.matrix
    return {"S": mat(b["S"], nb, nb), "Mbm": mat(b["Mbm"], nb, N_MODES), "K": mat(b["K"], nb, nb),
            "C": mat(b["C"], nb, nb), "w2": np.array(b["w2"], dtype=float), "cm": np.array(b["cm"], dtype=float)}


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


def _lumped_G() -> np.ndarray:
    G = np.zeros((N_BEND, 2 * N_THROWS))
    G[:2 * N_THROWS, :] = np.eye(2 * N_THROWS)
    return G.ravel()


def _bending_lumped(p) -> dict:
    # journal j carries m_journal_j; the absent 5th journal: any mass, held
    nl = N_LAT
    return {"L": np.eye(nl).ravel(), "D": [m for m in (*p.m_journal, 1.0) for _ in range(2)],
            "Mbm": [0.0] * (nl * N_BMODES), "K": [0.0] * nl ** 2, "C": [0.0] * nl ** 2, "beta": [0.0],
            "w2": [0.0] * N_BMODES, "cm": [0.0] * N_BMODES, "G": _lumped_G(), "on": [1.0] * N_JOURNALS + [0.0]}


def _bending_fe(p, beta) -> dict:
    lateral, G = fe_lateral()
    Mbb, Mbm, Kb, w2 = _reduced_block(lateral, N_LAT, N_BMODES, "bending ")
    L, D = _ldl(Mbb - Mbm @ Mbm.T)
    K = Kb.ravel()
    return {"L": L.ravel(), "D": D, "Mbm": Mbm.ravel(), "K": K, "C": [beta * k for k in K], "beta": [beta],
            "w2": w2, "cm": [beta * w for w in w2], "G": G.ravel(), "on": np.ones(N_FE_JOURNALS)}


def bending_block(p, fe, ops=NUMPY_OPS) -> dict:
    """The journals' lateral block as the stepper takes it, over the lateral DOFs
    q_b = (x_1, y_1, …, x_5, y_5) of the journals (bearing frame, m) and ζ (N_BMODES), as
    lists of entries (matrices row-major):

    ``L``, ``D``: LDLᵀ factors of A = M_bb − M_bm·M_mb (N_LAT²); ``Mbm``; ``K``, ``C`` (the
    shaft's boundary stiffness and damping C = β·K, ``beta``: [β], the stepper forms
    K·(q + β·q̇)); ``w2``, ``cm`` (modal stiffness, damping);
    ``G`` (N_BEND × 8): generalised forces of the pin forces (pin_1 x, y, pin_2 x, …);
    ``on`` (N_FE_JOURNALS): 1 where a journal exists.

    lumped: journal j carries m_journal_j and throw j's force only (G = I on its rows), the
    5th journal is absent; everything else zero — the stepper's arithmetic then reduces
    exactly to m·q̈ = R_j + F_film + F_rub − m·g·ŷ. ``p``, ``fe``, ``ops``: as
    :func:`shaft_block`."""
    return _select(fe, lambda: _bending_fe(p, _fe_damping_ratio(p)), lambda: _bending_lumped(p), ops)


def bending_matrices(p: CrankTrainParams) -> dict:
    """:func:`bending_block` of the parameters as numpy arrays (``beta`` a float)."""
    b, nl = bending_block(p, _fe_selected(p)), N_LAT
    mat = NUMPY_OPS.matrix
    return {"L": mat(b["L"], nl, nl), "D": np.array(b["D"], dtype=float), "Mbm": mat(b["Mbm"], nl, N_BMODES),
            "K": mat(b["K"], nl, nl), "C": mat(b["C"], nl, nl), "beta": b["beta"][0],
            "w2": np.array(b["w2"], dtype=float), "cm": np.array(b["cm"], dtype=float),
            "G": mat(b["G"], N_BEND, 2 * N_THROWS), "on": np.array(b["on"], dtype=float)}


def lateral_state_matrices(beta, K_rub, C_rub, u, ops=NUMPY_OPS) -> list:
    """The FE shaft's lateral block (journals + bending modes, shaft damping β·K) as
    first-order state matrices (2·N_BEND)² on the films of u (journal 5 on bearing 4's
    K, C): without and with the rub contact (K_rub, C_rub) engaged on every journal. Their
    spectral radius bounds the RK4 substep (:meth:`CrankTrain._fe_bending_lambda`)."""
    lateral, _ = fe_lateral()
    _, _, Kb, w2 = _reduced_block(lateral, N_LAT, N_BMODES, "bending ")
    nb, nl, nbend = len(BEARING_PORTS), N_LAT, N_BEND
    Minv = ops.const(np.linalg.inv(lateral.M))
    K, C = ops.zeros(nbend, nbend), ops.zeros(nbend, nbend)
    K[:nl, :nl] = ops.const(Kb)
    C[:nl, :nl] = beta * ops.const(Kb)
    K[nl:, nl:] = ops.const(np.diag(w2))
    C[nl:, nl:] = ops.diag(beta * ops.const(w2))
    for j in range(N_FE_JOURNALS):
        b0 = 2 + N_THROWS + nb * min(j, N_JOURNALS - 1)
        s = slice(2 * j, 2 * j + 2)
        K[s, s] = K[s, s] + ops.matrix(u[b0 + 2:b0 + 6], 2, 2)
        C[s, s] = C[s, s] + ops.matrix(u[b0 + 6:b0 + 10], 2, 2)
    out = []
    for k_add, c_add in ((0.0, 0.0), (K_rub, C_rub)):
        Kr = K + ops.diag([k_add] * nl + [0.0] * (nbend - nl))
        Cr = C + ops.diag([c_add] * nl + [0.0] * (nbend - nl))
        out.append(ops.block([[ops.zeros(nbend, nbend), ops.eye(nbend)],
                              [-ops.mtimes(Minv, Kr), -ops.mtimes(Minv, Cr)]]))
    return out


# ---- the linear torsional chain --------------------------------------------------------------
def torsional_chain_matrices(p, shaft: dict, n_modes: int, rotor_held: bool = True, ops=NUMPY_OPS):
    """Linear M, K of the torsional chain (throws at mean effective inertia: the mean of
    m_rec·x'² over a revolution) over hub_m, hub_c, throw 1…4 and n_modes (0 or N_MODES)
    modes of the shaft block ``shaft`` (:func:`shaft_block`'s ``S``, ``Mbm``, ``K``,
    ``w2``; lumped with N_MODES: the mode block M = I, K = 0). ``rotor_held``: hub_m is
    held to the prescribed motor rotor by k_motor_shaft (else it ends free there).
    ``p``: CrankTrainParams' attributes (floats, or CasADi symbols with :data:`CASADI_OPS`)."""
    assert n_modes in (0, N_MODES)
    ns = N_SHAFT
    S, Mbm, Ks = ops.matrix(shaft["S"], ns, ns), ops.matrix(shaft["Mbm"], ns, N_MODES), ops.matrix(shaft["K"], ns, ns)
    th = np.linspace(0.0, 2 * np.pi, 721)[:-1]
    mean_xp2 = ops.mean(lambda t, m: sc.dx_dtheta(t, p.r, p.l, ops=m) ** 2, th)
    Mb = S + ops.mtimes(Mbm, Mbm.T)
    Mb = Mb + ops.diag([p.J_hub_crank] + [p.m_rot[i] * p.r ** 2 + p.m_rec[i] * mean_xp2 for i in range(N_THROWS)])
    n = 1 + ns + n_modes
    M, K = ops.zeros(n, n), ops.zeros(n, n)
    M[0, 0] = p.J_hub_motor
    M[1:1 + ns, 1:1 + ns] = Mb
    K[1:1 + ns, 1:1 + ns] = Ks
    if n_modes:
        M[1:1 + ns, 1 + ns:] = Mbm
        M[1 + ns:, 1:1 + ns] = Mbm.T
        M[1 + ns:, 1 + ns:] = ops.eye(n_modes)
        K[1 + ns:, 1 + ns:] = ops.diag(shaft["w2"])
    kc = p.k_coupling
    K[0, 0] = K[0, 0] + kc + p.k_motor_shaft if rotor_held else K[0, 0] + kc
    K[0, 1] = K[0, 1] - kc
    K[1, 0] = K[1, 0] - kc
    K[1, 1] = K[1, 1] + kc
    return M, K


def torsional_matrices(p: CrankTrainParams, motor_inertia: float | None = None):
    """Linear M, K of the torsional chain (numpy, :func:`torsional_chain_matrices`).

    DOFs: hub_m, hub_c, throw 1…4 and, with ``shaft_model = "fe"``, the reduced shaft's
    modes 1…N_MODES. ``motor_inertia`` None: motor rotor fixed (prescribed speed);
    otherwise the rotor is a free first DOF of that inertia. The mean of m_rec·x'² over
    a revolution is used.
    """
    fe = _fe_selected(p)
    M, K = torsional_chain_matrices(p, shaft_block(p, fe), N_MODES if fe else 0, rotor_held=motor_inertia is None)
    if motor_inertia is None:
        return M, K
    n = len(M)
    Mf, Kf = np.zeros((n + 1, n + 1)), np.zeros((n + 1, n + 1))
    Mf[0, 0] = motor_inertia
    Mf[1:, 1:], Kf[1:, 1:] = M, K
    Kf[0:2, 0:2] += p.k_motor_shaft * np.array([[1, -1], [-1, 1]])
    return Mf, Kf


# ---- the parameter vector the generated code takes at run time ------------------------------
def _named(shaft: dict, bend: dict) -> dict:
    """The blocks' entries under their parameter-vector names."""
    out = {f"shaft_{k}": shaft[k] for k in ("S", "Mbm", "K", "C", "w2", "cm")}
    out.update({f"bend_{k}": bend[k] for k in ("L", "D", "Mbm", "K", "beta", "w2", "cm", "G")})
    out["journal_on"] = bend["on"]
    return out


def _blocks(p, fe, ops) -> dict:
    """:func:`shaft_block` and :func:`bending_block` (the FE ones of one β) by their
    parameter-vector names."""
    def fe_part():
        beta = _fe_damping_ratio(p)
        return _named(_shaft_fe(p, beta), _bending_fe(p, beta))
    return _select(fe, fe_part, lambda: _named(_shaft_lumped(p), _bending_lumped(p)), ops)


def param_entries(p, fe, film, codes, ops=NUMPY_OPS) -> list:
    """The entries of the vector the stepper takes (angles in rad; layout
    :data:`~.layout._PSCALARS`, :data:`~.layout._PARRAYS`). ``p``: CrankTrainParams'
    attributes (floats, or CasADi symbols with :data:`CASADI_OPS`); ``fe``: shaft_model is
    fe, ``film``: journal_support is film (bools or CasADi conditions); ``codes``: each
    throw's :data:`pin_contact.MODEL_CODE`."""
    E_eff = pc.effective_modulus(p.E_pin, p.nu_pin, p.E_bush, p.nu_bush)
    scal = {n: getattr(p, n) for n in _PSCALARS if hasattr(p, n)}
    scal["E_eff"] = E_eff
    scal["film"] = ops.if_else(film, 1.0, 0.0)
    deg = math.pi / 180.0                    # math.radians(a) is a * (pi / 180)
    arr = {
        "m_rec": p.m_rec, "m_rot": p.m_rot,
        "crank_phase": [v * deg for v in p.crank_phase_deg], "cyl_angle": [v * deg for v in p.cylinder_angle_deg],
        "c_abs": p.c_abs, "m_journal": p.m_journal, "c_bearing": p.c_bearing, "clearance": p.clearance,
        "model": codes, "restitution": p.restitution, "m_small_end": p.m_small_end,
        # ideal joints (clearance 0): 0, the stiffness of any clearance unused
        "K_ln": [ops.if_else(c > 0, pc.ln_stiffness(p.R_pin, ops.if_else(c > 0, c, 1.0), E_eff, ops), 0.0)
                 for c in p.clearance]}
    arr.update(_blocks(p, fe, ops))
    out = [scal[n] for n in _PSCALARS]
    for name, n in _PARRAYS:
        assert len(arr[name]) == n, name
        out += list(arr[name])
    return out


def param_vector(p: CrankTrainParams) -> np.ndarray:
    """Pack the parameters into the vector the stepper takes (:func:`param_entries`)."""
    codes = [pc.MODEL_CODE[m] for m in p.contact_model]
    return np.array([float(v) for v in param_entries(p, _fe_selected(p), p.journal_support == "film", codes)])
