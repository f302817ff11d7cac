r"""The crankshaft as one reduced flexible body in a floating frame that spins with the
crank angle (the paper's §2.2 rigid–flexible coupling, eqs. 6–9).

Frame and coordinates
---------------------
The body frame turns about the shaft axis z by θ, the rotation of the coupling seat
(``coupling.rz`` is the frame, so it is held in the elastic field; ``journal_1.uz`` is held
too, the thrust bearing). A material point at x0 (body frame) is at R(θ)·(x0 + u) in the
bearing frame; the elastic field u is a Craig–Bampton basis T of the free FE crankshaft
(:mod:`.crankshaft_fe`) over the boundary DOFs (x, y) of every main-journal centre and of
every crank-pin centre, plus ``n_modes`` fixed-interface modes: u = T·q, q constant-size
and measured in the body frame. The reduction is static-exact for forces at the journals
and pins and for anything attached there (films, conrods).

Kinetic energy (the nodal velocities seen from the bearing frame, v̄ = θ̇·(r + Ĵu) + u̇,
with r the unit rigid rotation about z and Ĵ the quarter turn about z acting on the
translations and on the rotations of each node)::

    T = ½ θ̇² J(q) + θ̇ b(q)ᵀ q̇ + ½ q̇ᵀ M q̇,
    J(q) = J0 + 2 aᵀq + qᵀ M_c q     (polar inertia, growing with the deflection)
    b(q) = s + G q                   (spin–elastic inertia coupling)

with J0 = rᵀMr, s = TᵀMr, a = TᵀĴᵀMr, M_c = TᵀĴᵀMĴT, G = TᵀMĴT, M = TᵀMT (all constant
in the body frame). Lagrange's equations in z = (θ, q)::

    J θ̈ + bᵀ q̈ = Q_θ − 2θ̇ (a + M_c q)ᵀ q̇ − q̇ᵀ G q̇
    b θ̈ + M q̈ = Q_q − θ̇ (G − Gᵀ) q̇ + θ̇² (a + M_c q) − K q − βK q̇

θ̇(G − Gᵀ)q̇ is the Coriolis force, θ̇²(a + M_c q) the centrifugal force (the body's own
unbalance a and the spin softening M_c q), bᵀq̈ the spin–elastic inertia coupling.
Gravity (−g along the bearing frame's y) and the loads of the stepper (coupling torque,
joints, films, rub) enter Q. The energy T + ½qᵀKq + V_g is conserved by these equations
without damping and loads (:func:`energy`).

Not included: the gyroscopic moment of the nodal rotary inertia (second order in the
node rotations), the geometric stiffening of the centrifugal prestress.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import craig_bampton as cbm
from . import crankshaft_fe as fe

#: body coordinates of a journal or pin centre, in the body frame
BOUNDARY_DOFS = ("ux", "uy")
N_BODY_MODES = 12     # default fixed-interface modes (see tests/test_spinning_body: frequencies)


def _quarter_turn(ndof: int) -> np.ndarray:
    """Ĵ on the FE DOFs (ux, uy, uz, rx, ry, rz per node): ẑ × (translation), ẑ × (rotation)."""
    J = np.zeros((ndof, ndof))
    for n in range(ndof // 6):
        b = 6 * n
        J[b + 0, b + 1], J[b + 1, b + 0] = -1.0, 1.0
        J[b + 3, b + 4], J[b + 4, b + 3] = -1.0, 1.0
    return J


def _translation(ndof: int, axis: int) -> np.ndarray:
    t = np.zeros(ndof)
    t[axis::6] = 1.0
    return t


@dataclass
class SpinningBody:
    """The reduced crankshaft in its spinning frame (SI: m, kg, rad, N).

    ``coords``: names of q (``journal_j.ux`` …, ``pin_k.uy``, ``mode_m``); ``M``, ``K``
    (n×n), ``J0`` [kg·m²], ``s``, ``a`` (n), ``Mc``, ``G`` (n×n): the terms of the module
    docstring; ``grav_q`` (n×2), ``grav_theta`` (2), ``grav_J`` (n×2): gravity's
    generalised forces per unit g along body x and y (see :func:`gravity_forces`);
    ``static_moment`` (2) [kg·m]: ∫ρ x0 dV along body x, y; ``T``: full FE DOFs ← q;
    ``pin_x0``: pin centres in the body frame at q = 0 (m); ``model``: the FE model."""

    coords: list
    M: np.ndarray
    K: np.ndarray
    J0: float
    s: np.ndarray
    a: np.ndarray
    Mc: np.ndarray
    G: np.ndarray
    grav_q: np.ndarray
    grav_theta: np.ndarray
    grav_J: np.ndarray
    static_moment: np.ndarray
    T: np.ndarray
    pin_x0: dict
    model: fe.FEModel
    f_fixed_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n(self) -> int:
        return len(self.coords)

    def index(self, name: str) -> int:
        return self.coords.index(name)

    def row(self, node: str, dof: str) -> np.ndarray:
        """The row of T of a full FE DOF (its displacement per unit q)."""
        return self.T[self.model.dof(node, dof)]

    def mass_matrix(self, q) -> np.ndarray:
        """Mass matrix over z = (θ, q) at the deflection q: [[J(q), b(q)ᵀ], [b(q), M]]."""
        q = np.asarray(q, float)
        b = self.s + self.G @ q
        A = np.empty((self.n + 1, self.n + 1))
        A[0, 0] = self.J0 + 2 * self.a @ q + q @ self.Mc @ q
        A[0, 1:], A[1:, 0] = b, b
        A[1:, 1:] = self.M
        return A


def build(geometry: fe.CrankshaftGeometry | None = None, n_modes: int = N_BODY_MODES,
          model: fe.FEModel | None = None) -> SpinningBody:
    """Reduce the FE crankshaft of ``geometry`` (default: the reconstructed machine's) to a
    :class:`SpinningBody` with ``n_modes`` fixed-interface modes."""
    model = model if model is not None else (geometry or fe.CrankshaftGeometry.default()).build()
    n = model.ndof
    nodes = cbm.interface_nodes(model)
    journals = [nd for nd in nodes if nd.startswith("journal_")]
    pins = [nd for nd in nodes if nd.startswith("pin_")]
    held = [model.dof("coupling", "rz"), model.dof("journal_1", "uz")]
    keep = np.setdiff1d(np.arange(n), held)
    pos = {int(k): m for m, k in enumerate(keep)}
    names = [f"{nd}.{d}" for nd in journals + pins for d in BOUNDARY_DOFS]
    b = [pos[model.dof(nd, d)] for nd in journals + pins for d in BOUNDARY_DOFS]
    red = cbm.craig_bampton(model.M[np.ix_(keep, keep)], model.K[np.ix_(keep, keep)], b, n_modes, names)
    T = np.zeros((n, red.n))
    T[keep] = red.T
    return _assemble(model, T, red.labels, red.f_fixed_hz, pins)


def _assemble(model, T, labels, f_fixed, pins) -> SpinningBody:
    M, K = model.M, model.K
    Jh = _quarter_turn(model.ndof)
    r = fe.rigid_rotation_z(model.x)
    MJT = M @ Jh @ T
    tx, ty = _translation(model.ndof, 0), _translation(model.ndof, 1)
    x0 = np.zeros(model.ndof)                       # position field (translations only)
    x0[0::6], x0[1::6] = model.x[:, 0], model.x[:, 1]
    sym = lambda A: 0.5 * (A + A.T)
    pin_x0 = {p: model.x[model.nodes[p], :2].copy() for p in pins}
    return SpinningBody(
        coords=list(labels), M=sym(T.T @ M @ T), K=sym(T.T @ K @ T), J0=float(r @ M @ r), s=T.T @ M @ r,
        a=(Jh @ T).T @ M @ r, Mc=sym((Jh @ T).T @ M @ (Jh @ T)), G=T.T @ MJT,
        grav_q=np.column_stack([T.T @ M @ tx, T.T @ M @ ty]), grav_theta=np.array([r @ M @ tx, r @ M @ ty]),
        grav_J=np.column_stack([(Jh @ T).T @ M @ tx, (Jh @ T).T @ M @ ty]),
        static_moment=np.array([tx @ M @ x0, ty @ M @ x0]), T=T, pin_x0=pin_x0, model=model,
        f_fixed_hz=np.asarray(f_fixed))


# ---- the equations (ops-generic: numpy, or CasADi with constant matrices) --------------------
def _mv(A, v, ops):
    """A·v for a constant numpy matrix A and a vector v of numbers or symbols."""
    if ops is None:
        return A @ np.asarray(v, float)
    return ops.mtimes(ops.sparsify(ops.DM(A)), v)


def inertia_terms(body: SpinningBody, omega, q, qd, ops=None):
    """The velocity-dependent inertia forces (Coriolis, centrifugal, the rate of the
    spin–elastic coupling) on z = (θ, q), moved to the right-hand side:
    (on θ, on q). ``ops`` None: numpy; ``casadi``: q, qd CasADi vectors."""
    acq = body.a + _mv(body.Mc, q, ops)                     # a + M_c q
    dot = (lambda x, y: float(np.dot(x, y))) if ops is None else ops.dot
    return inertia_forces(omega, qd, acq, _mv(body.G, qd, ops), _mv(body.G.T, qd, ops), dot)


def inertia_forces(omega, qd, acq, Gqd, GTqd, dot):
    """:func:`inertia_terms` from the products a + M_c q, G q̇, Gᵀq̇ (vectors of numbers or
    CasADi symbols; ``dot`` their scalar product): on θ −2θ̇(a + M_c q)ᵀq̇ − q̇ᵀGq̇, on q
    −θ̇(G − Gᵀ)q̇ + θ̇²(a + M_c q)."""
    on_theta = -2 * omega * dot(acq, qd) - dot(qd, Gqd)
    on_q = -omega * (Gqd - GTqd) + omega ** 2 * acq
    return on_theta, on_q


def gravity_forces(body: SpinningBody, theta, q, g, ops=None):
    """Generalised forces of gravity (−g along the bearing frame's y) on (θ, q): in the body
    frame gravity points along −(sin θ, cos θ)."""
    sn, cs = (np.sin, np.cos) if ops is None else (ops.sin, ops.cos)
    ex, ey = -g * sn(theta), -g * cs(theta)
    dot = (lambda x, y: float(np.dot(x, y))) if ops is None else ops.dot
    on_q = body.grav_q[:, 0] * ex + body.grav_q[:, 1] * ey
    on_theta = (ex * (body.grav_theta[0] + dot(body.grav_J[:, 0], q))
                + ey * (body.grav_theta[1] + dot(body.grav_J[:, 1], q)))
    return on_theta, on_q


def energy(body: SpinningBody, theta, omega, q, qd, g=0.0) -> float:
    """Kinetic + elastic + gravitational energy of the body [J] (numpy)."""
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    A = body.mass_matrix(q)
    zd = np.r_[omega, qd]
    # V_g = g·(height of the centre of mass)·mass: ŷ of R(θ)(x0 + u), summed with ρ
    height = (np.sin(theta) * (body.static_moment[0] + body.grav_q[:, 0] @ q)
              + np.cos(theta) * (body.static_moment[1] + body.grav_q[:, 1] @ q))
    return float(0.5 * zd @ A @ zd + 0.5 * q @ body.K @ q + g * height)


def free_rhs(body: SpinningBody, beta: float = 0.0, g: float = 0.0, torque=None):
    """ẏ = f(t, y) of the body alone, y = (θ, q, θ̇, q̇): damping βK, gravity g, a torque
    ``torque(t)`` [N·m] on θ (None: 0) — for the conservation and frequency checks."""
    n = body.n

    def f(t, y):
        theta, q, omega, qd = y[0], y[1:1 + n], y[1 + n], y[2 + n:]
        th_i, q_i = inertia_terms(body, omega, q, qd)
        th_g, q_g = gravity_forces(body, theta, q, g)
        rhs = np.r_[th_i + th_g + (torque(t) if torque else 0.0), q_i + q_g - body.K @ (q + beta * qd)]
        acc = np.linalg.solve(body.mass_matrix(q), rhs)
        return np.r_[omega, qd, acc]
    return f


def static_deflection(body: SpinningBody, loads: dict, held: list) -> np.ndarray:
    """q of the body at rest (θ = 0, no spin) under ``loads`` {coordinate name: force [N]},
    the coordinates named in ``held`` fixed at 0 (supports), the frame angle held."""
    free = [k for k, c in enumerate(body.coords) if c not in held]
    f = np.zeros(body.n)
    for name, v in loads.items():
        f[body.index(name)] += v
    q = np.zeros(body.n)
    q[free] = np.linalg.solve(body.K[np.ix_(free, free)], f[free])
    return q
