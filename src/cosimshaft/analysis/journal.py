"""Main-journal orbits and rub depth (paper §4.3.1, Figs. 12–13).

Bearing frame: x horizontal along the cylinder axes, y vertical up; journal centre
(x_j, y_j) [m] relative to the bearing centre. The eccentricity is e = √(x² + y²); the
rub depth is the eccentricity beyond the radial clearance c, δ = max(e − c, 0) [m]
(the CrankTrain records it as ``rub_j`` with its own c_bearing_j).
"""
from __future__ import annotations

import numpy as np


def journals_of(result, prefix: str = "crank") -> list[int]:
    """Journal numbers whose centre xj_j, yj_j is recorded."""
    out, j = [], 1
    while f"{prefix}.xj_{j}" in result and f"{prefix}.yj_{j}" in result:
        out.append(j)
        j += 1
    return out


def rub_depth(x: np.ndarray, y: np.ndarray, clearance: float) -> np.ndarray:
    """δ(t) = max(√(x² + y²) − c, 0) [m]."""
    if not clearance > 0:
        raise ValueError(f"rub depth: radial clearance {clearance!r} m must be > 0")
    return np.maximum(np.hypot(x, y) - clearance, 0.0)


def orbit_stats(x: np.ndarray, y: np.ndarray, clearance: float | None = None) -> dict:
    """Extent of an orbit: ``x_range``, ``y_range`` (peak-to-peak [m]), ``max_ecc`` [m],
    ``max_ecc_ratio`` (e/c) and ``max_rub`` [m] when the clearance is given."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    e = np.hypot(x, y)
    out = {"x_range": float(np.ptp(x)) if len(x) else 0.0, "y_range": float(np.ptp(y)) if len(y) else 0.0,
           "max_ecc": float(np.max(e)) if len(e) else 0.0}
    if clearance:
        out["max_ecc_ratio"] = out["max_ecc"] / clearance
        out["max_rub"] = float(np.max(rub_depth(x, y, clearance))) if len(x) else 0.0
    return out


def journal_analysis(result, clearances: dict[int, float], mask=None, prefix: str = "crank") -> dict:
    """Per recorded journal j: orbit statistics and the rub depth (the recorded ``rub_j`` if
    present, else computed from the orbit and ``clearances[j]``). Returns
    ``{"journals": {j: {...}}, "max_rub": m, "journal_of_max_rub": j, "reason": str}``;
    no journals recorded → max_rub 0 with the reason."""
    js = journals_of(result, prefix)
    out = {"journals": {}, "max_rub": 0.0, "journal_of_max_rub": 0, "reason": ""}
    if not js:
        out["reason"] = f"no journal centres ({prefix}.xj_j, {prefix}.yj_j) recorded"
        return out
    for j in js:
        x, y = result[f"{prefix}.xj_{j}"], result[f"{prefix}.yj_{j}"]
        rub = result[f"{prefix}.rub_{j}"] if f"{prefix}.rub_{j}" in result else None
        if mask is not None:
            x, y = x[mask], y[mask]
            rub = rub[mask] if rub is not None else None
        c = clearances.get(j)
        st = orbit_stats(x, y, c)
        if rub is not None:
            st["max_rub"] = float(np.max(rub)) if len(rub) else 0.0
        st["clearance"] = c
        out["journals"][j] = st
        if st.get("max_rub", 0.0) > out["max_rub"] or out["journal_of_max_rub"] == 0:
            out["max_rub"] = st.get("max_rub", 0.0)
            out["journal_of_max_rub"] = j
    if np.allclose([out["journals"][j]["max_ecc"] for j in js], 0.0):
        out["reason"] = "journals held centred (rigid support): no orbit, no rub"
    return out
