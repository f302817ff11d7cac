"""Exact slider-crank kinematics (ideal joints), SI units.

Conventions (shared with the gas-force block):
  theta  crank angle of the throw measured from its own cylinder's head-end (outer)
         dead centre, positive in the direction of rotation [rad];
  x      crosshead/piston displacement along the cylinder axis, positive toward the
         head end, measured from the crank-end (inner) dead centre, x ∈ [0, 2r] [m];
  r      crank radius (stroke/2), l conrod length (centre to centre) [m].

  s(θ) = r·cos θ + sqrt(l² − r²·sin²θ)   (crank centre → crosshead pin)
  x(θ) = s(θ) − (l − r)

The functions take a math backend (``numpy`` or ``casadi``) so the same expressions
feed both the reference code and the CasADi-generated stepper.
"""
from __future__ import annotations

import numpy as np


def _root(ops, l, r, theta):
    return ops.sqrt(l * l - (r * ops.sin(theta)) ** 2)


def displacement(theta, r, l, ops=np):
    """x(θ) [m]."""
    return r * ops.cos(theta) + _root(ops, l, r, theta) - (l - r)


def dx_dtheta(theta, r, l, ops=np):
    """x'(θ) = dx/dθ [m/rad]."""
    sn, cs = ops.sin(theta), ops.cos(theta)
    w = _root(ops, l, r, theta)
    return -r * sn - r * r * sn * cs / w


def d2x_dtheta2(theta, r, l, ops=np):
    """x''(θ) = d²x/dθ² [m/rad²]."""
    sn, cs = ops.sin(theta), ops.cos(theta)
    w = _root(ops, l, r, theta)
    return -r * cs - r * r * (cs * cs - sn * sn) / w - r ** 4 * sn * sn * cs * cs / w ** 3


def velocity(theta, omega, r, l, ops=np):
    """v = x'(θ)·ω [m/s]."""
    return dx_dtheta(theta, r, l, ops) * omega


def acceleration(theta, omega, alpha, r, l, ops=np):
    """a = x''(θ)·ω² + x'(θ)·α [m/s²]."""
    return d2x_dtheta2(theta, r, l, ops) * omega ** 2 + dx_dtheta(theta, r, l, ops) * alpha


def rod_angle(theta, r, l, ops=np):
    """Conrod obliquity β with sin β = (r/l)·sin θ [rad]."""
    return ops.arcsin(r * ops.sin(theta) / l) if ops is np else ops.asin(r * ops.sin(theta) / l)


#: crank angles of the revolution mean of x'² (the torsional chain's effective inertia)
MEAN_ANGLES = np.linspace(0.0, 2 * np.pi, 721)[:-1]


def mean_dx_dtheta_sq(r: float, l: float) -> float:
    """Mean of x'(θ)² over a revolution [m²/rad²]: a throw's reciprocating mass m_rec adds
    m_rec·mean(x'²) to the torsional inertia of a linear chain (the same 720 angles as the
    crank train's chain matrices)."""
    return float(np.mean(dx_dtheta(MEAN_ANGLES, r, l) ** 2))
