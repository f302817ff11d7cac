r"""Dynamic stress *estimate* at the crankshaft's journal and crank-pin fillets.

What is estimated, exactly (SI units, stresses in Pa):

* **Sections and geometry**: the default crankshaft of
  :class:`cosimshaft.physics.crankshaft_fe.CrankshaftGeometry` — main journals
  d = 89 mm, 60 mm long, at a 230 mm pitch; crank pins d = 95 mm, 90 mm between the web
  faces; one throw between two main journals. Solid circular sections at the fillet.
* **Internal torque** through the crankshaft (lumped chain of the CrankTrain):
  journal 1 (coupling side of throw 1) carries the crank-end coupling torque
  ``T_crank_end``; journal k + 1 (between throws k and k + 1) carries
  T_k = k_crank_k·(φ_k − φ_{k+1}) + c_crank_k·(φ̇_k − φ̇_{k+1}), φ_k = θ_k − γ_k + δ_k from
  the recorded crank angles θ_k (γ crank phase, δ cylinder angle) and φ̇_k the journal
  speeds ``omegaj_k``; the free-end journal carries none. The crank pin of throw k
  carries the torque entering the throw (journal k's).
* **Bending moment** by the statically determinate method of the classification rules
  for crankshafts (IACS UR M53): each throw is a beam simply supported at the centres of
  its two main bearings and loaded at its centre by the big-end force F_k, so each
  bearing reacts F_k/2 and the moment at axial distance z from a bearing centre is
  M = F_k·z/2: at the journal fillet (web face) z = L_journal/2, at the pin fillet
  (inner web face) z = pitch/2 − L_pin/2. F_k is the magnitude of the crosshead-pin force
  ``F_contact_k`` (the conrod force of an ideal pin; the contact force with clearance;
  the conrod's own inertia neglected); the magnitude is used for the one bending plane
  (radial and tangential components not separated: an upper bound).
* **Stresses**: nominal τ = 16T/(πd³), σ = 32M/(πd³) (solid round section), times the
  stated stress-concentration factors; equivalent (von Mises) stress
  σ_eq = √((K_b σ)² + 3 (K_t τ)²) at each fillet and sample. Defaults K_b = 2.6 (bending),
  K_t = 1.8 (torsion): typical of crankshaft fillets with a fillet radius ≈ 0.05 d
  (UR M53's α_B, α_T run 2–3.5 in bending and 1.5–2.5 in torsion); pass your own.

Not included: the web's own stress, the shaft's lateral deflection on the oil films (the
supports are the bearing centres in every case), residual and thermal stresses,
notch-sensitivity, fatigue assessment. It is a section-force estimate for ranking cases,
not the paper's 3-D FE stress field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosimshaft.physics.fillet_stress import KT_BENDING, KT_TORSION  # noqa: F401 (the estimate's factors)


def shaft_stresses(T, M, d: float, kt_torsion: float = KT_TORSION, kt_bending: float = KT_BENDING):
    """(τ, σ, σ_eq) [Pa] at a fillet of a solid round section of diameter d [m] carrying
    torque T [N·m] and bending moment M [N·m] (scalars or arrays):
    τ = K_t·16T/(πd³), σ = K_b·32M/(πd³), σ_eq = √(σ² + 3τ²)."""
    if not d > 0:
        raise ValueError(f"section diameter d = {d!r} m: must be > 0")
    T = np.asarray(T, dtype=float)
    M = np.asarray(M, dtype=float)
    tau = kt_torsion * 16.0 * T / (math.pi * d ** 3)
    sig = kt_bending * 32.0 * M / (math.pi * d ** 3)
    return tau, sig, np.sqrt(sig * sig + 3.0 * tau * tau)


@dataclass(frozen=True)
class FilletGeometry:
    """Section data of the estimate, from the FE crankshaft's default geometry."""
    d_journal: float
    L_journal: float
    d_pin: float
    L_pin: float
    pitch: float            # main-bearing centre distance across one throw
    n_journals: int

    @property
    def z_journal_fillet(self) -> float:
        return 0.5 * self.L_journal

    @property
    def z_pin_fillet(self) -> float:
        return 0.5 * (self.pitch - self.L_pin)

    @classmethod
    def default(cls) -> "FilletGeometry":
        from cosimshaft.physics.crankshaft_fe import CrankshaftGeometry

        g = CrankshaftGeometry.default()
        j, t = g.journals, g.throws
        return cls(d_journal=j[0].d, L_journal=j[0].length, d_pin=t[0].pin_d, L_pin=t[0].pin_length,
                   pitch=j[1].z - j[0].z, n_journals=len(j))


def section_torques(theta, omega, k_crank, c_crank, phase_deg, cyl_deg):
    """Torques T_k [N·m] in the crankshaft sections between throws k and k + 1 from the
    throw angles θ_k (N, n) [rad] and speeds (N, n) [rad/s]; returns (N, n − 1)."""
    theta = np.asarray(theta, dtype=float)
    omega = np.asarray(omega, dtype=float)
    off = np.radians(np.asarray(phase_deg, dtype=float) - np.asarray(cyl_deg, dtype=float))
    phi = theta - off[None, :]
    k = np.asarray(k_crank, dtype=float)[None, :]
    c = np.asarray(c_crank, dtype=float)[None, :]
    return k * (phi[:, :-1] - phi[:, 1:]) + c * (omega[:, :-1] - omega[:, 1:])


def big_end_magnitudes(result, n: int, prefix: str = "crank", sel=None):
    """|F_k| [N] (N, n) of the big-end forces of the estimate: the magnitude of each throw's
    crosshead-pin force ``F_contact_k`` (the conrod force of an ideal pin; the contact force
    with clearance; the conrod's own inertia neglected), over ``sel(y)`` (default: all)."""
    sel = sel or (lambda y: y)
    return np.abs(np.column_stack([sel(result[f"{prefix}.F_contact_{i}"]) for i in range(1, n + 1)]))


def _body_stresses(result, mask, prefix, out) -> dict:
    """The peaks of the FE body's own fillet stresses (the crank train's ``sigma_jf_j``,
    ``tau_jf_j``, ``sigma_pf_k``, ``tau_pf_k`` outputs: recovered from its elastic field with
    the same K_b, K_t), σ_eq = √(σ² + 3τ²) at each sample."""
    sel = (lambda y: np.asarray(y)[mask]) if mask is not None else np.asarray
    t = sel(result.time)
    out["source"] = "FE body"
    fillets = [(f"journal_{j}", "jf", j) for j in range(1, 6)] + [(f"pin_{k}", "pf", k) for k in range(1, 5)]
    for name, kind, i in fillets:
        if f"{prefix}.sigma_{kind}_{i}" not in result:
            continue
        sig, tau = sel(result[f"{prefix}.sigma_{kind}_{i}"]), sel(result[f"{prefix}.tau_{kind}_{i}"])
        _record_peak(out, name, t, tau, sig, np.sqrt(sig * sig + 3.0 * tau * tau))
        _record_fatigue(out, name, t, sig, tau)
    return out


def _record_fatigue(out, name, t, sig, tau, material=None) -> None:
    """Miner's damage of fillet ``name`` over the window (``damage``: of the event a
    transient run is) and per hour of the same running (:mod:`cosimshaft.physics.fatigue`:
    rainflow of the signed von Mises stress, the shaft steel's curve with endurance limit
    and Goodman's line), into its entry and ``out["fatigue"]`` (the worst fillet)."""
    from cosimshaft.physics import fatigue

    material = material or fatigue.ShaftSteel()
    span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    D = fatigue.miner_damage(fatigue.signed_von_mises(sig, tau), material)
    per_hour = D * 3600.0 / span if span > 0 else 0.0
    out["fillets"][name].update(damage=D, damage_per_hour=per_hour)
    fat = out.setdefault("fatigue", {"damage": 0.0, "damage_per_hour": 0.0, "fillet": "",
                                      "hours_to_initiation": None, "S_e": material.S_e, "S_ut": material.S_ut})
    if D > fat["damage"] or not fat["fillet"]:
        # hours_to_initiation None: no damage (every cycle below the endurance limit)
        fat.update(damage=D, damage_per_hour=per_hour, fillet=name,
                   hours_to_initiation=(1.0 / per_hour if per_hour > 0 else None))


def _record_peak(out, name, t, tau, sig, eq) -> None:
    """Fillet ``name``'s peaks into ``out["fillets"]``, and the run's peak if it is larger."""
    i = int(np.argmax(eq))
    out["fillets"][name] = {"peak_eq": float(eq[i]), "peak_tau": float(np.max(np.abs(tau))),
                            "peak_sigma": float(np.max(np.abs(sig))), "t_peak": float(t[i])}
    if eq[i] > out["peak_stress"]:
        out["peak_stress"], out["fillet_of_peak"] = float(eq[i]), name


def stress_analysis(result, crank_params, mask=None, prefix: str = "crank",
                    geometry: FilletGeometry | None = None, kt_torsion: float = KT_TORSION,
                    kt_bending: float = KT_BENDING) -> dict:
    """Peak equivalent stress per fillet over the window ``mask``.

    ``crank_params``: the run's :class:`cosimshaft.physics.crank_train.CrankTrainParams`.
    Returns ``{"fillets": {name: {"peak_eq", "peak_tau", "peak_sigma", "t_peak"}},
    "peak_stress", "fillet_of_peak", "reason", "kt_torsion", "kt_bending", "source"}``;
    names ``journal_j`` and ``pin_k``. Missing outputs → peak_stress 0 with the reason.
    ``shaft_model = fe`` with the body's fillet outputs recorded: their peaks ("source":
    "FE body": the shaft's own stresses on its actual supports, the throws' loads shared
    through it); else the estimate of this module ("source": "estimate")."""
    g = geometry or FilletGeometry.default()
    p = crank_params
    n = len(p.J_throw)
    out = {"fillets": {}, "peak_stress": 0.0, "fillet_of_peak": "", "reason": "",
           "kt_torsion": kt_torsion, "kt_bending": kt_bending, "source": "estimate",
           "geometry": {"d_journal": g.d_journal, "d_pin": g.d_pin, "z_journal_fillet": g.z_journal_fillet,
                        "z_pin_fillet": g.z_pin_fillet}}
    if getattr(p, "shaft_model", "lumped") == "fe" and f"{prefix}.sigma_jf_1" in result:
        return _body_stresses(result, mask, prefix, out)
    need = ([f"{prefix}.T_crank_end"] + [f"{prefix}.{q}_{i}" for q in ("theta", "omegaj", "F_contact")
                                         for i in range(1, n + 1)])
    missing = [v for v in need if v not in result]
    if missing:
        out["reason"] = f"not recorded: {', '.join(missing)}"
        return out
    sel = (lambda y: y[mask]) if mask is not None else (lambda y: y)
    t = sel(result.time)
    th = np.column_stack([sel(result[f"{prefix}.theta_{i}"]) for i in range(1, n + 1)])
    om = np.column_stack([sel(result[f"{prefix}.omegaj_{i}"]) for i in range(1, n + 1)])
    F = big_end_magnitudes(result, n, prefix, sel)
    T_in = [sel(result[f"{prefix}.T_crank_end"])]
    if getattr(p, "shaft_model", "lumped") == "lumped":
        Ts = section_torques(th, om, p.k_crank, p.c_crank, p.crank_phase_deg, p.cylinder_angle_deg)
        T_in += [Ts[:, k] for k in range(n - 1)]
    else:
        out["reason"] = ("shaft_model fe: section torques between throws not reconstructed; "
                         "every section takes T_crank_end")
        T_in += [T_in[0]] * (n - 1)
    zj, zp = g.z_journal_fillet, g.z_pin_fillet
    series = {}
    for j in range(1, min(g.n_journals, n + 1) + 1):
        # journal j sits between throw j − 1 (if any) and throw j (if any)
        adj = [F[:, k] for k in (j - 2, j - 1) if 0 <= k < n]
        M = 0.5 * zj * np.max(np.column_stack(adj), axis=1)
        T = T_in[j - 1] if j - 1 < len(T_in) else np.zeros_like(t)
        series[f"journal_{j}"] = (T, M, g.d_journal)
    for k in range(1, n + 1):
        series[f"pin_{k}"] = (T_in[k - 1], 0.5 * zp * F[:, k - 1], g.d_pin)
    for name, (T, M, d) in series.items():
        tau, sig, eq = shaft_stresses(T, M, d, kt_torsion, kt_bending)
        _record_peak(out, name, t, tau, sig, eq)
        _record_fatigue(out, name, t, sig, tau)
    return out
