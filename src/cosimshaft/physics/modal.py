r"""Modal analysis of the linearised train: motor, coupling and the flexible crankshaft
(Craig–Bampton reduced FE model) on its supports, for the paper's three cases.

What is implemented, exactly
----------------------------
Train (DOFs: the reduced crankshaft q, the motor-side hub angle, the motor rotor angle
if the motor is free, one crosshead displacement per throw with pin contact):

* crankshaft: :func:`craig_bampton.reduced_crankshaft` of the geometry (free-free FE
  model, interface nodes coupling / journals / pins);
* coupling-side hub + flywheel (``J_hub_crank``) as a disk on the coupling node (mass
  2J/R², diametral inertia J/2, R = ``hub_radius``), coupling ``k_coupling``/``c_coupling``
  to the motor hub (``J_hub_motor``), motor shaft ``k_motor_shaft``/``c_motor_shaft`` to the
  rotor: the rotor is held (``motor_inertia`` None, the prescribed-speed motor of the
  default scenario) or free with that inertia;
* each crank pin carries the rotating conrod mass ``m_rot`` (in x, y) and the
  reciprocating mass by its mean torsional effect: ``m_rec``·⟨x'(θ)²⟩/r² along the pin's
  tangential direction (ideal crosshead pin), or, with pin contact, a crosshead DOF of
  mass ``m_rec`` tied to that same tangential coordinate (scaled by √⟨x'²⟩/r) through the
  linearised contact spring (k → ∞ gives back the ideal pin);
* throw drag ``c_abs`` as a tangential damper c_abs/r² at each pin;
* supports: journal 1 held axially (thrust bearing) always; journals held in x, y
  (**rigid**) or on the oil film (**film**: 2×2 K, C per journal from a coefficient source,
  default the short-bearing closed form :func:`bearing_short.dynamic_coefficients` at the
  bearing's static load and the running speed; pass ``coefficients=`` for tables);
* no material damping of the shaft, no gyroscopic terms (at 1486 rpm the crankshaft's
  polar inertia makes them negligible next to the film coefficients).

Cases (the paper's): ``CPC`` rigid journals + crosshead-pin contact, ``SBC`` films +
ideal pins, ``MC`` films + pin contact; and ``rigid``: rigid journals + ideal pins.

Undamped analysis: symmetric eigenproblem with the films' *direct* stiffnesses Kxx, Kyy
only (cross-coupling and damping dropped). Damped analysis: state-space eigenproblem with
the full K (cross-coupled, non-symmetric) and C; f_d = Im λ/2π, ζ = −Re λ/|λ|.

Mode labels from strain-energy fractions (torsion, bending, tension-compression): shaft
elements by :data:`crankshaft_fe.ROLE_CATEGORIES` (a web's in-plane bending is shaft
torsion), coupling and motor shaft and the pin-contact springs (they carry the gas torque)
→ torsion, film springs (direct terms) → bending. Label: "bending-torsion" when torsion
and bending both hold ≥ :data:`MIXED` of the energy, else the largest category; modes
below :data:`RIGID_HZ` are "rigid-body".

Prestress (optional, ``prestress=True``): static solution of the crankshaft (journals
held laterally, journal 1 axially, coupling angle held) under the mean transmitted torque
``mean_torque`` reacted by equal tangential forces at the crank pins plus optional
``pin_forces``; the element axial forces of that solution give the beam geometric
stiffness (:func:`crankshaft_fe.beam_geometric_local`: bending and the Wagner torsion
term), reduced with the same Craig–Bampton basis and added to K. Not included: the
geometric stiffness of torsional and bending moments and stress-stiffening of 3-D solids.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
import scipy.linalg as sl

from . import bearing_short, craig_bampton as cbm, crankshaft_fe as fe
from . import pin_contact, slider_crank as sc
from .crank_train import CrankTrainParams

CASES = {"CPC": ("rigid", True), "SBC": ("film", False), "MC": ("film", True), "rigid": ("rigid", False)}
LABELS = ("torsion", "bending", "bending-torsion", "tension-compression", "rigid-body")
TORSIONAL_LABELS = ("torsion", "bending-torsion")
MIXED = 0.25
RIGID_HZ = 0.5


class ModalError(RuntimeError):
    """Singular or failed eigenproblem; reported, never hidden."""


@dataclass(frozen=True)
class Bearing:
    """One main bearing (defaults: the paper's Table 2).

    Attributes
    ----------
    L : float
        Bearing length [m].
    D : float
        Journal diameter [m].
    c : float
        Radial clearance [m].
    mu : float
        Dynamic viscosity of the oil [Pa·s].
    W_static : float
        Static load the film coefficients are evaluated at [N].
    """
    L: float = 0.0482
    D: float = 0.089
    c: float = 0.10e-3
    mu: float = 0.018
    W_static: float = 1800.0


@dataclass(frozen=True)
class PinContact:
    """Linearised crosshead-pin contact: the Lankarani–Nikravesh/Hertz law F = K h^n of
    :mod:`pin_contact` (K = (4/3)·E_eff·√(R_p R_b/c)), linearised at the penetration of
    the mean pin load: k = n K h0^(n−1), h0 = (F_mean/K)^(1/n). Pin and bushing data from
    the crank parameters (``R_pin``, ``E_pin``…, ``clearance`` when > 0, else 0.10 mm, the
    middle of Table 6); F_mean 20 kN assumed (order of the default machine's rod load)."""
    R_pin: float = 0.035
    clearance: float = 0.10e-3
    E_pin: float = 2.07e11
    nu_pin: float = 0.29
    E_bush: float = 1.10e11
    nu_bush: float = 0.34
    n: float = 1.5
    F_mean: float = 20e3
    k_override: float | None = None

    @classmethod
    def from_crank(cls, p: CrankTrainParams, throw: int = 0, **kw) -> "PinContact":
        """The contact of one throw from the crank parameters.

        Parameters
        ----------
        p : CrankTrainParams
            Pin radius ``R_pin`` [m], moduli ``E_pin``, ``E_bush`` [Pa] and Poisson ratios,
            and the per-throw ``clearance`` [m].
        throw : int
            0-based throw index; its clearance is used when > 0, else 0.10 mm.
        **kw
            Further fields (``n``, ``F_mean``, ``k_override``).

        Returns
        -------
        PinContact
        """
        c = p.clearance[throw] if p.clearance[throw] > 0 else cls.clearance
        return cls(R_pin=p.R_pin, clearance=c, E_pin=p.E_pin, nu_pin=p.nu_pin, E_bush=p.E_bush,
                   nu_bush=p.nu_bush, **kw)

    def stiffness(self) -> float:
        """The linearised contact stiffness.

        Returns
        -------
        float
            k = n K h0^(n−1) [N/m] at the penetration h0 of ``F_mean``, or
            ``k_override`` when set.
        """
        if self.k_override is not None:
            return float(self.k_override)
        K = pin_contact.ln_stiffness(self.R_pin, self.clearance,
                                     pin_contact.effective_modulus(self.E_pin, self.nu_pin,
                                                                   self.E_bush, self.nu_bush))
        h0 = (self.F_mean / K) ** (1.0 / self.n)
        return self.n * K * h0 ** (self.n - 1.0)


def fd_table_coefficients(tables):
    """Coefficient source from the finite-bearing tables (:mod:`bearing_tables`): the
    eccentricity whose load number W̄ = W c²/(μωR³L) matches, then K = K̄·W̄·μωR³L/c³,
    C = C̄·W̄·μR³L/c³. Use as ``TrainSpec(coefficients=fd_table_coefficients(t))``.

    Parameters
    ----------
    tables : bearing_tables.Tables
        Or any object with ``eps_coef`` (ascending ε [-]) and
        ``coefficients_at(ld, eps)`` → dict with ``Wbar``, ``Kbar``, ``Cbar``.

    Returns
    -------
    callable
        ``coefficients(W, L, D, c, mu, omega) -> (K, C)``: load W [N], length L [m],
        diameter D [m], radial clearance c [m], viscosity mu [Pa·s], speed omega
        [rad/s] → K [N/m], C [N·s/m] (2×2, cosimshaft frame). ε is found by 60
        bisection steps on the tables' W̄(ε); the callable raises :class:`ModalError`
        when W̄ is outside the tables' ε range (and ``coefficients_at``'s ValueError
        for an L/D outside them).
    """
    def coefficients(W, L, D, c, mu, omega):
        R = 0.5 * D
        scale = mu * omega * R**3 * L / c**3
        target = W * c**2 / (mu * omega * R**3 * L)
        lo, hi = float(tables.eps_coef[0]), float(tables.eps_coef[-1])
        ld = L / D
        if not (tables.coefficients_at(ld, lo)["Wbar"] <= target <= tables.coefficients_at(ld, hi)["Wbar"]):
            raise ModalError(f"bearing load number {target:.4g} outside the tables' eccentricity range")
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if tables.coefficients_at(ld, mid)["Wbar"] < target:
                lo = mid
            else:
                hi = mid
        co = tables.coefficients_at(ld, 0.5 * (lo + hi))
        return co["Kbar"] * co["Wbar"] * scale, co["Cbar"] * co["Wbar"] * scale / omega
    return coefficients


@dataclass
class TrainSpec:
    """What the linear train is built from (module doc).

    Attributes
    ----------
    crank : CrankTrainParams
        Inertias [kg·m²], stiffnesses [N·m/rad], dampings [N·m·s/rad], conrod masses
        [kg], throw drag ``c_abs`` [N·m·s/rad] and pin data.
    geometry : crankshaft_fe.CrankshaftGeometry
        The crankshaft of the FE model.
    motor_inertia : float or None
        Rotor inertia [kg·m²]; None: rotor held (prescribed speed).
    bearings : tuple of Bearing
        One per main journal, or one for all; () → the Table 2 :class:`Bearing` for all.
    coefficients : callable
        Film coefficient source ``(W, L, D, c, mu, omega) -> (K, C)`` in N, m, Pa·s,
        rad/s → N/m, N·s/m (2×2).
    pin : PinContact or None
        Pin contact of every throw; None: :meth:`PinContact.from_crank` per throw.
    hub_radius : float
        Flywheel disk radius [m] (hub mass 2J/R²).
    n_modes_cb : int
        Craig–Bampton fixed-interface modes kept.
    prestress : bool
        Add the geometric stiffness of the prestress load case.
    mean_torque : float
        Mean transmitted torque of the prestress case [N·m].
    pin_forces : tuple
        Optional static pin forces [N], one 3-vector (x, y, z) per throw, in throw order.
    """
    crank: CrankTrainParams = field(default_factory=CrankTrainParams)
    geometry: fe.CrankshaftGeometry = field(default_factory=fe.CrankshaftGeometry.default)
    motor_inertia: float | None = None          # None: rotor held (prescribed speed)
    bearings: tuple = ()                        # one Bearing per journal; () → Table 2 for all
    coefficients: Callable = bearing_short.dynamic_coefficients   # (W, L, D, c, mu, ω) → K, C
    pin: PinContact | None = None               # None: PinContact.from_crank per throw
    hub_radius: float = 0.30                    # m, flywheel disk radius (hub mass 2J/R²)
    n_modes_cb: int = 24
    prestress: bool = False
    mean_torque: float = 2.1e3                  # N·m: ≈ 330 kW at 155.6 rad/s
    pin_forces: tuple = ()                      # optional static pin forces (N, 3-vectors)


@dataclass
class Mode:
    """One mode of the train.

    Attributes
    ----------
    f_hz : float
        Natural frequency [Hz] (damped analysis: |λ|/2π).
    label : str
        One of :data:`LABELS`.
    fractions : dict
        Strain-energy fractions [-] by category (``torsion``, ``bending``, ``axial``).
    zeta : float or None
        Damping ratio −Re λ/|λ| [-]; None for an undamped mode.
    f_damped_hz : float or None
        Damped frequency Im λ/2π [Hz]; None for an undamped mode.
    """
    f_hz: float
    label: str
    fractions: dict                 # torsion / bending / axial strain-energy fractions
    zeta: float | None = None       # damped analysis only
    f_damped_hz: float | None = None

    def as_dict(self):
        """The mode as JSON-ready data.

        Returns
        -------
        dict
            ``f_hz``, ``label``, ``fractions`` (rounded to 4 decimals) and, for a damped
            mode, ``zeta`` and ``f_damped_hz``.
        """
        d = {"f_hz": self.f_hz, "label": self.label,
             "fractions": {k: round(v, 4) for k, v in self.fractions.items()}}
        if self.zeta is not None:
            d.update(zeta=self.zeta, f_damped_hz=self.f_damped_hz)
        return d


def label_from_fractions(fr: dict) -> str:
    """The mode label of strain-energy fractions (module doc).

    Parameters
    ----------
    fr : dict
        ``torsion``, ``bending``, ``axial`` fractions [-] (a missing key counts 0).

    Returns
    -------
    str
        ``"bending-torsion"`` when torsion and bending are both ≥ :data:`MIXED`, else
        ``"torsion"``, ``"bending"`` or ``"tension-compression"`` (the largest).
    """
    t, b, a = fr.get("torsion", 0.0), fr.get("bending", 0.0), fr.get("axial", 0.0)
    if t >= MIXED and b >= MIXED:
        return "bending-torsion"
    return {"torsion": "torsion", "bending": "bending", "axial": "tension-compression"}[
        max(("torsion", t), ("bending", b), ("axial", a), key=lambda kv: kv[1])[0]]


def mean_xp2(p: CrankTrainParams) -> float:
    """Mean of the squared slider-crank velocity ratio over a revolution.

    Parameters
    ----------
    p : CrankTrainParams
        Crank radius ``r`` and conrod length ``l`` [m].

    Returns
    -------
    float
        ⟨x'(θ)²⟩ [m²/rad²], x' = dx/dθ, the mean over 720 equally spaced crank angles.
    """
    th = np.linspace(0.0, 2 * np.pi, 721)[:-1]
    return float(np.mean(sc.dx_dtheta(th, p.r, p.l) ** 2))


# ---- the linear train ----------------------------------------------------------------------
@dataclass
class Train:
    """The linearised train of one case at one speed (:meth:`TrainBuilder.train`).

    Attributes
    ----------
    M : ndarray, shape (m, m)
        Mass matrix, SI in the DOFs' units (m, rad, Craig–Bampton modal amplitudes).
    K_sym : ndarray, shape (m, m)
        Stiffness of the undamped problem (film direct terms only), symmetric.
    K : ndarray, shape (m, m)
        Full stiffness (with the film cross-coupling), non-symmetric.
    C : ndarray, shape (m, m)
        Damping (coupling, motor shaft, throw drag, films).
    parts : dict of str to ndarray
        Stiffness parts by energy category (``torsion``, ``bending``, ``axial``),
        shape (m, m) each.
    dofs : list of str
        DOF names (held DOFs removed).
    case : str
        The case (:data:`CASES`).
    rpm : float
        The speed [rpm].
    """
    M: np.ndarray
    K_sym: np.ndarray       # undamped problem (film direct terms)
    K: np.ndarray           # full (film cross-coupling)
    C: np.ndarray
    parts: dict             # torsion / bending / axial energy matrices (train DOFs)
    dofs: list
    case: str
    rpm: float


class TrainBuilder:
    """Builds the reduced crankshaft once; :meth:`train` assembles a case at a speed.

    Parameters
    ----------
    spec : TrainSpec, optional
        What to build; None: ``TrainSpec()``.
    shaft : craig_bampton.ReducedShaft, optional
        A reduced crankshaft to reuse (it should be that of ``spec.geometry`` and
        ``spec.n_modes_cb``; not checked); None: reduced here.

    Attributes
    ----------
    spec : TrainSpec
    shaft : craig_bampton.ReducedShaft
    journals, pins : list of str
        Interface node names of the main journals and the crank pins.
    shaft_parts : dict of str to ndarray
        Reduced stiffness parts of the shaft by energy category.
    K_shaft : ndarray
        Reduced shaft stiffness (with the geometric stiffness when ``spec.prestress``).

    Raises
    ------
    ModalError
        The shaft's throws and the crank parameters disagree, the number of bearings is
        neither 0, 1 nor one per journal, or the prestress static problem is singular.
    """

    def __init__(self, spec: TrainSpec | None = None, shaft: cbm.ReducedShaft | None = None):
        self.spec = spec or TrainSpec()
        p = self.spec.crank
        self.shaft = shaft or cbm.reduced_crankshaft(self.spec.geometry, self.spec.n_modes_cb)
        model = self.shaft.model
        self.journals = [n for n in cbm.interface_nodes(model) if n.startswith("journal_")]
        self.pins = [n for n in cbm.interface_nodes(model) if n.startswith("pin_")]
        if len(self.pins) != len(p.m_rec):
            raise ModalError(f"crankshaft has {len(self.pins)} throws, crank parameters {len(p.m_rec)}")
        nb = len(self.spec.bearings)
        if nb not in (0, 1, len(self.journals)):
            raise ModalError(f"{nb} bearings for {len(self.journals)} main journals: give one per "
                             "journal or a single one for all")
        self.shaft_parts = {c: self.shaft.cb.reduce(model.K_parts[c]) for c in fe.CATEGORIES}
        self.K_shaft = self.shaft.K.copy()
        if self.spec.prestress:
            self.K_shaft = self.K_shaft + self.geometric_stiffness()

    def bearing(self, j: int) -> Bearing:
        """The bearing of a main journal.

        Parameters
        ----------
        j : int
            0-based journal index.

        Returns
        -------
        Bearing
            ``spec.bearings[j]``, the single one given for all, or the default.
        """
        b = self.spec.bearings
        return Bearing() if not b else (b[0] if len(b) == 1 else b[j])

    def geometric_stiffness(self):
        """Reduced geometric stiffness of the prestress load case (module doc).

        Returns
        -------
        ndarray, shape (len(shaft.dofs), len(shaft.dofs))
            The beam geometric stiffness of the static solution's axial forces, reduced
            with the Craig–Bampton basis.

        Raises
        ------
        ModalError
            The static problem (journals held laterally, journal 1 axially, the coupling
            angle held) is singular.
        """
        s, p = self.shaft, self.spec
        i = s.index
        held = [i(f"{j}.{d}") for j in self.journals for d in ("ux", "uy")]
        held += [i("journal_1.uz"), i("coupling.rz")]
        F = np.zeros(len(s.dofs))
        n_t = len(self.pins)
        for k, pn in enumerate(self.pins):
            r, psi = s.model.radius[pn]
            f = -(p.mean_torque / n_t) / r * np.array([-math.sin(psi), math.cos(psi), 0.0])
            if k < len(p.pin_forces):
                f = f + np.asarray(p.pin_forces[k], float)
            for a, d in enumerate(("ux", "uy", "uz")):
                F[i(f"{pn}.{d}")] += f[a]
        free = np.setdiff1d(np.arange(len(s.dofs)), held)
        q = np.zeros(len(s.dofs))
        try:
            q[free] = np.linalg.solve(s.K[np.ix_(free, free)], F[free])
        except np.linalg.LinAlgError:
            raise ModalError("prestress: the static problem is singular") from None
        u = s.cb.T @ q
        return s.cb.reduce(s.model.geometric_stiffness(u))

    def train(self, case: str = "SBC", rpm: float = 1486.0) -> Train:
        """The linear train of one case at one speed (module doc: what is assembled).

        Parameters
        ----------
        case : str
            ``"CPC"``, ``"SBC"``, ``"MC"`` or ``"rigid"`` (:data:`CASES`: journal support
            rigid or film, crosshead pins ideal or with contact).
        rpm : float
            Running speed [rpm] at which the film coefficients are evaluated
            (ω = rpm·π/30 rad/s; unused for rigid journals).

        Returns
        -------
        Train
            M, K_sym, K, C and the energy parts over the train's DOFs (the held ones
            removed), SI in the DOFs' units (m, rad, Craig–Bampton modal amplitudes).

        Raises
        ------
        ModalError
            Unknown ``case``, or a bearing's film coefficients are not finite.
        """
        if case not in CASES:
            raise ModalError(f"case {case!r}: allowed {', '.join(CASES)}")
        support, contact = CASES[case]
        a = self._shaft_matrices(contact)
        self._add_drive_line(a)
        self._add_throw_masses(a, contact)
        held = self._add_journal_supports(a, support, rpm)
        return a.reduced(held, case, rpm)

    def _shaft_matrices(self, contact: bool) -> _TrainMatrices:
        """The train's DOFs (the reduced crankshaft's, the motor hub, the rotor if free,
        a crosshead per throw with pin contact) and its matrices holding the crankshaft
        alone (M, the possibly prestressed K and its energy parts; C zero)."""
        sp, s = self.spec, self.shaft
        ns = len(s.dofs)
        extra = ["hub_motor.rz"] + (["rotor.rz"] if sp.motor_inertia is not None else [])
        if contact:
            extra += [f"crosshead_{k + 1}" for k in range(len(self.pins))]
        n = ns + len(extra)
        dofs = list(s.dofs) + extra
        ix = {d: k for k, d in enumerate(dofs)}
        M = np.zeros((n, n))
        M[:ns, :ns] = s.M
        Kd = np.zeros((n, n))                   # symmetric part (undamped problem)
        Kx = np.zeros((n, n))                   # film cross-coupling (damped problem)
        C = np.zeros((n, n))
        parts = {c: np.zeros((n, n)) for c in fe.CATEGORIES}
        Kd[:ns, :ns] = self.K_shaft
        for c in fe.CATEGORIES:
            parts[c][:ns, :ns] = self.shaft_parts[c]
        return _TrainMatrices(dofs, ix, M, Kd, Kx, C, parts)

    def _add_drive_line(self, a: _TrainMatrices) -> None:
        """Coupling-side hub + flywheel disk on the coupling node, the motor hub, the
        coupling and the motor shaft (to the free rotor, or to ground for a held one)."""
        sp, p = self.spec, self.spec.crank
        M, ix = a.M, a.ix
        J = p.J_hub_crank
        m_hub = 2.0 * J / sp.hub_radius**2
        cpl = [ix[f"coupling.{d}"] for d in fe.DOF_NAMES]
        M[np.ix_(cpl, cpl)] += np.diag([m_hub, m_hub, m_hub, J / 2, J / 2, J])
        M[ix["hub_motor.rz"], ix["hub_motor.rz"]] += p.J_hub_motor
        a.spring("hub_motor.rz", "coupling.rz", p.k_coupling, "torsion", p.c_coupling)
        if sp.motor_inertia is not None:
            M[ix["rotor.rz"], ix["rotor.rz"]] += sp.motor_inertia
            a.spring("rotor.rz", "hub_motor.rz", p.k_motor_shaft, "torsion", p.c_motor_shaft)
        else:
            a.spring("hub_motor.rz", None, p.k_motor_shaft, "torsion", p.c_motor_shaft)

    def _add_throw_masses(self, a: _TrainMatrices, contact: bool) -> None:
        """Conrod rotating masses and throw drag at the pins; the reciprocating masses
        by their mean torsional effect (ideal pins) or as crosshead DOFs on the
        linearised pin-contact springs (``contact``)."""
        sp, p, s = self.spec, self.spec.crank, self.shaft
        M, Kd, C, parts, ix = a.M, a.Kd, a.C, a.parts, a.ix
        n = len(a.dofs)
        xp2 = mean_xp2(p)
        for k, pn in enumerate(self.pins):
            r, psi = s.model.radius[pn]
            et = np.array([-math.sin(psi), math.cos(psi)])
            ii = [ix[f"{pn}.ux"], ix[f"{pn}.uy"]]
            M[np.ix_(ii, ii)] += p.m_rot[k] * np.eye(2)
            C[np.ix_(ii, ii)] += p.c_abs[k] / r**2 * np.outer(et, et)
            if contact:
                k_pin = (sp.pin or PinContact.from_crank(p, k)).stiffness()
                g = np.zeros(n)
                g[ii] = -math.sqrt(xp2) / r * et
                g[ix[f"crosshead_{k + 1}"]] = 1.0
                M[ix[f"crosshead_{k + 1}"], ix[f"crosshead_{k + 1}"]] += p.m_rec[k]
                Kd[:] += k_pin * np.outer(g, g)
                parts["torsion"][:] += k_pin * np.outer(g, g)
            else:
                M[np.ix_(ii, ii)] += p.m_rec[k] * xp2 / r**2 * np.outer(et, et)

    def _add_journal_supports(self, a: _TrainMatrices, support: str, rpm: float) -> list[int]:
        """The supports: journal 1 held axially; the journals held in x, y (``support``
        "rigid") or on their films' K, C at ``rpm`` (direct stiffness terms in the
        symmetric part, cross-coupling apart). Returns the held DOF indices."""
        sp = self.spec
        Kd, Kx, C, parts, ix = a.Kd, a.Kx, a.C, a.parts, a.ix
        held = [ix["journal_1.uz"]]
        omega = rpm * math.pi / 30.0
        for j, jn in enumerate(self.journals):
            jj = [ix[f"{jn}.ux"], ix[f"{jn}.uy"]]
            if support == "rigid":
                held += jj
                continue
            b = self.bearing(j)
            Kb, Cb = sp.coefficients(b.W_static, b.L, b.D, b.c, b.mu, omega)
            Kb, Cb = np.asarray(Kb, float), np.asarray(Cb, float)
            if not (np.all(np.isfinite(Kb)) and np.all(np.isfinite(Cb))):
                raise ModalError(f"bearing {j + 1}: non-finite film coefficients at {rpm:g} rpm")
            D = np.diag(np.diag(Kb))
            Kd[np.ix_(jj, jj)] += D
            parts["bending"][np.ix_(jj, jj)] += D
            Kx[np.ix_(jj, jj)] += Kb - D
            C[np.ix_(jj, jj)] += Cb
        return held


@dataclass
class _TrainMatrices:
    """The train's matrices while :meth:`TrainBuilder.train` assembles them, over
    ``dofs`` (``ix``: DOF name → index): M, the symmetric stiffness ``Kd`` (undamped
    problem), the film cross-coupling ``Kx`` (damped problem), C and the energy parts."""
    dofs: list
    ix: dict
    M: np.ndarray
    Kd: np.ndarray
    Kx: np.ndarray
    C: np.ndarray
    parts: dict

    def spring(self, a, b, k, cat, damp=0.0):
        """Spring ``k`` (energy category ``cat``) and damper ``damp`` between DOF a and
        DOF b (None: ground)."""
        v = np.zeros(len(self.dofs))
        v[self.ix[a]] = 1.0
        if b is not None:
            v[self.ix[b]] = -1.0
        self.Kd[:] += k * np.outer(v, v)
        self.parts[cat][:] += k * np.outer(v, v)
        self.C[:] += damp * np.outer(v, v)

    def reduced(self, held: list[int], case: str, rpm: float) -> Train:
        """The :class:`Train` without the ``held`` DOFs (K = Kd + Kx)."""
        keep = np.setdiff1d(np.arange(len(self.dofs)), held)
        sub = np.ix_(keep, keep)
        return Train(self.M[sub], self.Kd[sub], (self.Kd + self.Kx)[sub], self.C[sub],
                     {c: v[sub] for c, v in self.parts.items()}, [self.dofs[k] for k in keep], case, rpm)


# ---- eigen-solutions -------------------------------------------------------------------------
def _fractions(parts, phi):
    e = {c: max(0.0, float(np.real(np.conj(phi) @ A @ phi))) for c, A in parts.items()}
    tot = sum(e.values())
    return {c: (v / tot if tot > 0 else 0.0) for c, v in e.items()}


def _check(A, what):
    if not np.all(np.isfinite(A)):
        raise ModalError(f"{what}: non-finite entries")


def undamped_modes(train: Train, n: int = 10, include_rigid: bool = False):
    """The lowest modes of K_sym φ = ω² M φ (module doc: undamped analysis).

    Parameters
    ----------
    train : Train
        The linear train.
    n : int
        Modes wanted (of the lowest n + 8 eigenpairs).
    include_rigid : bool
        Keep the rigid-body modes (below :data:`RIGID_HZ`); False skips them.

    Returns
    -------
    list of Mode
        n modes, ascending in frequency [Hz], labelled; ``zeta`` None.

    Raises
    ------
    ModalError
        Non-finite M or K_sym, M not positive definite, the eigensolver failed, a
        negative eigenvalue, or fewer than n modes found.
    """
    _check(train.M, "mass matrix")
    _check(train.K_sym, "stiffness matrix")
    try:
        sl.cholesky(train.M)
    except np.linalg.LinAlgError:
        raise ModalError("mass matrix is not positive definite (a DOF without mass)") from None
    m = train.M.shape[0]
    try:
        w2, V = sl.eigh(train.K_sym, train.M, subset_by_index=[0, min(m, n + 8) - 1])
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ModalError(f"undamped eigenproblem failed: {exc}") from None
    scale = max(1.0, float(np.max(np.abs(w2))))
    if np.any(w2 < -1e-6 * scale):
        raise ModalError(f"undamped eigenproblem: negative eigenvalue {w2.min():.3g} (unstable prestress "
                         "or an indefinite stiffness)")
    out = []
    for k in range(len(w2)):
        f = math.sqrt(max(w2[k], 0.0)) / (2 * math.pi)
        fr = _fractions(train.parts, V[:, k])
        lab = "rigid-body" if f < RIGID_HZ else label_from_fractions(fr)
        if lab == "rigid-body" and not include_rigid:
            continue
        out.append(Mode(f, lab, fr))
        if len(out) == n:
            break
    if len(out) < n:
        raise ModalError(f"only {len(out)} modes found, {n} requested")
    return out


def damped_modes(train: Train, n: int = 10):
    """Complex modes of M q̈ + C q̇ + K q = 0 (full film K, C); lowest n oscillatory ones.

    Parameters
    ----------
    train : Train
        The linear train.
    n : int
        Modes wanted: eigenvalues with Im λ > 2π·:data:`RIGID_HZ`, by ascending |λ|.

    Returns
    -------
    list of Mode
        n modes: ``f_hz`` = |λ|/2π [Hz], ``zeta`` = −Re λ/|λ| [-], ``f_damped_hz`` =
        Im λ/2π [Hz], the label from the mode's strain-energy fractions.

    Raises
    ------
    ModalError
        Non-finite M, K or C, a singular M, the eigensolver failed, or fewer than n
        oscillatory modes.
    """
    M, K, C = train.M, train.K, train.C
    for A, w in ((M, "mass"), (K, "stiffness"), (C, "damping")):
        _check(A, f"{w} matrix")
    m = M.shape[0]
    try:
        Minv = np.linalg.inv(M)
    except np.linalg.LinAlgError:
        raise ModalError("mass matrix is singular") from None
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-Minv @ K, -Minv @ C]])
    try:
        lam, V = np.linalg.eig(A)
    except np.linalg.LinAlgError as exc:
        raise ModalError(f"damped eigenproblem did not converge: {exc}") from None
    sel = np.flatnonzero(lam.imag > 2 * math.pi * RIGID_HZ)
    sel = sel[np.argsort(np.abs(lam[sel]))]
    out = []
    for k in sel[:n]:
        phi = V[:m, k]
        fr = _fractions(train.parts, phi)
        out.append(Mode(abs(lam[k]) / (2 * math.pi), label_from_fractions(fr), fr,
                        zeta=float(-lam[k].real / abs(lam[k])), f_damped_hz=float(lam[k].imag / (2 * math.pi))))
    if len(out) < n:
        raise ModalError(f"only {len(out)} oscillatory damped modes found, {n} requested")
    return out


def analyse(case="SBC", rpm=1486.0, n=10, spec: TrainSpec | None = None, builder: TrainBuilder | None = None,
            damped=True):
    """Undamped (and damped) modes of one case at one speed → (undamped, damped or None).

    Parameters
    ----------
    case : str
        ``"CPC"``, ``"SBC"``, ``"MC"`` or ``"rigid"`` (:data:`CASES`).
    rpm : float
        Running speed [rpm].
    n : int
        Modes wanted of each analysis.
    spec : TrainSpec, optional
        What to build when no ``builder`` is given (None: ``TrainSpec()``).
    builder : TrainBuilder, optional
        A builder to reuse (its reduced crankshaft); ``spec`` is then ignored.
    damped : bool
        Also compute the damped modes.

    Returns
    -------
    undamped : list of Mode
        :func:`undamped_modes` (rigid-body modes skipped).
    damped : list of Mode or None
        :func:`damped_modes`, or None when ``damped`` is False.

    Raises
    ------
    ModalError
        From building the train or either eigenproblem.
    """
    b = builder or TrainBuilder(spec)
    tr = b.train(case, rpm)
    return undamped_modes(tr, n), (damped_modes(tr, n) if damped else None)


def campbell_sweep(rpms, case="SBC", n=10, spec: TrainSpec | None = None, builder: TrainBuilder | None = None):
    """Undamped natural frequencies (Hz) at each speed: array (len(rpms), n), modes sorted
    by frequency at each speed (no mode tracking across veerings), plus the labels.

    Parameters
    ----------
    rpms : sequence of float
        Speeds [rpm].
    case : str
        ``"CPC"``, ``"SBC"``, ``"MC"`` or ``"rigid"`` (:data:`CASES`).
    n : int
        Modes per speed.
    spec : TrainSpec, optional
        What to build when no ``builder`` is given (None: ``TrainSpec()``).
    builder : TrainBuilder, optional
        A builder to reuse; ``spec`` is then ignored.

    Returns
    -------
    F : ndarray, shape (len(rpms), n)
        Undamped natural frequencies [Hz].
    labels : list of list of str
        The mode labels at each speed.

    Raises
    ------
    ModalError
        From building a train or its eigenproblem.
    """
    b = builder or TrainBuilder(spec)
    F = np.zeros((len(rpms), n))
    labels = []
    for k, r in enumerate(rpms):
        ms = undamped_modes(b.train(case, float(r)), n)
        F[k] = [m.f_hz for m in ms]
        labels.append([m.label for m in ms])
    return F, labels


def spec_from_system(system) -> tuple[TrainSpec, float]:
    """TrainSpec and running speed (rpm) from a :class:`cosimshaft.cosim.system.System`:
    the CrankTrain component's parameters (scalars and ``name_i`` arrays), the
    OilFilmBearing components' L, D, c, mu, W_static (in component order) and their
    coefficient source (``method`` fd → the finite-bearing tables, short → closed form),
    the motor's mode (``prescribed`` → rotor held) and J_rotor / rpm_set.

    Parameters
    ----------
    system : System
        The scenario; the first MotorDrive component (if any) gives the motor data,
        otherwise the :class:`~cosimshaft.physics.motor.MotorParams` defaults.

    Returns
    -------
    spec : TrainSpec
        Geometry: the default crankshaft with the crank radius ``r`` and the crank
        phases of the parameters. With any bearing of ``method`` fd (the default) the
        coefficient source is :func:`fd_table_coefficients` of
        :func:`bearing_tables.get_tables` (built on first use) for all bearings.
    rpm : float
        Running speed [rpm] (the motor's ``rpm_set``).

    Raises
    ------
    ModalError
        Not exactly one CrankTrain component, crank parameters that fail their check,
        or a number of bearings other than 0, 1 or one per journal that are not all
        equal.
    """
    from .motor import MotorParams

    comps = list(system.components.values())
    crank = [c for c in comps if c.fmu == "CrankTrain"]
    if len(crank) != 1:
        raise ModalError(f"scenario has {len(crank)} CrankTrain components; need exactly one")
    d = CrankTrainParams()
    kw = {}
    pars = crank[0].parameters
    for f, v in d.as_dict().items():
        if isinstance(v, tuple):
            vals = list(v)
            for i in range(len(vals)):
                if f"{f}_{i + 1}" in pars:
                    x = pars[f"{f}_{i + 1}"]
                    vals[i] = str(x) if isinstance(v[i], str) else float(x)
            kw[f] = tuple(vals)
        elif f in pars:
            kw[f] = pars[f] if isinstance(v, str) else float(pars[f])
    crankp = replace(d, **kw)
    bad = crankp.check()
    if bad:
        raise ModalError(f"crank parameters: {bad[0][0]} {bad[0][1]}")
    geom = fe.CrankshaftGeometry.default().with_(r=crankp.r)
    phases = crankp.crank_phase_deg
    geom = geom.with_(throws=tuple(replace(t, angle_deg=a) for t, a in zip(geom.throws, phases)))
    bearings = []
    for c in comps:
        if c.fmu == "OilFilmBearing":
            bp = Bearing()
            bearings.append(replace(bp, **{k: float(c.parameters[k]) for k in ("L", "D", "c", "mu", "W_static")
                                             if k in c.parameters}))
    if len(bearings) not in (0, 1, len(geom.journals)) and len(set(bearings)) != 1:
        raise ModalError(f"{len(bearings)} different bearings for {len(geom.journals)} main journals")
    if len(bearings) not in (0, 1, len(geom.journals)):
        bearings = bearings[:1]
    motor = [c for c in comps if c.fmu == "MotorDrive"]
    mp = MotorParams()
    mpar = motor[0].parameters if motor else {}
    rpm = float(mpar.get("rpm_set", mp.rpm_set))
    mode = str(mpar.get("mode", mp.mode))
    J_rotor = None if mode == "prescribed" else float(mpar.get("J_rotor", mp.J_rotor))
    spec = TrainSpec(crank=crankp, geometry=geom, motor_inertia=J_rotor, bearings=tuple(bearings))
    methods = {str(c.parameters.get("method", "fd")) for c in comps if c.fmu == "OilFilmBearing"}
    if "fd" in methods:
        # the film coefficients the scenario's bearing FMUs use: the finite-bearing tables
        from . import bearing_tables
        spec = replace(spec, coefficients=fd_table_coefficients(bearing_tables.get_tables()))
    return spec, rpm


def default_case(system) -> str:
    """From the CrankTrain parameters: film journals → SBC (ideal pins) or MC (any pin
    clearance_i > 0); rigid journals → rigid (ideal pins) or CPC (pin clearance).

    Parameters
    ----------
    system : System
        The scenario (its first CrankTrain component's ``journal_support`` and
        ``clearance_i`` parameters; without one, the defaults: film, no clearance).

    Returns
    -------
    str
        ``"SBC"``, ``"MC"``, ``"rigid"`` or ``"CPC"``.
    """
    crank = [c for c in system.components.values() if c.fmu == "CrankTrain"]
    pars = crank[0].parameters if crank else {}
    film = str(pars.get("journal_support", "film")) == "film"
    clear = any(float(v) > 0 for k, v in pars.items() if k.startswith("clearance_"))
    return ("MC" if clear else "SBC") if film else ("CPC" if clear else "rigid")
