"""Gas force on double-acting compressor pistons (SI units, numpy, no FMI).

Conventions (shared with the crank train)
-----------------------------------------
Per cylinder: ``theta`` [rad] is the crank angle of its throw measured from that
cylinder's own head-end (outer) dead centre, positive in the direction of rotation,
unwrapped; ``x`` [m] is the piston/crosshead displacement along the cylinder axis,
positive toward the head end, measured from the crank-end (inner) dead centre, so
``x`` in ``[0, stroke]`` and ``x = stroke`` at ``theta = 0``. Then

    V_he = A_he (stroke - x) + V0_he,   A_he = pi bore^2 / 4,       V0_he = c_he A_he stroke
    V_ce = A_ce x + V0_ce,              A_ce = A_he - pi d_rod^2/4, V0_ce = c_ce A_ce stroke

and the gas force on the piston, positive toward the head end (+x), is the paper's
eq. (10): ``F_gas = p_ce A_ce - p_he A_he`` with absolute pressures [Pa].

Indicator cycle (:class:`IndicatorCycle`)
-----------------------------------------
Each end runs the ideal four-process cycle between the suction line
``p_lo = Ps (1 - loss_suction)`` and the discharge line ``p_hi = Pd (1 + loss_discharge)``:

1. compression ``p = p_lo (V_max / V)^n_compression`` from bottom dead centre until ``p_hi``;
2. discharge at ``p_hi`` down to the clearance volume ``V_min = V0``;
3. re-expansion of the clearance gas ``p = p_hi (V_min / V)^n_expansion`` down to ``p_lo``;
4. suction at ``p_lo`` up to ``V_max = V0 + swept volume``.

The model is quasi-static in ``(theta, x)``: the half of the revolution decides the
stroke direction -- the head end compresses/discharges while ``theta mod 2 pi`` is in
``(pi, 2 pi)`` (x moving toward the head), expands/sucks in ``[0, pi]``; the crank end is
shifted by pi -- and the volume from ``x`` gives the pressure on that branch. Volumes are
clipped to ``[V_min, V_max]`` so an ``x`` slightly outside ``[0, stroke]`` (joint
clearance) keeps the pressure between the two lines. The parameters must let the cycle
deliver gas (volumetric efficiency > 0 for both polytropes), else the compression never
reaches the discharge line or the re-expansion never reaches the suction line before the
dead centre, and the pressure would jump there; :meth:`CylinderGas.problems` reports it.

Measured table (:class:`GasTable`)
----------------------------------
``p_he(theta)``, ``p_ce(theta)`` per cylinder from a CSV table over one revolution, fitted
by a periodic cubic spline (scipy ``CubicSpline(bc_type="periodic")``, the counterpart
of ADAMS' CUBSPL used in the paper). File format: see :meth:`GasTable.from_csv`.

Work and torque
---------------
:func:`indicated_work` integrates ``-oint p dV`` numerically along a crank-angle grid;
:func:`analytic_cycle_work` is the closed-form area of the same cycle in the p-V plane.
:func:`torque_from_gas` is the gas torque on the crankshaft ``F_gas dx/dtheta``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from types import SimpleNamespace
from typing import NamedTuple, Sequence

import numpy as np
from scipy.interpolate import CubicSpline

from .torque_record import read_csv_columns
from . import slider_crank as sc

TWO_PI = 2.0 * math.pi
GAS_MODES = ("indicator", "table")

#: units accepted for the pressure columns of a gas table (factor to Pa)
PRESSURE_UNITS = {"Pa": 1.0, "kPa": 1e3, "bar": 1e5, "MPa": 1e6}


class GasParameterError(ValueError):
    """A gas-model parameter is outside its physical range; ``name`` says which."""

    def __init__(self, name: str, message: str):
        super().__init__(f"{name}: {message}")
        self.name = name


@dataclass(frozen=True)
class CylinderGas:
    """Parameters of one double-acting cylinder for the indicator cycle."""

    bore: float = 0.145            # [m] cylinder bore
    d_rod: float = 0.045           # [m] piston-rod diameter (crank end only)
    stroke: float = 0.0889         # [m] piston stroke
    Ps: float = 1.0e6              # [Pa] suction pressure (absolute, at the flange)
    Pd: float = 2.5e6              # [Pa] discharge pressure (absolute, at the flange)
    clearance_he: float = 0.15     # [-] head-end clearance volume / head-end swept volume
    clearance_ce: float = 0.18     # [-] crank-end clearance volume / crank-end swept volume
    n_compression: float = 1.30    # [-] polytropic exponent of compression
    n_expansion: float = 1.25      # [-] polytropic exponent of re-expansion
    loss_suction: float = 0.03     # [-] suction valve loss fraction: cylinder at Ps (1 - loss)
    loss_discharge: float = 0.04   # [-] discharge valve loss fraction: cylinder at Pd (1 + loss)

    # ---- derived ---------------------------------------------------------------------
    @property
    def A_he(self) -> float:
        return math.pi * self.bore ** 2 / 4.0

    @property
    def A_ce(self) -> float:
        return self.A_he - math.pi * self.d_rod ** 2 / 4.0

    @property
    def p_lo(self) -> float:
        """Cylinder pressure during suction [Pa]."""
        return self.Ps * (1.0 - self.loss_suction)

    @property
    def p_hi(self) -> float:
        """Cylinder pressure during discharge [Pa]."""
        return self.Pd * (1.0 + self.loss_discharge)

    def volumes(self, end: str) -> tuple[float, float]:
        """``(V_min, V_max)`` [m³] of ``end`` ("he" or "ce")."""
        area, c = (self.A_he, self.clearance_he) if end == "he" else (self.A_ce, self.clearance_ce)
        swept = area * self.stroke
        return c * swept, (1.0 + c) * swept

    # ---- validation ------------------------------------------------------------------
    def problems(self, geometry_only: bool = False) -> list[tuple[str, str]]:
        """``[(field, problem), ...]``; empty when the parameters are valid."""
        out: list[tuple[str, str]] = []
        vals = {f.name: getattr(self, f.name) for f in fields(self)}
        for name, v in vals.items():
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                out.append((name, f"{v!r} is not a finite number"))
        if out:
            return out
        rules = cylinder_rules(PY_OPS, self)
        out = [(name, problem) for violated, name, problem, group in rules
               if violated and (group == 0 or not geometry_only) and group < 2]
        if out or geometry_only:
            return out
        # the cycle must deliver: both polytropes must span p_lo..p_hi inside the stroke
        return [(name, problem) for violated, name, problem, group in rules if violated and group == 2]

    def check(self, geometry_only: bool = False) -> None:
        """Raise :class:`GasParameterError` for the first invalid parameter."""
        probs = self.problems(geometry_only)
        if probs:
            raise GasParameterError(*probs[0])


def cylinder_rules(ops, c) -> list[tuple]:
    """``(violated, field, problem, group)`` of every rule on a cylinder's parameters
    ``c`` (:class:`CylinderGas`' attributes: floats, or CasADi symbols): group 0 the
    geometry (table mode checks only these), 1 the operating point, 2 delivery (read only
    when groups 0 and 1 hold). The native FMU reports the first violated rule."""
    p_lo = c.Ps * (1.0 - c.loss_suction)
    ratio = c.Pd * (1.0 + c.loss_discharge) / ops.if_else(p_lo > 0, p_lo, 1.0)   # p_hi / p_lo
    n = ops.fmin(c.n_compression, c.n_expansion)

    def volume_ratio(clearance):             # (V0 + swept) / V0; the rules before refuse <= 0
        safe = ops.if_else(clearance > 0, clearance, 1.0)
        return (1.0 + safe) / safe
    no_delivery = ("too large: the cycle delivers no gas (((1 + clearance)/clearance)^n must exceed the "
                   "pressure ratio (Pd (1 + loss_discharge))/(Ps (1 - loss_suction))); lower the clearance "
                   "or the pressure ratio")
    return [
        (ops.logic_not(c.stroke > 0), "stroke", "must be > 0", 0),
        (ops.logic_not(c.bore > 0), "bore", "must be > 0", 0),
        (ops.logic_not(c.d_rod >= 0), "d_rod", "must be >= 0", 0),
        (ops.logic_not(c.d_rod < c.bore), "d_rod", "must be smaller than the bore", 0),
        (ops.logic_not(c.Ps > 0), "Ps", "must be > 0 (absolute pressure)", 1),
        (ops.logic_not(c.Pd > c.Ps), "Pd", "must be greater than the suction pressure Ps", 1),
        *[(ops.logic_not(ops.logic_and(0.0 <= getattr(c, name), getattr(c, name) < 1.0)), name,
           "must be in [0, 1)", 1) for name in ("loss_suction", "loss_discharge")],
        *[(ops.logic_not(getattr(c, name) > 0), name, "must be > 0", 1) for name in ("clearance_he", "clearance_ce")],
        *[(ops.logic_not(getattr(c, name) > 1.0), name, "must be > 1", 1)
          for name in ("n_compression", "n_expansion")],
        *[(ops.logic_not(volume_ratio(getattr(c, name)) ** n > ratio), name, no_delivery, 2)
          for name in ("clearance_he", "clearance_ce")],
    ]


# ---- the pressure of one end ---------------------------------------------------------
def end_pressure(V, compressing, V_min, V_max, p_lo, p_hi, n_c, n_e):
    """Indicator-cycle pressure [Pa] of one cylinder end at volume ``V`` (vectorised).

    ``compressing`` (bool array) selects the compression/discharge branch, otherwise the
    re-expansion/suction branch. All arguments broadcast together.
    """
    V = np.clip(V, V_min, V_max)
    p_comp = np.minimum(p_lo * (V_max / V) ** n_c, p_hi)
    p_exp = np.maximum(p_hi * (V_min / V) ** n_e, p_lo)
    return np.where(compressing, p_comp, p_exp)


#: the math backend of :func:`cylinder_force_slope` and :func:`cylinder_rules` for plain
#: floats (``casadi`` serves the native FMU with the same expressions)
PY_OPS = SimpleNamespace(if_else=lambda c, a, b: a if c else b, fmin=min, fmax=max, fmod=math.fmod,
                         logic_and=lambda a, b: a and b, logic_or=lambda a, b: a or b,
                         logic_not=lambda a: not a)

#: per-cylinder constants of :func:`cylinder_force_slope`, in this order
CYLINDER_CONSTANTS = ("stroke", "A_he", "A_ce", "p_lo", "p_hi", "n_c", "n_e",
                      "V0_he", "V1_he", "V0_ce", "V1_ce")


def mod_2pi(ops, theta):
    """theta mod 2π in [0, 2π) (Python's float ``%``: fmod, then the sign corrected)."""
    r = ops.fmod(theta, TWO_PI)
    return ops.if_else(r < 0, r + TWO_PI, r)


def cylinder_force_slope(ops, theta, x, k, unloaded_he=False, unloaded_ce=False):
    """Indicator-cycle ``(F_gas, p_he, p_ce, dF_gas/dx)`` of one cylinder at crank angle
    ``theta`` [rad] and piston displacement ``x`` [m]; ``k`` the constants of
    :data:`CYLINDER_CONSTANTS`. The slope is the gas-spring stiffness of the polytropic
    phases (dp/dV = −n·p/V) at fixed θ, 0 on the constant-pressure lines and outside the
    volume limits: it lets a crank train integrate F ≈ F_k + (dF/dx)·(x − x_k) within a
    communication step. An end ``unloaded_*`` (its suction valve held open by the
    unloader: capacity control) breathes at the suction pressure p_lo and stiffens
    nothing. ``ops``: :data:`PY_OPS` or ``casadi``."""
    stroke, A_he, A_ce, lo, hi, nc, ne, v0h, v1h, v0c, v1c = k
    head_comp = mod_2pi(ops, theta) > math.pi   # the crank end compresses in the other half
    Vh_raw = A_he * (stroke - x) + v0h
    Vh = ops.fmin(ops.fmax(Vh_raw, v0h), v1h)
    ph_c, ph_e = lo * (v1h / Vh) ** nc, hi * (v0h / Vh) ** ne
    ph = ops.if_else(head_comp, ops.fmin(ph_c, hi), ops.fmax(ph_e, lo))
    nh = ops.if_else(head_comp, ops.if_else(ph_c < hi, nc, 0.0), ops.if_else(ph_e > lo, ne, 0.0))
    Vc_raw = A_ce * x + v0c
    Vc = ops.fmin(ops.fmax(Vc_raw, v0c), v1c)
    pc_e, pc_c = hi * (v0c / Vc) ** ne, lo * (v1c / Vc) ** nc
    pc = ops.if_else(head_comp, ops.fmax(pc_e, lo), ops.fmin(pc_c, hi))
    ncn = ops.if_else(head_comp, ops.if_else(pc_e > lo, ne, 0.0), ops.if_else(pc_c < hi, nc, 0.0))
    # dp_he/dx = −n p/V · dV_he/dx = n p A_he / V;  dp_ce/dx = −n p A_ce / V
    dph = ops.if_else(ops.logic_and(Vh_raw > v0h, Vh_raw < v1h), nh * ph * A_he / Vh, 0.0)
    dpc = ops.if_else(ops.logic_and(Vc_raw > v0c, Vc_raw < v1c), -ncn * pc * A_ce / Vc, 0.0)
    ph, dph = ops.if_else(unloaded_he, lo, ph), ops.if_else(unloaded_he, 0.0, dph)
    pc, dpc = ops.if_else(unloaded_ce, lo, pc), ops.if_else(unloaded_ce, 0.0, dpc)
    return pc * A_ce - ph * A_he, ph, pc, A_ce * dpc - A_he * dph


def stepped_constants(k, suction_factor, discharge_factor):
    """:data:`CYLINDER_CONSTANTS` after a step of the suction and discharge pressures by
    the given factors (the cycle's volumes stay)."""
    return (*k[:3], k[3] * suction_factor, k[4] * discharge_factor, *k[5:])


def unloaded(ops, t, t_from, t_until):
    """An unloader window: unloaded for t_from ≤ t < t_until (floats or CasADi)."""
    return ops.logic_and(t >= t_from, t < t_until)


def start_loaded(ops, latched, omega, load_rpm):
    """An unloaded start ended: the latch already set, or the speed ω [rad/s] at
    ``load_rpm`` [rpm] now (0: loaded from the start)."""
    return ops.logic_or(latched > 0, omega >= load_rpm * math.pi / 30.0)


def cylinder_constants(cyl) -> tuple:
    """:data:`CYLINDER_CONSTANTS` of a cylinder (a :class:`CylinderGas`, or anything with
    its attributes, e.g. CasADi symbols)."""
    A_he = math.pi * cyl.bore ** 2 / 4.0
    A_ce = A_he - math.pi * cyl.d_rod ** 2 / 4.0
    sw_he, sw_ce = A_he * cyl.stroke, A_ce * cyl.stroke
    return (cyl.stroke, A_he, A_ce, cyl.Ps * (1.0 - cyl.loss_suction), cyl.Pd * (1.0 + cyl.loss_discharge),
            cyl.n_compression, cyl.n_expansion, cyl.clearance_he * sw_he, (1.0 + cyl.clearance_he) * sw_he,
            cyl.clearance_ce * sw_ce, (1.0 + cyl.clearance_ce) * sw_ce)


class IndicatorCycle:
    """Indicator-cycle pressures and gas forces of one or more cylinders.

    With ``k`` cylinders, :meth:`pressures` takes ``theta`` and ``x`` whose last axis has
    length ``k`` (or anything broadcasting against shape ``(k,)``; with one cylinder any
    shape works).
    """

    def __init__(self, cylinders: CylinderGas | Sequence[CylinderGas]):
        if isinstance(cylinders, CylinderGas):
            cylinders = [cylinders]
        self.cylinders = tuple(cylinders)
        for k, cyl in enumerate(self.cylinders):
            probs = cyl.problems()
            if probs:
                name, msg = probs[0]
                raise GasParameterError(name if len(self.cylinders) == 1 else f"{name}_{k + 1}", msg)
        a = lambda f: np.array([f(c) for c in self.cylinders], dtype=float)  # noqa: E731
        self.stroke = a(lambda c: c.stroke)
        self.A_he = a(lambda c: c.A_he)
        self.A_ce = a(lambda c: c.A_ce)
        self.p_lo = a(lambda c: c.p_lo)
        self.p_hi = a(lambda c: c.p_hi)
        self.n_c = a(lambda c: c.n_compression)
        self.n_e = a(lambda c: c.n_expansion)
        self.Vmin_he = a(lambda c: c.volumes("he")[0])
        self.Vmax_he = a(lambda c: c.volumes("he")[1])
        self.Vmin_ce = a(lambda c: c.volumes("ce")[0])
        self.Vmax_ce = a(lambda c: c.volumes("ce")[1])

        # per-cylinder constants for the scalar path used by the FMU step
        self._scalar = [cylinder_constants(c) for c in self.cylinders]

    def force_scalar(self, theta, x):
        """Same as :meth:`force` for one angle and displacement per cylinder, as lists
        ``(F_gas, p_he, p_ce)``; plain-float arithmetic (no numpy call overhead), for
        per-step use. Agrees with :meth:`force` to round-off."""
        F, P_he, P_ce, _ = self.force_slope_scalar(theta, x)
        return F, P_he, P_ce

    def force_slope_scalar(self, theta, x):
        """:meth:`force_scalar` plus the slope dF_gas/dx [N/m] at fixed θ
        (:func:`cylinder_force_slope`), as lists ``(F_gas, p_he, p_ce, slope)``."""
        out = [cylinder_force_slope(PY_OPS, th, xi, k) for k, th, xi in zip(self._scalar, theta, x)]
        return tuple(list(col) for col in zip(*out))

    def volumes(self, x):
        """``(V_he, V_ce)`` [m³] at piston displacement ``x`` (unclipped)."""
        x = np.asarray(x, dtype=float)
        return (self.A_he * (self.stroke - x) + self.Vmin_he, self.A_ce * x + self.Vmin_ce)

    def pressures(self, theta, x):
        """``(p_he, p_ce)`` [Pa] at crank angle ``theta`` [rad] and displacement ``x`` [m]."""
        theta = np.asarray(theta, dtype=float)
        phase = np.mod(theta, TWO_PI)
        V_he, V_ce = self.volumes(x)
        head_compressing = phase > math.pi  # the crank end compresses in the other half
        p_he = end_pressure(V_he, head_compressing, self.Vmin_he, self.Vmax_he,
                            self.p_lo, self.p_hi, self.n_c, self.n_e)
        p_ce = end_pressure(V_ce, ~head_compressing, self.Vmin_ce, self.Vmax_ce,
                            self.p_lo, self.p_hi, self.n_c, self.n_e)
        return p_he, p_ce

    def force(self, theta, x):
        """``(F_gas, p_he, p_ce)``: eq. (10) force [N] (+ toward the head end) and pressures."""
        p_he, p_ce = self.pressures(theta, x)
        return gas_force(p_he, p_ce, self.A_he, self.A_ce), p_he, p_ce


def gas_force(p_he, p_ce, A_he, A_ce):
    """Paper eq. (10): ``F_g = P_CE A_CE - P_HE A_HE`` [N], positive toward the head end."""
    return np.asarray(p_ce) * A_ce - np.asarray(p_he) * A_he


def torque_from_gas(F, dxdtheta):
    """Gas torque on the crankshaft [N·m], positive in the direction of rotation.

    Virtual work: the gas does ``F dx = F (dx/dtheta) dtheta`` on the mechanism, so
    ``T_gas = F dx/dtheta``; over a revolution its mean is ``-W_indicated / (2 pi)``
    (a compressor absorbs torque). Friction and inertia are not included.
    """
    return np.asarray(F) * np.asarray(dxdtheta)


def slider_crank(theta, stroke: float, conrod: float | None = None):
    """Reference kinematics ``(x, dx/dtheta)`` of an ideal slider crank
    (:mod:`cosimshaft.physics.slider_crank`, ``x = stroke`` at ``theta = 0``);
    ``conrod=None`` gives the harmonic limit ``x = r (1 + cos theta)``. For standalone
    cycle evaluation (work, power, tests); the crank-train model owns the dynamics.
    """
    theta = np.asarray(theta, dtype=float)
    r = 0.5 * stroke
    if conrod is None:
        return r * (1.0 + np.cos(theta)), -r * np.sin(theta)
    if not conrod > r:
        raise ValueError(f"conrod length {conrod!r} m must exceed the crank radius {r!r} m")
    return sc.displacement(theta, r, conrod), sc.dx_dtheta(theta, r, conrod)


# ---- work ----------------------------------------------------------------------------
class CycleWork(NamedTuple):
    """Indicated work per revolution [J] (work done on the gas, > 0 for a compressor)."""

    he: float
    ce: float

    @property
    def total(self) -> float:
        return self.he + self.ce


def loop_work(p, V) -> float:
    """``-oint p dV`` [J] of a closed sampled loop (trapezoidal rule)."""
    p = np.asarray(p, dtype=float)
    V = np.asarray(V, dtype=float)
    return float(-np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(V)))


def indicated_work(cyl: CylinderGas, n: int = 20001, conrod: float | None = None,
                   theta=None, x=None) -> CycleWork:
    """Numerical indicated work per revolution of one cylinder from the simulated pressures.

    By default samples ``n`` crank angles over ``[0, 2 pi]`` with :func:`slider_crank`
    kinematics (``conrod`` None: harmonic). Give ``theta`` and ``x`` arrays covering one
    closed revolution to integrate along your own trajectory instead.
    """
    if theta is None:
        theta = np.linspace(0.0, TWO_PI, n)
        x, _ = slider_crank(theta, cyl.stroke, conrod)
    cycle = IndicatorCycle(cyl)
    p_he, p_ce = cycle.pressures(theta, x)
    V_he, V_ce = cycle.volumes(x)
    return CycleWork(loop_work(p_he, V_he), loop_work(p_ce, V_ce))


def analytic_cycle_work(cyl: CylinderGas) -> CycleWork:
    """Closed-form p-V area [J] of the four-process cycle of each end.

    With ``V1 = V_max`` at ``p1 = p_lo``, compression to ``V2 = V1 (p1/p2)^(1/n_c)`` at
    ``p2 = p_hi``, discharge to ``V3 = V0``, re-expansion to ``V4 = V0 (p2/p1)^(1/n_e)``:
    ``-oint p dV = -[(p1 V1 - p2 V2)/(n_c - 1) + p2 (V3 - V2) + (p2 V3 - p1 V4)/(n_e - 1)
    + p1 (V1 - V4)]``, using ``int p dV = (p_a V_a - p_b V_b)/(n - 1)`` along a polytrope.
    """
    cyl.check()
    p1, p2 = cyl.p_lo, cyl.p_hi
    nc, ne = cyl.n_compression, cyl.n_expansion

    def one(end: str) -> float:
        V3, V1 = cyl.volumes(end)
        V2 = V1 * (p1 / p2) ** (1.0 / nc)
        V4 = V3 * (p2 / p1) ** (1.0 / ne)
        compression = (p1 * V1 - p2 * V2) / (nc - 1.0)
        discharge = p2 * (V3 - V2)
        expansion = (p2 * V3 - p1 * V4) / (ne - 1.0)
        suction = p1 * (V1 - V4)
        return -(compression + discharge + expansion + suction)

    return CycleWork(one("he"), one("ce"))


def indicated_power(cylinders: Sequence[CylinderGas], rpm: float) -> float:
    """Mean indicated power [W] of ``cylinders`` at ``rpm`` (closed-form cycle work)."""
    return sum(analytic_cycle_work(c).total for c in cylinders) * rpm / 60.0


# ---- measured p(theta) table -----------------------------------------------------------
class GasTable:
    """Measured head-/crank-end pressures over one revolution, periodic cubic spline.

    ``theta_deg`` (strictly increasing, spanning less than 360 deg, or exactly 360 deg
    with a closing row equal to the first), ``p_he`` and ``p_ce`` of shape
    ``(len(theta_deg), k)`` [Pa] for ``k`` cylinders. The angle is the cylinder's own
    crank angle (same convention as ``theta``). The spline is periodic with period
    360 deg: value, slope and curvature are continuous across the wrap. It passes
    through every table point; between points it is not clipped.
    """

    def __init__(self, theta_deg, p_he, p_ce, source: str = "<array>"):
        th = np.asarray(theta_deg, dtype=float)
        he = np.asarray(p_he, dtype=float)
        ce = np.asarray(p_ce, dtype=float)
        if he.ndim == 1:
            he, ce = he[:, None], ce[:, None]
        if th.ndim != 1 or he.shape != ce.shape or he.shape[0] != th.size:
            raise ValueError(f"{source}: theta_deg, p_he and p_ce have inconsistent shapes "
                             f"{th.shape}, {he.shape}, {ce.shape}")
        if not np.all(np.diff(th) > 0):
            raise ValueError(f"{source}: theta_deg is not strictly increasing")
        y = np.concatenate([he, ce], axis=1)
        span = th[-1] - th[0]
        if abs(span - 360.0) <= 1e-9 * 360.0:
            scale = max(float(np.max(np.abs(y))), 1.0)
            if not np.allclose(y[-1], y[0], rtol=1e-9, atol=1e-12 * scale):
                raise ValueError(f"{source}: the closing row at {th[-1]:g} deg differs from the "
                                 f"first row at {th[0]:g} deg (one revolution must be periodic)")
            y[-1] = y[0]
            th = th.copy()
            th[-1] = th[0] + 360.0
        elif span > 360.0:
            raise ValueError(f"{source}: theta_deg spans {span:g} deg, more than one revolution")
        else:
            th = np.append(th, th[0] + 360.0)
            y = np.vstack([y, y[:1]])
        if th.size < 4:
            raise ValueError(f"{source}: a periodic spline needs at least 3 distinct angles")
        self.source = source
        self.n_cylinders = he.shape[1]
        self.theta0 = math.radians(th[0])
        self.theta_deg = th
        self._spline = CubicSpline(np.radians(th), y, bc_type="periodic", axis=0)

    @classmethod
    def from_csv(cls, path, n_cylinders: int | None = None) -> "GasTable":
        """Read a gas-pressure table.

        File format (CSV, UTF-8)::

            # measured indicator diagrams, compressor K-101, 1486 rpm
            theta_deg, p_he_1 [bar], p_ce_1 [bar], p_he_2 [bar], p_ce_2 [bar], ...
            0,   25.9, 9.8, ...
            2.5, 25.7, 9.9, ...

        * ``#`` lines are comments, blank lines are skipped;
        * the first other line is the header: ``theta_deg`` (the cylinder's own crank
          angle from its head-end dead centre, degrees, strictly increasing, one
          revolution: span < 360, or = 360 with a closing row equal to the first) and,
          for each cylinder ``i = 1..k``, ``p_he_i`` and ``p_ce_i``: absolute pressures,
          unit in brackets after the name (``Pa`` default, ``kPa``, ``bar``, ``MPa``);
          ``theta_deg`` may carry ``[deg]``;
        * every data row has as many cells as the header, all finite numbers; pressures > 0;
        * ``n_cylinders`` (when given) columns must be present, cylinders numbered 1..k
          without gaps.

        Any violation raises ``ValueError("<file>, line <n>: ...")``.
        """
        cols = read_csv_columns(path, {"theta_deg": {"deg": 1.0}},
                                required=("theta_deg",), what="gas pressure table",
                                default_units={r"p_(he|ce)_\d+": PRESSURE_UNITS})
        name, hl = cols.path, cols.header_line
        k = 0
        while f"p_he_{k + 1}" in cols.data or f"p_ce_{k + 1}" in cols.data:
            k += 1
        need = n_cylinders if n_cylinders is not None else k
        if need < 1:
            raise ValueError(f"{name}, line {hl}: no pressure columns p_he_1, p_ce_1, ...")
        for i in range(1, need + 1):
            for end in ("he", "ce"):
                if f"p_{end}_{i}" not in cols.data:
                    raise ValueError(f"{name}, line {hl}: column p_{end}_{i} is missing "
                                     f"({need} cylinder(s) expected)")
        n = cols.lines.size
        if n < 3:
            where = cols.lines[-1] if n else hl
            raise ValueError(f"{name}, line {int(where)}: {n} data row(s); a periodic spline "
                             "needs at least 3")
        th = cols.data["theta_deg"]
        bad = np.nonzero(np.diff(th) <= 0)[0]
        if bad.size:
            r = int(bad[0]) + 1
            raise cols.line_error(r, f"theta_deg {th[r]:g} is not greater than the previous "
                                     f"{th[r - 1]:g}")
        span_bad = np.nonzero(th - th[0] > 360.0 * (1 + 1e-9))[0]
        if span_bad.size:
            raise cols.line_error(int(span_bad[0]), f"theta_deg {th[span_bad[0]]:g} lies more "
                                                    f"than 360 deg after the first row")
        he = np.column_stack([cols.data[f"p_he_{i}"] for i in range(1, need + 1)])
        ce = np.column_stack([cols.data[f"p_ce_{i}"] for i in range(1, need + 1)])
        for arr, end in ((he, "he"), (ce, "ce")):
            rows, cyl = np.nonzero(arr <= 0)
            if rows.size:
                raise cols.line_error(int(rows[0]), f"p_{end}_{cyl[0] + 1} = {arr[rows[0], cyl[0]]:g} Pa "
                                                    "is not a positive absolute pressure")
        if abs((th[-1] - th[0]) - 360.0) <= 1e-9 * 360.0:
            y = np.concatenate([he, ce], axis=1)
            scale = max(float(np.max(np.abs(y))), 1.0)
            if not np.allclose(y[-1], y[0], rtol=1e-9, atol=1e-12 * scale):
                raise cols.line_error(n - 1, "the closing row at 360 deg after the first differs "
                                             "from the first row (the table must be periodic)")
        return cls(th, he, ce, source=name)

    def pressures(self, theta):
        """``(p_he, p_ce)`` [Pa] at crank angles ``theta`` [rad], last axis = cylinder.

        With ``k`` cylinders, ``theta`` has shape ``(..., k)``; with one cylinder, any shape.
        """
        theta = np.asarray(theta, dtype=float)
        phase = self.theta0 + np.mod(theta - self.theta0, TWO_PI)
        k = self.n_cylinders
        y = self._spline(phase)                      # (..., [k,] 2k)
        if k == 1:
            return y[..., 0], y[..., 1]
        if theta.shape[-1:] != (k,):
            raise ValueError(f"{self.source}: theta must have a last axis of length {k}")
        # cylinder i is evaluated at its own angle theta[..., i]: take the diagonal
        return (np.diagonal(y[..., :k], axis1=-2, axis2=-1),
                np.diagonal(y[..., k:], axis1=-2, axis2=-1))

    def derivative(self, theta, order: int = 1):
        """d^order p / dtheta^order of all columns at scalar-or-array ``theta`` [rad]:
        shape ``(..., 2k)``, columns ``p_he_1..k`` then ``p_ce_1..k``."""
        theta = np.asarray(theta, dtype=float)
        phase = self.theta0 + np.mod(theta - self.theta0, TWO_PI)
        return self._spline(phase, order)

    def force(self, theta, A_he, A_ce):
        """``(F_gas, p_he, p_ce)`` with eq. (10) for end areas ``A_he``, ``A_ce`` [m²]."""
        p_he, p_ce = self.pressures(theta)
        return gas_force(p_he, p_ce, A_he, A_ce), p_he, p_ce
