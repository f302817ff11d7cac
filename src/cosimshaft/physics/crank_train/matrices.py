"""The linear blocks of the crank train: the shaft block (hub_c, throws, modes,
:func:`shaft_block`) of the lumped chain, or of the Craig–Bampton-reduced FE crankshaft's
torsion (the linear torsional chain of either, :func:`torsional_chain_matrices`); the
spinning FE body the ``fe`` stepper integrates (:func:`fe_body`) and its substep bound
(:func:`body_bound_terms`); the parameter vector that carries them into the stepper
(:func:`param_entries`).

Each formula is written once, ops-generic: ``ops`` is :data:`NUMPY_OPS` (floats and numpy
arrays; the numpy entry points :func:`shaft_matrices`,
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
from .layout import _PSCALARS, BEARING_PORTS, FE_LAYOUT, N_BODY_MODES, N_MODES
from .params import FE_ONLY_DEFAULT, MATH_OPS, SHAFT_MODELS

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
    if p.shaft_model == "fe" and not p.layout.has_fe:
        raise ValueError(FE_ONLY_DEFAULT)
    return p.shaft_model == "fe"


# ---- the shaft block (hub_c, throws, modes) -------------------------------------------------
def _sections(values) -> list:
    """Σ k·[[1, −1], [−1, 1]] over the consecutive sections k of a chain (one DOF more
    than sections), row-major entries."""
    n = len(values) + 1
    M = [[0.0] * n for _ in range(n)]
    for i, k in enumerate(values):
        M[i][i] = M[i][i] + k
        M[i][i + 1] = M[i][i + 1] - k
        M[i + 1][i] = M[i + 1][i] - k
        M[i + 1][i + 1] = M[i + 1][i + 1] + k
    return [e for row in M for e in row]


def _shaft_lumped(p) -> dict:
    nb = 1 + len(p.J_throw)
    S = [0.0] * nb ** 2
    for i, J in enumerate(p.J_throw):
        S[(i + 1) * (nb + 1)] = J
    return {"S": S, "Mbm": [0.0] * (nb * N_MODES), "K": _sections([p.k_crank_input, *p.k_crank]),
            "C": _sections([p.c_crank_input, *p.c_crank]), "w2": [0.0] * N_MODES, "cm": [0.0] * N_MODES}


def _shaft_fe(p, beta) -> dict:
    Mbb, Mbm, Kb, w2 = _reduced_block(fe_shaft(), FE_LAYOUT.N_SHAFT, N_MODES)
    K = Kb.ravel()
    return {"S": (Mbb - Mbm @ Mbm.T).ravel(), "Mbm": Mbm.ravel(), "K": K, "C": [beta * k for k in K],
            "w2": w2, "cm": [beta * w for w in w2]}


def shaft_block(p, fe, ops=NUMPY_OPS) -> dict:
    """The shaft block as the stepper takes it, over q_b = (hub_c, throws) and η, as lists
    of entries (matrices row-major): ``S`` = M_bb − M_bm·M_mb (N_SHAFT², N_SHAFT = 1 +
    n_throws, without J_hub_crank), ``Mbm`` (N_SHAFT × N_MODES), ``K``, ``C`` (N_SHAFT²,
    boundary part), ``w2``, ``cm`` (N_MODES: modal
    stiffness ω_m² and damping; the modes are mass-normalised, K and C have no
    boundary–mode coupling).

    lumped: S = diag(0, J_throw), K, C the chain's sections (k_crank_input, k_crank, …),
    modes inert; fe: the reduced FE shaft, C = β·K (:func:`_fe_damping_ratio`).
    ``p``: CrankTrainParams' attributes (floats, or CasADi symbols with :data:`CASADI_OPS`).
    A layout without the FE body forms the lumped block (its parameter rules refuse fe)."""
    fe = fe if p.layout.has_fe else False
    return _select(fe, lambda: _shaft_fe(p, _fe_damping_ratio(p)), lambda: _shaft_lumped(p), ops)


def shaft_matrices(p: CrankTrainParams) -> dict:
    """:func:`shaft_block` of the parameters as numpy arrays (``S``, ``Mbm``, ``K``, ``C``
    matrices, ``w2``, ``cm`` vectors)."""
    b, nb = shaft_block(p, _fe_selected(p)), p.layout.N_SHAFT
    mat = NUMPY_OPS.matrix
    return {"S": mat(b["S"], nb, nb), "Mbm": mat(b["Mbm"], nb, N_MODES), "K": mat(b["K"], nb, nb),
            "C": mat(b["C"], nb, nb), "w2": np.array(b["w2"], dtype=float), "cm": np.array(b["cm"], dtype=float)}


# ---- the spinning FE body (journals, pins, modes: replaces the lumped journals) ----------
def fe_body():
    """The spinning FE body of the default geometry
    (:func:`cosimshaft.physics.spinning_body.build`, N_BODY_MODES modes), built once."""
    if "body" not in _FE:
        from .. import spinning_body
        _FE["body"] = spinning_body.build(n_modes=N_BODY_MODES)
    return _FE["body"]


def _body_bound_constants():
    """The body's constants of the substep bound (:func:`body_bound_terms`), numpy, once:
    the journals' flexibility F = (A0⁻¹)_JJ (N_LAT², A0 the body's mass over (θ, q) at
    q = 0, without the hub: the conservative side), μ = (λmax(A0⁻¹K), λmax(A0⁻¹M_c),
    ρ(A0⁻¹(G − Gᵀ)))."""
    if "bound" not in _FE:
        import scipy.linalg as sl
        body = fe_body()
        n = body.n
        A0 = body.mass_matrix(np.zeros(n))
        pad = lambda X: np.block([[np.zeros((1, 1)), np.zeros((1, n))], [np.zeros((n, 1)), X]])
        jn = [1 + body.index(f"journal_{j + 1}.{d}") for j in range(FE_LAYOUT.n_fe_journals) for d in ("ux", "uy")]
        F = np.linalg.inv(A0)[np.ix_(jn, jn)]
        Li = np.linalg.inv(np.linalg.cholesky(A0))
        mu = (float(sl.eigh(pad(body.K), A0, eigvals_only=True).max()),
              float(sl.eigh(pad(body.Mc), A0, eigvals_only=True).max()),
              float(np.abs(np.linalg.eigvals(Li @ pad(body.G - body.G.T) @ Li.T)).max()))
        _FE["bound"] = (0.5 * (F + F.T), mu)
    return _FE["bound"]


def body_fillet_recovery():
    """(sections, R): the journal and pin fillet sections of the FE body's crankshaft
    (:func:`~cosimshaft.physics.fillet_stress.crankshaft_sections`) and the map R
    (3·sections × body coordinates) from the body's elastic coordinates q to each section's
    (T, M_y, M_z) [N·m]: the element forces of the displacement field T·q."""
    if "fillets" not in _FE:
        from .. import fillet_stress
        body = fe_body()
        sections = fillet_stress.crankshaft_sections(body.model)
        _FE["fillets"] = (sections, fillet_stress.recovery_matrix(body.model, sections) @ body.T)
    return _FE["fillets"]


def body_unit_twist() -> np.ndarray:
    """q of the FE body twisted statically by 1 N·m at its frame, reacted equally at the
    four crank pins (tangential forces), journals held — the pre-twist of T_initial."""
    if "twist" not in _FE:
        from .. import spinning_body
        body = fe_body()
        loads = {}
        n = len(body.pin_x0)
        for pin, (x, y) in body.pin_x0.items():
            rad = math.hypot(x, y)
            loads[f"{pin}.ux"], loads[f"{pin}.uy"] = y / (n * rad ** 2), -x / (n * rad ** 2)
        held = [c for c in body.coords if c.startswith("journal_")]
        _FE["twist"] = spinning_body.static_deflection(body, loads, held)
    return _FE["twist"]


def _body_lumped(p) -> dict:
    return {"on": [0.0], "beta": [0.0], "flex": [0.0] * p.layout.N_LAT ** 2, "mu": [0.0] * 3}


def _body_fe(p, beta, film, ops) -> dict:
    # "on": the stepper's variant, 1 on the films, 2 on rigid journals (:func:`~.stepper.variant`)
    F, mu = _body_bound_constants()
    return {"on": [ops.if_else(film, 1.0, 2.0)], "beta": [beta], "flex": F.ravel(), "mu": list(mu)}


def _spectral_norm2(a, b, c, d, ops):
    """Largest singular value of the 2 × 2 matrix [[a, b], [c, d]]."""
    s = a * a + b * b + c * c + d * d
    det = a * d - b * c
    return ops.sqrt(0.5 * (s + ops.sqrt(ops.fmax(s * s - 4 * det * det, 0.0))))


def body_bound_terms(par: dict, u, ops=NUMPY_OPS, film_damping: bool = True):
    """The FE body's substep bound from the films of u: (S_K, S_C, k0, c0), lists of
    N_LAT² entries (row-major) and scalars, with

    |λ| ≤ c/2 + √(c²/4 + k),  k = k0 + λmax(S_K),  c = c0 + λmax(S_C)

    for every eigenvalue λ of the body on its films and the rub contact (rub engaged on
    every journal): from the Rayleigh quotients of λ²A + λC + K, A ≥ A0, with
    |xᴴK_j x| ≤ ‖K_j‖·|x_j|² per journal and the journals' part bounded jointly through
    their flexibility F (x_Jᴴ F⁻¹ x_J ≤ xᴴA0x): S_K = D^½ F D^½, D the journals'
    ‖K_j‖ + K_rub; k0 = μ_K + ω²μ_c (spin softening), c0 = β·μ_K + |ω|·μ_G (shaft
    damping, Coriolis). ω: the frame's reference speed in u. Measured on the default
    body with random films: 1.2–2.1 × the exact spectral radius. ``par``: the parameter
    vector by name (:func:`~.layout._unpack`). ``film_damping`` False: the bound of the
    explicit part of the implicit–explicit substep (:mod:`.imex`), the films' C left out."""
    lay = par.layout
    nb = len(BEARING_PORTS)
    dk, dc = [], []
    on = par["film"]                  # rigid journals: held, neither films nor rub act
    for j in range(lay.n_fe_journals):
        b0 = 2 + lay.n_throws + nb * min(j, lay.n_journals - 1)
        k = on * (_spectral_norm2(*[u[b0 + 2 + m] for m in range(4)], ops) + par["K_rub"])
        c_film = _spectral_norm2(*[u[b0 + 6 + m] for m in range(4)], ops) if film_damping else 0.0
        c = on * (c_film + par["C_rub"])
        dk += [ops.sqrt(k)] * 2
        dc += [ops.sqrt(c)] * 2
    F = par["body_flex"]
    n = lay.N_LAT
    S_K = [dk[i] * F[i * n + m] * dk[m] for i in range(n) for m in range(n)]
    S_C = [dc[i] * F[i * n + m] * dc[m] for i in range(n) for m in range(n)]
    mu = par["body_mu"]
    omega = ops.fabs(u[lay.U_FRAME + 1])
    return S_K, S_C, mu[0] + omega ** 2 * mu[1], par["body_beta"][0] * mu[0] + omega * mu[2]


def body_lambda(par: dict, u, film_damping: bool = True) -> float:
    """The bound of :func:`body_bound_terms` evaluated (numpy) [1/s]."""
    S_K, S_C, k0, c0 = body_bound_terms(par, u, film_damping=film_damping)
    n = par.layout.N_LAT
    k = k0 + float(np.linalg.eigvalsh(np.reshape(S_K, (n, n))).max())
    c = c0 + float(np.linalg.eigvalsh(np.reshape(S_C, (n, n))).max())
    return 0.5 * c + math.sqrt(0.25 * c * c + k)


# ---- the linear torsional chain --------------------------------------------------------------
def torsional_chain_matrices(p, shaft: dict, n_modes: int, rotor_held: bool = True, ops=NUMPY_OPS):
    """Linear M, K of the torsional chain (throws at mean effective inertia: the mean of
    m_rec·x'² over a revolution) over hub_m, hub_c, throw 1…n_throws and n_modes (0 or N_MODES)
    modes of the shaft block ``shaft`` (:func:`shaft_block`'s ``S``, ``Mbm``, ``K``,
    ``w2``; lumped with N_MODES: the mode block M = I, K = 0). ``rotor_held``: hub_m is
    held to the prescribed motor rotor by k_motor_shaft (else it ends free there).
    ``p``: CrankTrainParams' attributes (floats, or CasADi symbols with :data:`CASADI_OPS`)."""
    assert n_modes in (0, N_MODES)
    ns = p.layout.N_SHAFT
    S, Mbm, Ks = ops.matrix(shaft["S"], ns, ns), ops.matrix(shaft["Mbm"], ns, N_MODES), ops.matrix(shaft["K"], ns, ns)
    th = np.linspace(0.0, 2 * np.pi, 721)[:-1]
    mean_xp2 = ops.mean(lambda t, m: sc.dx_dtheta(t, p.r, p.l, ops=m) ** 2, th)
    Mb = S + ops.mtimes(Mbm, Mbm.T)
    Mb = Mb + ops.diag([p.J_hub_crank] + [p.m_rot[i] * p.r ** 2 + p.m_rec[i] * mean_xp2
                                          for i in range(p.layout.n_throws)])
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

    DOFs: hub_m, hub_c, throw 1…n_throws and, with ``shaft_model = "fe"``, the reduced shaft's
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
def _named(shaft: dict, body: dict) -> dict:
    """The blocks' entries under their parameter-vector names."""
    out = {f"shaft_{k}": shaft[k] for k in ("S", "Mbm", "K", "C", "w2", "cm")}
    out.update({f"body_{k}": body[k] for k in ("on", "beta", "flex", "mu")})
    return out


def _blocks(p, fe, film, ops) -> dict:
    """:func:`shaft_block` and the FE body's entries (the FE ones of one β) by their
    parameter-vector names."""
    def fe_part():
        beta = _fe_damping_ratio(p)
        return _named(_shaft_fe(p, beta), _body_fe(p, beta, film, ops))
    fe = fe if p.layout.has_fe else False      # no FE body: lumped (the parameter rules refuse fe)
    return _select(fe, fe_part, lambda: _named(_shaft_lumped(p), _body_lumped(p)), ops)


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
    arr.update(_blocks(p, fe, film, ops))
    out = [scal[n] for n in _PSCALARS]
    for name, n in p.layout.PARRAYS:
        assert len(arr[name]) == n, name
        out += list(arr[name])
    return out


def param_vector(p: CrankTrainParams) -> np.ndarray:
    """Pack the parameters into the vector the stepper takes (:func:`param_entries`)."""
    codes = [pc.MODEL_CODE[m] for m in p.contact_model]
    return np.array([float(v) for v in param_entries(p, _fe_selected(p), p.journal_support == "film", codes)])
