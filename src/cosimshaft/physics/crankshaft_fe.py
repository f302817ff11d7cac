r"""Crankshaft finite elements: 3-D Timoshenko beams, consistent mass and stiffness.

Frame: the bearing frame of the project (x horizontal along the cylinder axes, y
vertical up) with the shaft axis z = x × y; z = 0 at the coupling end, positive
towards the free end. Throw k's crank pin sits at angle ψ_k (its crank phase) from +x,
in the direction of rotation. SI units.

Element (two nodes, 6 DOFs each: ux uy uz rx ry rz in global axes). In element axes
(x' along the beam, y', z' principal axes of the section):

* axial    EA/L [1 −1; −1 1],          mass ρAL/6 [2 1; 1 2]
* torsion  GJ_t/L [1 −1; −1 1],        mass ρI_pL/6 [2 1; 1 2]
  (J_t the torsion constant, I_p = I_y' + I_z' the polar moment of area)
* bending in x'–y' (v, θz') and in x'–z' (w, θy' = −w') with the Timoshenko shear
  parameter Φ = 12EI/(κGAL²): stiffness EI/((1+Φ)L³)·[12, 6L, −12, 6L; 6L, (4+Φ)L², …],
  consistent translational and rotary-inertia mass of Friswell, Penny, Garvey & Lees,
  *Dynamics of Rotating Machines* (CUP 2010) §5.4.1 (eqs. 5.36–5.38); κ: Cowper's
  shear coefficients (solid/hollow circle 6(1+ν)(1+m²)²/((7+6ν)(1+m²)²+(20+12ν)m²),
  rectangle 10(1+ν)/(12+11ν)).
* geometric stiffness of an axial force N (tension > 0), for the optional prestress:
  N/(30L)·[36, 3L, −36, 3L; 3L, 4L², −3L, −L²; …] in both bending planes and
  N·I_p/(A·L)·[1 −1; −1 1] in torsion (Wagner term).

Crankshaft model built from a :class:`CrankshaftGeometry` (journals and throws at given
axial positions, the coupling-end stub):

* the shaft axis carries the stub, the main journals, and the half-web thickness from
  each journal face to the web mid-plane (journal section; gaps between a journal and a
  web are filled with the journal section); inside a throw the axis is open;
* each web is a radial beam from the axis node at its mid-plane to the pin node at the
  same plane, rectangular section (width b tangential, thickness t axial);
* each crank pin is a beam between the two web mid-planes at radius r;
* lumped masses where a beam is wrong: the web tip beyond the pin (on the pin-end
  node), the web heel on the counterweight side and the counterweight (on the axis
  node of the web mid-plane), each a rigid body with its own inertia at an offset.

Known simplifications: the short, deep webs are beams (a 3-D solid model is stiffer in
web bending); the material of the journal and pin inside the web thickness is counted
twice (journal/pin beams run to the web mid-plane) — a few per cent of the throw mass.

Interface nodes (named, for Craig–Bampton and for the train): ``coupling`` (z = 0,
coupling hub seat), ``journal_j`` (journal centres), ``pin_k`` (crank-pin centres).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")


class GeometryError(ValueError):
    """Inconsistent crankshaft geometry; the message names the element."""


# ---- material and sections -----------------------------------------------------------
@dataclass(frozen=True)
class Material:
    E: float = 210e9      # Pa, forged steel
    nu: float = 0.30
    rho: float = 7850.0   # kg/m³

    @property
    def G(self) -> float:
        return self.E / (2.0 * (1.0 + self.nu))


@dataclass(frozen=True)
class CircularSection:
    d: float
    d_inner: float = 0.0

    def props(self, nu):
        ro, ri = 0.5 * self.d, 0.5 * self.d_inner
        A = math.pi * (ro**2 - ri**2)
        I = math.pi * (ro**4 - ri**4) / 4.0
        m = ri / ro
        kappa = 6 * (1 + nu) * (1 + m * m) ** 2 / ((7 + 6 * nu) * (1 + m * m) ** 2 + (20 + 12 * nu) * m * m)
        return dict(A=A, Iy=I, Iz=I, J=2 * I, Ip=2 * I, kappa=kappa)


@dataclass(frozen=True)
class RectSection:
    """Rectangle b (along the element's y' axis) × h (along z')."""
    b: float
    h: float

    def props(self, nu):
        b, h = self.b, self.h
        a, c = max(b, h), min(b, h)
        J = a * c**3 * (1.0 / 3.0 - 0.21 * (c / a) * (1.0 - c**4 / (12.0 * a**4)))   # Roark
        return dict(A=b * h, Iy=b * h**3 / 12.0, Iz=h * b**3 / 12.0, J=J,
                    Ip=b * h * (b * b + h * h) / 12.0, kappa=10 * (1 + nu) / (12 + 11 * nu))


# ---- element matrices ------------------------------------------------------------------
def _bending_std(L, EI, rhoA, rhoI, phi):
    """Timoshenko bending (v, θ, v, θ) with θ = dv/dx: K, M (Friswell et al. §5.4.1)."""
    K = EI / ((1 + phi) * L**3) * np.array([
        [12, 6 * L, -12, 6 * L],
        [6 * L, (4 + phi) * L * L, -6 * L, (2 - phi) * L * L],
        [-12, -6 * L, 12, -6 * L],
        [6 * L, (2 - phi) * L * L, -6 * L, (4 + phi) * L * L]])
    p2 = phi * phi
    m1 = 312 + 588 * phi + 280 * p2
    m2 = (44 + 77 * phi + 35 * p2) * L
    m3 = 108 + 252 * phi + 140 * p2
    m4 = -(26 + 63 * phi + 35 * p2) * L
    m5 = (8 + 14 * phi + 7 * p2) * L * L
    m6 = -(6 + 14 * phi + 7 * p2) * L * L
    Mt = rhoA * L / (840 * (1 + phi) ** 2) * np.array([
        [m1, m2, m3, m4], [m2, m5, -m4, m6], [m3, -m4, m1, -m2], [m4, m6, -m2, m5]])
    m7 = 36.0
    m8 = (3 - 15 * phi) * L
    m9 = (4 + 5 * phi + 10 * p2) * L * L
    m10 = (-1 - 5 * phi + 5 * p2) * L * L
    Mr = rhoI / (30 * (1 + phi) ** 2 * L) * np.array([
        [m7, m8, -m7, m8], [m8, m9, -m8, m10], [-m7, -m8, m7, -m8], [m8, m10, -m8, m9]])
    return K, Mt + Mr


def _geometric_std(L, N):
    return N / (30.0 * L) * np.array([
        [36, 3 * L, -36, 3 * L], [3 * L, 4 * L * L, -3 * L, -L * L],
        [-36, -3 * L, 36, -3 * L], [3 * L, -L * L, -3 * L, 4 * L * L]])


_AX, _TO = [0, 6], [3, 9]
_BXY = [1, 5, 7, 11]                  # v, θz'
_BXZ = [2, 4, 8, 10]                  # w, θy'   (θy' = −w')
_SXZ = np.diag([1.0, -1.0, 1.0, -1.0])


def beam_local(L, section, mat: Material):
    """Local 12×12 stiffness parts and mass of a Timoshenko beam of length L.

    Returns (parts, M) with parts = {"axial", "torsion", "bend_xy", "bend_xz"} (each 12×12;
    their sum is the element stiffness)."""
    p = section.props(mat.nu)
    E, G, rho = mat.E, mat.G, mat.rho
    parts = {k: np.zeros((12, 12)) for k in ("axial", "torsion", "bend_xy", "bend_xz")}
    M = np.zeros((12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    cons = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    parts["axial"][np.ix_(_AX, _AX)] = E * p["A"] / L * bar
    M[np.ix_(_AX, _AX)] += rho * p["A"] * L * cons
    parts["torsion"][np.ix_(_TO, _TO)] = G * p["J"] / L * bar
    M[np.ix_(_TO, _TO)] += rho * p["Ip"] * L * cons
    kGA = p["kappa"] * G * p["A"]
    Kb, Mb = _bending_std(L, E * p["Iz"], rho * p["A"], rho * p["Iz"], 12 * E * p["Iz"] / (kGA * L * L))
    parts["bend_xy"][np.ix_(_BXY, _BXY)] = Kb
    M[np.ix_(_BXY, _BXY)] += Mb
    Kb, Mb = _bending_std(L, E * p["Iy"], rho * p["A"], rho * p["Iy"], 12 * E * p["Iy"] / (kGA * L * L))
    parts["bend_xz"][np.ix_(_BXZ, _BXZ)] = _SXZ @ Kb @ _SXZ
    M[np.ix_(_BXZ, _BXZ)] += _SXZ @ Mb @ _SXZ
    return parts, M


def beam_geometric_local(L, section, mat: Material, N):
    """Local 12×12 geometric stiffness for the axial force N (tension > 0)."""
    p = section.props(mat.nu)
    Kg = np.zeros((12, 12))
    g = _geometric_std(L, N)
    Kg[np.ix_(_BXY, _BXY)] = g
    Kg[np.ix_(_BXZ, _BXZ)] = _SXZ @ g @ _SXZ
    Kg[np.ix_(_TO, _TO)] = N * p["Ip"] / (p["A"] * L) * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return Kg


def rotation(x1, x2, v_ref):
    """3×3 matrix whose rows are the element axes (x' along x1→x2, y' ⊥ x' towards v_ref)."""
    ex = np.asarray(x2, float) - np.asarray(x1, float)
    L = float(np.linalg.norm(ex))
    ex = ex / L
    v = np.asarray(v_ref, float)
    ey = v - ex * (v @ ex)
    n = np.linalg.norm(ey)
    if n < 1e-9:
        raise GeometryError("element orientation vector is parallel to the element axis")
    ey /= n
    return np.vstack([ex, ey, np.cross(ex, ey)]), L


# ---- model containers ---------------------------------------------------------------------
@dataclass
class Element:
    name: str
    n1: int
    n2: int
    section: object
    v_ref: tuple
    role: str = "axis"     # axis | pin | web: how its strain energy is labelled (modal)


@dataclass
class PointMass:
    """Rigid body lumped on a node: mass (scalar or 3×3 translational matrix), inertia
    (3×3 about its centre of gravity, global axes) at an offset from the node."""
    name: str
    node: int
    mass: object
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    offset: tuple = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        m = np.asarray(self.mass, float)
        Mt = m * np.eye(3) if m.ndim == 0 else m
        d = np.asarray(self.offset, float)
        dx = np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]])
        T = np.hstack([np.eye(3), -dx])            # u_cg = u + θ × d
        out = T.T @ Mt @ T
        out[3:, 3:] += np.asarray(self.inertia, float)
        return out


@dataclass
class FEModel:
    """Assembled model: x (n×3 node coordinates), M, K (6n×6n, global DOF order
    node·6 + (ux, uy, uz, rx, ry, rz)), the strain-energy parts of K by label
    category (torsion, bending, axial; they sum to K), named interface nodes."""
    x: np.ndarray
    elements: list
    masses: list
    material: Material
    M: np.ndarray
    K: np.ndarray
    K_parts: dict
    nodes: dict            # name → node index
    radius: dict = field(default_factory=dict)    # pin_k → (crank radius, ψ_k)

    @property
    def ndof(self):
        return self.M.shape[0]

    def dof(self, node, name):
        n = self.nodes[node] if isinstance(node, str) else node
        return 6 * n + DOF_NAMES.index(name)

    def mass_total(self):
        """Total mass (kg) from the mass matrix (rigid translation in x)."""
        u = np.zeros(self.ndof)
        u[0::6] = 1.0
        return float(u @ self.M @ u)

    def inertia_about_axis(self):
        """Polar inertia about the shaft axis (kg·m²) from the mass matrix."""
        u = rigid_rotation_z(self.x)
        return float(u @ self.M @ u)

    def geometric_stiffness(self, u):
        """Global geometric stiffness for the static displacement u (axial forces of
        every element from u; torsional moments are not included)."""
        Kg = np.zeros_like(self.K)
        for e in self.elements:
            R, L = rotation(self.x[e.n1], self.x[e.n2], e.v_ref)
            idx = np.r_[6 * e.n1:6 * e.n1 + 6, 6 * e.n2:6 * e.n2 + 6]
            ul = _T12(R) @ u[idx]
            p = e.section.props(self.material.nu)
            N = self.material.E * p["A"] / L * (ul[6] - ul[0])
            T = _T12(R)
            Kg[np.ix_(idx, idx)] += T.T @ beam_geometric_local(L, e.section, self.material, N) @ T
        return Kg


def rigid_rotation_z(x):
    """Displacement field of a unit rigid rotation about the z axis."""
    u = np.zeros(6 * len(x))
    u[0::6] = -x[:, 1]
    u[1::6] = x[:, 0]
    u[5::6] = 1.0
    return u


def _T12(R):
    T = np.zeros((12, 12))
    for i in range(4):
        T[3 * i:3 * i + 3, 3 * i:3 * i + 3] = R
    return T


#: which local stiffness part goes to which label category, per element role. Shaft
#: torsion bends the webs in their own plane (bend_xy of a web); everything else a web
#: does (stretch, twist, out-of-plane bending) belongs to shaft bending.
ROLE_CATEGORIES = {
    "axis": {"axial": "axial", "torsion": "torsion", "bend_xy": "bending", "bend_xz": "bending"},
    "pin": {"axial": "axial", "torsion": "torsion", "bend_xy": "bending", "bend_xz": "bending"},
    "web": {"axial": "bending", "torsion": "bending", "bend_xy": "torsion", "bend_xz": "bending"},
}
CATEGORIES = ("torsion", "bending", "axial")


def assemble(x, elements, masses, material: Material, nodes: dict, radius: dict | None = None) -> FEModel:
    x = np.asarray(x, float)
    n = 6 * len(x)
    M = np.zeros((n, n))
    parts = {c: np.zeros((n, n)) for c in CATEGORIES}
    for e in elements:
        R, L = rotation(x[e.n1], x[e.n2], e.v_ref)
        if not L > 0:
            raise GeometryError(f"element {e.name}: zero length")
        lp, Ml = beam_local(L, e.section, material)
        T = _T12(R)
        idx = np.r_[6 * e.n1:6 * e.n1 + 6, 6 * e.n2:6 * e.n2 + 6]
        ix = np.ix_(idx, idx)
        M[ix] += T.T @ Ml @ T
        for part, Kl in lp.items():
            parts[ROLE_CATEGORIES[e.role][part]][ix] += T.T @ Kl @ T
    for pm in masses:
        s = slice(6 * pm.node, 6 * pm.node + 6)
        M[s, s] += pm.matrix()
    K = sum(parts.values())
    return FEModel(x, list(elements), list(masses), material, M, K, parts, dict(nodes), dict(radius or {}))


# ---- geometry description -----------------------------------------------------------------
@dataclass(frozen=True)
class Journal:
    z: float              # m, centre
    length: float         # m
    d: float              # m


@dataclass(frozen=True)
class Throw:
    z: float                      # m, centre (mid-way between the webs)
    angle_deg: float              # crank phase ψ from +x in the direction of rotation
    pin_d: float = 0.095          # m
    pin_length: float = 0.090     # m, between the web faces
    web_thickness: float = 0.040  # m, axial
    web_width: float = 0.170      # m, tangential
    web_tip: float = 0.107        # m, radius of the web edge beyond the pin
    web_heel: float = 0.060       # m, radius of the web edge on the counterweight side
    cw_mass: float = 4.0          # kg, counterweight per web
    cw_radius: float = 0.100      # m, counterweight centre of gravity from the axis
    cw_width: float = 0.200       # m, tangential extent of a counterweight (its inertia)
    cw_depth: float = 0.050       # m, radial extent of a counterweight (its inertia)


@dataclass(frozen=True)
class CrankshaftGeometry:
    """Default: the reconstructed 4-throw machine (README "Default machine").

    Paper values: stroke 88.9 mm (r = 44.45 mm), main journal D 89 mm with bearing length
    48.2 mm (journal 60 mm long: bearing plus fillets). Everything else assumed for a
    1500-rpm separable compressor of this size: pin 95 mm × 90 mm (conrod big end),
    webs 40 mm × 170 mm, counterweights 2 × 4 kg per throw at 100 mm (balancing pin,
    web tip and the 10 kg rotating conrod mass), coupling-end stub 80 mm × 150 mm,
    5 main journals (one each side of every throw) at a 230 mm pitch."""
    journals: tuple = ()
    throws: tuple = ()
    r: float = 0.04445            # m, crank radius (stroke / 2)
    stub_length: float = 0.150    # m, coupling-end stub from the coupling node to journal 1
    stub_d: float = 0.080         # m
    h_max: float = 0.015          # m, largest element length along the axis and the pins
    material: Material = Material()

    @classmethod
    def default(cls) -> "CrankshaftGeometry":
        Lj, D, pitch = 0.060, 0.089, 0.230
        z1 = 0.150 + 0.5 * Lj
        journals = tuple(Journal(z1 + i * pitch, Lj, D) for i in range(5))
        throws = tuple(Throw(z1 + (i + 0.5) * pitch, a) for i, a in enumerate((0.0, 180.0, 90.0, 270.0)))
        return cls(journals=journals, throws=throws)

    def with_(self, **kw) -> "CrankshaftGeometry":
        return replace(self, **kw)

    # ---- checks ----------------------------------------------------------------------
    def check(self) -> None:
        """Raise :class:`GeometryError` naming the element of the first inconsistency."""
        if not self.journals:
            raise GeometryError("crankshaft: no main journals")
        for name in ("r", "stub_length", "stub_d", "h_max"):
            if not getattr(self, name) > 0:
                raise GeometryError(f"crankshaft {name} = {getattr(self, name)!r} m: must be > 0")
        for j, jr in enumerate(self.journals, 1):
            for name in ("length", "d"):
                if not getattr(jr, name) > 0:
                    raise GeometryError(f"journal {j}: {name} = {getattr(jr, name)!r} m: must be > 0")
        for k, t in enumerate(self.throws, 1):
            for name in ("pin_d", "pin_length", "web_thickness", "web_width", "web_tip", "web_heel",
                         "cw_radius", "cw_width", "cw_depth"):
                if not getattr(t, name) > 0:
                    raise GeometryError(f"throw {k}: {name} = {getattr(t, name)!r} m: must be > 0")
            if t.cw_mass < 0:
                raise GeometryError(f"throw {k}: cw_mass = {t.cw_mass!r} kg: must be >= 0")
            if self.r + 0.5 * t.pin_d > t.web_tip:
                raise GeometryError(
                    f"throw {k} pin: runs off the webs (crank radius + pin radius = "
                    f"{1e3 * (self.r + 0.5 * t.pin_d):.1f} mm > web tip radius {1e3 * t.web_tip:.1f} mm)")
            if t.pin_d > t.web_width:
                raise GeometryError(f"throw {k} pin: diameter {1e3 * t.pin_d:.1f} mm is wider than the webs "
                                    f"({1e3 * t.web_width:.1f} mm): pin off the webs")
        # axial extents must not overlap
        spans = []
        for j, jr in enumerate(self.journals, 1):
            spans.append((jr.z - 0.5 * jr.length, jr.z + 0.5 * jr.length, f"journal {j}"))
        for k, t in enumerate(self.throws, 1):
            half = 0.5 * t.pin_length + t.web_thickness
            spans.append((t.z - half, t.z + half, f"throw {k} (webs and pin)"))
        spans.sort()
        if spans[0][2] != "journal 1":
            raise GeometryError(f"{spans[0][2]}: must come after journal 1 (the coupling-end stub "
                                "joins journal 1)")
        for a, b in zip(spans, spans[1:]):
            if b[0] < a[1] - 1e-12:
                raise GeometryError(f"{b[2]} [{1e3 * b[0]:.1f}, {1e3 * b[1]:.1f}] mm overlaps "
                                    f"{a[2]} [{1e3 * a[0]:.1f}, {1e3 * a[1]:.1f}] mm")
        for k, t in enumerate(self.throws, 1):
            for j, jr in enumerate(self.journals, 1):
                if abs(jr.z - t.z) < 0.5 * t.pin_length + t.web_thickness + 0.5 * jr.length + 1e-3 \
                        and jr.d > t.web_width:
                    raise GeometryError(f"throw {k} webs: narrower ({1e3 * t.web_width:.1f} mm) than the "
                                        f"adjacent journal {j} ({1e3 * jr.d:.1f} mm)")

    # ---- model --------------------------------------------------------------------------
    def build(self) -> FEModel:
        """Nodes, elements and lumped masses → assembled :class:`FEModel`."""
        self.check()
        b = _ShaftBuilder(self)
        items = sorted([(j.z, "J", i) for i, j in enumerate(self.journals)]
                       + [(t.z, "T", i) for i, t in enumerate(self.throws)])
        j1 = self.journals[0]
        z = j1.z - 0.5 * j1.length - self.stub_length
        cur = b.node((0.0, 0.0, z))
        b.names["coupling"] = cur
        cur = b.axis_run(cur, z, z + self.stub_length, CircularSection(self.stub_d), "stub")
        z += self.stub_length
        last_sec = CircularSection(j1.d)
        for _, kind, i in items:
            if kind == "J":
                cur, z, last_sec = b.journal(i, cur, z)
            else:
                cur, z = b.throw(i, cur, z, last_sec)
        return b.model()


_EX = (1.0, 0.0, 0.0)     # orientation vector (v_ref) of the axis and pin elements


class _ShaftBuilder:
    """The nodes, elements, lumped masses and named nodes of the model of a
    :class:`CrankshaftGeometry`, added in the order :meth:`CrankshaftGeometry.build`
    walks the shaft from the coupling end."""

    def __init__(self, geometry: CrankshaftGeometry):
        self.g = geometry
        self.xs: list[np.ndarray] = []
        self.elements: list[Element] = []
        self.masses: list[PointMass] = []
        self.names: dict[str, int] = {}
        self.radius: dict[str, tuple[float, float]] = {}

    def node(self, p) -> int:
        self.xs.append(np.asarray(p, float))
        return len(self.xs) - 1

    def axis_run(self, n_from, z_from, z_to, section, name, mid_name=None) -> int:
        """Axis elements from node n_from (at z_from) to z_to; returns the end node."""
        L = z_to - z_from
        if L <= 1e-12:
            return n_from
        n_el = max(1, math.ceil(L / self.g.h_max - 1e-9))
        if mid_name is not None and n_el % 2:
            n_el += 1
        prev = n_from
        for i in range(1, n_el + 1):
            cur = self.node((0.0, 0.0, z_from + L * i / n_el))
            self.elements.append(Element(f"{name}[{i}]", prev, cur, section, _EX, "axis"))
            if mid_name is not None and i == n_el // 2:
                self.names[mid_name] = cur
            prev = cur
        return prev

    def journal(self, i: int, cur: int, z: float):
        """Journal i+1 and the fillet run up to it from node ``cur`` at ``z``; returns
        (its end node, its end z, its section)."""
        jr = self.g.journals[i]
        sec = CircularSection(jr.d)
        cur = self.axis_run(cur, z, jr.z - 0.5 * jr.length, sec, f"journal {i + 1} fillet")
        cur = self.axis_run(cur, jr.z - 0.5 * jr.length, jr.z + 0.5 * jr.length, sec,
                            f"journal {i + 1}", mid_name=f"journal_{i + 1}")
        return cur, jr.z + 0.5 * jr.length, sec

    def throw(self, i: int, cur: int, z: float, last_sec):
        """Throw i+1 from node ``cur`` at ``z``: the hub run (section ``last_sec``) to web A,
        both webs with their lumped masses and the pin; returns (the axis node at web B's
        mid-plane, its z)."""
        t, k = self.g.throws[i], i + 1
        zw = (t.z - 0.5 * (t.pin_length + t.web_thickness), t.z + 0.5 * (t.pin_length + t.web_thickness))
        psi = math.radians(t.angle_deg)
        er = np.array([math.cos(psi), math.sin(psi), 0.0])
        et = np.array([-math.sin(psi), math.cos(psi), 0.0])
        cur = self.axis_run(cur, z, zw[0], last_sec, f"throw {k} web A hub")
        web_sec = RectSection(t.web_width, t.web_thickness)
        pin_ends = []
        axis_nodes = [cur, None]
        for side, zs in enumerate(zw):
            if side == 1:
                axis_nodes[1] = self.node((0.0, 0.0, zs))
            pin_ends.append(self._web(k, "AB"[side], t, axis_nodes[side], zs, er, et, web_sec))
        self._pin(k, t, pin_ends, zw, er)
        self.radius[f"pin_{k}"] = (self.g.r, psi)
        return axis_nodes[1], zw[1]

    def _web(self, k, wn, t, a, zs, er, et, web_sec) -> int:
        """Web ``wn`` (A or B) of throw k: two radial beams from axis node ``a`` at ``zs``
        to a new pin-end node (returned), and its lumped masses."""
        mid = self.node(0.5 * self.g.r * er + (0, 0, zs))
        p = self.node(self.g.r * er + (0, 0, zs))
        self.elements.append(Element(f"throw {k} web {wn}[1]", a, mid, web_sec, tuple(et), "web"))
        self.elements.append(Element(f"throw {k} web {wn}[2]", mid, p, web_sec, tuple(et), "web"))
        # lumped: web tip beyond the pin centre, heel and counterweight opposite
        rho = self.g.material.rho
        tip = t.web_tip - self.g.r
        m_tip = rho * t.web_width * t.web_thickness * tip
        self.masses.append(PointMass(f"throw {k} web {wn} tip", p, m_tip,
                                     _plate_inertia(m_tip, tip, t.web_width, t.web_thickness, er, et),
                                     tuple(0.5 * tip * er)))
        m_heel = rho * t.web_width * t.web_thickness * t.web_heel
        self.masses.append(PointMass(f"throw {k} web {wn} heel", a, m_heel,
                                     _plate_inertia(m_heel, t.web_heel, t.web_width, t.web_thickness, er, et),
                                     tuple(-0.5 * t.web_heel * er)))
        if t.cw_mass > 0:
            self.masses.append(PointMass(f"throw {k} web {wn} counterweight", a, t.cw_mass,
                                         _plate_inertia(t.cw_mass, t.cw_depth, t.cw_width,
                                                        t.web_thickness, er, et),
                                         tuple(-t.cw_radius * er)))
        return p

    def _pin(self, k, t, pin_ends, zw, er) -> None:
        """Crank pin k between the web mid-planes ``zw`` (nodes ``pin_ends``), an even
        number of elements, the centre node named ``pin_k``."""
        pin_sec = CircularSection(t.pin_d)
        n_el = max(2, math.ceil((zw[1] - zw[0]) / self.g.h_max - 1e-9))
        n_el += n_el % 2
        prev = pin_ends[0]
        for s in range(1, n_el + 1):
            nxt = pin_ends[1] if s == n_el else self.node(self.g.r * er + (0, 0, zw[0] + (zw[1] - zw[0]) * s / n_el))
            self.elements.append(Element(f"throw {k} pin[{s}]", prev, nxt, pin_sec, _EX, "pin"))
            if s == n_el // 2:
                self.names[f"pin_{k}"] = nxt
            prev = nxt

    def model(self) -> FEModel:
        return assemble(np.array(self.xs), self.elements, self.masses, self.g.material, self.names, self.radius)


def _plate_inertia(m, e, b, t, er, et):
    """Inertia (global 3×3) of a plate: radial extent e along er, width b along et,
    thickness t along z."""
    Ir = m * (b * b + t * t) / 12.0
    It = m * (e * e + t * t) / 12.0
    Iz = m * (e * e + b * b) / 12.0
    R = np.column_stack([er, et, (0.0, 0.0, 1.0)])
    return R @ np.diag([Ir, It, Iz]) @ R.T


# ---- simple shafts (tests, examples) --------------------------------------------------------
def straight_shaft(length, d, n_el, material: Material = Material(), d_inner=0.0, disks=()) -> FEModel:
    """Uniform shaft along z from 0 to length with n_el elements; ``disks`` is a list of
    (z, mass, polar inertia, diametral inertia) lumped on the nearest node."""
    if not (length > 0 and d > 0 and n_el >= 1 and 0 <= d_inner < d):
        raise GeometryError(f"shaft: length {length!r}, d {d!r}, d_inner {d_inner!r}, n_el {n_el!r} invalid")
    x = np.column_stack([np.zeros(n_el + 1), np.zeros(n_el + 1), np.linspace(0, length, n_el + 1)])
    sec = CircularSection(d, d_inner)
    els = [Element(f"shaft[{i + 1}]", i, i + 1, sec, (1.0, 0.0, 0.0)) for i in range(n_el)]
    masses = []
    for i, (zd, m, Jp, Jd) in enumerate(disks):
        nd = int(np.argmin(np.abs(x[:, 2] - zd)))
        masses.append(PointMass(f"disk {i + 1}", nd, m, np.diag([Jd, Jd, Jp])))
    return assemble(x, els, masses, material, {"end_0": 0, "end_1": n_el})
