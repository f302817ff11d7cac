"""The system as one ODE: the CasADi graph of its right-hand side, outputs and RK4 step.

The same equations the co-simulation integrates, evaluated together at every stage:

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

The step is the crank train's own :func:`~cosimshaft.physics.crank_train.stepper.
rk4_impact_step` (classical RK4, then the Lankarani–Nikravesh impact-velocity update)
over the whole state. Why fixed-step explicit RK4: the pin contacts and the rub contact
are stiff but bounded (the crank train's :meth:`CrankTrain.substeps` gives the stability
bound λ_max), the gas cycle has kinks at every valve event that defeat the error control
of implicit multistep codes (LSODA/Radau take tiny steps there and cost far more per step
in Python), and a fixed step makes the convergence check explicit: halve the step and
compare (see ``tests/test_monolithic.py``). Default step: the largest that divides the
record interval, is at most ``max_step`` (default 1e-5 s) and satisfies h·λ_max ≤ 0.5
(half the crank train's own stability margin).

The outputs carry the co-simulation's column names (``crank.T_motor_end``,
``crank.omegaj_1``, ``motor.omega``, ``gas.F_gas_1``, ``bearing1.Fx`` …) and the units
the FMUs declare.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np

from ..cosim.system import ScenarioError, System
from ..physics import crank_train as ct
from ..physics import gas_force as gf
from ..physics import motor as mo
from ..physics.crank_train.stepper import rk4_impact_step
from .components import (
    GAS_OUTPUTS,
    MOTOR_OUTPUTS,
    N_GAS,
    N_MOTOR,
    NM,
    indicator_sx,
    indicator_vector,
    motor_sx,
    motor_vector,
    table_sx,
)
from .definitions import bearing_model, output_units
from .parameters import bearing_parameters, crank_params, gas_cylinders, motor_params
from .topology import N_CYL, topology

#: default upper bound of the RK4 step [s]
MAX_STEP = 1e-5
#: h·λ_max of the default step (RK4's stability limit is ≈ 2.8; the crank train uses 1.0)
STABILITY = 0.5
#: the crank train's FMU outputs (energy, max_pen_ratio stay internal)
CRANK_OUTPUTS = ct.OUTPUT_NAMES[:-2]

_I_THETA = [ct.OUTPUT_NAMES.index(f"theta_{i + 1}") for i in range(N_CYL)]
_I_X = [ct.OUTPUT_NAMES.index(f"x_{i + 1}") for i in range(N_CYL)]
_I_TME = ct.OUTPUT_NAMES.index("T_motor_end")
_I_PENMAX = ct.OUTPUT_NAMES.index("max_pen_ratio")
_OUT = list(ct.OUTPUT_NAMES)


class MonolithicModel:
    """The ODE of one system: state ``[crank train x, motor (φ, ω, T_em, ∫e)]``,
    parameter vector ``[crank p, gas, motor, bearing P and S per journal]``.

    Parameters
    ----------
    system : System
        A system of the standard topology (:func:`~cosimshaft.reference.topology.topology`).

    Attributes
    ----------
    rhs, out, rk4 : casadi.Function
        ``(x, p) -> ẋ``; ``(x, p) -> (outputs, max pin penetration / clearance)``;
        ``(x, p, h) -> x after one RK4 step with the impact update``.
    pvec : numpy.ndarray
        The parameter vector ``p`` of the system.
    out_names, out_units : list of str
        The outputs' co-simulation column names and units.

    Raises ScenarioError for a system of another topology or invalid parameters.
    """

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
        self.n_bp = len(bearing_model().param_names()) if top.bearings else 0
        self.B = [self._bearing_vector(name) for name in top.bearings]
        self.pvec = np.concatenate([ct.param_vector(self.crank), self.G, motor_vector(self.motor),
                                    *self.B])
        self.train = ct.CrankTrain(self.crank)
        f, g, _ = ct.functions(ct.uses_lateral_block(self.crank))
        self.out_names, self.out_units = self._names()
        self._build(f, g)

    def _bearing_vector(self, name: str) -> np.ndarray:
        """[P, S] of a bearing: its FMU parameters and the state its ``init`` makes."""
        m = bearing_model()
        P = bearing_parameters(name, self.system.components[name].parameters)
        S, status = m.init(P)
        status = int(status)
        if status:
            raise ScenarioError(f"{name}: initialisation failed: {m.messages[status - 1]}")
        return np.concatenate([P, np.asarray(S).ravel()])

    def _resolve(self, name: str) -> Path:
        p = Path(name)
        cands = [p] if p.is_absolute() else [Path.cwd() / p] + (
            [Path(self.system.source).parent / p] if self.system.source else [])
        for c in cands:
            if c.is_file():
                return c
        raise ScenarioError(f"{self.top.gas}.table_file: {name!r} not found")

    def _names(self) -> tuple[list[str], list[str]]:
        """Column names and units of the outputs, in the order of ``out``."""
        t = self.top
        cols = [(t.crank, "crank_train", CRANK_OUTPUTS), (t.motor, "motor_drive", MOTOR_OUTPUTS),
                (t.gas, "gas_force", [f"{n}_{i}" for i in range(1, N_CYL + 1) for n in GAS_OUTPUTS])]
        cols += [(b, "oilfilm_bearing", bearing_model().output_names()) for b in t.bearings]
        names, units = [], []
        for comp, folder, outputs in cols:
            unit = output_units(folder)
            names += [f"{comp}.{n}" for n in outputs]
            units += [unit[n] for n in outputs]
        return names, units

    # -- CasADi graph ------------------------------------------------------------------
    def _split(self, P):
        """The parameter vector's parts: crank train, gas, motor, [P, S] per bearing."""
        o = 0
        Pct = P[o:o + ct.NP]
        o += ct.NP
        G = P[o:o + N_GAS]
        o += N_GAS
        M = P[o:o + N_MOTOR]
        o += N_MOTOR
        nb = len(self.B[0]) if self.B else 0
        Bp = [P[o + j * nb:o + (j + 1) * nb] for j in range(len(self.B))]
        return Pct, G, M, Bp

    @staticmethod
    def _crank_inputs(xc, ms, tau, F_gas, Fb):
        """The crank train's u: the motor angle φ − ω·τ so that φ_m = φ at the stage,
        bearing force/K/C, reference = the current journal state."""
        u = [ms[0] - ms[1] * tau, ms[1], *F_gas]
        for j in range(ct.N_JOURNALS):
            u += [Fb[j][k] for k in range(len(ct.BEARING_PORTS))] if Fb else [0.0] * len(ct.BEARING_PORTS)
        for j in range(ct.N_JOURNALS):
            u += [xc[k] for k in ct.idx_journal(j)]
        u += [xc[ct.idx_angle(1)], xc[ct.idx_speed(1)]]      # the frame's (fe: the body's state is in it)
        u += [0.0] * (2 * ct.N_THROWS)        # gas-force slopes: the force is exact here
        return ca.vertcat(*u)

    def _gas(self, y0, G):
        """(F_gas, p_he, p_ce, slope) per cylinder at the kinematic outputs y0."""
        th = [y0[k] for k in _I_THETA]
        xp = [y0[k] for k in _I_X]
        if self.table is not None:
            return table_sx(th, self.table, self.A_he, self.A_ce)
        return indicator_sx(th, xp, G)

    def _films(self, y0, Bp):
        """The bearing FMU's outputs per journal at the journal's current state (the crank
        train's outputs: centre and velocity in the bearing frame, spin)."""
        bout = bearing_model().output if self.B else None
        Yb = []
        for j in range(len(self.B)):
            Ub = ca.vertcat(*[y0[_OUT.index(f"{q}_{j + 1}")] for q in ("xj", "yj", "vxj", "vyj", "omegaj")])
            Yb.append(bout(Bp[j][:self.n_bp], Bp[j][self.n_bp:], Ub, 0.0)[0])
        return Yb

    def _build(self, f, g):
        X, P = ca.MX.sym("x", ct.NX + NM), ca.MX.sym("p", len(self.pvec))
        Pct, G, M, Bp = self._split(P)
        xc, ms = X[:ct.NX], X[ct.NX:]
        tau = xc[ct.IDX_TAU]
        # 1) kinematic outputs (no dependence on the gas or film inputs)
        y0 = g(xc, self._crank_inputs(xc, ms, tau, [0.0] * N_CYL, None), Pct)
        F_gas, p_he, p_ce, slope = self._gas(y0, G)
        Yb = self._films(y0, Bp)
        U = self._crank_inputs(xc, ms, tau, F_gas, Yb)
        # the motor-end torque depends on the states and the motor inputs only: from y0
        dm, ym = motor_sx(ms, y0[_I_TME], M)
        xdot = ca.vertcat(f(xc, U, Pct), dm)
        y = g(xc, U, Pct)
        self.rhs = ca.Function("mono_rhs", [X, P], [xdot])
        Y = ca.vertcat(y[:len(CRANK_OUTPUTS)], ym,
                       *[v for i in range(N_CYL) for v in (F_gas[i], p_he[i], p_ce[i], slope[i])], *Yb)
        self.out = ca.Function("mono_out", [X, P], [Y, y[_I_PENMAX]])
        # 2) the step: RK4 with the crank train's impact-velocity update, as its substep
        impact = ct.impact_function(ct.uses_lateral_block(self.crank))
        h = ca.MX.sym("h")
        rhs = self.rhs
        self.rk4 = ca.Function("mono_rk4", [X, P, h], [rk4_impact_step(lambda x: rhs(x, P), X, h, impact, Pct)])

    # -- state, step -------------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        """The crank train's and the motor drive's initial states (τ = 0)."""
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
                Ub = x[[ix, iy, ivx, ivy, ct.idx_speed(2 + j)]]
                Yb = np.asarray(bout(b[:self.n_bp], b[self.n_bp:], Ub, 0.0)[0]).ravel()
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
