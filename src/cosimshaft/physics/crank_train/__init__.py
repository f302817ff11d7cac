"""Crank train: four slider-crank throws with crosshead-pin clearance on a lumped
torsional chain and lumped main journals, or on the FE crankshaft spinning as one
flexible body; the journals loaded by the throws, the oil film and rub-impact. SI units.

Torsional chain (angles positive in the direction of rotation)::

    motor rotor ─k_ms,c_ms─ hub_m ─k_c,c_c (elastic coupling)─ hub_c ─k_s0,c_s0─
        throw 1 ─k_s,c_s─ throw 2 ─k_s,c_s─ throw 3 ─k_s,c_s─ throw 4

The motor rotor angle and speed are inputs (MotorDrive FMU); the torque in the
motor-shaft section is the coupling *motor-end torque* ``T_motor_end`` and the one in
the hub_c → crankshaft section the *crank-end torque* ``T_crank_end``.

*Shaft model* (``shaft_model``).

* ``lumped``: the part hub_c → throws is one linear block M_s q̈ + C_s q̇ + K_s q = Q over
  q = (φ_hub_c, φ_1 … φ_4, η_1 … η_N_MODES), M_s = diag(J_hub_crank, J_throw), K_s, C_s the
  chain sections above (k_crank_input, k_crank, c_crank_input, c_crank); the modal
  coordinates η are inert. The journals are point masses (below).
* ``fe``: the FE crankshaft of the default geometry as one reduced body spinning with the
  crank angle (:mod:`.model_body` over :mod:`cosimshaft.physics.spinning_body`): journal
  and pin centres plus N_BODY_MODES fixed-interface modes, in a frame that turns with the
  coupling seat (φ_hub_c, J_hub_crank added); the throws' joints at the deformed pins, the
  films and rub at the five journals; damping β·K with β = (c_crank_input +
  Σc_crank)/(k_crank_input + Σk_crank). J_throw, k_crank_input, k_crank and m_journal are
  not used. Its own variants on films (``ctb``) and on rigid journals (``ctr``).

The lumped model (the rest of this section): the throws' slider-crank or clearance terms
add to the throw rows (their effective inertia and generalised force, the clearance
joint's conrod and crosshead DOFs eliminated per throw); the block is solved by
eliminating η (mass-normalised modes: η̈ = −ω_m² η − c_m η̇ − M_mb q̈_b) and an LDLᵀ solve
of the 5 × 5 rest.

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

*Lumped journals* (bearing frame: x horizontal along the cylinder axis, y up):
m_j·q̈ = R_j + F_film + F_rub − m_j·g·ŷ, each throw's whole load (the big-end force R_j)
on its own journal.

The film force uses the bearing's Jacobian (README, the coupling of the films): F_film ≈ F_k − K·(q − q_k) −
C·(q̇ − q̇_k), q_k the state the bearing saw at the start of the step; the stiff rub contact
F_rub = −(K_rub·δ + C_rub·δ̇)·n − μ_rub·|F_n|·t acts when the eccentricity exceeds the
bearing clearance by δ > 0, and its friction moment −μ_rub·|F_n|·R on the spin of the
throw the journal turns with (output ``M_rub_j``; fe: on the journal's own spin).

Stepping: classical RK4 substeps of one CasADi function of (x, u, p, h) per variant
(lumped, fe on films, fe on rigid journals: :func:`variant`) — parameters are an input
vector, so the functions are code-generated to C once at build time, the compiled driver
picking the variant from the parameter vector
(:mod:`cosimshaft.fmubuild.cranktrain_c`) and evaluated by CasADi's virtual machine
otherwise. The impact velocity of each pin contact (ḣ⁻ of Lankarani–Nikravesh) is
a state updated after each substep: in the substep where a contact begins, the approach
speed at the instant the gap closes (:func:`impact_speed`), so the contact's damping does
not depend on the substep. The FE body on films has a second substep, implicit–explicit
(:mod:`.imex`: the films' damping implicit, ARK4(3)6L[2]SA), which :meth:`CrankTrain.plan`
takes where it is the cheaper (``fe_stepper``). Substep count: see :meth:`CrankTrain.plan`.

Modules: :mod:`.params` (CrankTrainParams, parameter_rules), :mod:`.layout` (sizes as
data, :class:`Layout`: 1 to MAX_THROWS throws, DEFAULT_LAYOUT the four above; the input,
state, output and parameter-vector layouts), :mod:`.matrices` (shaft and torsional
matrices, the FE body's constants and substep bound; param_vector), :mod:`.model` (the
lumped CasADi equations), :mod:`.model_body` (the fe ones), :mod:`.equations` (the
variants' functions), :mod:`.imex` (the FE body's implicit–explicit substep),
:mod:`.stepper` (the CasADi functions, initial state, CrankTrain).
Every name is re-exported here.
"""
from __future__ import annotations

# ruff: noqa: F401 -- this module's purpose is the re-export
from .layout import (_BX, _CB, _FILM, _FILM_KC, _J5, _JB, _MB, _OUT_X, _PARRAYS, _PSCALARS, _REF_U, _REF_X,
                     _U_FRAME, _U_SLOPE, _U_XREF, BEARING_PORTS, DEFAULT_LAYOUT, FE_LAYOUT, FILLET_OUTPUTS,
                     IDX_TAU, JOURNAL_OUTPUTS, MAX_THROWS, N_BODY_EXTRA, Layout, Unpacked,
                     N_BODY_MODES, N_CHAIN, N_FE_JOURNALS, N_JOURNALS, N_LAT, N_MODES, N_SHAFT, N_THROWS, NP, NU,
                     NX, OUTPUT_NAMES, P_LATERAL, THROW_OUTPUTS, _unpack, idx_angle, idx_body, idx_clear,
                     idx_journal, idx_mode, idx_speed, param_index, u_index)
from .params import (FE_ONLY_DEFAULT, FE_STEPPERS, JOURNAL_SUPPORTS, MATH_OPS, SHAFT_MODELS, CrankTrainParams, _four, fe_shaft_geometry,
                     parameter_rules)
from .matrices import (_FE, CASADI_OPS, NUMPY_OPS, body_bound_terms, body_lambda, body_unit_twist, fe_body,
                       fe_shaft, param_entries, param_vector, shaft_block, shaft_matrices, torsional_chain_matrices,
                       torsional_matrices)
from .model import JOURNAL_RADIUS, _film_and_rub, _journal_forces, _journal_outputs, _ldl_solve, _rot
from .equations import _model
from .model_body import body_equations, coordinate_slots, journal_rate_slots
from .stepper import (_CACHE, _IMPACT, FE_H_LAMBDA, MAX_SUBSTEPS, CrankTrain, SubstepLimit, contact_lambda, functions,
                      imex_function, impact_function, impact_speed, initial_state, rk4_impact_step, rub_lambda, uses_lateral_block,
                      variant)
