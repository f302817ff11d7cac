"""Crank train: four exact slider-crank throws on a lumped torsional chain, with the
main-journal lateral degrees of freedom loaded by the throws and the oil film. SI units.

Torsional chain (angles positive in the direction of rotation)::

    motor rotor ─k_ms,c_ms─ hub_m ─k_c,c_c (elastic coupling)─ hub_c ─k_s0,c_s0─
        throw 1 ─k_s,c_s─ throw 2 ─k_s,c_s─ throw 3 ─k_s,c_s─ throw 4

The motor rotor angle and speed are inputs (from the MotorDrive FMU); the torque in
the motor-shaft section is the *coupling motor-end torque* ``T_motor_end`` and the one
in the hub_c → crankshaft section the *coupling crank-end torque* ``T_crank_end``.

Throw k (Lagrange, reciprocating mass m_rec on the exact slider-crank, conrod split
into a rotating part m_rot at the pin and a reciprocating part inside m_rec)::

    (J_k + m_rot·r² + m_rec·x'(θ)²)·φ̈ + m_rec·x'(θ)·x''(θ)·φ̇² = T_in − T_out + F_gas·x'(θ) − c_abs·φ̇

with θ = φ_k + γ_k − δ_k the crank angle relative to its cylinder (γ crank phase,
δ cylinder axis angle in the bearing frame). The conrod (two-force member) loads the
crank pin with R = (F_gas − m_rec·a)/cos β · u (u: unit vector pin → crosshead); the
rotating masses are taken as balanced by the counterweights.

Main journal j (bearing frame: x horizontal along the cylinder axis, y vertical up)
carries the pin force of throw j and its share of the crankshaft weight:
m_j·q̈ = R_j + F_film − m_j·g·ŷ. The film force comes from the bearing FMU with its
Jacobian (DESIGN §4): F_film ≈ F_k − K·(q − q_k) − C·(q̇ − q̇_k), q_k the state the bearing
saw at the start of the communication step, so a stiff film stays stable at large steps.

Stepping: classical RK4 built symbolically with CasADi (one native call per
communication step through ``mapaccum``); the substep count is chosen for stability
from the fastest eigenvalue estimate of the torsional chain and the film (see
:meth:`CrankTrain.substeps`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import casadi as ca
import numpy as np

from . import slider_crank as sc

N_THROWS = 4
N_JOURNALS = 4
NX = 2 * (2 + N_THROWS) + 4 * N_JOURNALS + 1     # angles, speeds, journals, local time
BEARING_PORTS = ("Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy")
JOURNAL_SUPPORTS = ("film", "rigid")
NU = 2 + N_THROWS + len(BEARING_PORTS) * N_JOURNALS + 4 * N_JOURNALS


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
    c_bearing: tuple = _four(0.10e-3)  # m, radial clearance for the rub indicator
    g: float = 9.81                  # m/s²
    omega0: float = 1486.0 * math.pi / 30.0   # rad/s, initial speed
    T_initial: float = 0.0           # N·m, torque pre-twisting the chain at t = 0
    max_substep: float = 5e-5        # s, accuracy bound on the RK4 substep
    journal_support: str = "film"    # film: journals on the bearing inputs; rigid: held centred

    def check(self) -> list[tuple[str, str]]:
        bad = []
        scalars_pos = ("r", "l", "J_hub_motor", "J_hub_crank", "k_motor_shaft", "k_coupling",
                       "k_crank_input", "max_substep")
        for n in scalars_pos:
            if not getattr(self, n) > 0:
                bad.append((n, "must be > 0"))
        if self.l <= self.r:
            bad.append(("l", "conrod must be longer than the crank radius"))
        for n in ("c_motor_shaft", "c_coupling", "c_crank_input", "g"):
            if getattr(self, n) < 0:
                bad.append((n, "must be >= 0"))
        for n, lo in (("m_rec", 0.0), ("m_rot", 0.0), ("J_throw", 1e-300), ("k_crank", 1e-300),
                      ("c_crank", 0.0), ("c_abs", 0.0), ("m_journal", 1e-300), ("c_bearing", 1e-300)):
            for i, v in enumerate(getattr(self, n)):
                if not v >= lo:
                    bad.append((f"{n}_{i + 1}", "must be > 0" if lo > 0 else "must be >= 0"))
        if self.journal_support not in JOURNAL_SUPPORTS:
            bad.append(("journal_support", f"allowed: {', '.join(JOURNAL_SUPPORTS)}"))
        return bad

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


# ---- index helpers -----------------------------------------------------------------
def idx_angle(k):          # k: 0 hub_m, 1 hub_c, 2.. throws
    return k


def idx_speed(k):
    return 2 + N_THROWS + k


def idx_journal(j):        # (x, y, vx, vy) of journal j
    base = 2 * (2 + N_THROWS)
    return base + 2 * j, base + 2 * j + 1, base + 2 * N_JOURNALS + 2 * j, base + 2 * N_JOURNALS + 2 * j + 1


IDX_TAU = NX - 1


def u_index():
    """Names of the entries of the input vector u (order of the stepper)."""
    names = ["phi_motor", "omega_motor"] + [f"F_gas_{i + 1}" for i in range(N_THROWS)]
    for j in range(N_JOURNALS):
        names += [f"{p}_{j + 1}" for p in BEARING_PORTS]
    for j in range(N_JOURNALS):
        names += [f"{p}_ref_{j + 1}" for p in ("x", "y", "vx", "vy")]
    return names


JOURNAL_OUTPUTS = ("xj", "yj", "vxj", "vyj", "omegaj", "rub")
OUTPUT_NAMES = (["T_motor_end", "T_crank_end"]
                + [f"{q}_{i + 1}" for q in ("theta", "x", "v", "a", "F_contact", "pen") for i in range(N_THROWS)]
                + [f"{q}_{j + 1}" for q in JOURNAL_OUTPUTS for j in range(N_JOURNALS)])


def _model(p: CrankTrainParams):
    """Symbolic state derivative and outputs (CasADi SX)."""
    X = ca.SX.sym("x", NX)
    U = ca.SX.sym("u", NU)
    nb = len(BEARING_PORTS)
    phi = [X[idx_angle(k)] for k in range(2 + N_THROWS)]
    om = [X[idx_speed(k)] for k in range(2 + N_THROWS)]
    tau = X[IDX_TAU]
    phi_m = U[0] + U[1] * tau                    # motor angle extrapolated within the step
    om_m = U[1]
    F_gas = [U[2 + i] for i in range(N_THROWS)]

    T_me = p.k_motor_shaft * (phi_m - phi[0]) + p.c_motor_shaft * (om_m - om[0])
    T_cp = p.k_coupling * (phi[0] - phi[1]) + p.c_coupling * (om[0] - om[1])
    T_ce = p.k_crank_input * (phi[1] - phi[2]) + p.c_crank_input * (om[1] - om[2])
    T_sec = [p.k_crank[i] * (phi[2 + i] - phi[3 + i]) + p.c_crank[i] * (om[2 + i] - om[3 + i])
             for i in range(N_THROWS - 1)]

    dphi = list(om)
    dom = [None] * (2 + N_THROWS)
    dom[0] = (T_me - T_cp) / p.J_hub_motor
    dom[1] = (T_cp - T_ce) / p.J_hub_crank
    outs_throw = {q: [] for q in ("theta", "x", "v", "a", "F_contact", "pen")}
    pin_forces = []
    for i in range(N_THROWS):
        gam, dlt = math.radians(p.crank_phase_deg[i]), math.radians(p.cylinder_angle_deg[i])
        th = phi[2 + i] + gam - dlt
        w = om[2 + i]
        xp = sc.dx_dtheta(th, p.r, p.l, ca)
        xpp = sc.d2x_dtheta2(th, p.r, p.l, ca)
        T_in = T_ce if i == 0 else T_sec[i - 1]
        T_out = T_sec[i] if i < N_THROWS - 1 else 0.0
        J_eff = p.J_throw[i] + p.m_rot[i] * p.r ** 2 + p.m_rec[i] * xp ** 2
        alpha = (T_in - T_out + F_gas[i] * xp - p.c_abs[i] * w - p.m_rec[i] * xp * xpp * w ** 2) / J_eff
        dom[2 + i] = alpha
        acc = xpp * w ** 2 + xp * alpha
        # conrod force on the crank pin (bearing frame)
        s = p.r * ca.cos(th) + ca.sqrt(p.l ** 2 - (p.r * ca.sin(th)) ** 2)
        psi = phi[2 + i] + gam
        pin = ca.vertcat(p.r * ca.cos(psi), p.r * ca.sin(psi))
        e = ca.vertcat(math.cos(dlt), math.sin(dlt))
        u_rod = (s * e - pin) / p.l
        cos_b = ca.dot(u_rod, e)
        S = (F_gas[i] - p.m_rec[i] * acc) / cos_b
        pin_forces.append(S * u_rod)
        outs_throw["theta"].append(th)
        outs_throw["x"].append(sc.displacement(th, p.r, p.l, ca))
        outs_throw["v"].append(xp * w)
        outs_throw["a"].append(acc)
        outs_throw["F_contact"].append(ca.fabs(S))
        outs_throw["pen"].append(ca.SX(0.0))     # ideal joint: no penetration

    dX = [None] * NX
    for k in range(2 + N_THROWS):
        dX[idx_angle(k)] = dphi[k]
        dX[idx_speed(k)] = dom[k]
    outs_j = {q: [] for q in JOURNAL_OUTPUTS}
    for j in range(N_JOURNALS):
        ix, iy, ivx, ivy = idx_journal(j)
        b0 = 2 + N_THROWS + nb * j
        Fx, Fy, Kxx, Kxy, Kyx, Kyy, Cxx, Cxy, Cyx, Cyy = [U[b0 + m] for m in range(nb)]
        r0 = 2 + N_THROWS + nb * N_JOURNALS + 4 * j
        dx, dy = X[ix] - U[r0], X[iy] - U[r0 + 1]
        dvx, dvy = X[ivx] - U[r0 + 2], X[ivy] - U[r0 + 3]
        Fbx = Fx - Kxx * dx - Kxy * dy - Cxx * dvx - Cxy * dvy
        Fby = Fy - Kyx * dx - Kyy * dy - Cyx * dvx - Cyy * dvy
        m = p.m_journal[j]
        free = 1.0 if p.journal_support == "film" else 0.0    # rigid: journal stays centred
        dX[ix], dX[iy] = free * X[ivx], free * X[ivy]
        dX[ivx] = free * ((pin_forces[j][0] + Fbx) / m)
        dX[ivy] = free * ((pin_forces[j][1] + Fby) / m - p.g)
        outs_j["xj"].append(X[ix])
        outs_j["yj"].append(X[iy])
        outs_j["vxj"].append(X[ivx])
        outs_j["vyj"].append(X[ivy])
        outs_j["omegaj"].append(om[2 + j])
        ecc = ca.sqrt(X[ix] ** 2 + X[iy] ** 2 + 1e-30)
        outs_j["rub"].append(ca.fmax(0.0, ecc - p.c_bearing[j]))
    dX[IDX_TAU] = 1.0
    f = ca.Function("crank_train_rhs", [X, U], [ca.vertcat(*dX)], ["x", "u"], ["xdot"])
    y = [T_me, T_ce]
    for q in ("theta", "x", "v", "a", "F_contact", "pen"):
        y += outs_throw[q]
    for q in JOURNAL_OUTPUTS:
        y += outs_j[q]
    g = ca.Function("crank_train_out", [X, U], [ca.vertcat(*y)], ["x", "u"], ["y"])
    return f, g


def torsional_matrices(p: CrankTrainParams, motor_inertia: float | None = None):
    """Linear M, K of the torsional chain (throws at mean effective inertia).

    ``motor_inertia`` None: motor rotor fixed (prescribed speed); otherwise the rotor
    is a free DOF of that inertia. The mean of m_rec·x'² over a revolution is used.
    """
    th = np.linspace(0.0, 2 * np.pi, 721)[:-1]
    J = [p.J_hub_motor, p.J_hub_crank]
    for i in range(N_THROWS):
        xp = sc.dx_dtheta(th, p.r, p.l)
        J.append(p.J_throw[i] + p.m_rot[i] * p.r ** 2 + p.m_rec[i] * float(np.mean(xp ** 2)))
    ks = [p.k_coupling, p.k_crank_input, *p.k_crank]
    if motor_inertia is not None:
        J = [motor_inertia] + J
        ks = [p.k_motor_shaft] + ks
    n = len(J)
    K = np.zeros((n, n))
    for i, k in enumerate(ks):
        K[i:i + 2, i:i + 2] += k * np.array([[1, -1], [-1, 1]])
    if motor_inertia is None:
        K[0, 0] += p.k_motor_shaft      # rotor held by the prescribed motion
    return np.diag(J), K


class CrankTrain:
    """Communication-step integrator of the crank train (CasADi RK4, mapaccum)."""

    def __init__(self, p: CrankTrainParams):
        self.p = p
        self.f, self.g = _model(p)
        xs, us, h = ca.SX.sym("x", NX), ca.SX.sym("u", NU), ca.SX.sym("h")
        k1 = self.f(xs, us)
        k2 = self.f(xs + 0.5 * h * k1, us)
        k3 = self.f(xs + 0.5 * h * k2, us)
        k4 = self.f(xs + h * k3, us)
        self._rk4 = ca.Function("rk4", [xs, us, h], [xs + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
        self._multi: dict[int, ca.Function] = {}
        M, K = torsional_matrices(p)
        self.omega_torsion_max = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)))
        self.x = self.initial_state()
        self.u = np.zeros(NU)

    def initial_state(self) -> np.ndarray:
        """Rigid rotation at omega0, sections pre-twisted by T_initial, journals centred."""
        p = self.p
        x = np.zeros(NX)
        T = p.T_initial
        # twist accumulates from the motor: each section carries T except the throws,
        # which share it (linear drop along the crankshaft, a good enough start)
        ang = -T / p.k_motor_shaft
        x[idx_angle(0)] = ang
        ang -= T / p.k_coupling
        x[idx_angle(1)] = ang
        ang -= T / p.k_crank_input
        x[idx_angle(2)] = ang
        for i in range(N_THROWS - 1):
            ang -= T * (N_THROWS - 1 - i) / N_THROWS / p.k_crank[i]
            x[idx_angle(3 + i)] = ang
        for k in range(2 + N_THROWS):
            x[idx_speed(k)] = p.omega0
        return x

    def substeps(self, dt: float, u: np.ndarray) -> int:
        """Number of RK4 substeps for one communication step dt.

        Stability: RK4's region reaches |h·λ| ≈ 2.8 on both axes; we keep h·λ_max ≤ 1.0
        where λ_max = max(ω_torsion_max, max_j(√(‖K_j‖/m_j) + ‖C_j‖/m_j)). Accuracy:
        h ≤ max_substep.
        """
        lam = self.omega_torsion_max
        nb = len(BEARING_PORTS)
        for j in range(N_JOURNALS if self.p.journal_support == "film" else 0):
            b0 = 2 + N_THROWS + nb * j
            Kn = np.abs(u[b0 + 2:b0 + 6]).max()
            Cn = np.abs(u[b0 + 6:b0 + 10]).max()
            m = self.p.m_journal[j]
            lam = max(lam, 2.0 * math.sqrt(Kn / m) + 2.0 * Cn / m)
        return max(1, math.ceil(dt / self.p.max_substep), math.ceil(dt * lam / 1.0))

    def _stepper(self, n: int) -> ca.Function:
        fn = self._multi.get(n)
        if fn is None:
            fn = self._rk4.mapaccum("rk4_n", n)
            self._multi[n] = fn
        return fn

    def set_reference(self, u: np.ndarray) -> None:
        """Fill the journal reference state (q_k, q̇_k) of u from the current state."""
        base = 2 + N_THROWS + len(BEARING_PORTS) * N_JOURNALS
        for j in range(N_JOURNALS):
            ix, iy, ivx, ivy = idx_journal(j)
            u[base + 4 * j:base + 4 * j + 4] = self.x[[ix, iy, ivx, ivy]]

    def step(self, dt: float, u: np.ndarray) -> int:
        """Advance the state by dt with inputs u (held over the step); returns substeps."""
        u = np.asarray(u, dtype=float).copy()
        self.set_reference(u)
        n = self.substeps(dt, u)
        x0 = self.x.copy()
        x0[IDX_TAU] = 0.0
        fn = self._stepper(n)
        traj = fn(x0, np.tile(u[:, None], (1, n)), np.full((1, n), dt / n))
        self.x = np.asarray(traj[:, -1]).ravel()
        self.u = u
        return n

    def outputs(self, u: np.ndarray | None = None) -> np.ndarray:
        u = self.u if u is None else np.asarray(u, dtype=float)
        return np.asarray(self.g(self.x, u)).ravel()

    def derivative(self, u: np.ndarray | None = None) -> np.ndarray:
        u = self.u if u is None else np.asarray(u, dtype=float)
        return np.asarray(self.f(self.x, u)).ravel()
