"""Crosshead-pin clearance contact: normal-force laws and friction (paper §2.1). SI units.

Geometry (paper eq. 1): e = r_pin − r_bushing (pin centre relative to the bushing
centre), penetration h = |e| − c with c the radial clearance (bushing radius minus pin
radius), normal n = e/|e|, normal velocity ḣ = (ṙ_pin − ṙ_bushing)·n, tangential
(sliding) velocity at the contact point v_t = (ṙ_pin − ṙ_bushing)·t − ψ̇·R_bushing with
t = n rotated by +90° and ψ̇ the conrod's angular speed (the pin is fixed in the
crosshead, the bushing turns with the conrod).

Normal-force laws (F_N ≥ 0 pushes pin and bushing apart, zero when h ≤ 0):

``ln``  Lankarani–Nikravesh: F = K·h^1.5·(1 + 3(1 − e_r²)/4 · ḣ/ḣ⁻), with the
        Hertz stiffness of a pin in a conforming bushing as used for revolute clearance
        joints (Flores): K = 4/(3(σ_p + σ_b))·sqrt(R_p·R_b/(R_b − R_p)), σ = (1 − ν²)/E,
        and ḣ⁻ the normal velocity when the contact began (kept as a state).
``efm`` Improved elastic foundation (paper eq. 3, made dimensionally consistent):
        the paper's E* is the compliance (1 − ν_p²)/E_p + (1 − ν_b²)/E_b [1/Pa]; we use
        the effective modulus E_eff = 1/E* [Pa] and the pin (bushing) length L:
        K(h) = (π/8)·E_eff·L·sqrt(2h(3c + 2h)² / (c + h)³)  [N/m],   F = K(h)·h
        (the foundation model is linear in h with an h-dependent stiffness), with the
        paper's damping C = 0.75·K(1 − e_r²)·exp(2(1 − e_r))·h / ḣ⁻, F += C·ḣ.
``hybrid`` The paper's ADAMS form (eqs. 2, 11, 12): the EFM elastic force plus the step
        damping C(h) = step(h, 0, 0, h_max, C_max)·ḣ.

Friction (paper eqs. 4–5, modified Coulomb with stiction, continuous): F_t = μ(v_t)·F_N
along t, with the signed coefficient μ (opposing v_t)::

    |v| > v_d:        μ = −μ_d·sign(v)
    v_s ≤ |v| ≤ v_d:  μ = −[μ_d + (μ_s − μ_d)·u²(3 − 2u)]·sign(v),  u = (|v| − v_d)/(v_s − v_d)
    |v| < v_s:        μ = μ_s − 2μ_s·w²(3 − 2w),  w = (v + v_s)/(2 v_s)

The printed eq. 5 has its first condition reversed (|v| ≤ v_d) and its middle line's
braces misplaced (that form jumps at v_s); the form above is the continuous one of
Ambrósio that the paper cites, and it reproduces the printed stiction line exactly.
The printed eq. 4 applies sign(v) twice; we apply it once (μ is signed).

Every function takes a math backend ``ops`` (numpy or casadi) so the same expressions
are tested in numpy and code-generated into the stepper.
"""
from __future__ import annotations

import math

import numpy as np

MODELS = ("ln", "efm", "hybrid")
#: m/s, floor of the impact velocity ḣ⁻ in the hysteresis damping: a pin that comes
#: into contact at rest (persistent gas load) would otherwise get unbounded damping
V_MIN_IMPACT = 0.1
MODEL_CODE = {m: i for i, m in enumerate(MODELS)}


def _where(ops, cond, a, b):
    return np.where(cond, a, b) if ops is np else ops.if_else(cond, a, b)


def effective_modulus(E_pin: float, nu_pin: float, E_bush: float, nu_bush: float) -> float:
    """E_eff = 1 / ((1 − ν_p²)/E_p + (1 − ν_b²)/E_b) [Pa]."""
    return 1.0 / ((1.0 - nu_pin ** 2) / E_pin + (1.0 - nu_bush ** 2) / E_bush)


def ln_stiffness(R_pin: float, clearance: float, E_eff: float, ops=math):
    """Hertz stiffness for a pin in a conforming bushing [N/m^1.5] (Flores form).

    4/(3(σ_p + σ_b)) = (4/3)·E_eff with σ = (1 − ν²)/E."""
    R_b = R_pin + clearance
    return 4.0 / 3.0 * E_eff * ops.sqrt(R_pin * R_b / clearance)


def efm_stiffness(h, clearance, E_eff, length, ops=np):
    """Improved elastic-foundation stiffness K(h) [N/m] (paper eq. 3, consistent units)."""
    hp = ops.fmax(h, 0.0) if ops is not np else np.maximum(h, 0.0)
    return math.pi / 8.0 * E_eff * length * ops.sqrt(2.0 * hp * (3.0 * clearance + 2.0 * hp) ** 2
                                                     / (clearance + hp) ** 3)


def step3(x, x0, y0, x1, y1, ops=np):
    """ADAMS STEP: cubic from (x0, y0) to (x1, y1), flat outside (paper eq. 12)."""
    u = (x - x0) / (x1 - x0)
    u = np.clip(u, 0.0, 1.0) if ops is np else ops.fmin(ops.fmax(u, 0.0), 1.0)
    return y0 + (y1 - y0) * u * u * (3.0 - 2.0 * u)


def normal_force(model: int, h, hdot, hdot_impact, *, K_ln, restitution, clearance, E_eff,
                 length, C_max, h_max, v_min=V_MIN_IMPACT, ops=np):
    """Normal contact force F_N ≥ 0 [N] for penetration h [m] and its rate ḣ [m/s].

    ``model``: 0 ln, 1 efm, 2 hybrid (may be symbolic: all three are evaluated and
    one is selected). ``hdot_impact``: ḣ⁻ at the start of the contact, floored at
    ``v_min`` so a contact that started at rest does not get infinite damping.
    """
    hp = np.maximum(h, 0.0) if ops is np else ops.fmax(h, 0.0)
    v0 = np.maximum(np.abs(hdot_impact), v_min) if ops is np else ops.fmax(ops.fabs(hdot_impact), v_min)
    e = restitution
    f_ln = K_ln * hp ** 1.5 * (1.0 + 3.0 * (1.0 - e * e) / 4.0 * hdot / v0)
    K_efm = efm_stiffness(hp, clearance, E_eff, length, ops)
    damp_efm = 0.75 * K_efm * (1.0 - e * e) * (np.exp(2.0 * (1.0 - e)) if ops is np else ops.exp(2.0 * (1.0 - e))) * hp / v0
    f_efm = K_efm * hp + damp_efm * hdot
    f_hyb = K_efm * hp + step3(hp, 0.0, 0.0, h_max, C_max, ops) * hdot
    f = _where(ops, model < 0.5, f_ln, _where(ops, model < 1.5, f_efm, f_hyb))
    f = np.maximum(f, 0.0) if ops is np else ops.fmax(f, 0.0)     # contact cannot pull
    return _where(ops, h > 0.0, f, 0.0 * f)


def friction_coefficient(v, mu_s, mu_d, v_s, v_d, ops=np):
    """Signed friction coefficient μ(v) of the modified Coulomb law (see module doc)."""
    av = np.abs(v) if ops is np else ops.fabs(v)
    sgn = np.sign(v) if ops is np else ops.sign(v)
    w = (v + v_s) / (2.0 * v_s)
    stick = mu_s - 2.0 * mu_s * w * w * (3.0 - 2.0 * w)
    u = (av - v_d) / (v_s - v_d)
    trans = -(mu_d + (mu_s - mu_d) * u * u * (3.0 - 2.0 * u)) * sgn
    slide = -mu_d * sgn
    return _where(ops, av < v_s, stick, _where(ops, av <= v_d, trans, slide))
