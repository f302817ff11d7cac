"""Timoshenko beam elements against closed-form beam, shaft and disk-chain frequencies;
the crankshaft geometry checks."""
import math

import numpy as np
import pytest
import scipy.linalg as sl

from cosimshaft.physics import crankshaft_fe as fe

MAT = fe.Material()


def freqs(model, fixed=(), n=None):
    free = np.setdiff1d(np.arange(model.ndof), np.asarray(fixed, int))
    w2 = sl.eigh(model.K[np.ix_(free, free)], model.M[np.ix_(free, free)], eigvals_only=True)
    f = np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)
    return f if n is None else f[:n]


def dofs(model, node, names):
    return [model.dof(node, d) for d in names]


L, D = 1.0, 0.005         # slender: shear and rotary inertia change f by < 0.03 %
A, I = math.pi * D**2 / 4, math.pi * D**4 / 64
C_EB = math.sqrt(MAT.E * I / (MAT.rho * A)) / (2 * math.pi * L**2)


def test_cantilever_bending_euler_bernoulli():
    m = fe.straight_shaft(L, D, 24)
    f = freqs(m, fixed=range(6))
    bend = f[[0, 2, 4]]                         # x–z and y–z pairs are degenerate
    np.testing.assert_allclose(f[[1, 3, 5]], bend, rtol=1e-9)
    ref = np.array([1.875104069, 4.694091133, 7.854757438]) ** 2 * C_EB
    np.testing.assert_allclose(bend, ref, rtol=2e-3)


def test_free_free_bending_torsion_axial():
    m = fe.straight_shaft(L, D, 40)
    f = freqs(m)
    assert np.all(f[:6] < 1e-2)                 # six rigid-body modes
    el = f[6:]
    ref_b = np.array([4.730040745, 7.853204624, 10.99560784]) ** 2 * C_EB
    for r in ref_b:
        assert np.min(np.abs(el / r - 1)) < 2e-3, r
    ct, ca = math.sqrt(MAT.G / MAT.rho), math.sqrt(MAT.E / MAT.rho)
    for r in (ct / (2 * L), ct / L, ca / (2 * L)):    # torsion n = 1, 2; axial n = 1
        assert np.min(np.abs(el / r - 1)) < 2e-3, r


def test_torsion_fixed_free():
    m = fe.straight_shaft(L, D, 40)
    f = freqs(m, fixed=range(6))
    ct = math.sqrt(MAT.G / MAT.rho)
    for n in (1, 2, 3):
        r = (2 * n - 1) * ct / (4 * L)
        assert np.min(np.abs(f / r - 1)) < 2e-3


def test_timoshenko_simply_supported_thick_beam():
    """Short, thick shaft: Timoshenko closed form for a simply supported beam
    (det of the two-field equations for w = sin kx, φ = cos kx) vs Euler–Bernoulli."""
    Ls, d = 0.30, 0.10
    m = fe.straight_shaft(Ls, d, 40)
    end = 40
    fixed = dofs(m, 0, ("ux", "uy", "uz", "rz")) + dofs(m, end, ("ux", "uy"))
    f = freqs(m, fixed=fixed)
    sec = fe.CircularSection(d).props(MAT.nu)
    A_, I_, kap = sec["A"], sec["Iy"], sec["kappa"]
    E, G, rho = MAT.E, MAT.G, MAT.rho
    for n in (1, 2):
        k = n * math.pi / Ls
        kGA = kap * G * A_
        a = rho * A_ * rho * I_
        b = -(rho * A_ * (E * I_ * k * k + kGA) + rho * I_ * kGA * k * k)
        c = kGA * k * k * E * I_ * k * k
        w2 = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
        f_timo = math.sqrt(w2) / (2 * math.pi)
        f_eb = k * k * math.sqrt(E * I_ / (rho * A_)) / (2 * math.pi)
        assert f_eb / f_timo - 1 > 0.04 * n      # the case discriminates shear/rotary inertia
        assert np.min(np.abs(f / f_timo - 1)) < 2e-3, (n, f_timo)


def test_rotated_rectangular_cantilever_principal_planes():
    """A web-like beam: radial, at 30° in the x–y plane, rectangle b (tangential) × h (axial)."""
    b, h, Lr, n_el = 0.04, 0.01, 0.8, 24
    er = np.array([math.cos(math.pi / 6), math.sin(math.pi / 6), 0.0])
    et = np.array([-er[1], er[0], 0.0])
    x = np.outer(np.linspace(0, Lr, n_el + 1), er)
    sec = fe.RectSection(b, h)
    els = [fe.Element(f"w{i}", i, i + 1, sec, tuple(et), "web") for i in range(n_el)]
    m = fe.assemble(x, els, [], MAT, {})
    f = freqs(m, fixed=range(6))
    for I_ in (h * b**3 / 12, b * h**3 / 12):   # in-plane (tangential), out-of-plane (axial)
        r = 1.875104069**2 * math.sqrt(MAT.E * I_ / (MAT.rho * b * h)) / (2 * math.pi * Lr**2)
        assert np.min(np.abs(f / r - 1)) < 3e-3, r


def test_two_disk_shaft_closed_form():
    """Two disks on a massless-ish shaft: ω² = k (J1 + J2)/(J1 J2), k = GJ/L."""
    light = fe.Material(rho=1e-3)
    Ls, d, J1, J2 = 0.5, 0.05, 2.0, 0.5
    m = fe.straight_shaft(Ls, d, 10, light, disks=[(0.0, 50.0, J1, J1 / 2), (Ls, 20.0, J2, J2 / 2)])
    f = freqs(m)
    k = light.G * math.pi * d**4 / 32 / Ls
    ref = math.sqrt(k * (J1 + J2) / (J1 * J2)) / (2 * math.pi)
    assert np.min(np.abs(f / ref - 1)) < 1e-4


def test_equal_disk_chain_textbook():
    """n equal disks on equal shaft sections, free-free: ω_m = 2√(k/J) sin(mπ/2n)."""
    light = fe.Material(rho=1e-3)
    n, seg, d, J = 5, 0.2, 0.04, 0.8
    disks = [(i * seg, 30.0, J, J / 2) for i in range(n)]
    m = fe.straight_shaft((n - 1) * seg, d, 4 * (n - 1), light, disks=disks)
    rz = [m.dof(i, "rz") for i in range(m.x.shape[0])]
    held = np.setdiff1d(np.arange(m.ndof), rz)           # torsion only
    f = freqs(m, fixed=held)
    k = light.G * math.pi * d**4 / 32 / seg
    ref = [2 * math.sqrt(k / J) * math.sin(mm * math.pi / (2 * n)) / (2 * math.pi) for mm in range(1, n)]
    np.testing.assert_allclose(f[1:n], ref, rtol=1e-4)
    assert f[0] < 1e-3 * f[1]


def test_point_mass_offset_inertia():
    pm = fe.PointMass("cw", 0, 4.0, np.diag([0.1, 0.2, 0.3]), (0.1, 0.0, 0.0))
    Mn = pm.matrix()
    assert Mn[5, 5] == pytest.approx(0.3 + 4.0 * 0.01)       # about z: own + m d²
    assert Mn[4, 4] == pytest.approx(0.2 + 4.0 * 0.01)
    assert Mn[3, 3] == pytest.approx(0.1)
    assert np.allclose(Mn, Mn.T)


def test_default_crankshaft_model():
    g = fe.CrankshaftGeometry.default()
    m = g.build()
    assert np.allclose(m.K, m.K.T) and np.allclose(m.M, m.M.T)
    assert set(m.nodes) >= {"coupling", *(f"journal_{j}" for j in range(1, 6)), *(f"pin_{k}" for k in range(1, 5))}
    f = freqs(m)
    assert np.all(f[:6] < 0.1) and f[6] > 50.0              # exactly six rigid-body modes
    # the energy parts sum to K, and a rigid rotation stores no energy
    assert np.allclose(sum(m.K_parts.values()), m.K)
    u = fe.rigid_rotation_z(m.x)
    assert abs(u @ m.K @ u) < 1e-6 * np.abs(m.K).max()
    # mass: beams + lumped masses
    assert 120.0 < m.mass_total() < 220.0
    assert 0.5 < m.inertia_about_axis() < 1.5


@pytest.mark.parametrize("change, words", [
    (lambda g: g.with_(journals=(fe.Journal(g.journals[0].z, 0.06, 0.089),
                                 fe.Journal(g.throws[0].z - 0.05, 0.06, 0.089), *g.journals[2:])),
     ["journal 2", "overlaps", "throw 1"]),
    (lambda g: g.with_(throws=(g.throws[0], g.throws[1], fe.Throw(g.throws[2].z, 90.0, pin_d=-0.01),
                               g.throws[3])), ["throw 3", "pin_d", "> 0"]),
    (lambda g: g.with_(throws=(g.throws[0], fe.Throw(g.throws[1].z, 180.0, web_tip=0.08), *g.throws[2:])),
     ["throw 2 pin", "off the webs"]),
    (lambda g: g.with_(throws=(fe.Throw(g.throws[0].z, 0.0, pin_d=0.18), *g.throws[1:])),
     ["throw 1 pin", "off the webs"]),
    (lambda g: g.with_(journals=(fe.Journal(g.journals[0].z, 0.0, 0.089), *g.journals[1:])),
     ["journal 1", "length"]),
    (lambda g: g.with_(stub_d=0.0), ["stub_d"]),
])
def test_bad_geometry_names_the_element(change, words):
    g = change(fe.CrankshaftGeometry.default())
    with pytest.raises(fe.GeometryError) as ei:
        g.build()
    for w in words:
        assert w in str(ei.value), (w, str(ei.value))
