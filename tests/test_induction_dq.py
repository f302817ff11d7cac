"""The induction-dq motor (physics.induction_dq) against independent references: the T
equivalent circuit's closed form (steady state), the run-up integral of the steady torque
curve (direct-on-line start), the supply frequency (locked rotor) and the classical
trapped-flux solution of a terminal short circuit."""
import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad

from cosimshaft.physics import induction_dq as dq
from cosimshaft.physics import motor as mo

P = mo.MotorParams(mode="induction-dq")
CIRCUIT = (P.R_s, P.R_r, P.X_ls, P.X_lr, P.X_m, P.V_line, P.f_grid, P.poles)
W_SYNC = P.omega_sync
H = 1e-4                                       # s, the scenarios' communication step
LOCKED = 1e30                                  # kg·m²: the rotor held at its speed


def trajectory(params: mo.MotorParams, omega0: float, t_end: float, T_load: float = 0.0, t0: float = 0.0):
    """(t, x, c): the dq model's RK4 steps of 1e-4 s (the FMU's, one substep each) from
    t0 over t_end, x = (φ, ω, ψ_sα, ψ_sβ, ψ_rα, ψ_rβ) per step; the fluxes start as the
    FMU's do (steady at omega0 when t_on < t0, else de-energised)."""
    c = mo.dq_coefficients(params, dq.FAULTS.index(params.fault))
    n = int(round(t_end / H))
    z = ca.SX.sym("z", 7)                      # the state and the time
    step = ca.Function("step", [z], [ca.vertcat(dq.rk4_step(ca, z[:6], z[6], T_load, c, H), z[6] + H)])
    z0 = np.r_[0.0, omega0, mo.dq_start_flux(mo.PY_OPS, omega0, t0, c), t0]
    zs = np.hstack([z0[:, None], np.asarray(step.mapaccum(n)(z0))])
    return zs[6], zs[:6].T, c


def torque(x, c):
    return np.array([dq.air_gap_torque(r[2:], c) for r in x])


@pytest.mark.parametrize("s", [0.002, P.s_rated, 0.04, 0.15, 0.5, 1.0])
def test_steady_state_is_the_equivalent_circuits(s):
    """From switch-on at a fixed speed, the torque averaged over the last supply cycle
    and the stator current's fundamental equal T = 3|I_r|²R_r/(s ω_sync) and |I_s| of
    the T equivalent circuit within 0.1 %. The switch-on's DC flux: its torque against
    the rotating field averages out over a cycle, its torque against the rotor's DC flux
    does not, and at standstill it decays with τ ≈ 2 s (measured: −9.7e-4 after 6 s,
    −4.7e-5 after 12 s), so 12 s there, 6 s elsewhere (measured ≤ 4e-6)."""
    t, x, c = trajectory(replace(P, J_rotor=LOCKED, t_on=0.0), (1 - s) * W_SYNC, 12.0 if s == 1.0 else 6.0)
    cycle = t >= t[-1] - 1.0 / P.f_grid
    T_ref, I_ref = dq.equivalent_circuit(*CIRCUIT, s)
    i_a = np.array([dq.currents(r[2:], c)[0] for r in x[cycle]])
    fundamental = 2.0 * abs(np.mean(i_a[:-1] * np.exp(-1j * W_SYNC * P.poles / 2 * t[cycle][:-1])))
    assert np.mean(torque(x[cycle][:-1], c)) == pytest.approx(T_ref, rel=1e-3)
    assert fundamental / math.sqrt(2) == pytest.approx(I_ref, rel=1e-3)


def run_up(J):
    """(simulated, ∫ J dω / T(ω)) time [s] of a direct-on-line start of the pure
    inertia J [kg·m²] (no load) to 95 % of synchronous speed."""
    w_end = 0.95 * W_SYNC
    t_ref = quad(lambda w: J / dq.equivalent_circuit(*CIRCUIT, 1 - w / W_SYNC)[0], 0.0, w_end, limit=200)[0]
    t, x, _ = trajectory(replace(P, J_rotor=J, t_on=0.0), 0.0, 1.3 * t_ref)
    assert x[:, 1].max() >= w_end
    return t[np.argmax(x[:, 1] >= w_end)], t_ref


def test_dol_run_up_time_is_the_torque_curves_integral():
    """A direct-on-line start of a pure inertia: the run-up time to 95 % of synchronous
    speed against ∫ J dω / T(ω) over the equivalent circuit's steady curve. The
    transient does add a shift, the same for any inertia: the switch-on's DC stator flux
    brakes the rotor while it decays (DC-injection braking; this motor's starting torque
    is only 0.19 T_rated) — measured 0.67 s at J = 20 kg·m² (3.67 s expected), 0.63 s at
    60, 0.48 s at 200. So: the shift is independent of J within 0.25 s, and at the
    large inertia (a compressor train with flywheel) the time is within 5 %."""
    (t60, ref60), (t200, ref200) = run_up(60.0), run_up(200.0)
    assert t60 > ref60 and t200 > ref200                  # the DC flux brakes, never drives
    assert abs((t200 - ref200) - (t60 - ref60)) < 0.25
    assert t200 == pytest.approx(ref200, rel=0.05)


def test_locked_rotor_torque_oscillates_at_the_supply_frequency():
    """Switched on at standstill, the air-gap torque oscillates at the supply frequency
    (the stator's DC flux against the rotating field): its maxima 1/f_grid apart within
    0.5 % (the maxima, not the zero crossings: the mean decays meanwhile)."""
    t, x, c = trajectory(replace(P, J_rotor=LOCKED, t_on=0.0), 0.0, 0.2)
    T = torque(x, c)
    peaks = np.flatnonzero((T[1:-1] > T[:-2]) & (T[1:-1] >= T[2:])) + 1
    f = (len(peaks) - 1) / (t[peaks[-1]] - t[peaks[0]])
    assert len(peaks) >= 9
    assert f == pytest.approx(P.f_grid, rel=5e-3)


def exact_fault_torque(s, t_fault, t):
    """Air-gap torque [N·m] at times t after a three-phase terminal short at t_fault,
    speed held at slip s: the exact solution ψ(t) = exp(A t) ψ0 of the constant-speed
    flux equations written as one 4 × 4 linear system here (v = 0: dψ/dt = −R L⁻¹ ψ
    + ω_e J ψ on the rotor pair), ψ0 from the equivalent circuit's phasors at t_fault."""
    from scipy.linalg import expm
    R_s, R_r, X_ls, X_lr, X_m, V, f, poles = CIRCUIT
    w = 2 * math.pi * f
    Z2 = R_r / s + 1j * X_lr
    I_s = V / math.sqrt(3) / (R_s + 1j * X_ls + 1j * X_m * Z2 / (1j * X_m + Z2))
    I_2 = I_s * 1j * X_m / (1j * X_m + Z2)              # the rotor branch's current (i_r = −I_2)
    Lls, Llr, Lm = X_ls / w, X_lr / w, X_m / w
    rot = np.exp(1j * w * t_fault) * math.sqrt(2)       # phasor → space vector at t_fault
    psi_s = (Lls * I_s + Lm * (I_s - I_2)) * rot
    psi_r = (Lm * (I_s - I_2) - Llr * I_2) * rot
    psi0 = np.array([psi_s.real, psi_s.imag, psi_r.real, psi_r.imag])
    L = np.array([[Lls + Lm, 0, Lm, 0], [0, Lls + Lm, 0, Lm], [Lm, 0, Llr + Lm, 0], [0, Lm, 0, Llr + Lm]])
    w_e = (1 - s) * w
    A = -np.diag([R_s, R_s, R_r, R_r]) @ np.linalg.inv(L) + w_e * np.array(
        [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, -1], [0, 0, 1, 0]])
    out = []
    for tk in t:
        psi = expm(A * tk) @ psi0
        i = np.linalg.solve(L, psi)
        out.append(1.5 * poles / 2 * (psi[0] * i[1] - psi[1] * i[0]))
    return np.array(out)


def test_three_phase_short_circuit_torque_is_the_exact_linear_solution():
    """Running at rated slip, speed held, a three-phase terminal short at 0.1 s: the
    torque over the next 50 ms equals the exact solution of the constant-speed fault
    (matrix exponential) within 1e-5 of its peak (measured 1.5e-7). Measured: peak
    −9637 N·m (4.3 T_rated) 5.7 ms after the short. The lossless trapped-flux
    estimate 3/2·p·(L_m/D)|ψ_s0||ψ_r0| (10.15 kN·m) bounds it from above: the fluxes decay
    by 3 % before the peak."""
    p = replace(P, J_rotor=LOCKED, t_on=-1.0, fault="3ph", t_fault=0.1)
    t, x, c = trajectory(p, P.omega_rated, 0.15)
    T = torque(x, c)
    T0 = dq.equivalent_circuit(*CIRCUIT, P.s_rated)[0]
    assert np.mean(T[t < 0.1]) == pytest.approx(T0, rel=1e-3)      # steady before the fault
    after = (t > 0.1 + H / 2)
    ref = exact_fault_torque(P.s_rated, 0.1, t[after] - 0.1)
    assert np.max(np.abs(T[after] - ref)) < 1e-5 * np.max(np.abs(ref))
    assert -T.min() > 4 * T0                                        # a multiple of the rated torque


def test_line_to_line_fault_pulsates_at_twice_the_supply_frequency():
    """A b–c terminal short (v_β = 0) leaves a single-phase supply: after the transient
    the torque pulsates at 2 f_grid (the negative-sequence field against the positive)."""
    p = replace(P, J_rotor=LOCKED, t_on=-1.0, fault="2ph", t_fault=0.0)
    t, x, c = trajectory(p, P.omega_rated, 1.2)
    T = torque(x, c)
    late = t > 1.0
    Tl = T[late] - T[late].mean()
    up = np.flatnonzero((Tl[:-1] < 0) & (Tl[1:] >= 0))
    f = (len(up) - 1) / (t[late][up[-1]] - t[late][up[0]])
    assert f == pytest.approx(2 * P.f_grid, rel=0.01)
    assert np.ptp(T[late]) > 0.5 * dq.equivalent_circuit(*CIRCUIT, P.s_rated)[0]


def test_a_voltage_dip_scales_the_steady_torque_by_the_voltage_squared():
    """A 30 % dip held for 1 s at rated slip, speed held: the torque settles at the
    equivalent circuit's value at 0.7 V_line (T ∝ V² at a given slip) within 0.1 %, and
    returns to the full value after the dip."""
    p = replace(P, J_rotor=LOCKED, t_on=-1.0, dip_depth=0.3, t_dip=0.1, dip_duration=1.0)
    t, x, c = trajectory(p, P.omega_rated, 2.2)
    T = torque(x, c)
    low = dq.equivalent_circuit(*CIRCUIT[:5], 0.7 * P.V_line, *CIRCUIT[6:], P.s_rated)[0]
    full = dq.equivalent_circuit(*CIRCUIT, P.s_rated)[0]
    assert np.mean(T[(t > 1.05) & (t <= 1.1)]) == pytest.approx(low, rel=1e-3)
    assert np.mean(T[(t > 2.15)]) == pytest.approx(full, rel=1e-3)
