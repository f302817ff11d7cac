"""Motor drive: prescribed speed, induction motor (Kloss), or VFD speed loop.

SI units. Angles and speeds positive in the direction of rotation.

Modes
-----
``prescribed``
    Speed imposed (the paper's ADAMS motion on the motor rotor): phi = phi0 + omega*t,
    and the electromagnetic torque is whatever the shaft demands (T_em = T_load).
``induction``
    Rotor inertia J driven by the Kloss slip-torque characteristic with an optional
    stator-resistance term ``a`` (Kloss' extended formula) and a first-order
    electromagnetic lag tau_em:  J*dω/dt = T_em − T_load,
    tau_em*dT_em/dt = T_kloss(s) − T_em,  s = 1 − ω/ω_sync.
``vfd``
    Inverter-fed drive: a PI speed loop (anti-windup by clamping) commands a torque
    limited to ±T_max, delivered through the same lag tau_em.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

MODES = ("prescribed", "induction", "vfd")


@dataclass
class MotorParams:
    mode: str = "prescribed"
    P_rated: float = 250e3          # W, rated shaft power
    rpm_rated: float = 1486.0       # rpm at rated load (DESIGN §5)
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

    @property
    def omega_sync(self) -> float:
        return 2.0 * math.pi * self.f_grid / (self.poles / 2.0)

    @property
    def omega_rated(self) -> float:
        return self.rpm_rated * 2.0 * math.pi / 60.0

    @property
    def s_rated(self) -> float:
        return 1.0 - self.omega_rated / self.omega_sync

    @property
    def T_rated(self) -> float:
        return self.P_rated / self.omega_rated

    def check(self) -> list[tuple[str, str]]:
        """(parameter, problem) pairs; empty when valid."""
        bad = []
        if self.mode not in MODES:
            bad.append(("mode", f"unknown mode, allowed: {', '.join(MODES)}"))
        for name in ("P_rated", "rpm_rated", "f_grid", "J_rotor", "tau_em", "T_max", "efficiency"):
            if not getattr(self, name) > 0:
                bad.append((name, "must be > 0"))
        if self.efficiency > 1:
            bad.append(("efficiency", "must be <= 1"))
        if self.poles < 2 or self.poles % 2:
            bad.append(("poles", "must be an even number >= 2"))
        if not (0.0 < self.s_rated < 1.0) and self.mode == "induction":
            bad.append(("rpm_rated", f"must be below synchronous speed {self.omega_sync * 30 / math.pi:.1f} rpm"))
        if self.breakdown_ratio <= 1.0:
            bad.append(("breakdown_ratio", "must be > 1 (pull-out torque above rated)"))
        if self.a_stator < 0:
            bad.append(("a_stator", "must be >= 0"))
        if self.Kp < 0 or self.Ki < 0:
            bad.append(("Kp" if self.Kp < 0 else "Ki", "must be >= 0"))
        if self.rpm_set <= 0:
            bad.append(("rpm_set", "must be > 0"))
        return bad


def kloss_torque(s: float, T_k: float, s_k: float, a: float = 0.0) -> float:
    """Kloss slip–torque: T = 2·T_k·(1 + a·s_k) / (s/s_k + s_k/s + 2·a·s_k)."""
    if s == 0.0:
        return 0.0
    return 2.0 * T_k * (1.0 + a * s_k) / (s / s_k + s_k / s + 2.0 * a * s_k)


def breakdown_slip(s_n: float, m: float, a: float = 0.0) -> float:
    """Breakdown slip s_k such that the Kloss curve passes T_k/m at slip s_n (rated point).

    For a = 0 this is the classic s_k = s_n·(m + sqrt(m² − 1)); with a stator term it is
    solved numerically on the stable side (s_k > s_n).
    """
    if a == 0.0:
        return s_n * (m + math.sqrt(m * m - 1.0))
    f = lambda sk: kloss_torque(s_n, 1.0, sk, a) - 1.0 / m
    return brentq(f, s_n * (1.0 + 1e-9), 1.0e3 * s_n)


class MotorDrive:
    """Time-stepped motor drive. State: phi, omega, T_em, integral of speed error."""

    def __init__(self, p: MotorParams):
        self.p = p
        self.T_k = p.breakdown_ratio * p.T_rated
        self.s_k = breakdown_slip(p.s_rated, p.breakdown_ratio, p.a_stator) if p.mode == "induction" else 0.0
        self.omega_set = p.rpm_set * 2.0 * math.pi / 60.0
        w0 = self.omega_set if p.mode != "induction" else p.omega_rated
        # start at steady state: rated torque (induction) / zero (others)
        self.state = [p.phi0, w0, p.T_rated if p.mode == "induction" else 0.0, 0.0]
        self.T_load = 0.0

    # T_em target for the lag, as a function of speed and the speed-error integral
    def _T_target(self, omega: float, integ: float) -> float:
        p = self.p
        if p.mode == "induction":
            return kloss_torque(1.0 - omega / p.omega_sync, self.T_k, self.s_k, p.a_stator)
        u = p.Kp * (self.omega_set - omega) + p.Ki * integ
        return max(-p.T_max, min(p.T_max, u))

    def _rhs(self, s, T_load):
        phi, omega, T_em, integ = s
        p = self.p
        target = self._T_target(omega, integ)
        e = self.omega_set - omega
        # anti-windup: freeze the integrator while the command is saturated outward
        if p.mode == "vfd" and abs(target) >= p.T_max and e * target > 0:
            e = 0.0
        return [omega, (T_em - T_load) / p.J_rotor, (target - T_em) / p.tau_em, e]

    def step(self, t: float, dt: float, T_load: float) -> None:
        """Advance by dt with the load torque held constant (zero-order hold)."""
        p = self.p
        self.T_load = T_load
        if p.mode == "prescribed":
            self.state[0] = p.phi0 + self.omega_set * (t + dt)
            self.state[1] = self.omega_set
            self.state[2] = T_load
            return
        # classical RK4, substeps bounded by the electromagnetic lag for accuracy
        n = max(1, math.ceil(dt / (0.2 * p.tau_em)))
        h = dt / n
        s = list(self.state)
        for _ in range(n):
            k1 = self._rhs(s, T_load)
            k2 = self._rhs([a + 0.5 * h * b for a, b in zip(s, k1)], T_load)
            k3 = self._rhs([a + 0.5 * h * b for a, b in zip(s, k2)], T_load)
            k4 = self._rhs([a + h * b for a, b in zip(s, k3)], T_load)
            s = [a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)]
        self.state = s

    @property
    def phi(self) -> float:
        return self.state[0]

    @property
    def omega(self) -> float:
        return self.state[1]

    @property
    def T_em(self) -> float:
        return self.state[2]

    @property
    def slip(self) -> float:
        return 1.0 - self.omega / self.p.omega_sync

    @property
    def P_el(self) -> float:
        """Electrical input power [W] (motoring: P_mech/η; generating: P_mech·η)."""
        P = self.T_em * self.omega
        return P / self.p.efficiency if P >= 0 else P * self.p.efficiency
