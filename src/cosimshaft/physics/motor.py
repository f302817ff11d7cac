"""Motor drive: prescribed speed, induction motor (Kloss or the dq model), or VFD speed loop.

SI units. Angles and speeds positive in the direction of rotation.

Modes
-----
``prescribed``
    Speed imposed (the paper's ADAMS motion on the motor rotor): phi = phi0 + omega*(t - t0),
    and the electromagnetic torque is whatever the shaft demands (T_em = T_load).
``induction``
    Rotor inertia J driven by the Kloss slip-torque characteristic with an optional
    stator-resistance term ``a`` (Kloss' extended formula) and a first-order
    electromagnetic lag tau_em:  J*dω/dt = T_em − T_load,
    tau_em*dT_em/dt = T_kloss(s) − T_em,  s = 1 − ω/ω_sync.
``vfd``
    Inverter-fed drive: a PI speed loop (anti-windup by clamping) commands a torque
    limited to ±T_max, delivered through the same lag tau_em. A start: with
    ``ramp_time`` > 0 the set speed ramps from ``rpm_initial`` at ``t_on`` to ``rpm_set``
    over ramp_time. The inverter's torque ripple: up to three harmonics
    ``A_ripple_k``·sin(``n_ripple_k``·θ_e), θ_e = poles/2·φ the electrical angle of the
    output (the drive's slip neglected), so harmonic n sits at order n·poles/2 of the
    running speed and sweeps through the torsional modes during the ramp.
``induction-dq``
    The induction motor with its electrical transients (:mod:`.induction_dq`: stator and
    rotor flux linkages from the equivalent circuit) on a supply with switch-on at t_on,
    voltage dip, terminal short circuits and reclosing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from scipy.optimize import brentq

from . import induction_dq as dq

MODES = ("prescribed", "induction", "vfd", "induction-dq")
DQ_MODE = MODES.index("induction-dq")

#: the drive's coefficients as one vector (numpy, or the CasADi FMU's parameters)
COEFFICIENTS = ("mode", "omega_set", "J_rotor", "tau_em", "T_k", "s_k", "a_stator", "omega_sync",
                "Kp", "Ki", "T_max", "efficiency", "pole_pairs",
                "A_ripple_1", "n_ripple_1", "A_ripple_2", "n_ripple_2", "A_ripple_3", "n_ripple_3")
#: the vfd's torque-ripple harmonics
N_RIPPLE = 3
#: RK4 substeps of one step: h ≤ SUBSTEP_TAU · tau_em (accuracy of the lag)
SUBSTEP_TAU = 0.2

#: the operations of the formulas below for plain floats (``ops=casadi`` is the other)
PY_OPS = SimpleNamespace(if_else=lambda c, a, b: a if c else b, fmin=min, fmax=max, fabs=abs,
                         logic_and=lambda a, b: a and b, logic_or=lambda a, b: a or b,
                         logic_not=lambda a: not a, fmod=math.fmod, ceil=math.ceil, sqrt=math.sqrt,
                         cos=math.cos, sin=math.sin, vertcat=lambda *v: np.array(v, dtype=float),
                         horzcat=lambda *v: np.array(v, dtype=float), solve=np.linalg.solve)


@dataclass
class MotorParams:
    mode: str = "prescribed"
    P_rated: float = 250e3          # W, rated shaft power
    rpm_rated: float = 1486.0       # rpm at rated load (the paper's machine)
    poles: int = 4                  # 4-pole 50 Hz: n_sync = 1500 rpm → s_n = 0.933 %
    f_grid: float = 50.0            # Hz
    J_rotor: float = 6.0            # kg·m², rotor + fans + balance ring
    breakdown_ratio: float = 2.2    # T_k / T_rated (pull-out torque ratio)
    a_stator: float = 0.0           # Kloss stator-resistance term a = R1/R2' (0: simple Kloss)
    tau_em: float = 0.01            # s, electromagnetic lag
    efficiency: float = 0.95        # P_el = P_mech / efficiency (motoring)
    rpm_set: float = 1486.0         # rpm, prescribed or VFD set speed
    Kp: float = 500.0               # N·m·s/rad, VFD speed-loop gain
    Ki: float = 5000.0              # N·m/rad, VFD integral gain
    T_max: float = 4000.0           # N·m, VFD torque limit
    phi0: float = 0.0               # rad, initial rotor angle
    ramp_time: float = 0.0          # s, vfd start: set speed ramps rpm_initial → rpm_set from t_on
    A_ripple_1: float = 0.0         # N·m, vfd torque ripple harmonic 1 amplitude
    n_ripple_1: float = 6.0         # its order of the output frequency
    A_ripple_2: float = 0.0
    n_ripple_2: float = 12.0
    A_ripple_3: float = 0.0
    n_ripple_3: float = 18.0
    # induction-dq: the equivalent circuit (Ω per phase at f_grid, star equivalent) and supply
    R_s: float = dq.DEFAULT_CIRCUIT["R_s"]
    R_r: float = dq.DEFAULT_CIRCUIT["R_r"]
    X_ls: float = dq.DEFAULT_CIRCUIT["X_ls"]
    X_lr: float = dq.DEFAULT_CIRCUIT["X_lr"]
    X_m: float = dq.DEFAULT_CIRCUIT["X_m"]
    V_line: float = dq.DEFAULT_CIRCUIT["V_line"]   # V rms, line to line
    rpm_initial: float = 1486.0     # rpm, rotor speed at the start (induction-dq; the vfd ramp's start)
    t_on: float = -1.0              # s, switch-on; before the start: running from the start
    fault: str = "none"             # terminal short circuit: none | 3ph | 2ph (lines b-c)
    t_fault: float = 0.0            # s, short circuit from
    t_clear: float = 1e9            # s, supply back (reclosing)
    dip_depth: float = 0.0          # voltage dip: v × (1 − dip_depth)
    t_dip: float = 0.0              # s
    dip_duration: float = 0.0       # s

    @property
    def omega_sync(self) -> float:
        return 2.0 * math.pi * self.f_grid / (self.poles / 2.0)

    @property
    def omega_rated(self) -> float:
        return self.rpm_rated * 2.0 * math.pi / 60.0

    @property
    def s_rated(self) -> float:
        return slip(self.omega_rated, self.omega_sync)

    @property
    def T_rated(self) -> float:
        return self.P_rated / self.omega_rated

    def check(self) -> list[tuple[str, str]]:
        """(parameter, problem) pairs; empty when valid."""
        known = self.mode in MODES
        bad = [] if known else [("mode", f"unknown mode, allowed: {', '.join(MODES)}")]
        if self.fault not in dq.FAULTS:
            bad.append(("fault", f"unknown fault, allowed: {', '.join(dq.FAULTS)}"))
        return bad + [(name, problem) for violated, name, problem
                      in parameter_checks(PY_OPS, self, MODES.index(self.mode) if known else -1) if violated]


def parameter_checks(ops, p, mode):
    """(violated, parameter, problem) of every rule on the drive's parameters; ``p`` has
    MotorParams' attributes (floats, or CasADi symbols), ``mode`` the index in MODES.
    The native FMU reports the first violated rule at initialisation."""
    rules = [(ops.logic_not(getattr(p, name) > 0), name, "must be > 0")
             for name in ("P_rated", "rpm_rated", "f_grid", "J_rotor", "tau_em", "T_max", "efficiency")]
    s_rated = p.s_rated
    return rules + [
        (p.efficiency > 1, "efficiency", "must be <= 1"),
        (ops.logic_or(p.poles < 2, ops.fmod(p.poles, 2) != 0), "poles", "must be an even number >= 2"),
        (ops.logic_and(mode == 1, ops.logic_not(ops.logic_and(0.0 < s_rated, s_rated < 1.0))), "rpm_rated",
         "must be below the synchronous speed 60 f_grid / (poles / 2) rpm (induction mode)"),
        (p.breakdown_ratio <= 1.0, "breakdown_ratio", "must be > 1 (pull-out torque above rated)"),
        (p.a_stator < 0, "a_stator", "must be >= 0"),
        (p.Kp < 0, "Kp", "must be >= 0"),
        (p.Ki < 0, "Ki", "must be >= 0"),
        (p.rpm_set <= 0, "rpm_set", "must be > 0"),
        (p.ramp_time < 0, "ramp_time", "must be >= 0"),
        (ops.logic_and(mode == 2, ops.logic_and(p.ramp_time > 0, p.rpm_initial < 0)), "rpm_initial",
         "must be >= 0 (vfd ramp)"),
        *dq_parameter_checks(ops, p, mode),
    ]


def dq_parameter_checks(ops, p, mode):
    """The induction-dq mode's rules (only checked in that mode)."""
    on = mode == DQ_MODE
    rules = [(ops.logic_and(on, ops.logic_not(getattr(p, n) > 0)), n, "must be > 0 (induction-dq mode)")
             for n in ("R_r", "X_ls", "X_lr", "X_m", "V_line")]
    return rules + [
        (ops.logic_and(on, p.R_s < 0), "R_s", "must be >= 0 (induction-dq mode)"),
        (ops.logic_and(on, p.rpm_initial < 0), "rpm_initial", "must be >= 0 (induction-dq mode)"),
        (ops.logic_and(on, ops.logic_or(p.dip_depth < 0, p.dip_depth > 1)), "dip_depth", "must be in [0, 1]"),
        (ops.logic_and(on, p.dip_duration < 0), "dip_duration", "must be >= 0"),
        (ops.logic_and(on, p.t_clear < p.t_fault), "t_clear", "must be >= t_fault (the fault clears after it starts)"),
    ]


def dq_coefficients(p, fault):
    """The :mod:`.induction_dq` coefficient list of MotorParams' attributes (floats or the
    FMU's symbols); ``fault`` its index in ``induction_dq.FAULTS``."""
    return dq.coefficients(p.R_s, p.R_r, p.X_ls, p.X_lr, p.X_m, p.V_line, p.f_grid, p.poles, p.J_rotor,
                           p.t_on, fault, p.t_fault, p.t_clear, p.dip_depth, p.t_dip, p.dip_duration)


def kloss_torque(s, T_k, s_k, a=0.0, ops=PY_OPS):
    """Kloss slip–torque: T = 2·T_k·(1 + a·s_k) / (s/s_k + s_k/s + 2·a·s_k) (0 at s = 0)."""
    s_safe = ops.if_else(s == 0, 1.0, s)          # both branches are evaluated
    return ops.if_else(s == 0, 0.0, 2.0 * T_k * (1.0 + a * s_k) / (s_safe / s_k + s_k / s_safe + 2.0 * a * s_k))


def breakdown_slip(s_n: float, m: float, a: float = 0.0) -> float:
    """Breakdown slip s_k such that the Kloss curve passes T_k/m at slip s_n (rated point).

    For a = 0 this is the classic s_k = s_n·(m + sqrt(m² − 1)); with a stator term it is
    solved numerically on the stable side (s_k > s_n).
    """
    if a == 0.0:
        return s_n * (m + math.sqrt(m * m - 1.0))
    f = lambda sk: kloss_torque(s_n, 1.0, sk, a) - 1.0 / m
    return brentq(f, s_n * (1.0 + 1e-9), 1.0e3 * s_n)


def set_speed(p):
    """omega_set [rad/s] of the prescribed and vfd modes, from rpm_set."""
    return p.rpm_set * 2.0 * math.pi / 60.0


def breakdown_torque(p):
    """Kloss pull-out torque T_k [N·m] = breakdown_ratio · T_rated."""
    return p.breakdown_ratio * p.T_rated


def coefficient_vector(p, mode, s_k) -> list:
    """The COEFFICIENTS of :func:`derivatives` from MotorParams' attributes and properties
    (``p`` a MotorParams or the FMU's symbols), the mode's index and the breakdown slip."""
    return [mode, set_speed(p), p.J_rotor, p.tau_em, breakdown_torque(p), s_k, p.a_stator, p.omega_sync,
            p.Kp, p.Ki, p.T_max, p.efficiency, p.poles / 2.0,
            p.A_ripple_1, p.n_ripple_1, p.A_ripple_2, p.n_ripple_2, p.A_ripple_3, p.n_ripple_3]


def ramp_set_speed(ops, t, p):
    """The vfd's set speed [rad/s] at time t: rpm_set, or with ramp_time > 0 the ramp
    from rpm_initial at t_on to rpm_set at t_on + ramp_time."""
    return ramp_speed(ops, t, *ramp_coefficients(p))


def ramp_coefficients(p) -> list:
    """(ω_initial, ω_set [rad/s], t_on, ramp_time [s]) of :func:`ramp_speed`."""
    return [p.rpm_initial * math.pi / 30.0, set_speed(p), p.t_on, p.ramp_time]


def ramp_speed(ops, t, w0, w1, t_on, ramp_time):
    """w1, or with ramp_time > 0 the linear ramp w0 → w1 over [t_on, t_on + ramp_time]."""
    frac = ops.fmin(1.0, ops.fmax(0.0, (t - t_on) / ops.if_else(ramp_time > 0, ramp_time, 1.0)))
    return ops.if_else(ramp_time > 0, w0 + (w1 - w0) * frac, w1)


def ripple_torque(ops, phi, c):
    """The vfd's torque ripple [N·m] at rotor angle φ (COEFFICIENTS ``c``)."""
    k = COEFFICIENTS.index("A_ripple_1")
    return sum(c[k + 2 * j] * ops.sin(c[k + 2 * j + 1] * c[k - 1] * phi) for j in range(N_RIPPLE))


def derived(p) -> None:
    """Give ``p`` (a namespace of MotorParams' fields, e.g. CasADi symbols) MotorParams'
    derived quantities, computed by MotorParams' own properties."""
    for name in ("omega_sync", "omega_rated", "s_rated", "T_rated"):
        setattr(p, name, getattr(MotorParams, name).fget(p))


def slip(omega, omega_sync):
    """Slip 1 − ω/ω_sync of the rotor speed ω against the synchronous speed (floats or
    CasADi)."""
    return 1.0 - omega / omega_sync


def derivatives(ops, s, T_load, c):
    """d/dt of the state (φ, ω, T_em, ∫e) of the induction (mode 1) or vfd (mode 2) drive
    with the load torque T_load [N·m]; ``c`` indexed as COEFFICIENTS. Induction: the Kloss
    curve through the lag tau_em; vfd: PI speed loop clamped to ±T_max, the integrator
    frozen while the command is saturated outward (anti-windup)."""
    mode, w_set, J, tau, T_k, s_k, a, w_s, Kp, Ki, T_max = (c[k] for k in range(11))
    phi, w, T_em, integ = s[0], s[1], s[2], s[3]
    target = ops.if_else(mode == 1, kloss_torque(slip(w, w_s), T_k, s_k, a, ops),
                         ops.fmax(-T_max, ops.fmin(T_max, Kp * (w_set - w) + Ki * integ)))
    e = w_set - w
    e = ops.if_else(ops.logic_and(mode == 2, ops.logic_and(ops.fabs(target) >= T_max, e * target > 0)), 0.0, e)
    ripple = ops.if_else(mode == 2, ripple_torque(ops, phi, c), 0.0)
    return ops.vertcat(w, (T_em + ripple - T_load) / J, (target - T_em) / tau, e)


def rk4_step(ops, s, T_load, c, h):
    """One classical RK4 step of :func:`derivatives` with the load held."""
    k1 = derivatives(ops, s, T_load, c)
    k2 = derivatives(ops, s + 0.5 * h * k1, T_load, c)
    k3 = derivatives(ops, s + 0.5 * h * k2, T_load, c)
    k4 = derivatives(ops, s + h * k3, T_load, c)
    return s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def substeps(ops, dt, tau_em):
    """RK4 substeps of a step dt: h ≤ SUBSTEP_TAU · tau_em."""
    return ops.fmax(1, ops.ceil(dt / (SUBSTEP_TAU * tau_em)))


def electrical_power(ops, T_em, omega, efficiency):
    """Electrical input power [W] (motoring: P_mech/η; generating: P_mech·η)."""
    P = T_em * omega
    return ops.if_else(P >= 0, P / efficiency, P * efficiency)


def breakdown_slip_bisection(ops, s_n, m, a, iterations: int = 100):
    """:func:`breakdown_slip` by bisection on (s_n, 1000 s_n) (for CasADi; brentq's
    answer to ≈ 1e-12 relative); a = 0: the closed form."""
    f = lambda sk: kloss_torque(s_n, 1.0, sk, a, ops) - 1.0 / m
    lo, hi = s_n * (1.0 + 1e-9), 1.0e3 * s_n
    f_lo = f(lo)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        same = f(mid) * f_lo > 0
        lo, hi = ops.if_else(same, mid, lo), ops.if_else(same, hi, mid)
    return ops.if_else(a == 0, s_n * (m + ops.sqrt(ops.fmax(m * m - 1.0, 0.0))), 0.5 * (lo + hi))


def dq_start_flux(ops, omega, t, c):
    """The flux linkages at the first step's time t: the balanced steady state at ω when
    the supply was switched on before it (t_on < t), zero (de-energised) otherwise."""
    running = dq.coef(c, "t_on") < t
    steady = dq.steady_flux(ops, omega, t, c)
    return [ops.if_else(running, v, 0.0) for v in steady]


def dq_initial_torque(ops, omega, c):
    """T_em [N·m] reported before the first step: the steady torque at ω when the machine
    is on from before t = 0 (independent of the time in the balanced steady state)."""
    return ops.if_else(dq.coef(c, "t_on") < 0, dq.air_gap_torque(dq.steady_flux(ops, omega, 0.0, c), c), 0.0)


def stator_current_rms(i, ops=PY_OPS):
    """Stator current [A rms]: the space vector's magnitude (the phase peak) / √2."""
    return ops.sqrt(i[0] * i[0] + i[1] * i[1]) / math.sqrt(2.0)


class MotorDrive:
    """Time-stepped motor drive. State: phi, omega, T_em, integral of speed error; in
    induction-dq mode also the flux linkages ``psi`` (set at the first step)."""

    def __init__(self, p: MotorParams):
        self.p = p
        self.T_k = breakdown_torque(p)
        self.s_k = breakdown_slip(p.s_rated, p.breakdown_ratio, p.a_stator) if p.mode == "induction" else 0.0
        self.omega_set = set_speed(p)
        w0 = {"induction": p.omega_rated, "induction-dq": p.rpm_initial * math.pi / 30.0,
              "vfd": ramp_set_speed(PY_OPS, -math.inf, p)}.get(p.mode, self.omega_set)
        # start at steady state: rated torque (induction) / zero (others)
        self.state = [p.phi0, w0, p.T_rated if p.mode == "induction" else 0.0, 0.0]
        self.T_load = 0.0
        if p.mode == "induction-dq":
            self.dq_c = dq_coefficients(p, dq.FAULTS.index(p.fault))
            self.psi = None                  # set at the first step, at its time
            self.state[2] = dq_initial_torque(PY_OPS, w0, self.dq_c)

    @property
    def coefficients(self) -> np.ndarray:
        """The COEFFICIENTS vector of :func:`derivatives` (s_k = 1 where unused)."""
        return np.array(coefficient_vector(self.p, MODES.index(self.p.mode), self.s_k if self.s_k > 0 else 1.0))

    def step(self, t: float, dt: float, T_load: float) -> None:
        """Advance by dt with the load torque held constant (zero-order hold)."""
        p = self.p
        self.T_load = T_load
        if p.mode == "prescribed":
            # advanced by the step, not phi0 + omega·t: the angle must not depend on the
            # experiment's start time (a run from t = -0.01 s started 1.5 rad out of phase)
            self.state[0] = self.state[0] + self.omega_set * dt
            self.state[1] = self.omega_set
            self.state[2] = T_load
            return
        if p.mode == "induction-dq":
            self._step_dq(t, dt, T_load)
            return
        # classical RK4, substeps bounded by the electromagnetic lag for accuracy
        n = substeps(PY_OPS, dt, p.tau_em)
        h = dt / n
        c = self.coefficients
        s = np.array(self.state, dtype=float)
        for k in range(n):
            c[1] = ramp_set_speed(PY_OPS, t + k * h, p)        # held over the substep
            s = rk4_step(PY_OPS, s, T_load, c, h)
        self.state = s.tolist()

    def _step_dq(self, t: float, dt: float, T_load: float) -> None:
        c = self.dq_c
        if self.psi is None:
            self.psi = dq_start_flux(PY_OPS, self.omega, t, c)
        n = int(dq.substeps(PY_OPS, dt, c))
        h = dt / n
        x = np.array([self.state[0], self.state[1], *self.psi], dtype=float)
        for k in range(n):
            x = dq.rk4_step(PY_OPS, x, t + k * h, T_load, c, h)
        self.psi = x[2:6].tolist()
        self.state = [x[0], x[1], dq.air_gap_torque(self.psi, c), 0.0]
        self.t_dq = t + dt

    @property
    def stator_current(self) -> float:
        """Stator current [A rms] of the space vector (induction-dq; 0 otherwise)."""
        if self.p.mode != "induction-dq" or self.psi is None:
            return 0.0
        return stator_current_rms(dq.currents(self.psi, self.dq_c))

    @property
    def phi(self) -> float:
        return self.state[0]

    @property
    def omega(self) -> float:
        return self.state[1]

    @property
    def T_em(self) -> float:
        """Electromagnetic torque [N·m] (vfd: with its ripple)."""
        if self.p.mode == "vfd":
            return self.state[2] + ripple_torque(PY_OPS, self.state[0], self.coefficients)
        return self.state[2]

    @property
    def slip(self) -> float:
        return slip(self.omega, self.p.omega_sync)

    @property
    def P_el(self) -> float:
        """Electrical input power [W] (motoring: P_mech/η; generating: P_mech·η); the
        induction-dq model's own 3/2·(v·i) at its time."""
        if self.p.mode == "induction-dq" and self.psi is not None:
            return dq.electrical_power(PY_OPS, self.psi, self.t_dq, self.dq_c)
        return electrical_power(PY_OPS, self.T_em, self.omega, self.p.efficiency)
