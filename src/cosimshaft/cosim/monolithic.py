"""Monolithic reference: the co-simulated system as ONE ODE in one process.

For systems of the standard topology — MotorDrive (prescribed | induction | vfd),
GasForce (indicator | table), CrankTrain and 0 or 4 OilFilmBearing, wired as in the
embedded scenarios — the same equations are integrated together:

* the crank train's own right-hand side and outputs (``crank_train.functions()``);
* the gas force evaluated from the current crank angle and piston position at every
  integrator stage (the co-simulation holds it over a communication step);
* the film force of each bearing evaluated from the current journal state at every
  stage through the bearing FMU's own CasADi output function (``fmus/oilfilm_bearing/
  model.py``, whatever coefficient source it uses), handed to the crank train with the
  journal's current state as the reference state, so F_k − K·(q − q_k) − C·(q̇ − q̇_k)
  is exactly F(q, q̇);
* the motor drive's equations as extra states, coupled continuously (the motor-end
  torque is the crank train's output at the current state).

Component parameters are read as the FMUs read them: scenario values over the
defaults of the physics dataclasses (:class:`CrankTrainParams`, :class:`MotorParams`,
:class:`CylinderGas`) and of the bearing FMU's variables.

Integrator: classical RK4 with a fixed step, all stages and the Lankarani–Nikravesh
impact-velocity update of the crank train after each step, code-generated to C by
CasADi and compiled once per generated source (cached under ``build/monolithic``;
parameters are run-time inputs, so one library serves every parameter set). Why fixed-
step explicit RK4: the pin contacts and the rub contact are stiff but bounded (the
crank train's :meth:`CrankTrain.substeps` gives the stability bound λ_max), the gas
cycle has kinks at every valve event that defeat the error control of implicit
multistep codes (LSODA/Radau take tiny steps there and cost far more per step in
Python), and a fixed step makes the convergence check explicit: halve the step and
compare (see ``tests/test_monolithic.py``). Default step: the largest that divides the
record interval, is at most ``max_step`` (default 1e-5 s) and satisfies h·λ_max ≤ 0.5
(half the crank train's own stability margin).

The result carries the co-simulation's column names (``crank.T_motor_end``,
``crank.omegaj_1``, ``motor.omega``, ``gas.F_gas_1``, ``bearing1.Fx`` …) so
:func:`cosimshaft.analysis.summary.summarize` and the plots work on it unchanged.
"""
from __future__ import annotations

import ctypes
import dataclasses
import importlib.util
import math
import sys
import tempfile
import time
from dataclasses import dataclass, fields
from pathlib import Path

import casadi as ca
import numpy as np

from cosimshaft import fmu_definitions
from ..physics import crank_train as ct
from ..physics import gas_force as gf
from ..physics import motor as mo
from ..fmubuild.native import casadi_c
from .results import Result
from .system import ScenarioError, System

FMU_SOURCES = fmu_definitions.SOURCES
N_CYL = ct.N_THROWS
#: default upper bound of the RK4 step [s]
MAX_STEP = 1e-5
#: h·λ_max of the default step (RK4's stability limit is ≈ 2.8; the crank train uses 1.0)
STABILITY = 0.5
KINDS = ("MotorDrive", "GasForce", "CrankTrain", "OilFilmBearing")
MOTOR_OUTPUTS = (("phi", "rad"), ("omega", "rad/s"), ("T_em", "N.m"), ("slip", ""), ("P_el", "W"))
GAS_OUTPUTS = (("F_gas", "N"), ("p_he", "Pa"), ("p_ce", "Pa"), ("dFdx", "N/m"))
NM = 4                       # motor states: phi, omega, T_em, integral of the speed error


def _load_fmu_module(rel: str, name: str):
    """A definition module of ``fmus/`` (not an installed package), loaded once."""
    if name not in sys.modules:
        path = FMU_SOURCES / rel
        if not path.exists():
            raise ScenarioError(f"monolithic reference: {rel} not found beside the package ({path})")
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return sys.modules[name]


_BEARING = {}


def bearing_model():
    """The bearing FMU's model (variables, ``init``, ``output``): the one function
    through which the reference evaluates the film, whatever its coefficient source."""
    if "m" not in _BEARING:
        mod = _load_fmu_module("oilfilm_bearing/model.py", "cosimshaft_oilfilm_bearing_model")
        _BEARING["m"] = mod.make_model()
    return _BEARING["m"]


# ---- topology and parameters ------------------------------------------------------------
@dataclass
class Topology:
    motor: str
    gas: str
    crank: str
    bearings: list[str]          # component of journal 1..4 (empty: none)


def _kind(fmu: str) -> str:
    return Path(fmu).name.removesuffix(".fmu")


def topology(system: System) -> Topology:
    """The components by role; ScenarioError when the system is not of the supported
    topology or is wired differently from the standard connections."""
    by = {k: [] for k in KINDS}
    for c in system.components.values():
        k = _kind(c.fmu)
        if k not in by:
            raise ScenarioError(f"monolithic reference: component {c.name!r} ({c.fmu}) is not one of "
                                f"{', '.join(KINDS)}")
        by[k].append(c.name)
    for k in KINDS[:3]:
        if len(by[k]) != 1:
            raise ScenarioError(f"monolithic reference: needs exactly one {k}, found {len(by[k])}")
    motor, gas, crank = by["MotorDrive"][0], by["GasForce"][0], by["CrankTrain"][0]
    conns = {(c.src, c.dst) for c in system.connections}
    bearings = []
    if by["OilFilmBearing"]:
        if len(by["OilFilmBearing"]) != ct.N_JOURNALS:
            raise ScenarioError(f"monolithic reference: needs 0 or {ct.N_JOURNALS} OilFilmBearing, "
                                f"found {len(by['OilFilmBearing'])}")
        for j in range(1, ct.N_JOURNALS + 1):
            b = [s.split(".")[0] for s, d in conns if d == f"{crank}.Fx_{j}"]
            if len(b) != 1 or b[0] not in by["OilFilmBearing"]:
                raise ScenarioError(f"monolithic reference: {crank}.Fx_{j} is not fed by a bearing")
            bearings.append(b[0])
    expect = {(f"{motor}.phi", f"{crank}.phi_motor"), (f"{motor}.omega", f"{crank}.omega_motor"),
              (f"{crank}.T_motor_end", f"{motor}.T_load")}
    for i in range(1, N_CYL + 1):
        expect |= {(f"{crank}.theta_{i}", f"{gas}.theta_{i}"), (f"{crank}.x_{i}", f"{gas}.x_{i}"),
                   (f"{gas}.F_gas_{i}", f"{crank}.F_gas_{i}")}
    for j, b in enumerate(bearings, start=1):
        for q, v in (("xj", "x"), ("yj", "y"), ("vxj", "vx"), ("vyj", "vy"), ("omegaj", "omega")):
            expect.add((f"{crank}.{q}_{j}", f"{b}.{v}"))
        for port in ct.BEARING_PORTS:
            expect.add((f"{b}.{port}", f"{crank}.{port}_{j}"))
    # optional: the gas-force slopes (co-simulation coupling aid; exact force here)
    expect |= {(f"{gas}.dFdx_{i}", f"{crank}.dFdx_{i}") for i in range(1, N_CYL + 1)} & conns
    missing, extra = expect - conns, conns - expect
    if missing or extra:
        what = [f"missing {s} -> {d}" for s, d in sorted(missing)][:3] + \
               [f"unsupported {s} -> {d}" for s, d in sorted(extra)][:3]
        raise ScenarioError("monolithic reference: the system is not wired as the standard train: "
                            + "; ".join(what))
    return Topology(motor, gas, crank, bearings)


def _unknown(comp: str, params: dict, known) -> None:
    bad = sorted(set(params) - set(known))
    if bad:
        raise ScenarioError(f"{comp} has no parameter {bad[0]!r}; parameters: {', '.join(sorted(known))}")


def crank_params(comp: str, params: dict) -> ct.CrankTrainParams:
    """CrankTrainParams from the FMU parameters (``name`` / ``name_i``) over the defaults."""
    d = ct.CrankTrainParams()
    kw, known = {}, set()
    for f in fields(d):
        v = getattr(d, f.name)
        if isinstance(v, tuple):
            names = [f"{f.name}_{i + 1}" for i in range(len(v))]
            known |= set(names)
            kw[f.name] = tuple(type(v[i])(params.get(n, v[i])) for i, n in enumerate(names))
        else:
            known.add(f.name)
            kw[f.name] = type(v)(params.get(f.name, v))
    _unknown(comp, params, known)
    p = ct.CrankTrainParams(**kw)
    for name, problem in p.check():
        raise ScenarioError(f"{comp}.{name}: {problem}")
    return p


def motor_params(comp: str, params: dict) -> mo.MotorParams:
    d = mo.MotorParams()
    _unknown(comp, params, [f.name for f in fields(d)])
    p = mo.MotorParams(**{f.name: type(getattr(d, f.name))(params.get(f.name, getattr(d, f.name)))
                          for f in fields(d)})
    for name, problem in p.check():
        raise ScenarioError(f"{comp}.{name}: {problem}")
    return p


_GAS_SHARED = ("n_compression", "n_expansion", "loss_suction", "loss_discharge")
_GAS_PER_CYL = ("bore", "d_rod", "Ps", "Pd", "clearance_he", "clearance_ce")


def gas_cylinders(comp: str, params: dict) -> tuple[str, list[gf.CylinderGas], str]:
    """(mode, cylinders, table_file) as the GasForce FMU builds them."""
    d = gf.CylinderGas()
    known = {"mode", "table_file", "stroke", *_GAS_SHARED} | {f"{n}_{i}" for n in _GAS_PER_CYL
                                                              for i in range(1, N_CYL + 1)}
    _unknown(comp, params, known)
    mode = str(params.get("mode", "indicator"))
    if mode not in gf.GAS_MODES:
        raise ScenarioError(f"{comp}.mode = {mode!r}; allowed: {', '.join(gf.GAS_MODES)}")
    cyls = []
    for i in range(1, N_CYL + 1):
        kw = {n: float(params.get(f"{n}_{i}", getattr(d, n))) for n in _GAS_PER_CYL}
        kw.update({n: float(params.get(n, getattr(d, n))) for n in _GAS_SHARED})
        cyl = gf.CylinderGas(stroke=float(params.get("stroke", d.stroke)), **kw)
        for name, problem in cyl.problems(geometry_only=mode == "table"):
            raise ScenarioError(f"{comp}.{name if name in _GAS_SHARED else f'{name}_{i}'}: {problem}")
        cyls.append(cyl)
    return mode, cyls, str(params.get("table_file", ""))


def bearing_parameters(comp: str, params: dict) -> np.ndarray:
    """The bearing FMU's parameter vector P (Reals in order, then String indices)."""
    m = bearing_model()
    var = {v.name: v for v in m.variables if v.causality == "parameter"}
    _unknown(comp, params, var)
    P = []
    for name in m.param_names():
        v = var[name]
        val = params.get(name, v.start)
        if v.is_string:
            if val not in v.choices:
                raise ScenarioError(f"{comp}.{name} = {val!r}; allowed: {', '.join(v.choices)}")
            P.append(float(v.choices.index(val)))
        else:
            P.append(float(val))
    return np.array(P)


# ---- symbolic pieces --------------------------------------------------------------------
def _mod2pi(th):
    return th - gf.TWO_PI * ca.floor(th / gf.TWO_PI)


def indicator_vector(cycle: gf.IndicatorCycle) -> np.ndarray:
    """Per cylinder (stroke, A_he, A_ce, p_lo, p_hi, n_c, n_e, V0_he, V1_he, V0_ce, V1_ce)."""
    a = [cycle.stroke, cycle.A_he, cycle.A_ce, cycle.p_lo, cycle.p_hi, cycle.n_c, cycle.n_e,
         cycle.Vmin_he, cycle.Vmax_he, cycle.Vmin_ce, cycle.Vmax_ce]
    return np.column_stack(a).ravel()


N_GAS = 11 * N_CYL


def indicator_sx(theta, x, G):
    """The indicator cycle of :func:`cosimshaft.physics.gas_force.cylinder_force_slope` in
    CasADi: (F_gas, p_he, p_ce, dF_gas/dx) per cylinder from parameters G
    (:func:`indicator_vector`)."""
    rows = [gf.cylinder_force_slope(ca, theta[i], x[i], [G[11 * i + k] for k in range(11)])
            for i in range(N_CYL)]
    return tuple(list(col) for col in zip(*rows))


def table_sx(theta, table: gf.GasTable, A_he, A_ce):
    """The periodic cubic spline of :class:`GasTable`, exactly: per segment its Taylor
    polynomial about the segment midpoint (from :meth:`GasTable.derivative`)."""
    xb = np.radians(table.theta_deg)                      # closed: last = first + 2π
    mid = 0.5 * (xb[1:] + xb[:-1])
    c = np.stack([table.derivative(mid, k) / math.factorial(k) for k in range(4)])   # (4, n_seg, 2k)
    k = table.n_cylinders
    F, Ph, Pc = [], [], []
    for i in range(N_CYL):
        ph = table.theta0 + _mod2pi(theta[i] - table.theta0)
        steps = [ph >= xb[s] for s in range(1, len(xb) - 1)]
        sel = lambda v: v[0] + sum((v[s] - v[s - 1]) * steps[s - 1] for s in range(1, len(v)))  # noqa: E731
        dx = ph - sel(mid)
        out = []
        for col in (i, k + i):
            a0, a1, a2, a3 = (sel(c[j, :, col]) for j in range(4))
            out.append(((a3 * dx + a2) * dx + a1) * dx + a0)
        Ph.append(out[0])
        Pc.append(out[1])
        F.append(out[1] * A_ce[i] - out[0] * A_he[i])
    return F, Ph, Pc, [0.0] * N_CYL          # table mode: no slope (as the GasForce FMU)


def motor_vector(p: mo.MotorParams) -> np.ndarray:
    """The drive's COEFFICIENTS vector (mode, ω_set, J, τ_em, T_k, s_k, a, ω_sync, Kp, Ki,
    T_max, η), as its numpy model and the native FMU take it."""
    return mo.MotorDrive(p).coefficients


N_MOTOR = len(mo.COEFFICIENTS)


def motor_sx(s, T_load, M):
    """Derivatives of (φ, ω, T_em, ∫e) and outputs (φ, ω, T_em, slip, P_el) of the drive:
    :func:`cosimshaft.physics.motor.derivatives` (``M`` is its COEFFICIENTS vector) where
    driven; prescribed: ω held, T_em = T_load."""
    driven = M[0] != 0
    phi, w, T_em = s[0], s[1], s[2]
    d = mo.derivatives(ca, s, T_load, M)
    ds = ca.vertcat(w, ca.if_else(driven, d[1], 0.0), ca.if_else(driven, d[2], 0.0), ca.if_else(driven, d[3], 0.0))
    T_out = ca.if_else(driven, T_em, T_load)
    y = ca.vertcat(phi, w, T_out, 1.0 - w / M[7], mo.electrical_power(ca, T_out, w, M[11]))
    return ds, y


# ---- the model --------------------------------------------------------------------------
_I_THETA = [ct.OUTPUT_NAMES.index(f"theta_{i + 1}") for i in range(N_CYL)]
_I_X = [ct.OUTPUT_NAMES.index(f"x_{i + 1}") for i in range(N_CYL)]
_I_TME = ct.OUTPUT_NAMES.index("T_motor_end")
_I_PENMAX = ct.OUTPUT_NAMES.index("max_pen_ratio")
_U_REF = 2 + N_CYL + len(ct.BEARING_PORTS) * ct.N_JOURNALS
N_BP, N_BS = 8, 12          # bearing parameter and state vector sizes (FMU model)


class MonolithicModel:
    """The ODE of one system: state ``[crank train x, motor (φ, ω, T_em, ∫e)]``,
    parameter vector ``[crank p, gas, motor, bearing P and S per journal]``."""

    def __init__(self, system: System):
        self.system = system
        self.top = top = topology(system)
        comps = system.components
        self.crank = crank_params(top.crank, comps[top.crank].parameters)
        self.motor = motor_params(top.motor, comps[top.motor].parameters)
        self.gas_mode, self.cylinders, table_file = gas_cylinders(top.gas, comps[top.gas].parameters)
        self.table = None
        if self.gas_mode == "table":
            self.table = gf.GasTable.from_csv(self._resolve(table_file), n_cylinders=N_CYL)
            self.G = np.zeros(N_GAS)
        else:
            self.G = indicator_vector(gf.IndicatorCycle(self.cylinders))
        self.A_he = np.array([c.A_he for c in self.cylinders])
        self.A_ce = np.array([c.A_ce for c in self.cylinders])
        self.B = []
        if top.bearings:
            m = bearing_model()
            for name in top.bearings:
                P = bearing_parameters(name, comps[name].parameters)
                S, status = m.init(P)
                status = int(status)
                if status:
                    raise ScenarioError(f"{name}: initialisation failed: {m.messages[status - 1]}")
                self.B.append(np.concatenate([P, np.asarray(S).ravel()]))
        self.pvec = np.concatenate([ct.param_vector(self.crank), self.G, motor_vector(self.motor),
                                    *self.B])
        self.train = ct.CrankTrain(self.crank)
        f, g, _ = ct.functions(ct.uses_lateral_block(self.crank))
        self.out_names, self.out_units = self._names()
        self._build(f, g)

    def _resolve(self, name: str) -> Path:
        p = Path(name)
        cands = [p] if p.is_absolute() else [Path.cwd() / p] + (
            [Path(self.system.source).parent / p] if self.system.source else [])
        for c in cands:
            if c.is_file():
                return c
        raise ScenarioError(f"{self.top.gas}.table_file: {name!r} not found")

    def _names(self):
        crank_mod = _load_fmu_module("crank_train/model.py", "cosimshaft_crank_train_model")
        meta = crank_mod.OUT_META
        t = self.top
        names, units = [], []
        for n in ct.OUTPUT_NAMES[:-2]:                    # energy, max_pen_ratio: not FMU outputs
            names.append(f"{t.crank}.{n}")
            units.append({"T_motor_end": "N.m", "T_crank_end": "N.m"}.get(n) or meta[n.rsplit("_", 1)[0]][0] or "")
        names += [f"{t.motor}.{n}" for n, _ in MOTOR_OUTPUTS]
        units += [u for _, u in MOTOR_OUTPUTS]
        for i in range(1, N_CYL + 1):
            for n, u in GAS_OUTPUTS:
                names.append(f"{t.gas}.{n}_{i}")
                units.append(u)
        if t.bearings:
            bv = {v.name: v for v in bearing_model().variables}
            for b in t.bearings:
                for n in bearing_model().output_names():
                    names.append(f"{b}.{n}")
                    units.append(bv[n].unit or "")
        return names, units

    # -- CasADi graph ------------------------------------------------------------------
    def _build(self, f, g):
        nx = ct.NX + NM
        X, P = ca.MX.sym("x", nx), ca.MX.sym("p", len(self.pvec))
        o = 0
        Pct = P[o:o + ct.NP]
        o += ct.NP
        G = P[o:o + N_GAS]
        o += N_GAS
        M = P[o:o + N_MOTOR]
        o += N_MOTOR
        Bp = [P[o + j * (N_BP + N_BS):o + (j + 1) * (N_BP + N_BS)] for j in range(len(self.B))]
        xc, ms = X[:ct.NX], X[ct.NX:]
        tau = xc[ct.IDX_TAU]
        bout = bearing_model().output if self.B else None

        def inputs(xc, ms, F_gas, Fb):
            """The crank train's u: the motor angle φ − ω·τ so that φ_m = φ at the stage,
            bearing force/K/C, reference = the current journal state."""
            u = [ms[0] - ms[1] * tau, ms[1], *F_gas]
            for j in range(ct.N_JOURNALS):
                u += [Fb[j][k] for k in range(len(ct.BEARING_PORTS))] if Fb else [0.0] * len(ct.BEARING_PORTS)
            for j in range(ct.N_JOURNALS):
                u += [xc[k] for k in ct.idx_journal(j)]
            u += [0.0] * (2 * ct.N_THROWS)        # gas-force slopes: the force is exact here
            return ca.vertcat(*u)

        # 1) kinematic outputs (no dependence on the gas or film inputs)
        y0 = g(xc, inputs(xc, ms, [0.0] * N_CYL, None), Pct)
        th = [y0[k] for k in _I_THETA]
        xp = [y0[k] for k in _I_X]
        if self.table is not None:
            F_gas, p_he, p_ce, slope = table_sx(th, self.table, self.A_he, self.A_ce)
        else:
            F_gas, p_he, p_ce, slope = indicator_sx(th, xp, G)
        Yb = []
        for j in range(len(self.B)):
            ix, iy, ivx, ivy = ct.idx_journal(j)
            Ub = ca.vertcat(xc[ix], xc[iy], xc[ivx], xc[ivy], xc[ct.idx_speed(2 + j)])
            Yb.append(bout(Bp[j][:N_BP], Bp[j][N_BP:], Ub, 0.0)[0])
        U = inputs(xc, ms, F_gas, Yb)
        # the motor-end torque depends on the states and the motor inputs only: from y0
        dm, ym = motor_sx(ms, y0[_I_TME], M)
        xdot = ca.vertcat(f(xc, U, Pct), dm)
        y = g(xc, U, Pct)
        self.rhs = ca.Function("mono_rhs", [X, P], [xdot])
        Y = ca.vertcat(y[:len(ct.OUTPUT_NAMES) - 2], ym,
                       *[v for i in range(N_CYL) for v in (F_gas[i], p_he[i], p_ce[i], slope[i])], *Yb)
        self.out = ca.Function("mono_out", [X, P], [Y, y[_I_PENMAX]])
        # 2) impact-velocity memory, as in the crank train's substep: where a pin contact
        #    begins within a step, ḣ⁻ = the approach speed when the gap closes
        imp_fn = ct.impact_function(ct.uses_lateral_block(self.crank))
        h = ca.MX.sym("h")
        rhs = self.rhs
        k1 = rhs(X, P)
        k2 = rhs(X + 0.5 * h * k1, P)
        k3 = rhs(X + 0.5 * h * k2, P)
        k4 = rhs(X + h * k3, P)
        Xn = X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        pen0, hd0, hdd0 = imp_fn(X[:ct.NX], k1[:ct.NX], Pct)
        pen1, _, _ = imp_fn(Xn[:ct.NX], k1[:ct.NX], Pct)
        v_imp = ct.impact_speed(pen0, hd0, hdd0, pen1, h)
        parts = [Xn[k] for k in range(nx)]
        for i in range(N_CYL):
            iimp = ct.idx_clear(i)[4]
            parts[iimp] = ca.if_else(ca.logic_and(pen0[i] <= 0, pen1[i] > 0), v_imp[i], Xn[iimp])
        self.rk4 = ca.Function("mono_rk4", [X, P, h], [ca.vertcat(*parts)])

    # -- state, step -------------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        m = mo.MotorDrive(self.motor)
        x = np.concatenate([self.train.initial_state(), m.state])
        x[ct.IDX_TAU] = 0.0
        return x

    def stability_bound(self, x: np.ndarray | None = None) -> float:
        """λ_max [1/s] of the crank train (torsion, pin contacts, film, rub) at state x."""
        x = self.initial_state() if x is None else x
        u = np.zeros(ct.NU)
        if self.B:
            bout = bearing_model().output
            nb = len(ct.BEARING_PORTS)
            for j, b in enumerate(self.B):
                ix, iy, ivx, ivy = ct.idx_journal(j)
                Yb = np.asarray(bout(b[:N_BP], b[N_BP:], x[[ix, iy, ivx, ivy, ct.idx_speed(2 + j)]], 0.0)[0]).ravel()
                u[2 + N_CYL + nb * j:2 + N_CYL + nb * (j + 1)] = Yb[:nb]
        # the crank train's substep rule without its accuracy bound: ceil(1 s · λ_max)
        wide = ct.CrankTrain(dataclasses.replace(self.crank, max_substep=1e3))
        return float(wide.substeps(1.0, u))

    def default_step(self, interval: float, max_step: float = MAX_STEP) -> tuple[float, int]:
        """(h, steps per interval): h divides ``interval``, h ≤ max_step, h·λ_max ≤ STABILITY."""
        lam = self.stability_bound()
        h_max = min(max_step, STABILITY / lam)
        n = max(1, math.ceil(interval / h_max * (1 - 1e-9)))
        return interval / n, n


# ---- compiled stepping ------------------------------------------------------------------
DRIVER_C = r"""
/* n_rec records of n_sub RK4 steps of the monolithic model. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "mono_gen.h"

#define NX %(NX)d
#define NY %(NY)d
#define EXPORT __attribute__((visibility("default")))

/* MX functions with calls need arg/res arrays of sz_arg/sz_res entries (scratch) */
static const casadi_real **arg_s = 0, **arg_o = 0;
static casadi_real **res_s = 0, **res_o = 0;
static casadi_int *iw_s = 0, *iw_o = 0;
static casadi_real *w_s = 0, *w_o = 0;

static int ensure_work(void) {
    if (w_s) return 0;
    casadi_int na, nr, ni, nw;
    mono_rk4_work(&na, &nr, &ni, &nw);
    arg_s = (const casadi_real**)calloc(na + 3, sizeof(casadi_real*));
    res_s = (casadi_real**)calloc(nr + 1, sizeof(casadi_real*));
    iw_s = (casadi_int*)calloc(ni + 1, sizeof(casadi_int));
    w_s = (casadi_real*)calloc(nw + 1, sizeof(casadi_real));
    mono_out_work(&na, &nr, &ni, &nw);
    arg_o = (const casadi_real**)calloc(na + 2, sizeof(casadi_real*));
    res_o = (casadi_real**)calloc(nr + 2, sizeof(casadi_real*));
    iw_o = (casadi_int*)calloc(ni + 1, sizeof(casadi_int));
    w_o = (casadi_real*)calloc(nw + 1, sizeof(casadi_real));
    return (w_s && w_o && iw_s && iw_o && arg_s && res_s && arg_o && res_o) ? 0 : -1;
}

EXPORT int mono_outputs(const double *x, const double *p, double *y, double *pen) {
    if (ensure_work()) return -1;
    arg_o[0] = x; arg_o[1] = p;
    res_o[0] = y; res_o[1] = pen;
    mono_out(arg_o, res_o, iw_o, w_o, 0);
    return 0;
}

/* Returns 0, or 1 + the index of the step that made the state non-finite (x keeps the
   last finite state, records up to there are written), -1 when out of memory. */
EXPORT int mono_run(double *x, const double *p, double h, int n_sub, int n_rec, double *y,
                    double *pen_max) {
    double xn[NX], pen;
    if (ensure_work()) return -1;
    *pen_max = 0.0;
    for (int r = 0; r < n_rec; ++r) {
        for (int k = 0; k < n_sub; ++k) {
            arg_s[0] = x; arg_s[1] = p; arg_s[2] = &h;
            res_s[0] = xn;
            mono_rk4(arg_s, res_s, iw_s, w_s, 0);
            for (int i = 0; i < NX; ++i)
                if (!isfinite(xn[i])) return r * n_sub + k + 1;
            memcpy(x, xn, sizeof(xn));
        }
        mono_outputs(x, p, y + (long)r * NY, &pen);
        if (pen > *pen_max) *pen_max = pen;
    }
    return 0;
}
"""

_DP = ctypes.POINTER(ctypes.c_double)


def _library(model: MonolithicModel, nx: int, ny: int) -> Path:
    """The model's C library, compiled once per generated source and driver (cached in
    ``cache_root()/monolithic``): generating the code is cheap, compiling it is not."""
    from ..fmubuild.ccache import compile_cached

    with tempfile.TemporaryDirectory(prefix="mono_gen_") as tmp:
        gen_c, gen_h = casadi_c("mono_gen.c", (model.rk4, model.out), Path(tmp), casadi_int="long long int")
        sources = [(p.name, p.read_text()) for p in (gen_c, gen_h)]
    sources.append(("mono_driver.c", DRIVER_C % {"NX": nx, "NY": ny}))
    return compile_cached("monolithic", "monolithic", sources)


class CompiledModel:
    """The model's RK4 step and outputs as a C library (built once per generated source)."""

    def __init__(self, model: MonolithicModel):
        self.nx = model.rk4.size1_in(0)
        self.ny = model.out.size1_out(0)
        self.path = _library(model, self.nx, self.ny)
        self.lib = ctypes.CDLL(str(self.path))
        self.lib.mono_run.argtypes = [_DP, _DP, ctypes.c_double, ctypes.c_int, ctypes.c_int, _DP, _DP]
        self.lib.mono_run.restype = ctypes.c_int
        self.lib.mono_outputs.argtypes = [_DP, _DP, _DP, _DP]

    def outputs(self, x, p):
        y, pen = np.empty(self.ny), ctypes.c_double()
        self.lib.mono_outputs(x.ctypes.data_as(_DP), p.ctypes.data_as(_DP), y.ctypes.data_as(_DP),
                              ctypes.byref(pen))
        return y, pen.value

    def run(self, x, p, h, n_sub, n_rec):
        """Advance x in place by n_rec·n_sub steps; (outputs per record, max penetration ratio, rc)."""
        y = np.empty((n_rec, self.ny))
        pen = ctypes.c_double()
        rc = self.lib.mono_run(x.ctypes.data_as(_DP), p.ctypes.data_as(_DP), h, n_sub, n_rec,
                               y.ctypes.data_as(_DP), ctypes.byref(pen))
        return y, pen.value, rc


class _VMModel:
    """Same interface as :class:`CompiledModel` in CasADi's virtual machine (slow)."""

    def __init__(self, model: MonolithicModel):
        self.m = model

    def outputs(self, x, p):
        y, pen = self.m.out(x, p)
        return np.asarray(y).ravel(), float(pen)

    def run(self, x, p, h, n_sub, n_rec):
        ys, pmax = [], 0.0
        for _ in range(n_rec):
            for _ in range(n_sub):
                xn = np.asarray(self.m.rk4(x, p, h)).ravel()
                if not np.isfinite(xn).all():
                    return np.array(ys).reshape(-1, self.m.out.size1_out(0)), pmax, 1
                x[:] = xn
            y, pen = self.outputs(x, p)
            ys.append(y)
            pmax = max(pmax, pen)
        return np.array(ys), pmax, 0


_COMPILED: dict[str, CompiledModel] = {}


def run_monolithic(system: System, step: float | None = None, max_step: float = MAX_STEP,
                   compiled: bool = True, out_csv: str | Path | None = None) -> Result:
    """Integrate ``system`` as one ODE (see the module docstring) and record every
    output at the experiment's record interval (or step size) under the co-simulation's
    column names. ``step``: the RK4 step (rounded down to divide the record interval);
    default :meth:`MonolithicModel.default_step` with ``max_step``.

    ``result.macro_steps`` is the number of RK4 steps, ``result.fmu_seconds`` is
    ``{"monolithic": seconds inside the compiled integrator}``.
    """
    wall0 = time.perf_counter()
    system.validate()
    ex = system.experiment
    model = MonolithicModel(system)
    interval = ex.record_interval or ex.step_size
    if step is None:
        h, n_sub = model.default_step(interval, max_step)
    else:
        n_sub = max(1, math.ceil(interval / step * (1 - 1e-9)))
        h = interval / n_sub
    n_rec = int(round((ex.stop_time - ex.start_time) / interval))
    if compiled:
        stepper = CompiledModel(model)
        _COMPILED[str(stepper.path)] = stepper      # keep the library loaded
    else:
        stepper = _VMModel(model)
    x = model.initial_state()
    p = np.ascontiguousarray(model.pvec, dtype=float)
    res = Result(system.name, model.out_names, model.out_units, n_rec + 1)
    y0, _ = stepper.outputs(x, p)
    res.record(ex.start_time, y0)
    res.step = h
    inner = 0.0
    chunk = max(1, int(round(0.05 / interval)))
    limit = model.crank.blowup_factor
    done = 0
    try:
        while done < n_rec:
            n = min(chunk, n_rec - done)
            t0 = time.perf_counter()
            ys, pen, rc = stepper.run(x, p, h, n_sub, n)
            inner += time.perf_counter() - t0
            if rc:
                k_ok = (rc - 1) // n_sub if rc > 0 else 0
                for r in range(k_ok):
                    res.record(ex.start_time + (done + r + 1) * interval, ys[r])
                t_bad = ex.start_time + (done * n_sub + rc) * h
                raise FloatingPointError(f"monolithic reference: the state became non-finite at "
                                         f"t = {t_bad:.6g} s (RK4 step {h:.3g} s too large for the "
                                         "contact stiffness; pass a smaller step)")
            for r in range(n):
                res.record(ex.start_time + (done + r + 1) * interval, ys[r])
            done += n
            res.macro_steps = done * n_sub
            if pen > limit:
                raise FloatingPointError(f"monolithic reference: pin penetration reached {pen:.1f}× "
                                         f"the clearance by t = {ex.start_time + done * interval:.6g} s "
                                         f"(limit blowup_factor = {limit:g})")
    finally:
        res.wall_time_s = time.perf_counter() - wall0
        res.fmu_seconds = {"monolithic": inner}
        if out_csv:
            res.to_csv(out_csv)
    return res


def consistent_start(system: System) -> dict[str, float]:
    """Start values for the inputs fed by crank-train outputs (``{"gas.theta_1": …,
    "bearing1.x": …}``) equal to the crank train's outputs at its initial state.

    Without them the GasForce and OilFilmBearing FMUs compute their outputs at
    initialisation from their own input start values (θ = 0, x = stroke; the default
    equilibrium), and the crank train's first communication step integrates with those:
    a kick that the lightly damped torsional modes carry through a short run. Apply with
    ``for k, v in consistent_start(s).items(): s.set(k, v)``.
    """
    model = MonolithicModel(system)
    y, _ = model.out(model.initial_state(), model.pvec)
    values = dict(zip(model.out_names, np.asarray(y).ravel()))
    crank = model.top.crank
    return {c.dst: float(values[c.src]) for c in system.connections
            if c.src.split(".", 1)[0] == crank and c.src in values
            and c.dst.split(".", 1)[0] != model.top.motor}
