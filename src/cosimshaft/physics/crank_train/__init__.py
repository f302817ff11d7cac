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
bearing clearance by δ > 0, and its friction moment −μ_rub·|F_n|·R on the spin of the
throw the journal turns with (output ``M_rub_j``). The block is solved with A = M_bb − M_bm·M_mb factored (LDLᵀ)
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

Modules: :mod:`.params` (CrankTrainParams, parameter_rules), :mod:`.layout` (sizes; the
input, state, output and parameter-vector layouts), :mod:`.matrices` (shaft, bending and
torsional matrices; param_vector), :mod:`.model` (the CasADi equations), :mod:`.stepper`
(the CasADi functions, initial state, CrankTrain). Every name is re-exported here.
"""
from __future__ import annotations

# ruff: noqa: F401 -- this module's purpose is the re-export
from .layout import (_BX, _CB, _FILM, _FILM_KC, _J5, _JB, _MB, _OUT_X, _PARRAYS, _PSCALARS, _REF_U, _REF_X,
                     _U_FRAME, _U_SLOPE, _U_XREF, BEARING_PORTS, IDX_TAU, JOURNAL_OUTPUTS, N_BODY_EXTRA,
                     N_BODY_MODES, N_CHAIN, N_FE_JOURNALS, N_JOURNALS, N_LAT, N_MODES, N_SHAFT, N_THROWS, NP, NU,
                     NX, OUTPUT_NAMES, P_LATERAL, THROW_OUTPUTS, _unpack, idx_angle, idx_body, idx_clear,
                     idx_journal, idx_mode, idx_speed, param_index, u_index)
from .params import (JOURNAL_SUPPORTS, MATH_OPS, SHAFT_MODELS, CrankTrainParams, _four, fe_shaft_geometry,
                     parameter_rules)
from .matrices import (_FE, CASADI_OPS, NUMPY_OPS, body_bound_terms, body_lambda, body_unit_twist, fe_body,
                       fe_shaft, param_entries, param_vector, shaft_block, shaft_matrices, torsional_chain_matrices,
                       torsional_matrices)
from .model import JOURNAL_RADIUS, _film_and_rub, _journal_forces, _journal_outputs, _ldl_solve, _rot
from .equations import _model
from .model_body import body_equations, coordinate_slots
from .stepper import (_CACHE, _IMPACT, MAX_SUBSTEPS, CrankTrain, SubstepLimit, contact_lambda, functions,
                      impact_function, impact_speed, initial_state, rk4_impact_step, rub_lambda, uses_lateral_block)
