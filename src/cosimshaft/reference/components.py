"""The gas force and the motor drive in CasADi, from their physics functions, with the
parameter vectors the reference passes them (the crank train and the bearings come as
their own CasADi functions: ``crank_train.functions()``, the bearing FMU's ``output``)."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..physics import gas_force as gf
from ..physics import motor as mo
from .topology import N_CYL

#: the constants of one cylinder in the gas parameters (:data:`gas_force.CYLINDER_CONSTANTS`)
N_CONST = len(gf.CYLINDER_CONSTANTS)
N_GAS = N_CONST * N_CYL
N_MOTOR = len(mo.COEFFICIENTS)
NM = 4                       # motor states: phi, omega, T_em, integral of the speed error
#: the outputs of :func:`motor_sx`, and of the gas force per cylinder (``F_gas_1`` …)
MOTOR_OUTPUTS = ("phi", "omega", "T_em", "slip", "P_el", "I_s")
GAS_OUTPUTS = ("F_gas", "p_he", "p_ce", "dFdx")
_MODE, _OMEGA_SYNC, _EFFICIENCY = (mo.COEFFICIENTS.index(n) for n in ("mode", "omega_sync", "efficiency"))


def indicator_vector(cycle: gf.IndicatorCycle) -> np.ndarray:
    """Per cylinder its :func:`gas_force.cylinder_constants` (stroke, A_he, A_ce, p_lo,
    p_hi, n_c, n_e, V0_he, V1_he, V0_ce, V1_ce)."""
    return np.array([v for cyl in cycle.cylinders for v in gf.cylinder_constants(cyl)], dtype=float)


def indicator_sx(theta, x, G):
    """The indicator cycle of :func:`cosimshaft.physics.gas_force.cylinder_force_slope` in
    CasADi: (F_gas, p_he, p_ce, dF_gas/dx) per cylinder from parameters G
    (:func:`indicator_vector`)."""
    rows = [gf.cylinder_force_slope(ca, theta[i], x[i], [G[N_CONST * i + k] for k in range(N_CONST)])
            for i in range(N_CYL)]
    return tuple(list(col) for col in zip(*rows))


def table_sx(theta, table: gf.GasTable, A_he, A_ce):
    """The periodic cubic spline of :class:`GasTable`, exactly: per segment its Taylor
    polynomial about the segment midpoint (from :meth:`GasTable.derivative`), at the
    phase θ0 + (θ − θ0) mod 2π (:func:`gas_force.mod_2pi`, as the GasForce FMU)."""
    xb = np.radians(table.theta_deg)                      # closed: last = first + 2π
    mid = 0.5 * (xb[1:] + xb[:-1])
    c = np.stack([table.derivative(mid, k) / math.factorial(k) for k in range(4)])   # (4, n_seg, 2k)
    k = table.n_cylinders
    F, Ph, Pc = [], [], []
    for i in range(N_CYL):
        ph = table.theta0 + gf.mod_2pi(ca, theta[i] - table.theta0)
        steps = [ph >= xb[s] for s in range(1, len(xb) - 1)]
        sel = lambda v, steps=steps: v[0] + sum((v[s] - v[s - 1]) * steps[s - 1] for s in range(1, len(v)))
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


def motor_sx(s, T_load, M):
    """Derivatives of (φ, ω, T_em, ∫e) and outputs (:data:`MOTOR_OUTPUTS`) of the drive:
    :func:`cosimshaft.physics.motor.derivatives` (``M`` is its COEFFICIENTS vector) where
    driven; prescribed: ω held, T_em = T_load."""
    driven = M[_MODE] != 0
    phi, w, T_em = s[0], s[1], s[2]
    d = mo.derivatives(ca, s, T_load, M)
    ds = ca.vertcat(w, ca.if_else(driven, d[1], 0.0), ca.if_else(driven, d[2], 0.0), ca.if_else(driven, d[3], 0.0))
    T_out = ca.if_else(driven, T_em, T_load)
    y = ca.vertcat(phi, w, T_out, mo.slip(w, M[_OMEGA_SYNC]), mo.electrical_power(ca, T_out, w, M[_EFFICIENCY]),
                   0.0)                     # I_s: the induction-dq mode's only (not in the reference)
    return ds, y
