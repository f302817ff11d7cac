"""Piston motion errors against the ideal joint (paper §3.2.1, Fig. 6).

The CrankTrain outputs, per throw i, the piston displacement, velocity and acceleration
minus the ideal-joint values at the *same* crank motion (``x_err_i`` [m], ``v_err_i``
[m/s], ``a_err_i`` [m/s²]; identically 0 for an ideal pin). This module takes their
extremes over a window and relates them to the ideal motion's range.
"""
from __future__ import annotations

import numpy as np

QUANTITIES = (("x", "m"), ("v", "m/s"), ("a", "m/s2"))


def throws_of(result, prefix: str = "crank") -> list[int]:
    """Throw numbers whose x_err_i is recorded."""
    out, i = [], 1
    while f"{prefix}.x_err_{i}" in result:
        out.append(i)
        i += 1
    return out


def signed_peak(y: np.ndarray) -> float:
    """The sample of largest magnitude, with its sign."""
    y = np.asarray(y, dtype=float)
    return float(y[np.argmax(np.abs(y))]) if len(y) else 0.0


def piston_errors(result, mask=None, prefix: str = "crank") -> dict:
    """Per throw and quantity q ∈ {x, v, a}: ``{"throws": {i: {"x_err": signed peak,
    "x_range": (min, max) of the motion itself, …}}, "max_x_err": max |x_err| over the
    throws, …, "throw_of_max_a_err": i}``. Missing outputs → empty throws and zeros."""
    out = {"throws": {}}
    for q, _ in QUANTITIES:
        out[f"max_{q}_err"] = 0.0
        out[f"throw_of_max_{q}_err"] = 0
    for i in throws_of(result, prefix):
        row = {}
        for q, _ in QUANTITIES:
            e = result[f"{prefix}.{q}_err_{i}"]
            m = result[f"{prefix}.{q}_{i}"] if f"{prefix}.{q}_{i}" in result else np.zeros_like(e)
            if mask is not None:
                e, m = e[mask], m[mask]
            pk = signed_peak(e)
            row[f"{q}_err"] = pk
            row[f"{q}_range"] = (float(np.min(m)), float(np.max(m))) if len(m) else (0.0, 0.0)
            if abs(pk) > out[f"max_{q}_err"]:
                out[f"max_{q}_err"] = abs(pk)
                out[f"throw_of_max_{q}_err"] = i
        out["throws"][i] = row
    return out
