"""Fillet stresses of the FE crankshaft recovered from its displacements: the sections
(both faces of every main journal and both web-face ends of every crank pin), the map from
the FE displacements to their torque and bending moments, and the stresses with the
fillets' stress-concentration factors — for a static solve (:mod:`cosimshaft.analysis.shaft_stress`)
and for the spinning FE body's elastic field in the time domain (the crank train's ``fe``
outputs).

Recovery: each element's end forces f = k_e·u_e in its local axes (k_e from
:func:`crankshaft_fe.beam_local`); between its nodes the section moment is linear and the
torque constant, so a section at distance s from node 1 carries T = −m₁ₓ and
M = −m₁ + s·e_x × F₁ (local axes), M_b = √(M_y² + M_z²). Stresses:
σ_b = K_b·32·M_b/(πd³), τ = K_t·16·T/(πd³), σ_eq = √(σ_b² + 3τ²).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import crankshaft_fe as fe

#: fillet stress-concentration factors in bending and torsion (crankshaft fillets with
#: r/d ≈ 0.05, the usual design range; README "Stress")
KT_BENDING = 2.6
KT_TORSION = 1.8


@dataclass(frozen=True)
class Section:
    """A cut through element ``element`` (index in model.elements) at distance ``s`` [m]
    from its first node; ``d`` the fillet diameter [m]; ``group`` the fillet it reports to."""
    name: str
    element: int
    s: float
    d: float
    group: str


def _element_at(model, point, inside, roles):
    """(element index, s) of the element of ``roles`` through ``point`` whose midpoint is
    nearest ``inside``."""
    best = None
    p, q = np.asarray(point, float), np.asarray(inside, float)
    for i, e in enumerate(model.elements):
        if e.role not in roles:
            continue
        a, b = model.x[e.n1], model.x[e.n2]
        L = np.linalg.norm(b - a)
        s = float((p - a) @ (b - a) / L)
        if -1e-9 <= s <= L + 1e-9 and np.linalg.norm(a + (b - a) * s / L - p) < 1e-9:
            dist = np.linalg.norm(0.5 * (a + b) - q)
            if best is None or dist < best[0]:
                best = (dist, i, min(max(s, 0.0), L))
    if best is None:
        raise fe.GeometryError(f"no {roles} element through {tuple(p)}")
    return best[1], best[2]


def crankshaft_sections(model, geometry: fe.CrankshaftGeometry | None = None) -> list:
    """Both faces of every main journal and both web-face ends of every crank pin."""
    g = geometry or fe.CrankshaftGeometry.default()
    out = []
    for j, jr in enumerate(g.journals, 1):
        c = np.array([0.0, 0.0, jr.z])
        for side, sg in (("a", -1), ("b", 1)):
            e, s = _element_at(model, c + (0, 0, sg * 0.5 * jr.length), c, ("axis",))
            out.append(Section(f"journal_{j}{side}", e, s, jr.d, f"journal_{j}"))
    for k, t in enumerate(g.throws, 1):
        c = model.x[model.nodes[f"pin_{k}"]]
        for side, sg in (("a", -1), ("b", 1)):
            e, s = _element_at(model, c + (0, 0, sg * 0.5 * t.pin_length), c, ("pin",))
            out.append(Section(f"pin_{k}{side}", e, s, t.pin_d, f"pin_{k}"))
    return out


def _k_local(model, e):
    """k_e·T_e (local forces from global DOFs), cached on the model."""
    cache = model.__dict__.setdefault("_k_local_cache", {})
    key = id(e)
    if key not in cache:
        R, L = fe.rotation(model.x[e.n1], model.x[e.n2], e.v_ref)
        parts, _ = fe.beam_local(L, e.section, model.material)
        cache[key] = (e, sum(parts.values()) @ fe._T12(R))
    return cache[key][1]


def element_end_forces(model, e, u) -> np.ndarray:
    """Local 12-vector k_e·u_e: forces and moments on the element at node 1 then node 2."""
    kT = _k_local(model, e)
    idx = np.r_[6 * e.n1:6 * e.n1 + 6, 6 * e.n2:6 * e.n2 + 6]
    return kT @ u[idx]


def recovery_matrix(model, sections) -> np.ndarray:
    """(3·len(sections), ndof): u → (T, M_y, M_z) per section in element axes,
    T = −m₁ₓ, M = −m₁ + s·e_x × F₁ from the element's end forces k_e·u_e."""
    Rm = np.zeros((3 * len(sections), model.ndof))
    for i, sec in enumerate(sections):
        e = model.elements[sec.element]
        kT = _k_local(model, e)
        idx = np.r_[6 * e.n1:6 * e.n1 + 6, 6 * e.n2:6 * e.n2 + 6]
        rows = np.vstack([-kT[3], -kT[4] - sec.s * kT[2], -kT[5] + sec.s * kT[1]])
        Rm[3 * i:3 * i + 3, idx] = rows
    return Rm


def fillet_stresses(T, Mb, d, kt_torsion: float = KT_TORSION, kt_bending: float = KT_BENDING, ops=np):
    """(τ, σ_b) [Pa] at a fillet of diameter d [m] under torque T and bending moment M_b
    [N·m] (numbers, arrays or CasADi symbols with ``ops = casadi``)."""
    return (kt_torsion * 16.0 * ops.fabs(T) / (math.pi * d ** 3), kt_bending * 32.0 * Mb / (math.pi * d ** 3))


def fillet_groups(sections) -> list:
    """The fillets (journal_j, pin_k) in the order of ``sections``, each once."""
    out = []
    for s in sections:
        if s.group not in out:
            out.append(s.group)
    return out
