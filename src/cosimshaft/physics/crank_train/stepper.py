"""Stepping the crank train: the RK4 substep and outputs as CasADi functions per variant
(:func:`functions`, with the pin contacts' impact-velocity update, :func:`impact_speed`),
the initial state, the contact and stiffness estimates for the substep count, and the
communication-step integrator :class:`CrankTrain`."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .. import pin_contact as pc
from .. import slider_crank as sc
from .layout import BEARING_PORTS, DEFAULT_LAYOUT, FE_LAYOUT, Layout
from .matrices import body_lambda, body_unit_twist, param_vector, shaft_matrices, torsional_matrices
from .equations import _damping_model, _model
from . import imex
from .model_body import coordinate_slots, journal_rate_slots
from .params import MATH_OPS, CrankTrainParams

#: most RK4 substeps of one communication step: beyond it a step is refused with a
#: SubstepLimit naming what asked for so many (k_coupling = 1e300 asked ~1e146, which
#: ctypes truncated to 0 and froze the train; max_substep = 1e-12 asked 1e8, a C call
#: of minutes that Ctrl-C cannot interrupt). The default train needs 4 per 1e-4 s.
MAX_SUBSTEPS = 100_000


#: fe: h·λ_bound ≤ FE_H_LAMBDA. The body's bound is at or above its exact |λ| (1.2–2.5×),
#: and RK4's stability region holds the left half-disc of radius 2.6157 (2.83 on the
#: imaginary axis, 2.785 on the real one, 2.70 at 135°): with 2.6 every damped eigenvalue
#: stays inside even where the bound is exact. Measured on the bench train (ideal pins,
#: fixed films, 0.3 s): 5 substeps per 1e-4 s against 7 with 2; against a 26-substep
#: reference the crank-end torque within 1.9e-4 (0.9e-4 with 2) of its largest value.
FE_H_LAMBDA = 2.6


class SubstepLimit(ValueError):
    """A communication step would need more than MAX_SUBSTEPS RK4 substeps."""


#: the CasADi functions per (layout, variant), and the FE body's implicit–explicit substep
_CACHE = {}
_IMPACT = {}


def impact_function(lateral: bool = False, _built=None, layout: Layout = DEFAULT_LAYOUT):
    """CasADi function (x, ẋ, p) → (pen, ḣ, ḧ) of the pin contacts (one per throw of
    ``layout``): penetration [m] (negative: gap), its rate [m/s] from the positions and
    velocities of x, and the rate's derivative along ẋ [m/s²] — what the
    Lankarani–Nikravesh impact-velocity update needs."""
    key = (layout, int(lateral))
    if key not in _IMPACT:
        if _built is None:
            functions(lateral, layout)
        else:
            imp, X, P = _built
            XD = ca.SX.sym("xd", layout.NX)
            pen = ca.vertcat(*[p for _, p, _ in imp])
            hd = ca.vertcat(*[hd for _, _, hd in imp])
            _IMPACT[key] = ca.Function("pin_impact", [X, XD, P], [pen, hd, ca.jtimes(hd, X, XD)])
    return _IMPACT[key]


def impact_speed(pen0, hd0, hdd0, pen1, h, ops=ca):
    """ḣ⁻ of a contact that begins within a step of length h (pen0 ≤ 0 < pen1): the
    approach speed at the instant the gap closes, ḣ0 + ḧ0·τ with τ from the penetration
    interpolated linearly over the step. Free flight before that instant (no contact
    force at the step's start), so ḣ0, ḧ0 of the start state carry it to second order;
    ḣ at the step's end would include up to one step of contact braking (first order)."""
    tau = h * (-pen0) / ops.fmax(pen1 - pen0, 1e-30)
    return hd0 + hdd0 * tau


def rk4_impact_step(rhs, X, h, impact, P, layout: Layout = DEFAULT_LAYOUT):
    """One classical RK4 step of ẋ = rhs(x), then the pin contacts' impact-velocity
    update: the step of the crank train's substep and of the monolithic reference.

    Lankarani–Nikravesh memory: where a pin contact begins within the step (penetration
    ≤ 0 at its start, > 0 at its end), its ḣ⁻ state (``idx_clear(i)[4]``) becomes the
    approach speed at the instant the gap closes (:func:`impact_speed`); elsewhere it
    keeps the RK4 value. ḣ at the step's end (the former rule) is first order in the
    step (measured: ζ of the default train +2.2 % at 25 µs against 5 µs steps with it).

    Parameters
    ----------
    rhs : callable
        ``rhs(x) -> ẋ`` of the whole state (CasADi SX or MX).
    X : casadi.SX or casadi.MX
        The state at the step's start: the crank train's NX states first, then any
        further states (e.g. a motor's), which the update leaves as RK4 made them.
    h : casadi.SX or casadi.MX
        The step [s].
    impact : casadi.Function
        :func:`impact_function` of the crank-train variant, ``(x, ẋ, p) -> (pen, ḣ, ḧ)``.
    P : casadi.SX or casadi.MX
        The crank train's parameter vector (:func:`param_vector`), for ``impact``.
    layout : Layout
        The crank train's sizes (its NX states, a pin contact per throw).

    Returns
    -------
    casadi.SX or casadi.MX
        The state after the step, the shape of ``X``.
    """
    k1 = rhs(X)
    k2 = rhs(X + 0.5 * h * k1)
    k3 = rhs(X + 0.5 * h * k2)
    k4 = rhs(X + h * k3)
    return impact_update(X, X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), k1, h, impact, P, layout)


def impact_update(X, Xn, k1, h, impact, P, layout: Layout = DEFAULT_LAYOUT):
    """Xn, the state after a step of length h from X (derivative k1 at X), with the pin
    contacts' impact-velocity states set where a contact begins within the step
    (:func:`rk4_impact_step`); entries of X beyond the crank train's NX (of ``layout``)
    are kept."""
    nx = layout.NX
    # the crank train's part of a vector (the whole vector when there is nothing else)
    crank = (lambda v: v) if X.shape[0] == nx else (lambda v: v[:nx])
    pen0, hd0, hdd0 = impact(crank(X), crank(k1), P)
    pen1, _, _ = impact(crank(Xn), crank(k1), P)
    v_imp = impact_speed(pen0, hd0, hdd0, pen1, h)
    parts = [Xn[k] for k in range(X.shape[0])]
    for m in range(layout.n_throws):
        iimp = layout.idx_clear(m)[4]
        parts[iimp] = ca.if_else(ca.logic_and(pen0[m] <= 0, pen1[m] > 0), v_imp[m], Xn[iimp])
    return ca.vertcat(*parts)


def functions(lateral: int = 0, layout: Layout = DEFAULT_LAYOUT):
    """(rhs, outputs, rk4_substep) CasADi functions, built once per process, layout and
    variant (``lateral``: :func:`variant`; see :func:`.equations._model`; the fe variants
    for :data:`~.layout.FE_LAYOUT` only); the substep is :func:`rk4_impact_step` of the rhs."""
    lateral = int(lateral)
    key = (layout, lateral)
    if lateral and not layout.has_fe:
        raise ValueError(f"variant {lateral} (the FE body): only for the default geometry {FE_LAYOUT}, not {layout}")
    if key not in _CACHE:
        f, g, imp, (X, U, P) = _model(lateral, layout)
        h = ca.SX.sym("h")
        Xn = rk4_impact_step(lambda x: f(x, U, P), X, h, impact_function(lateral, (imp, X, P), layout), P, layout)
        pre = ("ct", "ctb", "ctr")[lateral]
        f = ca.Function(f"{pre}_rhs", [X, U, P], [f(X, U, P)], ["x", "u", "p"], ["xdot"])
        g = ca.Function(f"{pre}_out", [X, U, P], [g(X, U, P)], ["x", "u", "p"], ["y"])
        rk4 = ca.Function(f"{pre}_rk4", [X, U, P, h], [Xn], ["x", "u", "p", "h"], ["x_next"])
        _CACHE[key] = (f, g, rk4)
    return _CACHE[key]


def imex_function():
    """The FE body's implicit–explicit substep on its films (:mod:`.imex`), with the
    impact-velocity update: CasADi function (x, u, p, h) → x_next, built once per process."""
    if "imex" not in _CACHE:
        rhs = functions(1)[0]
        # SX, the derivatives inlined (as the RK4 substep): 127 k instructions against 70 k of
        # RK4; an MX composition of the same calls measured 2.7× RK4's time per substep
        lay = FE_LAYOUT
        X, U, P, h = ca.SX.sym("x", lay.NX), ca.SX.sym("u", lay.NU), ca.SX.sym("p", lay.NP), ca.SX.sym("h")
        Xn, f1 = imex.imex_substep(rhs, _damping_model(), imex.stage_matrix_function(), journal_rate_slots(),
                                   X, U, P, h)
        Xn = impact_update(X, Xn, f1, h, impact_function(1, layout=lay), P, lay)
        _CACHE["imex"] = ca.Function("ctb_imex", [X, U, P, h], [Xn], ["x", "u", "p", "h"], ["x_next"])
    return _CACHE["imex"]


def variant(p: CrankTrainParams) -> int:
    """Which stepper variant p runs: 0 the lumped chain, 1 the spinning FE body on its
    films, 2 the FE body on rigid journals (the parameter vector's ``body_on``)."""
    if p.shaft_model != "fe":
        return 0
    return 1 if p.journal_support == "film" else 2


uses_lateral_block = variant


def contact_lambda(p, codes, E_eff, ops=MATH_OPS):
    """Fastest pin-contact mode √(k/m) + c/m [1/s] at a penetration of 20 % of the
    clearance (the blow-up guard sits far beyond), over the clearance throws (0 without).
    ``p``: CrankTrainParams' attributes (floats or CasADi symbols), ``codes`` each throw's
    :data:`pin_contact.MODEL_CODE`, ``E_eff`` the pair's effective modulus [Pa]."""
    lam = 0.0
    for i in range(len(p.clearance)):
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


def rub_lambda(m_journal, K_rub, C_rub, ops=MATH_OPS):
    """Fastest rub-contact mode √(K_rub/m) + C_rub/m [1/s] over the journals of masses
    ``m_journal`` [kg] (floats or CasADi symbols)."""
    lam = 0.0
    for m in m_journal:
        inv = 1.0 / m
        lam = ops.fmax(lam, ops.sqrt(K_rub * inv) + C_rub * inv)
    return lam


def initial_state(p, Ks, ops=MATH_OPS, fe_on=0.0):
    """Rigid rotation at omega0, sections pre-twisted by T_initial, journals centred,
    clearance joints at the ideal-joint position (pin centred in the bushing).

    ``p``: CrankTrainParams' attributes (floats, or CasADi symbols with ``ops = casadi``
    plus ``solve``/``vector``), ``Ks``: the shaft block's stiffness without the hub row
    and column (n_throws², :func:`shaft_matrices`); ``fe_on``: 1 for the fe variant (its
    body pre-twisted statically by T_initial, :func:`~.matrices.body_unit_twist`), else 0.
    The sizes are ``p.layout``'s (no FE body's slots for a layout without one)."""
    lay = p.layout
    nt = lay.n_throws
    x = [0.0] * lay.NX
    if lay.has_fe:
        for (slot, _), q1 in zip(coordinate_slots(), body_unit_twist()):
            x[slot] = fe_on * p.T_initial * float(q1)
    T = p.T_initial
    ang = -T / p.k_motor_shaft
    x[lay.idx_angle(0)] = ang
    ang = ang - T / p.k_coupling
    x[lay.idx_angle(1)] = ang
    # shaft: each throw takes T / n_throws, hub_c carries T (the modes are not
    # loaded statically: no boundary–mode stiffness coupling)
    d = ops.solve(Ks, ops.vector([-T / nt] * nt))
    for i in range(nt):
        x[lay.idx_angle(2 + i)] = ang + d[i]
    for k in range(lay.N_CHAIN):
        x[lay.idx_speed(k)] = p.omega0
    for i in range(nt):
        # math.radians(a) is a * (pi / 180)
        th = x[lay.idx_angle(2 + i)] + (p.crank_phase_deg[i] - p.cylinder_angle_deg[i]) * (math.pi / 180.0)
        s = p.r * ops.cos(th) + ops.sqrt(p.l ** 2 - (p.r * ops.sin(th)) ** 2)
        psi = -ops.asin(p.r * ops.sin(th) / p.l)
        xp = sc.dx_dtheta(th, p.r, p.l, ops=ops)
        ipsi, is_, idpsi, ids, _ = lay.idx_clear(i)
        x[ipsi], x[is_] = psi, s
        # ψ̇ from differentiating sin ψ = −(r/l) sin θ
        x[idpsi] = -p.r * ops.cos(th) * p.omega0 / (p.l * ops.cos(psi))
        x[ids] = xp * p.omega0
    return ops.vector(x)


def _needed(count) -> float:
    """The substeps a :meth:`CrankTrain._count` asks, for comparing two (not finite: ∞)."""
    return max(1.0, *(math.ceil(c) if math.isfinite(c) else math.inf for c in count[:2]))


class CrankTrain:
    """Communication-step integrator of the crank train.

    ``library``: a compiled stepper (:class:`cosimshaft.fmubuild.cranktrain_c.CompiledStepper`);
    None evaluates the same CasADi functions in CasADi's virtual machine.
    """

    def __init__(self, p: CrankTrainParams, library=None):
        self.p = p
        self.layout = p.layout
        if library is not None and self.layout != DEFAULT_LAYOUT:
            raise ValueError(f"the compiled stepper is the default layout's ({DEFAULT_LAYOUT}), not {self.layout}")
        self.pvec = param_vector(p)
        self.lib = library
        M, K = torsional_matrices(p)
        self.omega_torsion_max = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)))
        self.omega_contact_max = self._contact_eigen_estimate()
        self._inv_mj = 1.0 / np.asarray(p.m_journal, dtype=float)
        self._par = self.layout.unpack(self.pvec)
        self._sub_key, self._sub_n = None, (0, False)
        self._lam_rub = float(rub_lambda(p.m_journal, p.K_rub, p.C_rub))
        self.x = self.initial_state()
        self.u = np.zeros(self.layout.NU)
        self.n_sub, self.imex = 0, False

    def _contact_eigen_estimate(self) -> float:
        """:func:`contact_lambda` of the parameters."""
        p = self.p
        E_eff = pc.effective_modulus(p.E_pin, p.nu_pin, p.E_bush, p.nu_bush)
        return contact_lambda(p, [pc.MODEL_CODE[m] for m in p.contact_model], E_eff)

    def initial_state(self) -> np.ndarray:
        """Rigid rotation at omega0, sections pre-twisted by T_initial, journals centred,
        clearance joints at the ideal-joint position (:func:`initial_state`)."""
        return initial_state(self.p, shaft_matrices(self.p)["K"][1:, 1:], fe_on=float(self.p.shaft_model == "fe"))

    # CasADi functions only when needed: with a compiled library no CasADi object lives
    # in the instance (a host's interpreter shutdown then has nothing of CasADi's to free)
    @property
    def f(self):
        return functions(uses_lateral_block(self.p), self.layout)[0]

    @property
    def g(self):
        return functions(uses_lateral_block(self.p), self.layout)[1]

    @property
    def rk4(self):
        return functions(uses_lateral_block(self.p), self.layout)[2]

    def substeps(self, dt: float, u: np.ndarray) -> int:
        return self.plan(dt, u)[0]

    def plan(self, dt: float, u: np.ndarray) -> tuple[int, bool]:
        """(substeps, imex) of a communication step dt: how many substeps, and whether
        they are the implicit–explicit ones (:mod:`.imex`; the FE body on films only)."""
        if self.p.shaft_model == "fe":       # the body's bound follows the films and the speed
            return self._plan(dt, u)
        # the film K, C inputs rarely change (linear mode: never): reuse the last count
        key = (dt, u[self.layout.FILM_KC].tobytes()) if self.p.journal_support == "film" else dt
        if key != self._sub_key:
            self._sub_key, self._sub_n = key, self._plan(dt, u)
        return self._sub_n

    def _plan(self, dt: float, u: np.ndarray) -> tuple[int, bool]:
        """RK4 substeps for one communication step dt, or the implicit–explicit ones.

        Stability: RK4's region reaches |h·λ| ≈ 2.8 on both axes; we keep h·λ_max ≤ 1.0
        with λ_max the largest of the torsional chain's top frequency, the film
        (2√(‖K‖/m) + 2‖C‖/m per journal, K, C from the bearing inputs), the rub contact
        (√(K_rub/m) + C_rub/m) and the pin contacts (√(k/m) + c/m at 20 % of the
        clearance). Accuracy: h ≤ max_substep.

        FE shaft: the journals are coupled through the shaft, so the film and rub terms are
        replaced by a bound on the spinning body's |λ| on its films with the rub engaged
        (:func:`~.matrices.body_lambda`, every step: it costs two 10 × 10 eigenvalues).
        Rigid journals: the same bound without films counts the journals' own motion too.
        On films the implicit–explicit substep needs the bound without the films' damping
        (h·λ ≤ IMEX_H_LAMBDA); ``fe_stepper`` = auto takes it where its count times
        IMEX_COST is below RK4's.
        """
        p = self.p
        terms = [(self.omega_torsion_max, self._torsion_driver()),
                 (self.omega_contact_max, "the pin contacts (clearance_i, E_pin, E_bush, restitution_i, C_max)")]
        if p.shaft_model != "fe":
            if p.journal_support == "film":
                lay = self.layout
                b = np.abs(u[lay.FILM].reshape(lay.n_journals, len(BEARING_PORTS)))
                Kn, Cn = b[:, 2:6].max(axis=1), b[:, 6:10].max(axis=1)
                terms += [(float(np.max(2.0 * np.sqrt(Kn * self._inv_mj) + 2.0 * Cn * self._inv_mj)),
                           "the film inputs K, C (the bearing's coefficients over m_journal)"),
                          (self._lam_rub, f"the rub contact (K_rub = {p.K_rub:g} N/m, C_rub = {p.C_rub:g} N.s/m)")]
            return self._checked(dt, self._count(dt, terms)), False
        rk4 = self._count(dt, terms + [(body_lambda(self._par, u) / FE_H_LAMBDA,
                                        "the FE body (shaft, film inputs K, C, K_rub, C_rub)")])
        if p.journal_support == "film" and p.fe_stepper != "rk4":
            lam = body_lambda(self._par, u, film_damping=False) / imex.IMEX_H_LAMBDA
            ie = self._count(dt, terms + [(lam, "the FE body (shaft, film inputs K, K_rub, C_rub; the films' "
                                                "damping implicit)")])
            if p.fe_stepper == "imex" or _needed(ie) * imex.IMEX_COST < _needed(rk4):
                return self._checked(dt, ie), True
        return self._checked(dt, rk4), False

    def _count(self, dt, terms) -> tuple:
        """(n_accuracy, n_stability, λ, driver): the substeps h ≤ max_substep and
        h·λ_max ≤ 1 over ``terms`` ask, unrounded and unchecked."""
        lam, driver = max(terms, key=lambda t: t[0] if math.isfinite(t[0]) else math.inf)
        # (1 − 1e-9): a host's dt a few ulp above a multiple of max_substep (libcosim's
        # integer-nanosecond clock) must not add a substep
        return dt / self.p.max_substep * (1 - 1e-9), dt * lam / 1.0, lam, driver

    def _checked(self, dt, count) -> int:
        """The substeps of a :meth:`_count`, or SubstepLimit beyond MAX_SUBSTEPS."""
        n_accuracy, n_stability, lam, driver = count
        if not n_accuracy <= MAX_SUBSTEPS:
            raise SubstepLimit(f"max_substep = {self.p.max_substep:g} s asks {math.ceil(n_accuracy):.3g} RK4 "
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
        lay = self.layout
        u[lay.REF_U] = self.x[lay.REF_X]
        if np.any(u[lay.U_SLOPE:lay.U_XREF]):
            y = self.outputs(u) if y_now is None else y_now
            u[lay.U_XREF:lay.U_XREF + lay.n_throws] = y[lay.OUT_X]

    def step(self, dt: float, u: np.ndarray, y_now: np.ndarray | None = None) -> int:
        """Advance the state by dt with inputs u (held over the step); returns substeps.
        ``y_now``: the outputs at the current state, if known (saves one evaluation)."""
        u = np.asarray(u, dtype=float).copy()
        self.set_reference(u, y_now)
        n, use_imex = self.plan(dt, u)
        x = self.x.copy()
        x[self.layout.IDX_TAU] = 0.0
        if self.lib is not None:
            x = self.lib.step(x, u, self.pvec, dt / n, n, use_imex)
        else:
            h = dt / n
            substep = imex_function() if use_imex else self.rk4
            for _ in range(n):                # reference path only (no compiled library)
                x = np.asarray(substep(x, u, self.pvec, h)).ravel()
        self.x = x
        self.u = u
        self.n_sub, self.imex = n, use_imex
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
        return float(self.outputs()[self.layout.OUTPUT_NAMES.index(name)])
