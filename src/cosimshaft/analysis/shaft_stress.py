r"""Fillet stresses recovered from the FE crankshaft itself (a step beyond :mod:`.stress`).

:mod:`.stress` estimates the fillet stresses throw by throw (each throw simply supported
at its bearing centres). Here the whole beam FE crankshaft of
:mod:`cosimshaft.physics.crankshaft_fe` is solved statically at each instant, on its
actual supports, and the section forces are recovered from its elements.

Loads at one instant (shaft-fixed frame of the FE model: pin k at its crank phase ψ_k):

* the crank-end coupling torque ``T_crank_end`` as a moment about z at the ``coupling`` node;
* the big-end force at each ``pin_k`` node: its magnitude is :func:`.stress.big_end_magnitudes`
  (the recorded ``F_contact_k``, the same reconstruction as the estimate), its line the
  ideal conrod's at the recorded crank angle θ_k, its sign that of the ideal joint's rod
  force (F_gas,k − m_rec,k·a_k) from the recorded gas force and piston acceleration
  (positive if the gas force is not recorded). With pin clearance the contact normal is
  taken along the ideal rod line (an approximation: the normal is within a clearance-sized
  angle of it). The conrod's own inertia is neglected, as in the estimate.

Supports and equilibrium (the choice, and why):

* laterally the journal centres ``journal_j``: rigid journals held (ux = uy = 0); film
  journals on springs with the film's stiffness K at that instant (recorded
  ``bearing<j>.Kxx…Kyy``, journal 5 on bearing 4's film as in the FE train; held if not
  recorded), rotated from the bearing frame into the shaft frame. The lateral problem is
  statically indeterminate and that is the point: the FE shaft shares the loads.
* torsion: the instantaneous loads are *not* in static equilibrium about the shaft axis —
  the coupling torque minus the pins' moments is what accelerates the shaft's inertia.
  Holding rz somewhere would dump that imbalance into one section (at the coupling: the
  coupling torque never enters the shaft; at the free end: the whole train inertia torque
  passes the last throw). We use **inertia relief** instead: the net torque is balanced
  by the d'Alembert load −α·M·u_rz of a rigid angular acceleration
  α = u_rzᵀf / (u_rzᵀ M u_rz) (u_rz the rigid rotation about z, M the FE mass matrix),
  so every section sees the coupling torque less the pin moments and the inertia
  torque of the shaft upstream of it. rz at the coupling is then held only to remove the
  rigid mode; its reaction is ≈ 0 (returned as a check). The shaft's torsional
  *vibration* is quasi-static in this picture (its first mode is far above the orders).
* axially uz is held at the coupling (no axial load is applied).

Not included: the centrifugal loads of the rotating shaft, counterweights and the conrods'
rotating mass (the estimate ignores them too; the counterweights balance them in large
part), the lateral inertia of the shaft, residual/thermal stresses, fatigue.

Recovery: each element's end forces f = k_e·u_e in its local axes (k_e from
:func:`crankshaft_fe.beam_local`); between its nodes the section moment is linear and the
torque constant, so a section at distance s from node 1 carries T = −m₁ₓ and
M = −m₁ + s·e_x × F₁ (local axes), M_b = √(M_y² + M_z²). Sections: both faces of every
main journal (journal section) and both ends of every crank pin at the web faces (pin
section); per journal/pin the worse face is reported. Stresses as in the estimate:
σ_b = K_b·32·M_b/(πd³), τ = K_t·16·T/(πd³), σ_eq = √(σ_b² + 3τ²).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from cosimshaft.physics import crankshaft_fe as fe
from cosimshaft.physics.fillet_stress import (Section, _element_at, _k_local, crankshaft_sections,  # noqa: F401
                                             element_end_forces, recovery_matrix)
from . import stress

#: instants of a window the run-level analysis solves at most
MAX_INSTANTS = 200


@dataclass
class Supports:
    """``held``: global DOF indices fixed at zero; ``springs``: node → 2×2 lateral stiffness
    [N/m] on (ux, uy) in the model's axes (non-symmetric allowed)."""
    held: tuple = ()
    springs: dict = field(default_factory=dict)


@dataclass
class Loads:
    """One instant: moment about z at the coupling node [N·m] and the big-end force
    (Fx, Fy) [N] at each ``pin_k`` node (shaft-fixed axes)."""
    T_coupling: float
    F_pin: np.ndarray


def load_vector(model, loads) -> np.ndarray:
    if not isinstance(loads, Loads):
        f = np.asarray(loads, float)
        if f.shape != (model.ndof,):
            raise ValueError(f"load vector of shape {f.shape}: need ({model.ndof},)")
        return f
    f = np.zeros(model.ndof)
    f[model.dof("coupling", "rz")] += loads.T_coupling
    for k, (fx, fy) in enumerate(np.asarray(loads.F_pin, float), 1):
        f[model.dof(f"pin_{k}", "ux")] += fx
        f[model.dof(f"pin_{k}", "uy")] += fy
    return f


def crankshaft_supports(model, springs: dict | None = None) -> Supports:
    """Journals held laterally unless in ``springs`` (node name or index → 2×2 K); uz and
    rz held at the coupling (rz's reaction ≈ 0 under inertia relief)."""
    springs = {model.nodes[k] if isinstance(k, str) else k: np.asarray(v, float)
               for k, v in (springs or {}).items()}
    held = [model.dof("coupling", "uz"), model.dof("coupling", "rz")]
    for name, n in model.nodes.items():
        if name.startswith("journal_") and n not in springs:
            held += [model.dof(n, "ux"), model.dof(n, "uy")]
    return Supports(tuple(held), springs)


class StaticSolver:
    """K u = f on the free DOFs (``supports.held`` removed), lateral springs by a
    Woodbury update of one factorisation (so changing film stiffness costs a small
    solve per instant), optional inertia relief of the rigid rotation about z."""

    def __init__(self, model, supports: Supports, relief: bool = True, spring_nodes=None):
        self.model, self.relief = model, relief
        n = model.ndof
        self.held = np.array(sorted(set(int(i) for i in supports.held)), dtype=int)
        self.free = np.setdiff1d(np.arange(n), self.held)
        pos = -np.ones(n, dtype=int)
        pos[self.free] = np.arange(len(self.free))
        self.spring_nodes = sorted(set(spring_nodes if spring_nodes is not None else supports.springs))
        bd = [model.dof(nd, c) for nd in self.spring_nodes for c in ("ux", "uy")]
        if np.any(pos[bd] < 0):
            raise ValueError("a spring acts on a held DOF")
        self.b = pos[bd]
        Kff = model.K[np.ix_(self.free, self.free)].copy()
        # reference springs (any SPD value): the diagonal scale of K at those DOFs
        self.S_ref = model.K[bd, bd].copy() if len(bd) else np.zeros(0)
        Kff[self.b, self.b] += self.S_ref
        self.fac = sla.cho_factor(Kff)
        U = np.zeros((len(self.free), len(bd)))
        U[self.b, np.arange(len(bd))] = 1.0
        self.Z = sla.cho_solve(self.fac, U)
        self.Zb = self.Z[self.b, :]
        self.u_rz = fe.rigid_rotation_z(model.x)
        self.Mu_rz = model.M @ self.u_rz
        self.J = float(self.u_rz @ self.Mu_rz)
        self.default_springs = supports.springs

    def solve(self, f, springs: dict | None = None):
        """(u, reactions, α): displacements (all DOFs), support forces on the shaft
        r = K u − f_eff (held DOFs and springs; zero elsewhere to round-off) and the
        inertia-relief acceleration α [rad/s²] (f_eff = f − α·M·u_rz)."""
        f = np.asarray(f, float)
        alpha = float(self.u_rz @ f) / self.J if self.relief else 0.0
        f_eff = f - alpha * self.Mu_rz
        y = sla.cho_solve(self.fac, f_eff[self.free])
        if len(self.b):
            sp = self.default_springs if springs is None else springs
            D = -np.diag(self.S_ref)
            for i, nd in enumerate(self.spring_nodes):
                D[2 * i:2 * i + 2, 2 * i:2 * i + 2] += np.asarray(sp[nd], float)
            y = y - self.Z @ np.linalg.solve(np.eye(len(self.b)) + D @ self.Zb, D @ y[self.b])
        u = np.zeros(self.model.ndof)
        u[self.free] = y
        return u, self.model.K @ u - f_eff, alpha


def section_forces(model, section: Section, u):
    """(T, M_b) [N·m] at the section: torque and bending-moment resultant (local axes)."""
    T, My, Mz = recovery_matrix(model, [section]) @ u
    return float(T), float(math.hypot(My, Mz))


def _stresses(TM, sections, kt_torsion, kt_bending):
    """TM (..., 3·ns) → (T, M_b, τ, σ, σ_eq) each (..., ns)."""
    TM = np.asarray(TM).reshape(TM.shape[:-1] + (len(sections), 3))
    T, Mb = TM[..., 0], np.hypot(TM[..., 1], TM[..., 2])
    d3 = np.array([s.d for s in sections]) ** 3
    tau = kt_torsion * 16.0 * np.abs(T) / (math.pi * d3)
    sig = kt_bending * 32.0 * Mb / (math.pi * d3)
    return T, Mb, tau, sig, np.sqrt(sig * sig + 3.0 * tau * tau)


def fillet_stresses(model, loads, supports: Supports, sections=None, relief: bool = True,
                    kt_torsion: float = stress.KT_TORSION, kt_bending: float = stress.KT_BENDING,
                    solver: StaticSolver | None = None, springs: dict | None = None) -> dict:
    """Static FE solve under ``loads`` (:class:`Loads` or a full load vector) on
    ``supports``; stresses at ``sections`` (default :func:`crankshaft_sections`).

    Returns ``{"sections": {name: {"T", "M", "tau", "sigma", "eq", "group"}}, "u",
    "reactions", "alpha", "f"}`` (``f``: the applied load vector before inertia relief)."""
    sections = crankshaft_sections(model) if sections is None else sections
    solver = solver or StaticSolver(model, supports, relief)
    f = load_vector(model, loads)
    u, r, alpha = solver.solve(f, springs)
    T, M, tau, sig, eq = _stresses(recovery_matrix(model, sections) @ u, sections, kt_torsion, kt_bending)
    out = {sec.name: {"T": float(T[i]), "M": float(M[i]), "tau": float(tau[i]), "sigma": float(sig[i]),
                      "eq": float(eq[i]), "group": sec.group} for i, sec in enumerate(sections)}
    return {"sections": out, "u": u, "reactions": r, "alpha": alpha, "f": f}


def _rot(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def big_end_vectors(result, p, idx, prefix: str = "crank"):
    """(F (N, n, 2) shaft-frame big-end forces, reason): magnitude from
    :func:`.stress.big_end_magnitudes`, line of the ideal conrod, sign of F_gas − m_rec·a."""
    n = len(p.J_throw)
    sel = lambda y: np.asarray(y)[idx]     # noqa: E731
    Fm = stress.big_end_magnitudes(result, n, prefix, sel)
    th = np.column_stack([sel(result[f"{prefix}.theta_{i}"]) for i in range(1, n + 1)])
    names = list(getattr(result, "names", []))
    reason = ""
    sign = np.ones_like(Fm)
    for k in range(1, n + 1):
        gas = [v for v in names if v.endswith(f".F_gas_{k}") and not v.startswith(prefix + ".")]
        if gas and f"{prefix}.a_{k}" in result:
            s = np.sign(sel(result[gas[0]]) - p.m_rec[k - 1] * sel(result[f"{prefix}.a_{k}"]))
            sign[:, k - 1] = np.where(s == 0, 1.0, s)
        else:
            reason = "gas force or piston acceleration not recorded: rod forces taken positive"
    r, L = p.r, p.l
    s_id = r * np.cos(th) + np.sqrt(L * L - (r * np.sin(th)) ** 2)
    u_rod = np.stack([(s_id - r * np.cos(th)) / L, -r * np.sin(th) / L], axis=-1)   # cylinder frame
    F_cyl = (sign * Fm)[..., None] * u_rod
    gam = np.radians(np.asarray(p.crank_phase_deg, float))
    ang = gam[None, :] - th                    # cylinder frame → shaft frame: R(γ_k − θ_k)
    c, s = np.cos(ang), np.sin(ang)
    F = np.stack([c * F_cyl[..., 0] - s * F_cyl[..., 1], s * F_cyl[..., 0] + c * F_cyl[..., 1]], axis=-1)
    return F, reason


def _subsample(mask, n_time, max_instants):
    idx = np.flatnonzero(mask) if mask is not None else np.arange(n_time)
    if len(idx) > max_instants:
        idx = idx[np.unique(np.round(np.linspace(0, len(idx) - 1, max_instants)).astype(int))]
    return idx


def shaft_stress_analysis(result, crank_params, mask=None, prefix: str = "crank",
                          geometry: fe.CrankshaftGeometry | None = None,
                          max_instants: int = MAX_INSTANTS, bearing_prefix: str = "bearing",
                          kt_torsion: float = stress.KT_TORSION,
                          kt_bending: float = stress.KT_BENDING) -> dict:
    """Peak FE-recovered fillet stresses over the window ``mask`` (at most
    ``max_instants`` evenly spaced samples of it).

    Returns ``{"fillets": {name: {"peak_eq", "peak_tau", "peak_sigma", "t_peak"}},
    "peak_stress", "fillet_of_peak", "reason", "supports", "n_instants",
    "max_coupling_reaction"}`` (names ``journal_j``, ``pin_k`` as :func:`.stress.stress_analysis`);
    missing outputs → peak_stress 0 with the reason."""
    g = geometry or fe.CrankshaftGeometry.default()
    p = crank_params
    n = len(p.J_throw)
    out = {"fillets": {}, "peak_stress": 0.0, "fillet_of_peak": "", "reason": "", "supports": "",
           "n_instants": 0, "max_coupling_reaction": 0.0}
    need = [f"{prefix}.T_crank_end"] + [f"{prefix}.{q}_{i}" for q in ("theta", "F_contact")
                                        for i in range(1, n + 1)]
    missing = [v for v in need if v not in result]
    if missing:
        out["reason"] = f"not recorded: {', '.join(missing)}"
        return out
    if len(g.throws) != n or any(abs(t.angle_deg - a) > 1e-9 for t, a in zip(g.throws, p.crank_phase_deg)):
        raise ValueError("FE crankshaft throws do not match the crank train's crank phases")
    model = g.build()
    sections = crankshaft_sections(model, g)
    idx = _subsample(mask, len(result.time), max_instants)
    t = np.asarray(result.time)[idx]
    F, out["reason"] = big_end_vectors(result, p, idx, prefix)
    Tc = np.asarray(result[f"{prefix}.T_crank_end"])[idx]
    # film springs per journal: bearing j (journal 5: bearing 4), if recorded and not rigid
    nb = len(p.c_bearing)
    film = {}
    if getattr(p, "journal_support", "film") != "rigid":
        for j in range(1, len(g.journals) + 1):
            bp = f"{bearing_prefix}{min(j, nb)}"
            keys = [f"{bp}.K{a}" for a in ("xx", "xy", "yx", "yy")]
            if all(k in result for k in keys):
                film[model.nodes[f"journal_{j}"]] = np.stack(
                    [np.asarray(result[k])[idx] for k in keys], axis=-1).reshape(-1, 2, 2)
    out["supports"] = f"film springs at {len(film)} journal(s), others held" if film else "journals held"
    sup = crankshaft_supports(model, {nd: K[0] for nd, K in film.items()})
    solver = StaticSolver(model, sup, relief=True)
    phi = (np.asarray(result[f"{prefix}.theta_1"])[idx] + math.radians(p.cylinder_angle_deg[0])
           - math.radians(p.crank_phase_deg[0]))
    iz = model.dof("coupling", "rz")
    Rm = recovery_matrix(model, sections)
    # load components: T at the coupling, (Fx, Fy) at each pin
    cols = [model.dof("coupling", "rz")] + [model.dof(f"pin_{k}", c) for k in range(1, n + 1)
                                            for c in ("ux", "uy")]
    Lm = np.column_stack([Tc, F.reshape(len(idx), 2 * n)])
    if not film:       # linear, constant supports: unit-load responses once
        E = np.zeros((model.ndof, len(cols)))
        E[cols, np.arange(len(cols))] = 1.0
        Uu, Ru = np.zeros_like(E), np.zeros_like(E)
        for c in range(len(cols)):
            Uu[:, c], Ru[:, c], _ = solver.solve(E[:, c])
        TM = Lm @ (Rm @ Uu).T
        reac = Lm @ Ru[iz]
    else:
        TM = np.zeros((len(idx), Rm.shape[0]))
        reac = np.zeros(len(idx))
        for m in range(len(idx)):
            R = _rot(phi[m])
            f = np.zeros(model.ndof)
            f[cols] = Lm[m]
            u, rr, _ = solver.solve(f, {nd: R.T @ K[m] @ R for nd, K in film.items()})
            TM[m], reac[m] = Rm @ u, rr[iz]
    out["max_coupling_reaction"] = float(np.max(np.abs(reac))) if len(reac) else 0.0
    _, _, tau, sig, eq = _stresses(TM, sections, kt_torsion, kt_bending)
    peaks = {}
    for i, sec in enumerate(sections):
        m = int(np.argmax(eq[:, i]))
        pk = peaks.setdefault(sec.group, {"peak_eq": -1.0, "peak_tau": 0.0, "peak_sigma": 0.0, "t_peak": 0.0})
        pk["peak_tau"] = max(pk["peak_tau"], float(np.max(tau[:, i])))
        pk["peak_sigma"] = max(pk["peak_sigma"], float(np.max(sig[:, i])))
        if eq[m, i] > pk["peak_eq"]:
            pk["peak_eq"], pk["t_peak"] = float(eq[m, i]), float(t[m])
    out["fillets"], out["n_instants"] = peaks, int(len(idx))
    for name, pk in peaks.items():
        if pk["peak_eq"] > out["peak_stress"]:
            out["peak_stress"], out["fillet_of_peak"] = pk["peak_eq"], name
    return out
