r"""Craig–Bampton reduction (the paper's §3.1 component-mode method) and the reduced
crankshaft the crank train can use instead of its lumped constants.

With the DOFs split into boundary b (kept physically) and interior i,

    u = T q,   T = [[I, 0], [Ψ, Φ]],   Ψ = −K_ii⁻¹ K_ib (static constraint modes),
    Φ = the n lowest fixed-interface modes (K_ii − ω² M_ii) φ = 0, mass-normalised,

and the reduced matrices are M_r = Tᵀ M T, K_r = Tᵀ K T over q = (u_b, η). The reduction
is exact for static loads on the boundary and for anything attached at the boundary DOFs
(supports, bearings, conrods), so the train is assembled on the reduced shaft.

Interface functions (for the CrankTrain FMU owner):

* :func:`reduced_crankshaft` — all 6 DOFs of the coupling node, every main-journal
  centre and every crank-pin centre, plus ``n_modes`` fixed-interface modes; free-free
  (supports and films are added by the user at the journal DOFs).
* :func:`torsional_interface` — the torsional replacement for the lumped chain
  hub_c → throws: DOFs (coupling angle, throw angles 1…4, η…), where the throw angle is
  the pin-centre tangential displacement divided by the crank radius; journals held
  laterally and journal 1 axially (the chain's assumption), every other DOF condensed
  (the fe crank train's linear torsional chain: the report's API 618 bands).

The crank train itself integrates the whole shaft as one body spinning with the crank
angle: :mod:`cosimshaft.physics.spinning_body`, over :func:`craig_bampton`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sl

from . import crankshaft_fe as fe


class ReductionError(RuntimeError):
    """Singular or failed reduction (reported, never hidden)."""


@dataclass
class CBModel:
    M: np.ndarray                 # reduced mass, (nb + n_modes)²
    K: np.ndarray                 # reduced stiffness
    T: np.ndarray                 # full DOFs (kept set) ← reduced coordinates
    boundary: np.ndarray          # indices (in the kept full DOF set) of the boundary DOFs
    f_fixed_hz: np.ndarray        # fixed-interface natural frequencies of the kept modes
    labels: list = field(default_factory=list)   # names of the reduced coordinates

    @property
    def n(self):
        return self.M.shape[0]

    def reduce(self, A):
        """Tᵀ A T of a full-size matrix (e.g. a stiffness part, a geometric stiffness)."""
        return self.T.T @ A @ self.T


def craig_bampton(M, K, boundary, n_modes: int, labels=None) -> CBModel:
    """Reduce (M, K) to the DOFs ``boundary`` plus ``n_modes`` fixed-interface modes."""
    M = np.asarray(M, float)
    K = np.asarray(K, float)
    n = M.shape[0]
    b = np.asarray(boundary, int)
    if len(set(b.tolist())) != len(b) or (len(b) and (b.min() < 0 or b.max() >= n)):
        raise ReductionError("boundary DOFs must be distinct indices of the model")
    mask = np.ones(n, bool)
    mask[b] = False
    i = np.flatnonzero(mask)
    if n_modes < 0 or n_modes > len(i):
        raise ReductionError(f"n_modes = {n_modes}: between 0 and the {len(i)} interior DOFs")
    Kii, Kib = K[np.ix_(i, i)], K[np.ix_(i, b)]
    try:
        cf = sl.cho_factor(Kii)
    except np.linalg.LinAlgError:
        raise ReductionError("interior stiffness K_ii is singular or indefinite: part of the model "
                             "can move without deforming while the boundary is held (add boundary "
                             "DOFs or supports)") from None
    Psi = -sl.cho_solve(cf, Kib)
    if n_modes:
        try:
            w2, Phi = sl.eigh(Kii, M[np.ix_(i, i)], subset_by_index=[0, n_modes - 1])
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise ReductionError(f"fixed-interface eigenproblem failed: {exc}") from None
    else:
        w2, Phi = np.zeros(0), np.zeros((len(i), 0))
    T = np.zeros((n, len(b) + n_modes))
    T[b, np.arange(len(b))] = 1.0
    T[np.ix_(i, np.arange(len(b)))] = Psi
    T[np.ix_(i, len(b) + np.arange(n_modes))] = Phi
    Mr, Kr = T.T @ M @ T, T.T @ K @ T
    Mr, Kr = 0.5 * (Mr + Mr.T), 0.5 * (Kr + Kr.T)
    lab = list(labels) if labels is not None else [f"dof_{k}" for k in b]
    lab += [f"mode_{m + 1}" for m in range(n_modes)]
    return CBModel(Mr, Kr, T, b, np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi), lab)


# ---- the crankshaft's interfaces ----------------------------------------------------------------
def interface_nodes(model: fe.FEModel) -> list[str]:
    """coupling, journal_1…, pin_1… (in this order)."""
    js = sorted((n for n in model.nodes if n.startswith("journal_")), key=lambda s: int(s.split("_")[1]))
    ps = sorted((n for n in model.nodes if n.startswith("pin_")), key=lambda s: int(s.split("_")[1]))
    return ["coupling", *js, *ps]


@dataclass
class ReducedShaft:
    """Reduced crankshaft: ``M``, ``K`` over ``dofs`` (names ``node.ux`` … ``node.rz``,
    ``throw_k`` (rad), ``mode_m``), node positions (m, bearing frame, z along the shaft),
    the full model and the reduction (for recovery ``u_full = cb.T @ q``)."""
    M: np.ndarray
    K: np.ndarray
    dofs: list
    positions: dict
    model: fe.FEModel
    cb: CBModel

    def index(self, name: str) -> int:
        return self.dofs.index(name)


def reduced_crankshaft(geometry: fe.CrankshaftGeometry | None = None, n_modes: int = 12,
                       model: fe.FEModel | None = None) -> ReducedShaft:
    """Free-free crankshaft reduced to 6 DOFs at the coupling node, every journal and every
    crank-pin centre (global axes: ux uy uz rx ry rz) plus ``n_modes`` fixed-interface modes."""
    model = model if model is not None else (geometry or fe.CrankshaftGeometry.default()).build()
    nodes = interface_nodes(model)
    b, names = [], []
    for nd in nodes:
        for dn in fe.DOF_NAMES:
            b.append(model.dof(nd, dn))
            names.append(f"{nd}.{dn}")
    cb = craig_bampton(model.M, model.K, b, n_modes, names)
    return ReducedShaft(cb.M, cb.K, cb.labels, {n: model.x[model.nodes[n]].copy() for n in nodes}, model, cb)


def torsional_interface(geometry: fe.CrankshaftGeometry | None = None, n_modes: int = 0,
                        model: fe.FEModel | None = None) -> ReducedShaft:
    """Torsional replacement of the lumped crankshaft (hub_c → throw 1 … throw 4).

    DOFs: ``coupling.rz`` (rad), ``throw_k`` = (pin-centre tangential displacement)/r (rad),
    then ``mode_m``. Journal centres held in x, y and journal 1 in z (rigid supports, the
    lumped chain's assumption); everything else condensed (``n_modes`` = 0: Guyan, exact
    statically). A rigid rotation (all angles equal) is a zero-energy mode of K."""
    model = model if model is not None else (geometry or fe.CrankshaftGeometry.default()).build()
    n = model.ndof
    held = [model.dof(j, d) for j in model.nodes if j.startswith("journal_") for d in ("ux", "uy")]
    held.append(model.dof("journal_1", "uz"))
    # change of variables at the pin centres: (ux, uy) → (radial, r·angle)
    Q = np.eye(n)
    pins = sorted((p for p in model.nodes if p.startswith("pin_")), key=lambda s: int(s.split("_")[1]))
    for p in pins:
        r, psi = model.radius[p]
        ix, iy = model.dof(p, "ux"), model.dof(p, "uy")
        c, s = np.cos(psi), np.sin(psi)
        Q[np.ix_([ix, iy], [ix, iy])] = [[c, -s * r], [s, c * r]]    # columns: radial, angle
    keep = np.setdiff1d(np.arange(n), held)
    Mq = (Q.T @ model.M @ Q)[np.ix_(keep, keep)]
    Kq = (Q.T @ model.K @ Q)[np.ix_(keep, keep)]
    pos = {int(k): m for m, k in enumerate(keep)}
    bfull = [model.dof("coupling", "rz")] + [model.dof(p, "uy") for p in pins]   # uy slot = angle
    b = [pos[k] for k in bfull]
    names = ["coupling.rz"] + [f"throw_{p.split('_')[1]}" for p in pins]
    cb = craig_bampton(Mq, Kq, b, n_modes, names)
    # recovery into the physical full DOFs: u = Q · embed(T q)
    E = np.zeros((n, len(keep)))
    E[keep, np.arange(len(keep))] = 1.0
    cb.T = Q @ E @ cb.T
    return ReducedShaft(cb.M, cb.K, cb.labels,
                        {nm: model.x[model.nodes[nd]].copy() for nm, nd in
                         zip(names, ["coupling"] + pins)}, model, cb)


def equivalent_chain(ts: ReducedShaft):
    """Lumped-chain reading of a Guyan torsional interface: section stiffnesses
    −K[i, i+1] (N·m/rad) and the inertias row sums of M (kg·m²), for comparison with
    CrankTrainParams (k_crank_input, k_crank, J_throw)."""
    nb = len([d for d in ts.dofs if not d.startswith("mode_")])
    K, M = ts.K[:nb, :nb], ts.M[:nb, :nb]
    k = [-K[i, i + 1] for i in range(nb - 1)]
    J = M.sum(axis=1)
    return np.array(k), J
