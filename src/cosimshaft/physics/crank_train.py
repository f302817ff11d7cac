"""Crank train: four slider-crank throws with crosshead-pin clearance on a lumped
torsional chain, and the main-journal lateral degrees of freedom loaded by the throws,
the oil film and rub-impact. SI units.

Torsional chain (angles positive in the direction of rotation)::

    motor rotor ─k_ms,c_ms─ hub_m ─k_c,c_c (elastic coupling)─ hub_c ─k_s0,c_s0─
        throw 1 ─k_s,c_s─ throw 2 ─k_s,c_s─ throw 3 ─k_s,c_s─ throw 4

The motor rotor angle and speed are inputs (MotorDrive FMU); the torque in the
motor-shaft section is the coupling *motor-end torque* ``T_motor_end`` and the one in
the hub_c → crankshaft section the *crank-end torque* ``T_crank_end``.

*Shaft model* (``shaft_model``). The part hub_c → throws is one linear block
M_s q̈ + C_s q̇ + K_s q = Q over q = (φ_hub_c, φ_1 … φ_4, η_1 … η_N_MODES), whose matrices
travel in the parameter vector, so one generated stepper serves both models:

* ``lumped``: M_s = diag(J_hub_crank, J_throw), K_s, C_s the chain sections above
  (k_crank_input, k_crank, c_crank_input, c_crank); the modal coordinates η are inert.
* ``fe``: the Craig–Bampton-reduced FE crankshaft of the default geometry
  (:func:`cosimshaft.physics.craig_bampton.torsional_interface`, ``N_MODES``
  fixed-interface modes): M_s = M_r + J_hub_crank at ``coupling.rz`` (= φ_hub_c),
  K_s = K_r, C_s = β·K_r with β = (c_crank_input + Σc_crank)/(k_crank_input + Σk_crank);
  J_throw, k_crank_input and k_crank are not used. The journals' lateral DOFs are the
  reduced shaft's bending block (below).

The throws' slider-crank or clearance terms add to the throw rows (their effective
inertia and generalised force, the clearance joint's conrod and crosshead DOFs
eliminated per throw); the block is solved by eliminating η (mass-normalised modes:
η̈ = −ω_m² η − c_m η̇ − M_mb q̈_b) and an LDLᵀ solve of the 5 × 5 rest.

Throw k, crank angle relative to its cylinder θ = φ_k + γ_k − δ_k (γ crank phase, δ
cylinder axis angle in the bearing frame), cylinder frame: axis toward the head end.

*Ideal joint* (clearance 0): exact slider-crank, Lagrange on the reduced coordinate::

    (J_k + m_rot·r² + m_rec·x'(θ)²)·φ̈ + m_rec·x'·x''·φ̇² = T_in − T_out + F_gas·x' − c_abs·φ̇

*Clearance joint* (clearance c > 0): the conrod angle ψ and the crosshead position s
are free; the conrod is a two-mass equivalent (m_rot at the crank pin, m_se at the
small-end bushing, l from pin to bushing), the crosshead + piston m_rec − m_se slides
on the guide. Pin and bushing meet through the contact laws of
:mod:`cosimshaft.physics.pin_contact` (normal force + friction, friction moment on the
conrod); Lagrange's equations are formed symbolically (CasADi: M = ∂²T/∂q̇², Coriolis
terms from the Jacobians) and solved per throw. The conrod's small end carries gravity.

*Journals' lateral block* (bearing frame: x horizontal along the cylinder axis, y up),
over q_b = (x_1, y_1, …, x_5, y_5) and ζ_1 … ζ_N_BMODES, one linear block
M_b q̈ + C_b q̇ + K_b q = G·R + F_film + F_rub − g·M_b·ŷ (R the big-end forces on the four
crank pins), whose matrices travel in the parameter vector like the shaft block's:

* ``lumped``: m_j·q̈ = R_j + F_film + F_rub − m_j·g·ŷ, each throw's whole load on its
  own journal; journal 5 and ζ are inert. It runs a stepper variant without the lateral
  block (``functions(lateral=False)``, 13 250 RK4-substep instructions against 17 148);
  the lateral block given the lumped matrices (M_b = diag(m_journal), K_b = C_b = 0, G
  sending throw j's force to journal j alone) reproduces it bit for bit.
* ``fe``: the bending of the same FE crankshaft,
  :func:`cosimshaft.physics.craig_bampton.lateral_interface` (N_BMODES = 4
  bending-dominated fixed-interface modes, 323–905 Hz): boundary DOFs the five main
  journals' centres (x, y), coupling angle and journal 1 axially held (the torsional block
  carries the torque; thrust bearing); M_b, K_b its reduced mass and stiffness (160.6 kg of
  shaft: m_journal is not used), C_b = β·K_b with the shaft block's β; G = Tᵀ at the
  crank-pin centres, so a pin force reaches the journals through the shaft's static
  constraint modes — the statically indeterminate reactions of the full FE model, exactly
  (journals held: R_journal = −Ψᵀf), shared by the neighbouring journals instead of one.
  *Journals ↔ bearings*: the FE shaft has five main journals (one each side of every
  throw; the modal / Campbell model keeps them), the FMU four bearing ports. FE journals
  1–4 (coupling side of throws 1–4) are the bearing ports 1–4; journal 5 (free end, beyond
  throw 4) runs in a bearing identical to bearing 4: bearing 4's film force linearised
  about bearing 4's reference state, F_5 = F_4 − K_4·(q_5 − q_4,k) − C_4·(q̇_5 − q̇_4,k), and
  bearing 4's clearance for its rub. Its state is internal (no outputs).
  Not included: the bending–torsion coupling between the two blocks (they are reduced
  from the same FE model with complementary supports and superposed), the rotation of
  the shaft's bending matrices with the crank angle (they are the reference position's,
  throw 1 on +x, as in :mod:`cosimshaft.physics.modal`), gyroscopic and centrifugal terms,
  and any feedback of the journals' motion into the throws' kinematics (as lumped). The
  ``energy`` output stays the torsional chain's.

The film force uses the bearing's Jacobian (DESIGN §4): F_film ≈ F_k − K·(q − q_k) −
C·(q̇ − q̇_k), q_k the state the bearing saw at the start of the step; the stiff rub contact
F_rub = −(K_rub·δ + C_rub·δ̇)·n − μ_rub·|F_n|·t acts when the eccentricity exceeds the
bearing clearance by δ > 0. The block is solved with A = M_bb − M_bm·M_mb factored (LDLᵀ)
at parameter time: A·a = Q_b − M_bm·f_ζ, q̈_b = a − g·ŷ, ζ̈ = f_ζ − M_mb·a.

Stepping: classical RK4 substeps of one CasADi function of (x, u, p, h) per variant
(lumped journals / lateral block, :func:`uses_lateral_block`) — parameters are an input
vector, so the functions are code-generated to C once at build time, the compiled driver
picking the variant from the parameter vector
(:mod:`cosimshaft.fmubuild.cranktrain_c`) and evaluated by CasADi's virtual machine
otherwise. The impact velocity of each pin contact (ḣ⁻ of Lankarani–Nikravesh) is
a state updated after each substep: in the substep where a contact begins, the approach
speed at the instant the gap closes (:func:`impact_speed`), so the contact's damping does
not depend on the substep. Substep count: see :meth:`CrankTrain.substeps`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from types import SimpleNamespace

import casadi as ca
import numpy as np

from . import pin_contact as pc
from . import slider_crank as sc

N_THROWS = 4
N_JOURNALS = 4
N_CHAIN = 2 + N_THROWS
BEARING_PORTS = ("Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy")
JOURNAL_SUPPORTS = ("film", "rigid")
SHAFT_MODELS = ("lumped", "fe")
N_MODES = 6               # fixed-interface modes of the reduced shaft (states; inert when lumped)
N_SHAFT = 1 + N_THROWS    # physical DOFs of the shaft block: hub_c, throws
N_FE_JOURNALS = 5         # main journals of the FE shaft: 1…4 on the bearing ports, 5 on bearing 4's film
N_LAT = 2 * N_FE_JOURNALS  # lateral (x, y) DOFs of the bending block
N_BMODES = 4              # bending fixed-interface modes of the reduced shaft (states; inert when lumped)
N_BEND = N_LAT + N_BMODES
FE_LAMBDA_RTOL = 0.02      # fe: film K, C drift that triggers a new eigen-solve for the substeps
FE_LAMBDA_MARGIN = 1.05    # fe: margin on the lateral block's |λ|max for that drift
#: most RK4 substeps of one communication step: beyond it a step is refused with a
#: SubstepLimit naming what asked for so many (k_coupling = 1e300 asked ~1e146, which
#: ctypes truncated to 0 and froze the train; max_substep = 1e-12 asked 1e8, a C call
#: of minutes that Ctrl-C cannot interrupt). The default train needs 4 per 1e-4 s.
MAX_SUBSTEPS = 100_000


class SubstepLimit(ValueError):
    """A communication step would need more than MAX_SUBSTEPS RK4 substeps."""


NU = 2 + N_THROWS + len(BEARING_PORTS) * N_JOURNALS + 4 * N_JOURNALS + 2 * N_THROWS
# u layout: φ_m, ω_m, F_gas (4), bearing ports (4 × 10), journal reference states (4 × 4),
# gas-force slopes dF/dx (4), piston reference positions x_k (4, the gas FMU's x input)
_U_SLOPE = 2 + N_THROWS + len(BEARING_PORTS) * N_JOURNALS + 4 * N_JOURNALS
_U_XREF = _U_SLOPE + N_THROWS


def _four(v):
    return field(default_factory=lambda: tuple([v] * 4))


@dataclass
class CrankTrainParams:
    """Reconstructed default machine (DESIGN §5); every value's source in the README."""

    r: float = 0.04445               # m, crank radius: stroke 88.9 mm (3.5 in)
    l: float = 0.210                 # m, conrod length: r/l = 0.212 → v ±7.07 m/s, a_max +1304 m/s²
    m_rec: tuple = _four(30.0)       # kg, piston + rod + crosshead + 1/3 conrod
    m_rot: tuple = _four(10.0)       # kg, 2/3 conrod at the crank pin
    J_throw: tuple = _four(0.35)     # kg·m², webs + pin + counterweights of one throw
    crank_phase_deg: tuple = (0.0, 180.0, 90.0, 270.0)     # balanced opposed 4-throw
    cylinder_angle_deg: tuple = (0.0, 180.0, 0.0, 180.0)   # cylinder axes ±x
    J_hub_motor: float = 0.4         # kg·m², coupling hub on the motor shaft
    J_hub_crank: float = 4.0         # kg·m², coupling hub + flywheel on the crankshaft (ζ near the paper)
    k_motor_shaft: float = 3.0e6     # N·m/rad, motor shaft rotor → hub (d ≈ 120 mm, 0.5 m)
    c_motor_shaft: float = 60.0      # N·m·s/rad
    k_coupling: float = 9.75e5       # N·m/rad, elastic coupling: modes 55.4, 135.1, 329.7 Hz, ≥ 9 % from orders 1–10
    c_coupling: float = 150.0        # N·m·s/rad
    k_crank_input: float = 2.0e6     # N·m/rad, crankshaft input end hub → throw 1
    c_crank_input: float = 40.0      # N·m·s/rad
    k_crank: tuple = (1.5e6, 1.5e6, 1.5e6)   # N·m/rad, journal sections between throws
    c_crank: tuple = (30.0, 30.0, 30.0)      # N·m·s/rad
    c_abs: tuple = _four(0.12)       # N·m·s/rad, throw-to-ground drag: 4·c·ω² ≈ 11.6 kW (≈ 5 % mech. loss)
    m_journal: tuple = _four(40.0)   # kg, crankshaft mass carried by each main journal
    c_bearing: tuple = _four(0.10e-3)  # m, radial clearance of the main bearings (rub limit)
    g: float = 9.81                  # m/s²
    omega0: float = 1486.0 * math.pi / 30.0   # rad/s, initial speed
    T_initial: float = 0.0           # N·m, torque pre-twisting the chain at t = 0
    max_substep: float = 5e-5        # s, accuracy bound on the RK4 substep
    journal_support: str = "film"    # film: journals on the bearing inputs; rigid: held centred
    shaft_model: str = "lumped"      # lumped: J_throw/k_crank chain; fe: Craig–Bampton-reduced FE shaft
    # ---- crosshead-pin clearance joints (paper §2.1) ----
    clearance: tuple = _four(0.0)    # m, radial pin clearance per throw; 0 ⇒ ideal joint
    contact_model: tuple = _four("ln")   # ln | efm | hybrid per throw
    restitution: tuple = _four(0.9)  # coefficient of restitution e_r ∈ (0, 1]
    m_small_end: tuple = _four(5.0)  # kg, conrod small-end share of m_rec (moves with the bushing)
    R_pin: float = 0.035             # m, crosshead pin radius (70 mm pin)
    L_pin: float = 0.080             # m, bushing (contact) length
    E_pin: float = 2.07e11           # Pa, steel pin
    nu_pin: float = 0.29
    E_bush: float = 1.10e11          # Pa, bronze bushing
    nu_bush: float = 0.34
    C_max: float = 1.0e5             # N·s/m, hybrid: full step damping (ADAMS IMPACT cmax)
    h_max: float = 1.0e-5            # m, hybrid: penetration of full damping (ADAMS dmax)
    mu_s: float = 0.10               # static friction coefficient (lubricated bronze/steel)
    mu_d: float = 0.08               # dynamic friction coefficient
    v_s: float = 1.0e-3              # m/s, stiction velocity limit
    v_d: float = 1.0e-2              # m/s, full dynamic friction from this sliding speed
    blowup_factor: float = 10.0      # penetration beyond this multiple of the clearance = blow-up
    # ---- main-journal rub-impact ----
    K_rub: float = 2.0e9             # N/m, rub contact stiffness
    C_rub: float = 2.0e4             # N·s/m, rub contact damping
    mu_rub: float = 0.15             # rub friction coefficient

    def check(self) -> list[tuple[str, str]]:
        """``[(parameter, problem), ...]``, empty when the parameters are valid."""
        bad = []
        for i in range(N_THROWS):
            if self.contact_model[i] not in pc.MODELS:
                bad.append((f"contact_model_{i + 1}", f"allowed: {', '.join(pc.MODELS)}"))
        if self.journal_support not in JOURNAL_SUPPORTS:
            bad.append(("journal_support", f"allowed: {', '.join(JOURNAL_SUPPORTS)}"))
        if self.shaft_model not in SHAFT_MODELS:
            bad.append(("shaft_model", f"allowed: {', '.join(SHAFT_MODELS)}"))
        fe = self.shaft_model == "fe"
        return [(name, problem) for violated, name, problem in parameter_rules(self, fe) if violated] + bad

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def parameter_rules(p, fe, ops=None) -> list[tuple]:
    """``(violated, parameter, problem)`` of every rule on the numeric parameters ``p``
    (CrankTrainParams' attributes: floats, or CasADi symbols with ``ops = casadi``);
    ``fe``: shaft_model is fe. The native FMU reports the first violated rule."""
    ops = ops or MATH_OPS
    rules = [(ops.logic_not(getattr(p, n) > 0), n, "must be > 0")
             for n in ("r", "l", "J_hub_motor", "J_hub_crank", "k_motor_shaft", "k_coupling", "k_crank_input",
                       "max_substep", "R_pin", "L_pin", "E_pin", "E_bush", "h_max", "v_s", "blowup_factor",
                       "K_rub")]
    rules.append((p.l <= p.r, "l", "conrod must be longer than the crank radius"))
    rules += [(getattr(p, n) < 0, n, "must be >= 0")
              for n in ("c_motor_shaft", "c_coupling", "c_crank_input", "g", "C_max", "mu_s", "mu_d",
                        "C_rub", "mu_rub")]
    rules.append((p.v_d <= p.v_s, "v_d", "must be > v_s"))
    rules.append((p.mu_d > p.mu_s, "mu_d", "dynamic friction must not exceed static friction mu_s"))
    rules += [(ops.logic_not(ops.logic_and(0 <= getattr(p, n), getattr(p, n) < 0.5)), n,
               "Poisson ratio must be in [0, 0.5)") for n in ("nu_pin", "nu_bush")]
    for n, lo in (("m_rec", 0.0), ("m_rot", 0.0), ("J_throw", 1e-300), ("k_crank", 1e-300),
                  ("c_crank", 0.0), ("c_abs", 0.0), ("m_journal", 1e-300), ("c_bearing", 1e-300),
                  ("clearance", 0.0)):
        rules += [(ops.logic_not(v >= lo), f"{n}_{i + 1}", "must be > 0" if lo > 0 else "must be >= 0")
                  for i, v in enumerate(getattr(p, n))]
    for i in range(N_THROWS):
        e_r, m_se = p.restitution[i], p.m_small_end[i]
        rules.append((ops.logic_not(ops.logic_and(0.0 < e_r, e_r <= 1.0)), f"restitution_{i + 1}",
                      "must be in (0, 1]"))
        rules.append((ops.logic_and(p.clearance[i] > 0, ops.logic_not(ops.logic_and(0.0 < m_se, m_se < p.m_rec[i]))),
                      f"m_small_end_{i + 1}", "must be in (0, m_rec) for a clearance joint"))
    r_fe, phases = fe_shaft_geometry()
    rules.append((ops.logic_and(fe, ops.fabs(p.r - r_fe) > 1e-9), "r",
                  f"shaft_model = fe: must be the reduced shaft's crank radius {r_fe:g} m"))
    for i in range(N_THROWS):
        off = ops.fmod(p.crank_phase_deg[i] - phases[i] + 180.0, 360.0)    # Python's %: sign of 360
        off = ops.if_else(off < 0, off + 360.0, off) - 180.0
        rules.append((ops.logic_and(fe, ops.fabs(off) > 1e-6), f"crank_phase_deg_{i + 1}",
                      f"shaft_model = fe: must be the reduced shaft's pin angle {phases[i]:g} deg"))
    return rules


# ---- the shaft block (hub_c, throws, modes) -------------------------------------------------
_FE = {}


def fe_shaft():
    """The reduced FE crankshaft of the default geometry (torsional interface with
    N_MODES fixed-interface modes), built once per process."""
    if "ts" not in _FE:
        from . import craig_bampton
        _FE["ts"] = craig_bampton.torsional_interface(n_modes=N_MODES)
    return _FE["ts"]


def fe_shaft_geometry():
    """(crank radius [m], pin angles [deg]) of the default FE crankshaft."""
    from . import crankshaft_fe
    g = crankshaft_fe.CrankshaftGeometry.default()
    return g.r, tuple(t.angle_deg for t in g.throws)


def shaft_matrices(p: CrankTrainParams) -> dict:
    """The shaft block as the stepper takes it (numpy), over q_b = (hub_c, throws) and η:

    ``S`` = M_bb − M_bm·M_mb (5×5, without J_hub_crank), ``Mbm`` (5×N_MODES), ``K``, ``C``
    (5×5, boundary part), ``w2``, ``cm`` (N_MODES: modal stiffness ω_m² and damping; the
    modes are mass-normalised, K and C have no boundary–mode coupling)."""
    nb = N_SHAFT
    out = {"Mbm": np.zeros((nb, N_MODES)), "w2": np.zeros(N_MODES), "cm": np.zeros(N_MODES)}
    if p.shaft_model == "fe":
        ts = fe_shaft()
        M, K = ts.M, ts.K
        Mbm = M[:nb, nb:]
        if not np.allclose(M[nb:, nb:], np.eye(N_MODES), atol=1e-9):
            raise ValueError("reduced shaft: fixed-interface modes are not mass-normalised")
        if np.abs(K[:nb, nb:]).max() > 1e-9 * np.abs(K).max():     # Craig–Bampton: K_bm = 0
            raise ValueError("reduced shaft: boundary-mode stiffness coupling is not zero")
        beta = (p.c_crank_input + sum(p.c_crank)) / (p.k_crank_input + sum(p.k_crank))
        Kb = 0.5 * (K[:nb, :nb] + K[:nb, :nb].T)
        w2 = np.diag(K)[nb:].copy()
        out.update(S=M[:nb, :nb] - Mbm @ Mbm.T, Mbm=Mbm.copy(), K=Kb, C=beta * Kb, w2=w2, cm=beta * w2)
    elif p.shaft_model == "lumped":
        S = np.diag([0.0, *p.J_throw])
        K, C = np.zeros((nb, nb)), np.zeros((nb, nb))
        for i, (k, c) in enumerate(zip([p.k_crank_input, *p.k_crank], [p.c_crank_input, *p.c_crank])):
            K[i:i + 2, i:i + 2] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
            C[i:i + 2, i:i + 2] += c * np.array([[1.0, -1.0], [-1.0, 1.0]])
        out.update(S=S, K=K, C=C)
    else:
        raise ValueError(f"shaft_model = {p.shaft_model!r}: allowed: {', '.join(SHAFT_MODELS)}")
    return out


def fe_lateral():
    """(reduced shaft, pin-load matrix G) of the default FE crankshaft's bending
    (:func:`cosimshaft.physics.craig_bampton.lateral_interface`, N_BMODES modes), built once."""
    if "lat" not in _FE:
        from . import craig_bampton
        _FE["lat"] = craig_bampton.lateral_interface(n_modes=N_BMODES)
    return _FE["lat"]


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
        ls, G = fe_lateral()
        M, K = ls.M, ls.K
        nb = N_LAT
        Mbm = M[:nb, nb:]
        if not np.allclose(M[nb:, nb:], np.eye(N_BMODES), atol=1e-9):
            raise ValueError("reduced shaft: bending fixed-interface modes are not mass-normalised")
        if np.abs(K[:nb, nb:]).max() > 1e-9 * np.abs(K).max():
            raise ValueError("reduced shaft: boundary-mode stiffness coupling is not zero")
        beta = (p.c_crank_input + sum(p.c_crank)) / (p.k_crank_input + sum(p.k_crank))
        Kb = 0.5 * (K[:nb, :nb] + K[:nb, :nb].T)
        L, D = _ldl(M[:nb, :nb] - Mbm @ Mbm.T)
        w2 = np.diag(K)[nb:].copy()
        out.update(L=L, D=D, Mbm=Mbm.copy(), K=Kb, C=beta * Kb, beta=beta, w2=w2, cm=beta * w2, G=G.copy(),
                   on=np.ones(N_FE_JOURNALS))
    elif p.shaft_model == "lumped":
        m = [*p.m_journal, 1.0]                      # the absent 5th journal: any mass, held
        out.update(L=np.eye(N_LAT), D=np.repeat(np.asarray(m, float), 2),
                   on=np.array([1.0] * N_JOURNALS + [0.0]))
        out["G"][:2 * N_THROWS, :] = np.eye(2 * N_THROWS)
    else:
        raise ValueError(f"shaft_model = {p.shaft_model!r}: allowed: {', '.join(SHAFT_MODELS)}")
    return out


# ---- parameter vector: what the generated code takes at run time ---------------------------
_PSCALARS = ["r", "l", "J_hub_motor", "J_hub_crank", "k_motor_shaft", "c_motor_shaft", "k_coupling",
             "c_coupling", "g", "R_pin", "L_pin", "C_max", "h_max",
             "mu_s", "mu_d", "v_s", "v_d", "K_rub", "C_rub", "mu_rub", "E_eff", "film"]
_PARRAYS = [("m_rec", 4), ("m_rot", 4), ("crank_phase", 4), ("cyl_angle", 4),
            ("c_abs", 4), ("m_journal", 4), ("c_bearing", 4),
            ("clearance", 4), ("model", 4), ("restitution", 4), ("m_small_end", 4), ("K_ln", 4),
            ("shaft_S", N_SHAFT ** 2), ("shaft_Mbm", N_SHAFT * N_MODES), ("shaft_K", N_SHAFT ** 2),
            ("shaft_C", N_SHAFT ** 2), ("shaft_w2", N_MODES), ("shaft_cm", N_MODES),
            ("journal_on", N_FE_JOURNALS), ("bend_L", N_LAT ** 2), ("bend_D", N_LAT),
            ("bend_Mbm", N_LAT * N_BMODES), ("bend_K", N_LAT ** 2), ("bend_beta", 1),
            ("bend_w2", N_BMODES), ("bend_cm", N_BMODES), ("bend_G", N_BEND * 2 * N_THROWS)]
NP = len(_PSCALARS) + sum(n for _, n in _PARRAYS)


def param_index(name: str, k: int = 0) -> int:
    """Position of entry k of parameter ``name`` in the parameter vector."""
    if name in _PSCALARS:
        return _PSCALARS.index(name)
    i = len(_PSCALARS)
    for n, size in _PARRAYS:
        if n == name:
            return i + k
        i += size
    raise KeyError(name)


#: the parameter that selects the compiled stepper's variant: journal 5 exists ⇔ fe
P_LATERAL = param_index("journal_on", N_FE_JOURNALS - 1)


def param_vector(p: CrankTrainParams) -> np.ndarray:
    """Pack the parameters into the vector the stepper takes (angles in rad)."""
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


def _unpack(P):
    d, i = {}, 0
    for n in _PSCALARS:
        d[n] = P[i]
        i += 1
    for name, n in _PARRAYS:
        d[name] = [P[i + k] for k in range(n)]
        i += n
    return d


# ---- state layout --------------------------------------------------------------------------
def idx_angle(k):          # k: 0 hub_m, 1 hub_c, 2.. throws
    return k


def idx_speed(k):
    return N_CHAIN + k


_JB = 2 * N_CHAIN


def idx_journal(j):        # (x, y, vx, vy) of journal j (j = N_JOURNALS: the FE shaft's 5th journal)
    if j == N_JOURNALS:
        return _J5, _J5 + 1, _J5 + 2, _J5 + 3
    return _JB + 2 * j, _JB + 2 * j + 1, _JB + 2 * N_JOURNALS + 2 * j, _JB + 2 * N_JOURNALS + 2 * j + 1


_CB = _JB + 4 * N_JOURNALS


def idx_clear(i):          # (psi, s, psi_dot, s_dot, hdot_impact) of throw i
    return _CB + 2 * i, _CB + 2 * i + 1, _CB + 2 * N_THROWS + 2 * i, _CB + 2 * N_THROWS + 2 * i + 1, \
        _CB + 4 * N_THROWS + i


_MB = _CB + 5 * N_THROWS


def idx_mode(m):           # (η, η̇) of fixed-interface mode m of the reduced shaft
    return _MB + m, _MB + N_MODES + m


_J5 = _MB + 2 * N_MODES
_BM = _J5 + 4


def idx_bmode(m):          # (ζ, ζ̇) of bending fixed-interface mode m of the reduced shaft
    return _BM + m, _BM + N_BMODES + m


_REF_U = np.arange(2 + N_THROWS + len(BEARING_PORTS) * N_JOURNALS, _U_SLOPE)
_REF_X = np.array([i for j in range(N_JOURNALS) for i in idx_journal(j)])
_FILM = slice(2 + N_THROWS, 2 + N_THROWS + len(BEARING_PORTS) * N_JOURNALS)
# the film's K and C entries of u (the substep count depends on them, not on Fx, Fy)
_FILM_KC = np.array([2 + N_THROWS + len(BEARING_PORTS) * j + k
                     for j in range(N_JOURNALS) for k in range(2, len(BEARING_PORTS))])
IDX_TAU = _BM + 2 * N_BMODES
NX = IDX_TAU + 1


def u_index():
    """Names of the entries of the input vector u (order of the stepper)."""
    names = ["phi_motor", "omega_motor"] + [f"F_gas_{i + 1}" for i in range(N_THROWS)]
    for j in range(N_JOURNALS):
        names += [f"{p}_{j + 1}" for p in BEARING_PORTS]
    for j in range(N_JOURNALS):
        names += [f"{p}_ref_{j + 1}" for p in ("x", "y", "vx", "vy")]
    names += [f"dFdx_{i + 1}" for i in range(N_THROWS)]
    names += [f"xp_ref_{i + 1}" for i in range(N_THROWS)]
    return names


THROW_OUTPUTS = ("theta", "x", "v", "a", "x_err", "v_err", "a_err", "F_contact", "pen", "F_friction",
                 "contact")
JOURNAL_OUTPUTS = ("xj", "yj", "vxj", "vyj", "omegaj", "rub")
OUTPUT_NAMES = (["T_motor_end", "T_crank_end"]
                + [f"{q}_{i + 1}" for q in THROW_OUTPUTS for i in range(N_THROWS)]
                + [f"{q}_{j + 1}" for q in JOURNAL_OUTPUTS for j in range(N_JOURNALS)]
                + ["energy", "max_pen_ratio"])
_OUT_X = np.array([OUTPUT_NAMES.index(f"x_{i + 1}") for i in range(N_THROWS)])


def _rot(a):
    return ca.vertcat(ca.horzcat(ca.cos(a), -ca.sin(a)), ca.horzcat(ca.sin(a), ca.cos(a)))


def _ldl_solve(A, b):
    """x with A x = b for a symmetric positive definite A (lists of SX, lower triangle
    read), by an unrolled LDLᵀ factorisation; exact divisions for a diagonal A."""
    n = len(b)
    L = [[None] * n for _ in range(n)]
    D = [None] * n
    for j in range(n):
        D[j] = A[j][j] - sum(L[j][k] ** 2 * D[k] for k in range(j))
        for i in range(j + 1, n):
            L[i][j] = (A[i][j] - sum(L[i][k] * L[j][k] * D[k] for k in range(j))) / D[j]
    z = []
    for i in range(n):
        z.append(b[i] - sum(L[i][k] * z[k] for k in range(i)))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = z[i] / D[i] - sum(L[k][i] * x[k] for k in range(i + 1, n))
    return x


def _journal_forces(X, U, q, om, j, jb):
    """Film and rub forces on journal j (state X) from bearing jb's ports in U.

    Film: F ≈ F_k − K·Δq − C·Δq̇ about the reference state the stepper stored in U
    (the Jacobian-augmented coupling). Rub: a stiff, damped contact once the
    eccentricity exceeds the bearing clearance, with Coulomb friction (tanh-smoothed)
    against the journal surface's slip. Returns (F_film_x, F_film_y, F_rub, delta)."""
    nb = len(BEARING_PORTS)
    ix, iy, ivx, ivy = idx_journal(j)
    b0 = 2 + N_THROWS + nb * jb
    Fx, Fy, Kxx, Kxy, Kyx, Kyy, Cxx, Cxy, Cyx, Cyy = [U[b0 + m] for m in range(nb)]
    r0 = 2 + N_THROWS + nb * N_JOURNALS + 4 * jb
    dxj, dyj = X[ix] - U[r0], X[iy] - U[r0 + 1]
    dvx, dvy = X[ivx] - U[r0 + 2], X[ivy] - U[r0 + 3]
    Fbx = Fx - Kxx * dxj - Kxy * dyj - Cxx * dvx - Cxy * dvy
    Fby = Fy - Kyx * dxj - Kyy * dyj - Cyx * dvx - Cyy * dvy
    qj = ca.vertcat(X[ix], X[iy])
    vj = ca.vertcat(X[ivx], X[ivy])
    ecc = ca.sqrt(ca.dot(qj, qj) + 1e-30)
    nj = qj / ecc
    tj = ca.vertcat(-nj[1], nj[0])
    delta = ecc - q["c_bearing"][jb]
    Fn_rub = ca.if_else(delta > 0, ca.fmax(q["K_rub"] * delta + q["C_rub"] * ca.dot(vj, nj), 0.0), 0.0)
    # journal surface slides with ω·R relative to the bush: friction opposes it
    v_slide = om[2 + jb] * 0.0445 + ca.dot(vj, tj)      # 0.0445 m: journal radius D/2
    F_rub = -Fn_rub * nj - q["mu_rub"] * Fn_rub * ca.tanh(v_slide / 1e-2) * tj
    return Fbx, Fby, F_rub, delta


def _journal_outputs(outs, X, om, j, delta):
    """Append journal j's outputs (JOURNAL_OUTPUTS order: centre, velocity, spin, rub depth)."""
    ix, iy, ivx, ivy = idx_journal(j)
    for name, v in zip(JOURNAL_OUTPUTS, (X[ix], X[iy], X[ivx], X[ivy], om[2 + j], ca.fmax(0.0, delta))):
        outs[name].append(v)


def _model(lateral: bool = False):
    """Symbolic state derivative f(x, u, p), outputs g(x, u, p) and the impact-velocity
    update h(x, p) (CasADi SX). ``lateral``: the journals' lateral block (any shaft
    model's matrices; needed for fe); False: the lumped journals alone (journal 5 and ζ
    inert), the cheaper function the lumped model runs."""
    X, U, P = ca.SX.sym("x", NX), ca.SX.sym("u", NU), ca.SX.sym("p", NP)
    q = _unpack(P)
    nb = len(BEARING_PORTS)
    phi = [X[idx_angle(k)] for k in range(N_CHAIN)]
    om = [X[idx_speed(k)] for k in range(N_CHAIN)]
    tau = X[IDX_TAU]
    phi_m = U[0] + U[1] * tau                    # motor angle extrapolated within the step
    om_m = U[1]
    r, l = q["r"], q["l"]
    # gas force with its Jacobian (like the film): F ≈ F_k + (dF/dx)·(x − x_k) within the
    # step, x_k the piston position the gas FMU saw; slope 0 ⇒ the held F_k
    F_gas = []
    for i in range(N_THROWS):
        th_i = phi[2 + i] + q["crank_phase"][i] - q["cyl_angle"][i]
        x_now = ca.if_else(q["clearance"][i] > 0.0, X[idx_clear(i)[1]] - (l - r),
                           sc.displacement(th_i, r, l, ca))
        F_gas.append(U[2 + i] + U[_U_SLOPE + i] * (x_now - U[_U_XREF + i]))

    T_me = q["k_motor_shaft"] * (phi_m - phi[0]) + q["c_motor_shaft"] * (om_m - om[0])
    T_cp = q["k_coupling"] * (phi[0] - phi[1]) + q["c_coupling"] * (om[0] - om[1])
    # shaft block hub_c → throws: angles relative to hub_c (a rigid rotation is free)
    ns = N_SHAFT
    mat = lambda name, nc: [[q[name][i * nc + j] for j in range(nc)] for i in range(len(q[name]) // nc)]
    S_, Mbm, K_, C_ = mat("shaft_S", ns), mat("shaft_Mbm", N_MODES), mat("shaft_K", ns), mat("shaft_C", ns)
    d = [phi[1 + k] - phi[1] for k in range(ns)]
    dv = [om[1 + k] - om[1] for k in range(ns)]
    T_sh = [sum(K_[i][k] * d[k] + C_[i][k] * dv[k] for k in range(1, ns)) for i in range(ns)]
    eta = [X[idx_mode(m)[0]] for m in range(N_MODES)]
    etad = [X[idx_mode(m)[1]] for m in range(N_MODES)]
    f_m = [-q["shaft_w2"][m] * eta[m] - q["shaft_cm"][m] * etad[m] for m in range(N_MODES)]
    V_el = (0.5 * q["k_motor_shaft"] * (phi_m - phi[0]) ** 2 + 0.5 * q["k_coupling"] * (phi[0] - phi[1]) ** 2
            + 0.5 * sum(d[i] * K_[i][k] * d[k] for i in range(1, ns) for k in range(1, ns))
            + 0.5 * sum(q["shaft_w2"][m] * eta[m] ** 2 for m in range(N_MODES)))
    wb = [om[1 + k] for k in range(ns)]
    v_mode = [sum(Mbm[i][m] * wb[i] for i in range(ns)) + etad[m] for m in range(N_MODES)]
    T_kin = (0.5 * q["J_hub_motor"] * om[0] ** 2 + 0.5 * q["J_hub_crank"] * om[1] ** 2
             + 0.5 * sum(wb[i] * S_[i][k] * wb[k] for i in range(ns) for k in range(ns))
             + 0.5 * sum(v ** 2 for v in v_mode))

    dX = [ca.SX(0.0)] * NX
    dX[idx_speed(0)] = (T_me - T_cp) / q["J_hub_motor"]
    for k in range(N_CHAIN):
        dX[idx_angle(k)] = om[k]
    # -- pass 1: each throw's effective inertia and generalised force on its shaft row,
    #    beyond the shaft's own torques (clearance joint: ψ, s eliminated) ----------------
    thr = []
    m_eff, f_eff = [], []
    for i in range(N_THROWS):
        gam, dlt = q["crank_phase"][i], q["cyl_angle"][i]
        th = phi[2 + i] + gam - dlt
        w = om[2 + i]
        m_rec, m_rot = q["m_rec"][i], q["m_rot"][i]
        Q_abs = -q["c_abs"][i] * w
        # -- ideal joint --------------------------------------------------------------
        xp = sc.dx_dtheta(th, r, l, ca)
        xpp = sc.d2x_dtheta2(th, r, l, ca)
        m_id = m_rot * r ** 2 + m_rec * xp ** 2
        f_id = Q_abs + F_gas[i] * xp - m_rec * xp * xpp * w ** 2
        # -- clearance joint ----------------------------------------------------------
        ipsi, is_, idpsi, ids, iimp = idx_clear(i)
        v_imp = X[iimp]
        c = ca.fmax(q["clearance"][i], 1e-9)
        m_se = q["m_small_end"][i]
        m_xh = m_rec - m_se
        # Lagrange on local symbols (CasADi differentiates w.r.t. pure symbols only),
        # substituted by the actual coordinates afterwards
        qs, qds, qdds = ca.SX.sym("q", 3), ca.SX.sym("qd", 3), ca.SX.sym("qdd", 3)
        ths, psis, ss = qs[0], qs[1], qs[2]
        Pp = ca.vertcat(r * ca.cos(ths), r * ca.sin(ths))
        B = Pp + l * ca.vertcat(ca.cos(psis), ca.sin(psis))
        Cp = ca.vertcat(ss, 0.0)
        dB = ca.jtimes(B, qs, qds)
        # throw inertia (J_throw or the FE shaft's) sits in the shaft block
        Tk = 0.5 * m_rot * r ** 2 * qds[0] ** 2 + 0.5 * m_se * ca.dot(dB, dB) + 0.5 * m_xh * qds[2] ** 2
        e = Cp - B
        dist = ca.sqrt(ca.dot(e, e) + 1e-24)
        n = e / dist
        t = ca.vertcat(-n[1], n[0])
        pen = dist - c
        dC = ca.vertcat(qds[2], 0.0)
        hdot = ca.dot(dC - dB, n)
        R_b = q["R_pin"] + c
        v_t = ca.dot(dC - dB, t) - qds[1] * R_b
        FN = pc.normal_force(q["model"][i], pen, hdot, v_imp, K_ln=q["K_ln"][i],
                             restitution=q["restitution"][i], clearance=c, E_eff=q["E_eff"],
                             length=q["L_pin"], C_max=q["C_max"], h_max=q["h_max"], ops=ca)
        mu = pc.friction_coefficient(v_t, q["mu_s"], q["mu_d"], q["v_s"], q["v_d"], ops=ca)
        Ff = mu * FN
        F_pin = -FN * n + Ff * t                   # on the pin (crosshead)
        F_bush = -F_pin                            # on the bushing (conrod small end)
        M_bush = -R_b * Ff                         # friction moment on the conrod
        g_loc = ca.vertcat(-q["g"] * ca.sin(dlt), -q["g"] * ca.cos(dlt))
        Qc = (ca.mtimes(ca.jacobian(B, qs).T, F_bush + m_se * g_loc) + ca.mtimes(ca.jacobian(Cp, qs).T, F_pin)
              + ca.vertcat(Q_abs, M_bush, F_gas[i]))
        Mq = ca.hessian(Tk, qds)[0]
        bq = ca.mtimes(ca.jacobian(ca.gradient(Tk, qds), qs), qds) - ca.gradient(Tk, qs)
        rq = Qc - bq
        ddB = ca.jtimes(dB, qs, qds) + ca.mtimes(ca.jacobian(B, qs), qdds)
        # big-end reaction on the crank pin: conrod (point mass m_se at B, massless rod)
        R_cl = F_bush + m_se * g_loc - m_se * ddB
        actual = ca.vertcat(th, X[ipsi], X[is_], w, X[idpsi], X[ids])
        sub = lambda ex: ca.substitute(ex, ca.vertcat(qs, qds), actual)
        Mq, rq, R_cl, FN, Ff, pen, hdot, Tk = (sub(v) for v in (Mq, rq, R_cl, FN, Ff, pen, hdot, Tk))
        # eliminate (ψ, s): [a bᵀ; b D]·(θ̈, ÿ) = (r0, r1) → ÿ = D⁻¹(r1 − b θ̈)
        a_, b_ = Mq[0, 0], Mq[1:, 0]
        D_ = Mq[1:, 1:]
        det = D_[0, 0] * D_[1, 1] - D_[0, 1] * D_[1, 0]
        Dinv = ca.vertcat(ca.horzcat(D_[1, 1], -D_[0, 1]), ca.horzcat(-D_[1, 0], D_[0, 0])) / det
        Db = ca.mtimes(Dinv, b_)
        Dr = ca.mtimes(Dinv, rq[1:])
        clear = q["clearance"][i] > 0.0
        m_eff.append(ca.if_else(clear, a_ - ca.dot(b_, Db), m_id))
        f_eff.append(ca.if_else(clear, rq[0] - ca.dot(b_, Dr), f_id))
        thr.append(dict(th=th, w=w, xp=xp, xpp=xpp, Db=Db, Dr=Dr, R_cl=R_cl, qdds=qdds, FN=FN, Ff=Ff,
                        pen=pen, hdot=hdot, Tk=Tk, m_id=m_id, clear=clear, c=c, iimp=iimp))
    # -- the shaft block: η̈ = f_m − M_mb q̈_b, (S + diag(J_hub_crank, m_eff)) q̈_b = Q_b − M_bm f_m
    Q_b = [T_cp - T_sh[0]] + [f_eff[i] - T_sh[1 + i] for i in range(N_THROWS)]
    Q_b = [Q_b[k] - sum(Mbm[k][m] * f_m[m] for m in range(N_MODES)) for k in range(ns)]
    A = [[S_[i][k] + (([q["J_hub_crank"]] + m_eff)[i] if i == k else 0.0) for k in range(ns)] for i in range(ns)]
    acc = _ldl_solve(A, Q_b)
    dX[idx_speed(1)] = acc[0]
    # crank-end torque: what hub_c passes into the shaft at the coupling seat (lumped:
    # the hub_c → throw 1 section torque; fe: includes the seat's share of the shaft's
    # consistent mass, not only the elastic + damping torque T_sh[0])
    T_ce = T_cp - q["J_hub_crank"] * acc[0]
    for m in range(N_MODES):
        ie, ied = idx_mode(m)
        dX[ie] = etad[m]
        dX[ied] = f_m[m] - sum(Mbm[k][m] * acc[k] for k in range(ns))
    # -- pass 2: per throw, the joint's accelerations and reactions ----------------------
    outs = {n: [] for n in THROW_OUTPUTS}
    big_end = []                      # force of the conrod on the crank pin, bearing frame
    imp_update = []
    max_pen = ca.SX(0.0)
    for i in range(N_THROWS):
        tr = thr[i]
        th, w, xp, xpp, clear, c = tr["th"], tr["w"], tr["xp"], tr["xpp"], tr["clear"], tr["c"]
        dlt, m_rec = q["cyl_angle"][i], q["m_rec"][i]
        ipsi, is_, idpsi, ids, iimp = idx_clear(i)
        alpha = acc[1 + i]
        dX[idx_speed(2 + i)] = alpha
        # ideal joint: the piston follows the crank
        acc_id_of = lambda al: xpp * w ** 2 + xp * al     # ideal piston accel for crank accel
        s_id = r * ca.cos(th) + ca.sqrt(l ** 2 - (r * ca.sin(th)) ** 2)
        pin_id = ca.vertcat(r * ca.cos(th), r * ca.sin(th))
        u_rod = (ca.vertcat(s_id, 0.0) - pin_id) / l
        S = (F_gas[i] - m_rec * acc_id_of(alpha)) / u_rod[0]
        R_id = S * u_rod                                          # on the crank pin, cylinder frame
        # clearance joint: ψ̈, s̈ back-substituted
        yy = tr["Dr"] - tr["Db"] * alpha
        R_cl = ca.substitute(tr["R_cl"], tr["qdds"], ca.vertcat(alpha, yy))
        FN, Ff, pen, hdot = tr["FN"], tr["Ff"], tr["pen"], tr["hdot"]
        s, ds, dpsi = X[is_], X[ids], X[idpsi]
        # -- select ----------------------------------------------------------------------
        dX[ipsi] = ca.if_else(clear, dpsi, 0.0)
        dX[is_] = ca.if_else(clear, ds, 0.0)
        dX[idpsi] = ca.if_else(clear, yy[0], 0.0)
        dX[ids] = ca.if_else(clear, yy[1], 0.0)
        R_loc = ca.if_else(clear, R_cl, R_id)
        big_end.append(ca.mtimes(_rot(dlt), R_loc))
        x_id = sc.displacement(th, r, l, ca)
        v_id = xp * w
        a_id = acc_id_of(alpha)
        x_cl = s - (l - r)
        outs["theta"].append(th)
        outs["x"].append(ca.if_else(clear, x_cl, x_id))
        outs["v"].append(ca.if_else(clear, ds, v_id))
        outs["a"].append(ca.if_else(clear, yy[1], a_id))
        outs["x_err"].append(ca.if_else(clear, x_cl - x_id, 0.0))
        outs["v_err"].append(ca.if_else(clear, ds - v_id, 0.0))
        outs["a_err"].append(ca.if_else(clear, yy[1] - a_id, 0.0))
        outs["F_contact"].append(ca.if_else(clear, FN, ca.fabs(S)))
        outs["pen"].append(ca.if_else(clear, ca.fmax(pen, 0.0), 0.0))
        outs["F_friction"].append(ca.if_else(clear, Ff, 0.0))
        outs["contact"].append(ca.if_else(clear, ca.if_else(pen > 0, 1.0, 0.0), 1.0))
        # energy (kinetic + elastic), for the conservation test
        T_kin += ca.if_else(clear, tr["Tk"], 0.5 * tr["m_id"] * w ** 2)
        V_el += ca.if_else(clear, ca.if_else(pen > 0, 0.4 * q["K_ln"][i] * ca.fmax(pen, 0) ** 2.5, 0.0), 0.0)
        max_pen = ca.fmax(max_pen, ca.if_else(clear, ca.fmax(pen, 0.0) / c, 0.0))
        imp_update.append((iimp, pen, hdot))

    outs_j = {n: [] for n in JOURNAL_OUTPUTS}
    free = q["film"]
    if not lateral:
        # lumped journals: m_j·q̈ = R_j + F_film + F_rub − m_j·g·ŷ (journal 5, ζ inert)
        for j in range(N_JOURNALS):
            ix, iy, ivx, ivy = idx_journal(j)
            Fbx, Fby, F_rub, delta = _journal_forces(X, U, q, om, j, j)
            m = q["m_journal"][j]
            dX[ix], dX[iy] = free * X[ivx], free * X[ivy]
            dX[ivx] = free * ((big_end[j][0] + Fbx + F_rub[0]) / m)
            dX[ivy] = free * ((big_end[j][1] + Fby + F_rub[1]) / m - q["g"])
            _journal_outputs(outs_j, X, om, j, delta)
    else:
        # -- journals' lateral block: A·a = Q_b − M_bm·f_ζ, q̈_b = a − g·ŷ, ζ̈ = f_ζ − M_mb·a
        #    (lumped: A = diag(m_journal), G = I, the rest zero ⇒ q̈ = (R_j + F_film + F_rub)/m − g·ŷ)
        nl, nbm = N_LAT, N_BMODES
        Lb, Kbb = mat("bend_L", nl), mat("bend_K", nl)
        Mbb_m = mat("bend_Mbm", nbm)
        Gb = mat("bend_G", 2 * N_THROWS)
        F_pin = [big_end[i][c] for i in range(N_THROWS) for c in range(2)]
        qb, Q_b, on = [], [], []
        for j in range(N_FE_JOURNALS):
            ix, iy, ivx, ivy = idx_journal(j)
            qb += [X[ix] + q["bend_beta"][0] * X[ivx], X[iy] + q["bend_beta"][0] * X[ivy]]   # K·(q + β·q̇)
        for j in range(N_FE_JOURNALS):
            jb = min(j, N_JOURNALS - 1)                # the 5th journal runs on bearing 4's film
            ix, iy, ivx, ivy = idx_journal(j)
            Fbx, Fby, F_rub, delta = _journal_forces(X, U, q, om, j, jb)
            for c, (Fb_c, Fr_c) in enumerate(((Fbx, F_rub[0]), (Fby, F_rub[1]))):
                row = 2 * j + c
                R_c = sum(Gb[row][k] * F_pin[k] for k in range(2 * N_THROWS))
                Q_b.append(R_c + Fb_c + Fr_c
                           - sum(Kbb[row][k] * qb[k] for k in range(nl)))
            on.append(q["journal_on"][j])
            if j < N_JOURNALS:
                _journal_outputs(outs_j, X, om, j, delta)
        zeta = [X[idx_bmode(m)[0]] for m in range(nbm)]
        zetad = [X[idx_bmode(m)[1]] for m in range(nbm)]
        f_z = [-q["bend_w2"][m] * zeta[m] - q["bend_cm"][m] * zetad[m]
               + sum(Gb[nl + m][k] * F_pin[k] for k in range(2 * N_THROWS)) for m in range(nbm)]
        Q_b = [Q_b[k] - sum(Mbb_m[k][m] * f_z[m] for m in range(nbm)) for k in range(nl)]
        # A = L·diag(D)·Lᵀ factored at parameter time: two triangular solves
        z = []
        for i in range(nl):
            z.append(Q_b[i] - sum(Lb[i][k] * z[k] for k in range(i)))
        a_b = [None] * nl
        for i in reversed(range(nl)):
            a_b[i] = z[i] / q["bend_D"][i] - sum(Lb[k][i] * a_b[k] for k in range(i + 1, nl))
        a_act = []                                      # a of the journals as they move (held: g·ŷ)
        for j in range(N_FE_JOURNALS):
            ix, iy, ivx, ivy = idx_journal(j)
            act = free * on[j]
            dX[ix], dX[iy] = act * X[ivx], act * X[ivy]
            dX[ivx] = act * a_b[2 * j]
            dX[ivy] = act * (a_b[2 * j + 1] - q["g"])
            a_act += [dX[ivx], dX[ivy] + q["g"]]
        for m in range(nbm):
            iz, izd = idx_bmode(m)
            dX[iz] = zetad[m]
            dX[izd] = f_z[m] - sum(Mbb_m[k][m] * a_act[k] for k in range(nl))
    dX[IDX_TAU] = ca.SX(1.0)
    f = ca.Function("ct_rhs", [X, U, P], [ca.vertcat(*dX)], ["x", "u", "p"], ["xdot"])
    y = [T_me, T_ce]
    for nme in THROW_OUTPUTS:
        y += outs[nme]
    for nme in JOURNAL_OUTPUTS:
        y += outs_j[nme]
    y += [T_kin + V_el, max_pen]
    g = ca.Function("ct_out", [X, U, P], [ca.vertcat(*y)], ["x", "u", "p"], ["y"])
    return f, g, imp_update, (X, U, P)


_CACHE = {}
_IMPACT = {}


def impact_function(lateral: bool = False, _built=None):
    """CasADi function (x, ẋ, p) → (pen, ḣ, ḧ) of the four pin contacts: penetration [m]
    (negative: gap), its rate [m/s] from the positions and velocities of x, and the rate's
    derivative along ẋ [m/s²] — what the Lankarani–Nikravesh impact-velocity update needs."""
    if lateral not in _IMPACT:
        if _built is None:
            functions(lateral)
        else:
            imp, X, P = _built
            XD = ca.SX.sym("xd", NX)
            pen = ca.vertcat(*[p for _, p, _ in imp])
            hd = ca.vertcat(*[hd for _, _, hd in imp])
            _IMPACT[lateral] = ca.Function("pin_impact", [X, XD, P], [pen, hd, ca.jtimes(hd, X, XD)])
    return _IMPACT[lateral]


def impact_speed(pen0, hd0, hdd0, pen1, h, ops=ca):
    """ḣ⁻ of a contact that begins within a step of length h (pen0 ≤ 0 < pen1): the
    approach speed at the instant the gap closes, ḣ0 + ḧ0·τ with τ from the penetration
    interpolated linearly over the step. Free flight before that instant (no contact
    force at the step's start), so ḣ0, ḧ0 of the start state carry it to second order;
    ḣ at the step's end would include up to one step of contact braking (first order)."""
    tau = h * (-pen0) / ops.fmax(pen1 - pen0, 1e-30)
    return hd0 + hdd0 * tau


def functions(lateral: bool = False):
    """(rhs, outputs, rk4_substep) CasADi functions, built once per process and variant
    (``lateral``: with the journals' lateral block, see :func:`_model`)."""
    if lateral not in _CACHE:
        f, g, imp, (X, U, P) = _model(lateral)
        h = ca.SX.sym("h")
        k1 = f(X, U, P)
        k2 = f(X + 0.5 * h * k1, U, P)
        k3 = f(X + 0.5 * h * k2, U, P)
        k4 = f(X + h * k3, U, P)
        Xn = X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        # Lankarani–Nikravesh memory: where a pin contact begins within the substep, ḣ⁻ is
        # the approach speed at the instant the gap closes (:func:`impact_speed`). ḣ at the
        # substep's end (the former rule) is first order in the substep (measured: ζ of the
        # default train +2.2 % at 25 µs against 5 µs steps with it)
        imp_fn = impact_function(lateral, (imp, X, P))
        pen0, hd0, hdd0 = imp_fn(X, k1, P)
        pen1, _, _ = imp_fn(Xn, k1, P)
        v_imp = impact_speed(pen0, hd0, hdd0, pen1, h)
        for m, (iimp, _, _) in enumerate(imp):
            Xn[iimp] = ca.if_else(ca.logic_and(pen0[m] <= 0, pen1[m] > 0), v_imp[m], Xn[iimp])
        pre = "ctb" if lateral else "ct"
        f = ca.Function(f"{pre}_rhs", [X, U, P], [f(X, U, P)], ["x", "u", "p"], ["xdot"])
        g = ca.Function(f"{pre}_out", [X, U, P], [g(X, U, P)], ["x", "u", "p"], ["y"])
        rk4 = ca.Function(f"{pre}_rk4", [X, U, P, h], [Xn], ["x", "u", "p", "h"], ["x_next"])
        _CACHE[lateral] = (f, g, rk4)
    return _CACHE[lateral]


def uses_lateral_block(p: CrankTrainParams) -> bool:
    """Which stepper variant p runs: the journals' lateral block for the FE shaft."""
    return p.shaft_model == "fe"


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


#: math backend of the ops-generic functions below for plain floats (``casadi`` serves the
#: native FMU with the same expressions)
MATH_OPS = SimpleNamespace(sin=math.sin, cos=math.cos, sqrt=math.sqrt, asin=math.asin, exp=math.exp,
                           fmax=max, fabs=abs, fmod=math.fmod, if_else=lambda c, a, b: a if c else b,
                           logic_and=lambda a, b: a and b, logic_not=lambda a: not a,
                           solve=np.linalg.solve, vector=lambda v: np.array(v, dtype=float))


def contact_lambda(p, codes, E_eff, ops=MATH_OPS):
    """Fastest pin-contact mode √(k/m) + c/m [1/s] at a penetration of 20 % of the
    clearance (the blow-up guard sits far beyond), over the clearance throws (0 without).
    ``p``: CrankTrainParams' attributes (floats or CasADi symbols), ``codes`` each throw's
    :data:`pin_contact.MODEL_CODE`, ``E_eff`` the pair's effective modulus [Pa]."""
    lam = 0.0
    for i in range(N_THROWS):
        clear = p.clearance[i] > 0
        c = ops.if_else(clear, p.clearance[i], 1.0)       # ideal joints: any value, unused
        h = 0.2 * c
        m_rec = ops.if_else(clear, p.m_rec[i], 1.0)
        m_se = ops.if_else(clear, p.m_small_end[i], 0.5)
        m = m_se * (m_rec - m_se) / m_rec                  # reduced mass of the pair
        e_r, v0 = p.restitution[i], pc.V_MIN_IMPACT
        K = pc.ln_stiffness(p.R_pin, c, E_eff, ops)
        k_ln = 1.5 * K * ops.sqrt(h)                      # dF/dh of K·h^1.5
        cd_ln = K * h ** 1.5 * 3 * (1 - e_r ** 2) / (4 * v0)
        k_efm = pc.efm_stiffness(h, c, E_eff, p.L_pin, ops=ops) * 2.0    # ≈ d(K(h)·h)/dh
        cd_efm = ops.if_else(codes[i] == pc.MODEL_CODE["hybrid"], p.C_max,
                             0.75 * k_efm / 2 * (1 - e_r ** 2) * ops.exp(2 * (1 - e_r)) * h / v0)
        ln = codes[i] == pc.MODEL_CODE["ln"]
        k, cd = ops.if_else(ln, k_ln, k_efm), ops.if_else(ln, cd_ln, cd_efm)
        lam = ops.if_else(clear, ops.fmax(lam, ops.sqrt(k / m) + cd / m), lam)
    return lam


def initial_state(p, Ks, ops=MATH_OPS):
    """Rigid rotation at omega0, sections pre-twisted by T_initial, journals centred,
    clearance joints at the ideal-joint position (pin centred in the bushing).

    ``p``: CrankTrainParams' attributes (floats, or CasADi symbols with ``ops = casadi``
    plus ``solve``/``vector``), ``Ks``: the shaft block's stiffness without the hub row
    and column (4 × 4, :func:`shaft_matrices`)."""
    x = [0.0] * NX
    T = p.T_initial
    ang = -T / p.k_motor_shaft
    x[idx_angle(0)] = ang
    ang = ang - T / p.k_coupling
    x[idx_angle(1)] = ang
    # shaft: each throw takes T / N_THROWS, hub_c carries T (the modes are not
    # loaded statically: no boundary–mode stiffness coupling)
    d = ops.solve(Ks, ops.vector([-T / N_THROWS] * N_THROWS))
    for i in range(N_THROWS):
        x[idx_angle(2 + i)] = ang + d[i]
    for k in range(N_CHAIN):
        x[idx_speed(k)] = p.omega0
    for i in range(N_THROWS):
        # math.radians(a) is a * (pi / 180)
        th = x[idx_angle(2 + i)] + (p.crank_phase_deg[i] - p.cylinder_angle_deg[i]) * (math.pi / 180.0)
        s = p.r * ops.cos(th) + ops.sqrt(p.l ** 2 - (p.r * ops.sin(th)) ** 2)
        psi = -ops.asin(p.r * ops.sin(th) / p.l)
        xp = sc.dx_dtheta(th, p.r, p.l, ops=ops)
        ipsi, is_, idpsi, ids, _ = idx_clear(i)
        x[ipsi], x[is_] = psi, s
        # ψ̇ from differentiating sin ψ = −(r/l) sin θ
        x[idpsi] = -p.r * ops.cos(th) * p.omega0 / (p.l * ops.cos(psi))
        x[ids] = xp * p.omega0
    return ops.vector(x)


class CrankTrain:
    """Communication-step integrator of the crank train.

    ``library``: a compiled stepper (:class:`cosimshaft.fmubuild.cranktrain_c.CompiledStepper`);
    None evaluates the same CasADi functions in CasADi's virtual machine.
    """

    def __init__(self, p: CrankTrainParams, library=None):
        self.p = p
        self.pvec = param_vector(p)
        self.lib = library
        M, K = torsional_matrices(p)
        self.omega_torsion_max = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)))
        self.omega_contact_max = self._contact_eigen_estimate()
        self._inv_mj = 1.0 / np.asarray(p.m_journal, dtype=float)
        if p.shaft_model == "fe":       # the lateral block's matrices for its exact |λ|_max
            self._bend = bending_matrices(p)
            self._bend_M = fe_lateral()[0].M
        self._sub_key, self._sub_n = None, 0
        self._lam_rub = float(np.max(np.sqrt(p.K_rub * self._inv_mj) + p.C_rub * self._inv_mj))
        self.x = self.initial_state()
        self.u = np.zeros(NU)
        self.n_sub = 0

    def _fe_bending_lambda(self, u: np.ndarray | None) -> float:
        """|λ|_max of the FE shaft's lateral block (journals + bending modes, shaft damping
        β·K) on the films of u (journal 5 on bearing 4's K, C), computed exactly from the
        2·N_BEND state matrix, and the same with the rub contact (K_rub, C_rub) engaged on
        every journal; u None: rigid journals (the modes alone)."""
        bm = self._bend
        if u is None:
            return float(np.max(np.sqrt(bm["w2"]) + bm["cm"]))
        M = self._bend_M
        K = np.zeros((N_BEND, N_BEND))
        C = np.zeros((N_BEND, N_BEND))
        K[:N_LAT, :N_LAT], C[:N_LAT, :N_LAT] = bm["K"], bm["C"]
        K[N_LAT:, N_LAT:], C[N_LAT:, N_LAT:] = np.diag(bm["w2"]), np.diag(bm["cm"])
        nb = len(BEARING_PORTS)
        for j in range(N_FE_JOURNALS):
            b0 = 2 + N_THROWS + nb * min(j, N_JOURNALS - 1)
            s = slice(2 * j, 2 * j + 2)
            K[s, s] += u[b0 + 2:b0 + 6].reshape(2, 2)
            C[s, s] += u[b0 + 6:b0 + 10].reshape(2, 2)
        lam = 0.0
        Minv = np.linalg.inv(M)
        for k_add, c_add in ((0.0, 0.0), (self.p.K_rub, self.p.C_rub)):
            Kr, Cr = K.copy(), C.copy()
            Kr[np.arange(N_LAT), np.arange(N_LAT)] += k_add
            Cr[np.arange(N_LAT), np.arange(N_LAT)] += c_add
            S = np.block([[np.zeros((N_BEND, N_BEND)), np.eye(N_BEND)], [-Minv @ Kr, -Minv @ Cr]])
            lam = max(lam, float(np.max(np.abs(np.linalg.eigvals(S)))))
        return lam

    def _contact_eigen_estimate(self) -> float:
        """:func:`contact_lambda` of the parameters."""
        p = self.p
        E_eff = pc.effective_modulus(p.E_pin, p.nu_pin, p.E_bush, p.nu_bush)
        return contact_lambda(p, [pc.MODEL_CODE[m] for m in p.contact_model], E_eff)

    def initial_state(self) -> np.ndarray:
        """Rigid rotation at omega0, sections pre-twisted by T_initial, journals centred,
        clearance joints at the ideal-joint position (:func:`initial_state`)."""
        return initial_state(self.p, shaft_matrices(self.p)["K"][1:, 1:])

    # CasADi functions only when needed: with a compiled library no CasADi object lives
    # in the instance (a host's interpreter shutdown then has nothing of CasADi's to free)
    @property
    def f(self):
        return functions(uses_lateral_block(self.p))[0]

    @property
    def g(self):
        return functions(uses_lateral_block(self.p))[1]

    @property
    def rk4(self):
        return functions(uses_lateral_block(self.p))[2]

    def substeps(self, dt: float, u: np.ndarray) -> int:
        if self.p.shaft_model == "fe" and self.p.journal_support == "film":
            # the lateral block's exact |λ|max costs an eigen-solve: redo it only when a film
            # K (C) entry moved by more than FE_LAMBDA_RTOL of the largest K (C) since the last
            # one (the λ used carries the margin FE_LAMBDA_MARGIN for that drift)
            kc = u[_FILM_KC].reshape(N_JOURNALS, len(BEARING_PORTS) - 2)
            last = self._sub_key
            if last is not None and last[0] == dt and kc.tobytes() == last[2]:
                return self._sub_n                        # unchanged K, C (linear films)
            if (last is None or last[0] != dt
                    or any(np.max(np.abs(kc[:, s] - last[1][:, s])) > FE_LAMBDA_RTOL * np.max(np.abs(last[1][:, s]))
                           for s in (slice(0, 4), slice(4, 8)))):
                self._sub_key, self._sub_n = (dt, kc.copy(), kc.tobytes()), self._substeps(dt, u)
            return self._sub_n
        # the film K, C inputs rarely change (linear mode: never): reuse the last count
        key = (dt, u[_FILM_KC].tobytes()) if self.p.journal_support == "film" else dt
        if key != self._sub_key:
            self._sub_key, self._sub_n = key, self._substeps(dt, u)
        return self._sub_n

    def _substeps(self, dt: float, u: np.ndarray) -> int:
        """RK4 substeps for one communication step dt.

        Stability: RK4's region reaches |h·λ| ≈ 2.8 on both axes; we keep h·λ_max ≤ 1.0
        with λ_max the largest of the torsional chain's top frequency, the film
        (2√(‖K‖/m) + 2‖C‖/m per journal, K, C from the bearing inputs), the rub contact
        (√(K_rub/m) + C_rub/m) and the pin contacts (√(k/m) + c/m at 20 % of the
        clearance). Accuracy: h ≤ max_substep.

        FE shaft: the journals are coupled through the shaft, so the film and rub terms are
        replaced by the exact |λ|_max of the lateral block (:meth:`_fe_bending_lambda`: shaft
        bending + films, and with the rub engaged) times FE_LAMBDA_MARGIN, recomputed only
        when a film K or C entry moves by more than FE_LAMBDA_RTOL (:meth:`substeps`).
        """
        p = self.p
        terms = [(self.omega_torsion_max, self._torsion_driver()),
                 (self.omega_contact_max, "the pin contacts (clearance_i, E_pin, E_bush, restitution_i, C_max)")]
        if p.shaft_model == "fe":
            terms.append((FE_LAMBDA_MARGIN * self._fe_bending_lambda(u if p.journal_support == "film" else None),
                          "the FE shaft's lateral block (bending, film inputs K, C, K_rub, C_rub)"))
        elif p.journal_support == "film":
            nb = len(BEARING_PORTS)
            b = np.abs(u[2 + N_THROWS:2 + N_THROWS + nb * N_JOURNALS].reshape(N_JOURNALS, nb))
            Kn, Cn = b[:, 2:6].max(axis=1), b[:, 6:10].max(axis=1)
            terms += [(float(np.max(2.0 * np.sqrt(Kn * self._inv_mj) + 2.0 * Cn * self._inv_mj)),
                       "the film inputs K, C (the bearing's coefficients over m_journal)"),
                      (self._lam_rub, f"the rub contact (K_rub = {p.K_rub:g} N/m, C_rub = {p.C_rub:g} N.s/m)")]
        lam, driver = max(terms, key=lambda t: t[0] if math.isfinite(t[0]) else math.inf)
        # (1 − 1e-9): a host's dt a few ulp above a multiple of max_substep (libcosim's
        # integer-nanosecond clock) must not add a substep
        n_accuracy, n_stability = dt / p.max_substep * (1 - 1e-9), dt * lam / 1.0
        if not n_accuracy <= MAX_SUBSTEPS:
            raise SubstepLimit(f"max_substep = {p.max_substep:g} s asks {math.ceil(n_accuracy):.3g} RK4 "
                               f"substeps for a step of {dt:g} s (at most {MAX_SUBSTEPS})")
        if not n_stability <= MAX_SUBSTEPS:
            raise SubstepLimit(f"{n_stability:.3g} RK4 substeps needed for a step of {dt:g} s by {driver} "
                               f"(h·λ ≤ 1 with λ = {lam:.3g} 1/s; at most {MAX_SUBSTEPS})")
        return max(1, math.ceil(n_accuracy), math.ceil(n_stability))

    def _torsion_driver(self) -> str:
        """The torsional chain's stiffest section, for messages."""
        p = self.p
        k = {"k_motor_shaft": p.k_motor_shaft, "k_coupling": p.k_coupling, "k_crank_input": p.k_crank_input,
             **{f"k_crank_{i + 1}": v for i, v in enumerate(p.k_crank)}}
        name = max(k, key=k.get)
        return f"the torsional chain (stiffest section {name} = {k[name]:g} N.m/rad)"

    def set_reference(self, u: np.ndarray, y_now: np.ndarray | None = None) -> None:
        """Fill the references of u from the current state: journal states (q_k, q̇_k)
        for the film Jacobian, piston positions x_k for the gas-force slope (from
        ``y_now``, the outputs at the current state, when the caller has them)."""
        u[_REF_U] = self.x[_REF_X]
        if np.any(u[_U_SLOPE:_U_XREF]):
            y = self.outputs(u) if y_now is None else y_now
            u[_U_XREF:_U_XREF + N_THROWS] = y[_OUT_X]

    def step(self, dt: float, u: np.ndarray, y_now: np.ndarray | None = None) -> int:
        """Advance the state by dt with inputs u (held over the step); returns substeps.
        ``y_now``: the outputs at the current state, if known (saves one evaluation)."""
        u = np.asarray(u, dtype=float).copy()
        self.set_reference(u, y_now)
        n = self.substeps(dt, u)
        x = self.x.copy()
        x[IDX_TAU] = 0.0
        if self.lib is not None:
            x = self.lib.step(x, u, self.pvec, dt / n, n)
        else:
            h = dt / n
            for _ in range(n):                # reference path only (no compiled library)
                x = np.asarray(self.rk4(x, u, self.pvec, h)).ravel()
        self.x = x
        self.u = u
        self.n_sub = n
        return n

    def outputs(self, u: np.ndarray | None = None) -> np.ndarray:
        u = self.u if u is None else np.asarray(u, dtype=float)
        if self.lib is not None:
            return self.lib.outputs(self.x, u, self.pvec)
        return np.asarray(self.g(self.x, u, self.pvec)).ravel()

    def derivative(self, u: np.ndarray | None = None) -> np.ndarray:
        u = self.u if u is None else np.asarray(u, dtype=float)
        return np.asarray(self.f(self.x, u, self.pvec)).ravel()

    def output(self, name: str) -> float:
        return float(self.outputs()[OUTPUT_NAMES.index(name)])
