r"""Induction motor with its electrical transients: the fifth-order model (stator and
rotor flux linkages, rotor speed) in the stator's stationary αβ frame, on a supply with
switch-on, voltage dip, terminal short circuits and reclosing.

SI units; per-phase equivalent-circuit values of the star equivalent (Ω at the supply
frequency f_grid); space vectors amplitude-invariant (|v| = phase peak voltage).

    dψ_s/dt = v_s − R_s i_s
    dψ_r/dt = −R_r i_r + j ω_e ψ_r          (ω_e = poles/2 · ω, electrical rotor speed)
    ψ_s = L_s i_s + L_m i_r,  ψ_r = L_m i_s + L_r i_r,  L_s = L_ls + L_m, L_r = L_lr + L_m
    T_em = 3/2 · poles/2 · (ψ_sα i_sβ − ψ_sβ i_sα)

The stationary frame keeps unbalanced supplies exact (a line-to-line fault is v_β = 0);
the state's own frequency is the supply's, so RK4 needs h·ω_s ≤ DQ_H_OMEGA.

Supply (phase a at its positive peak at t = 0): zero before ``t_on`` (the de-energised
machine: zero flux, zero current), scaled by (1 − ``dip_depth``) over the dip, and from
``t_fault`` until ``t_clear`` a terminal short circuit: ``3ph`` v_s = 0, ``2ph`` (lines b
and c shorted behind equal source impedances, so v_b = v_c = −v_a/2) v_β = 0. After
``t_clear`` the supply returns: reclosing onto the residual flux.

The formulas take ``ops`` (:data:`cosimshaft.physics.motor.PY_OPS` or casadi), so the
native MotorDrive FMU and the tests run the same lines.
"""
from __future__ import annotations

import math

import numpy as np

#: supply faults, their codes in the coefficient vector
FAULTS = ("none", "3ph", "2ph")
#: RK4 substep bound h·ω_s ≤ DQ_H_OMEGA. Measured (tests/test_induction_dq.py): at
#: 0.05 the steady torque of the default motor at rated slip is within 7.8e-7 of the
#: closed form.
DQ_H_OMEGA = 0.05

#: the dq model's coefficients, in the order of :func:`coefficients`
COEFFICIENTS = ("R_s", "R_r", "L_ls", "L_lr", "L_m", "v_peak", "omega_s", "pole_pairs", "J",
                "t_on", "fault", "t_fault", "t_clear", "dip_depth", "t_dip", "dip_duration")

#: the reconstructed motor (data/machines/paper-4throw.toml: 350 kW, 4 poles, 50 Hz, 1486 rpm at rated load) as a
#: single-cage 6 kV machine: per-unit R_s 0.01, X_ls = X_lr 0.12, X_m 3.0 on 423 kVA, R_r
#: set so the closed form gives 350 kW at 1486 rpm. Measured (closed form): T(1486 rpm)
#: = 2249 N·m, pull-out 2.26 T_rated at s = 4.1 %, starting torque 0.19 T_rated (a single
#: cage with 0.93 % rated slip starts weakly: the start-up scenarios start unloaded),
#: starting current 4.3 × the rated 40.1 A.
DEFAULT_CIRCUIT = dict(R_s=0.850, R_r=0.822, X_ls=10.20, X_lr=10.20, X_m=255.0, V_line=6000.0)


def coefficients(R_s, R_r, X_ls, X_lr, X_m, V_line, f_grid, poles, J, t_on=0.0, fault=0,
                 t_fault=math.inf, t_clear=math.inf, dip_depth=0.0, t_dip=math.inf, dip_duration=0.0):
    """The COEFFICIENTS list (floats or CasADi): reactances at f_grid turned into
    inductances, the line voltage into the phase peak; ``fault`` its index in FAULTS."""
    w_b = 2.0 * math.pi * f_grid
    return [R_s, R_r, X_ls / w_b, X_lr / w_b, X_m / w_b, V_line * math.sqrt(2.0 / 3.0), w_b,
            poles / 2.0, J, t_on, fault, t_fault, t_clear, dip_depth, t_dip, dip_duration]


def coef(c, name):
    """Coefficient ``name`` (one of :data:`COEFFICIENTS`) of the list ``c``."""
    return c[COEFFICIENTS.index(name)]


def supply_voltage(ops, t, c, t_switch=None):
    """(v_α, v_β) [V] of the supply at the terminals at time t, with its events as they
    stand at ``t_switch`` (default t). The RK4 step passes its substep's midpoint, so an
    event takes effect at the substep boundary nearest to it, for all four stages (an
    event on the step grid then starts exactly there, not in the previous step's last
    stage)."""
    ts = t if t_switch is None else t_switch
    on = ts >= coef(c, "t_on")
    in_dip = ops.logic_and(ts >= coef(c, "t_dip"), ts < coef(c, "t_dip") + coef(c, "dip_duration"))
    faulted = ops.logic_and(ts >= coef(c, "t_fault"), ts < coef(c, "t_clear"))
    scale = ops.if_else(on, 1.0, 0.0) * ops.if_else(in_dip, 1.0 - coef(c, "dip_depth"), 1.0)
    fault = coef(c, "fault")
    a_on = ops.if_else(ops.logic_and(faulted, fault == 1), 0.0, 1.0)
    b_on = ops.if_else(ops.logic_and(faulted, fault >= 1), 0.0, 1.0)
    ph = coef(c, "omega_s") * t
    v = coef(c, "v_peak") * scale
    return v * a_on * ops.cos(ph), v * b_on * ops.sin(ph)


def currents(psi, c):
    """(i_sα, i_sβ, i_rα, i_rβ) [A] of the flux linkages ψ = (ψ_sα, ψ_sβ, ψ_rα, ψ_rβ) [Wb]."""
    L_m = coef(c, "L_m")
    L_s, L_r = coef(c, "L_ls") + L_m, coef(c, "L_lr") + L_m
    D = L_s * L_r - L_m * L_m
    return ((L_r * psi[0] - L_m * psi[2]) / D, (L_r * psi[1] - L_m * psi[3]) / D,
            (L_s * psi[2] - L_m * psi[0]) / D, (L_s * psi[3] - L_m * psi[1]) / D)


def electrical_power(ops, psi, t, c):
    """Electrical input power [W] at the terminals, 3/2·(v_α i_sα + v_β i_sβ) (amplitude-
    invariant space vectors), at time t."""
    v, i = supply_voltage(ops, t, c), currents(psi, c)
    return 1.5 * (v[0] * i[0] + v[1] * i[1])


def air_gap_torque(psi, c):
    """Electromagnetic (air-gap) torque [N·m] on the rotor, positive motoring."""
    i = currents(psi, c)
    return 1.5 * coef(c, "pole_pairs") * (psi[0] * i[1] - psi[1] * i[0])


def flux_derivatives(ops, psi, omega, t, c, t_switch=None):
    """dψ/dt [V] at rotor speed ω [rad/s] and time t (events at ``t_switch``)."""
    v_a, v_b = supply_voltage(ops, t, c, t_switch)
    i = currents(psi, c)
    w_e = coef(c, "pole_pairs") * omega
    R_s, R_r = coef(c, "R_s"), coef(c, "R_r")
    return (v_a - R_s * i[0], v_b - R_s * i[1], -R_r * i[2] - w_e * psi[3], -R_r * i[3] + w_e * psi[2])


def derivatives(ops, x, t, T_load, c, t_switch=None):
    """d/dt of x = (φ, ω, ψ_sα, ψ_sβ, ψ_rα, ψ_rβ): the rotor J·dω/dt = T_em − T_load."""
    psi = [x[2], x[3], x[4], x[5]]
    d = flux_derivatives(ops, psi, x[1], t, c, t_switch)
    return ops.vertcat(x[1], (air_gap_torque(psi, c) - T_load) / coef(c, "J"), *d)


def rk4_step(ops, x, t, T_load, c, h):
    """One classical RK4 step of :func:`derivatives` from t with the load held and the
    supply's events as they stand at the step's midpoint."""
    tm = t + 0.5 * h
    k1 = derivatives(ops, x, t, T_load, c, tm)
    k2 = derivatives(ops, x + 0.5 * h * k1, tm, T_load, c, tm)
    k3 = derivatives(ops, x + 0.5 * h * k2, tm, T_load, c, tm)
    k4 = derivatives(ops, x + h * k3, t + h, T_load, c, tm)
    return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def substeps(ops, dt, c):
    """RK4 substeps of a step dt: h·ω_s ≤ DQ_H_OMEGA."""
    return ops.fmax(1, ops.ceil(dt * coef(c, "omega_s") / DQ_H_OMEGA))


def steady_flux(ops, omega, t, c):
    """The balanced steady state's flux linkages at rotor speed ω and time t (the machine
    running on the undisturbed supply): the phasors of j ω_s Ψ_s = V − R_s I_s,
    j (ω_s − ω_e) Ψ_r = −R_r I_r, turned to time t. A 4 × 4 real solve, ``ops.solve``."""
    L_m = coef(c, "L_m")
    L_s, L_r = coef(c, "L_ls") + L_m, coef(c, "L_lr") + L_m
    D = L_s * L_r - L_m * L_m
    w_s, R_s, R_r = coef(c, "omega_s"), coef(c, "R_s"), coef(c, "R_r")
    w_slip = w_s - coef(c, "pole_pairs") * omega
    # Ψ = (a + jb) for the stator, (e + jf) for the rotor; I = L⁻¹Ψ; unknowns (a, b, e, f)
    gs, gm, gr = R_s * L_r / D, R_s * L_m / D, R_r * L_s / D
    hm = R_r * L_m / D
    A = ops.vertcat(
        ops.horzcat(gs, -w_s, -gm, 0.0), ops.horzcat(w_s, gs, 0.0, -gm),
        ops.horzcat(-hm, 0.0, gr, -w_slip), ops.horzcat(0.0, -hm, w_slip, gr))
    v = coef(c, "v_peak")
    a, b, e, f = (ops.solve(A, ops.vertcat(v, 0.0, 0.0, 0.0))[k] for k in range(4))
    cs, sn = ops.cos(w_s * t), ops.sin(w_s * t)
    return a * cs - b * sn, a * sn + b * cs, e * cs - f * sn, e * sn + f * cs


def equivalent_circuit(R_s, R_r, X_ls, X_lr, X_m, V_line, f_grid, poles, slip):
    """Steady torque [N·m] and stator current [A rms] of the T equivalent circuit at
    ``slip`` (numpy; the textbook closed form the dq model is checked against):
    Z = R_s + jX_ls + jX_m ∥ (R_r/s + jX_lr), T = 3 |I_r|² R_r / (s ω_sync)."""
    s = np.asarray(slip, float)
    V = V_line / math.sqrt(3.0)
    Zr = R_r / s + 1j * X_lr
    Zm = 1j * X_m
    I_s = V / (R_s + 1j * X_ls + Zm * Zr / (Zm + Zr))
    I_r = I_s * Zm / (Zm + Zr)
    w_sync = 2.0 * math.pi * f_grid / (poles / 2.0)
    return 3.0 * np.abs(I_r) ** 2 * R_r / s / w_sync, np.abs(I_s)
