r"""Infinitely-short (Ocvirk) plain journal bearing, closed form, SI units.

Frame and signs (the cosimshaft bearing frame)
----------------------------------------------
x horizontal (along the compressor cylinder axis), y vertical up, gravity -y; the
shaft axis is z = x × y and the journal spins with ``omega`` > 0 counter-clockwise
(from +x towards +y). ``(x, y)`` is the journal centre relative to the bearing centre,
``(vx, vy)`` its velocity. Forces are the film force ON the journal. The static load
``W`` acts on the journal in -y, so at equilibrium the film force is (0, +W) and the
journal sits at the bottom, shifted in the direction of rotation (x0 > 0).
Dynamic coefficients follow ΔF = -K·Δq - C·Δq̇; dimensionless K̄ = K c / W,
C̄ = C c ω / W.

Equations
---------
Short-bearing Reynolds equation (axial pressure flow only, journal speed ωR):

    ∂/∂z (h³/(12 μ) ∂p/∂z) = (ω/2) ∂h/∂θ + ∂h/∂t,   p(±L/2) = 0,
    h(θ, t) = c - x cos θ - y sin θ = c (1 - ε cos ψ),   ψ = θ - φ_e,

so p = 6 μ G(θ) (z² - L²/4) / h³ with G = (ω/2) h_θ + h_t. In the eccentricity frame
G = c (a sin ψ + b cos ψ), a = ε (ω/2 - φ̇_e), b = -ε̇ (computed here from x, y, vx, vy
without dividing by e). Cavitation: the film carries pressure only where p > 0, i.e.
where G < 0, a half circle ψ ∈ (π - β, 2π - β), β = atan2(b, a) (the π-film, whose
boundaries follow the squeeze motion). Integrating over z (∫(z² - L²/4) dz = -L³/6):

    F_r = μ R L³/c² ∫ (a sin ψ cos ψ + b cos² ψ) / (1 - ε cos ψ)³ dψ   (along e)
    F_t = μ R L³/c² ∫ (a sin² ψ + b sin ψ cos ψ) / (1 - ε cos ψ)³ dψ   (ω-direction)

The integrals are closed form through the Sommerfeld substitution
cos ψ = (cos γ + ε)/(1 + ε cos γ), which turns the integrands into trigonometric
polynomials in γ (no 1/ε, valid down to ε = 0):

    ∫ sin²ψ/D³ dψ = (1-ε²)^(-3/2) ∫ sin²γ dγ
    ∫ cos²ψ/D³ dψ = (1-ε²)^(-5/2) ∫ (cos γ + ε)² dγ
    ∫ sinψ cosψ/D³ dψ = (1-ε²)^(-2) ∫ sin γ (cos γ + ε) dγ

Steady state (a = εω/2, b = 0) this gives the classic Ocvirk results
F_r = -μωRL³ε²/(c²(1-ε²)²), F_t = πμωRL³ε/(4c²(1-ε²)^(3/2)), the load

    W = μ ω R L³/(4 c²) · f(ε),  f(ε) = ε √(π²(1-ε²) + 16ε²) / (1-ε²)²,

Sommerfeld number S = μ N L D (R/c)²/W = (D/L)²/(π f(ε)) (N = ω/2π rev/s) and the
attitude angle tan φ = π √(1-ε²)/(4ε).

The eight dynamic coefficients about the equilibrium are the closed-form short-bearing
(π-film) values of Lund (1966, in Childs, *Turbomachinery Rotordynamics*, Wiley 1993,
ch. 3) as tabulated in Friswell, Penny, Garvey & Lees, *Dynamics of Rotating Machines*,
CUP 2010, eq. (5.77), with h0 = (π²(1-ε²) + 16ε²)^(-3/2), written here in the frame above:

    K̄xx = 4 h0 (π²(2-ε²) + 16ε²)
    K̄xy = h0 π (π²(1-ε²)² - 16ε⁴) / (ε√(1-ε²))
    K̄yx = -h0 π (π²(1-ε²)(1+2ε²) + 32ε²(1+ε²)) / (ε√(1-ε²))
    K̄yy = 4 h0 (π²(1+2ε²) + 32ε²(1+ε²)/(1-ε²))
    C̄xx = 2π h0 √(1-ε²) (π²(1+2ε²) - 16ε²) / ε
    C̄xy = C̄yx = -8 h0 (π²(1+2ε²) - 16ε²)
    C̄yy = 2π h0 (π²(1-ε²)² + 48ε²) / (ε√(1-ε²))

(the same numbers as differentiating the force above at the equilibrium; the tests
check both and a brute-force quadrature of the pressure).

Every formula is written once against a tiny math backend so that the numpy
functions and the CasADi expressions (:func:`casadi_functions`, used to generate the
bearing FMU's C code) are the same physics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

PI = math.pi
#: eccentricity ratio used for the equilibrium of an unloaded bearing (W = 0), so
#: that the attitude frame and the coefficients stay defined (force error ~1e-6 W_ref)
EPS_FLOOR = 1e-6
#: eccentricity ratio beyond which a film linearised about its static equilibrium is far
#: outside its validity (the film stiffens without bound as ε → 1, its K, C of ε0 do not);
#: the OilFilmBearing FMU warns past it in linear mode
LINEAR_VALID_EPS = 0.9
#: a bearing's parameters by default (the paper's Table 2; omega_nominal: 1486 rpm) — the
#: OilFilmBearing FMU's defaults
FILM_DEFAULTS = dict(L=0.0482, D=0.089, c=0.10e-3, mu=0.018, W_static=1344.0, omega_nominal=155.6)
#: bisection steps of the equilibrium solve (2^-64 resolution in ε, branch-free so it
#: code-generates)
N_BISECT = 64

_NP = SimpleNamespace(sin=np.sin, cos=np.cos, sqrt=np.sqrt, atan2=np.arctan2,
                      floor=np.floor, where=np.where, fmax=np.maximum)


def _casadi_backend():
    import casadi as ca
    return SimpleNamespace(sin=ca.sin, cos=ca.cos, sqrt=ca.sqrt, atan2=ca.atan2,
                           floor=ca.floor, where=ca.if_else, fmax=ca.fmax)


# ---- formulas, backend-agnostic -----------------------------------------------------
def _load_number(m, eps):
    """f(ε) with W = μωRL³/(4c²)·f(ε)."""
    s2 = 1.0 - eps * eps
    return eps * m.sqrt(PI**2 * s2 + 16.0 * eps * eps) / (s2 * s2)


def _bisect_eps(m, wbar, n=N_BISECT):
    """ε solving f(ε) = wbar, as the root of g = ε√(π²(1-ε²)+16ε²) - wbar(1-ε²)²
    (no pole at ε = 1; g(0) = -wbar ≤ 0, g(1) = 4 > 0, g increasing)."""
    lo, hi = 0.0 * wbar, 0.0 * wbar + 1.0
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        s2 = 1.0 - mid * mid
        g = mid * m.sqrt(PI**2 * s2 + 16.0 * mid * mid) - wbar * s2 * s2
        lo = m.where(g < 0, mid, lo)
        hi = m.where(g < 0, hi, mid)
    return 0.5 * (lo + hi)


def _attitude(m, eps):
    return m.atan2(PI * m.sqrt(1.0 - eps * eps), 4.0 * eps)


def _dimensionless_coefficients(m, eps):
    """(K̄xx, K̄xy, K̄yx, K̄yy, C̄xx, C̄xy, C̄yx, C̄yy) at equilibrium ε (see module doc)."""
    e2 = eps * eps
    s2 = 1.0 - e2
    s = m.sqrt(s2)
    p2 = PI**2
    h0 = 1.0 / (p2 * s2 + 16.0 * e2) ** 1.5
    kxx = 4.0 * h0 * (p2 * (2.0 - e2) + 16.0 * e2)
    kxy = h0 * PI * (p2 * s2 * s2 - 16.0 * e2 * e2) / (eps * s)
    kyx = -h0 * PI * (p2 * s2 * (1.0 + 2.0 * e2) + 32.0 * e2 * (1.0 + e2)) / (eps * s)
    kyy = 4.0 * h0 * (p2 * (1.0 + 2.0 * e2) + 32.0 * e2 * (1.0 + e2) / s2)
    cxx = 2.0 * PI * h0 * s * (p2 * (1.0 + 2.0 * e2) - 16.0 * e2) / eps
    cxy = -8.0 * h0 * (p2 * (1.0 + 2.0 * e2) - 16.0 * e2)
    cyy = 2.0 * PI * h0 * (p2 * s2 * s2 + 48.0 * e2) / (eps * s)
    return kxx, kxy, kyx, kyy, cxx, cxy, cxy, cyy


def _film_force(m, x, y, vx, vy, omega, L, D, c, mu):
    """Cavitated (π-film) short-bearing force on the journal, (Fx, Fy) in N."""
    R = 0.5 * D
    # Exactly at the centre (or with no motion at all) the line of centres (or the
    # film boundary) has no direction: shift by a negligible 1e-9 c (or 1e-15 1/s) so
    # that values and code-generated Jacobians stay finite (changes F by ~1e-9 relative).
    x = x + m.where(x * x + y * y > (1e-9 * c) ** 2, 0.0, 1e-9 * c)
    e2 = x * x + y * y
    eps = m.sqrt(e2) / c
    phi = m.atan2(y, x)                # line of centres
    cp, sp = m.cos(phi), m.sin(phi)
    gs = 0.5 * omega * x - vy          # G = gs sin θ + gc cos θ  (m/s)
    gc = -0.5 * omega * y - vx
    a = (gs * cp - gc * sp) / c        # G = c (a sin ψ + b cos ψ)  (1/s)
    b = (gs * sp + gc * cp) / c
    a = a + m.where(a * a + b * b > 1e-30, 0.0, 1e-15)
    beta = m.atan2(b, a)
    s2 = 1.0 - eps * eps
    s = m.sqrt(s2)
    # pressure region ψ ∈ (π-β, 2π-β) mapped to γ (monotone in ψ; span in (0, 2π))
    g1 = m.atan2(s * m.sin(beta), -m.cos(beta) - eps)   # ψ1 = π - β
    g2 = m.atan2(-s * m.sin(beta), m.cos(beta) - eps)   # ψ2 = 2π - β
    d = g2 - g1
    d = d - 2.0 * PI * m.floor(d / (2.0 * PI))
    g2 = g1 + d
    Iss = ((0.5 * d) - 0.25 * (m.sin(2.0 * g2) - m.sin(2.0 * g1))) / (s2 * s)
    Icc = ((0.5 + eps * eps) * d + 0.25 * (m.sin(2.0 * g2) - m.sin(2.0 * g1))
           + 2.0 * eps * (m.sin(g2) - m.sin(g1))) / (s2 * s2 * s)
    Isc = (0.5 * (m.sin(g2) ** 2 - m.sin(g1) ** 2) - eps * (m.cos(g2) - m.cos(g1))) / (s2 * s2)
    k = mu * R * L**3 / c**2
    Fr = k * (a * Isc + b * Icc)
    Ft = k * (a * Iss + b * Isc)
    return Fr * cp - Ft * sp, Fr * sp + Ft * cp


# ---- numpy API ------------------------------------------------------------------------
def load_number(eps):
    """Dimensionless short-bearing load f(ε) = W / (μ ω R L³ / (4 c²)).

    Parameters
    ----------
    eps : float or array_like
        Eccentricity ratio e/c [-], in [0, 1) (f → ∞ as ε → 1).

    Returns
    -------
    ndarray
        f(ε) [-], the shape of ``eps`` (0-d for a scalar).
    """
    return _load_number(_NP, np.asarray(eps, dtype=float))


def load_capacity(eps, L, D, c, mu, omega):
    """Static load W (N) carried at eccentricity ratio ε.

    Parameters
    ----------
    eps : float or array_like
        Eccentricity ratio e/c [-], in [0, 1).
    L : float
        Bearing length [m].
    D : float
        Journal diameter [m] (R = D/2).
    c : float
        Radial clearance [m].
    mu : float
        Dynamic viscosity of the oil [Pa·s].
    omega : float
        Journal speed [rad/s].

    Returns
    -------
    ndarray
        W = μωRL³/(4c²)·f(ε) [N], the shape of ``eps`` (broadcast with the other
        arguments).
    """
    return mu * omega * (0.5 * D) * L**3 / (4.0 * c**2) * load_number(eps)


def sommerfeld_number(W, L, D, c, mu, omega):
    """Sommerfeld number S = μ N L D (R/c)² / W, N = ω/2π in rev/s (dimensionless).

    Parameters
    ----------
    W : float or array_like
        Static load [N] (W = 0 divides by zero).
    L, D, c : float
        Bearing length, journal diameter and radial clearance [m].
    mu : float
        Dynamic viscosity [Pa·s].
    omega : float
        Journal speed [rad/s].

    Returns
    -------
    float or ndarray
        S [-] (numpy broadcasting of the arguments).
    """
    return mu * omega / (2.0 * PI) * L * D * (0.5 * D / c) ** 2 / W


def eccentricity_from_load(W, L, D, c, mu, omega):
    """Equilibrium eccentricity ratio ε for the static load W (N), ε ≥ EPS_FLOOR.

    Solves f(ε) = W / (μωRL³/(4c²)) by :data:`N_BISECT` bisection steps on [0, 1].

    Parameters
    ----------
    W : float or array_like
        Static load on the journal [N]; W ≤ 0 (or below the load at :data:`EPS_FLOOR`)
        gives ε = EPS_FLOOR.
    L, D, c : float
        Bearing length, journal diameter and radial clearance [m].
    mu : float
        Dynamic viscosity [Pa·s].
    omega : float
        Journal speed [rad/s], > 0.

    Returns
    -------
    ndarray
        ε [-] in [EPS_FLOOR, 1), the shape of ``W`` (0-d for a scalar).
    """
    wbar = np.asarray(W, dtype=float) / (mu * omega * (0.5 * D) * L**3 / (4.0 * c**2))
    return np.maximum(_bisect_eps(_NP, wbar), EPS_FLOOR)


def attitude_angle(eps):
    """Attitude angle φ (rad) between the load line and the line of centres.

    Parameters
    ----------
    eps : float or array_like
        Eccentricity ratio [-], in [0, 1]: tan φ = π√(1-ε²)/(4ε).

    Returns
    -------
    ndarray
        φ [rad] in [0, π/2] (π/2 at ε = 0), the shape of ``eps``.
    """
    return _attitude(_NP, np.asarray(eps, dtype=float))


@dataclass(frozen=True)
class Equilibrium:
    eps: float       #: eccentricity ratio (-)
    attitude: float  #: attitude angle (rad), from the load line (-y) in the ω direction
    x: float         #: journal centre x (m)
    y: float         #: journal centre y (m)


def equilibrium(W, L, D, c, mu, omega) -> Equilibrium:
    """Static equilibrium under a load W (N) acting on the journal in -y.

    Parameters
    ----------
    W, L, D, c, mu, omega : float
        Load [N], bearing length, journal diameter, radial clearance [m], viscosity
        [Pa·s] and journal speed [rad/s], as in :func:`eccentricity_from_load`.

    Returns
    -------
    Equilibrium
        ε [-], the attitude angle φ [rad] and the journal centre x = e sin φ,
        y = -e cos φ [m] (e = ε c).
    """
    eps = float(eccentricity_from_load(W, L, D, c, mu, omega))
    phi = float(attitude_angle(eps))
    e = eps * c
    return Equilibrium(eps, phi, e * math.sin(phi), -e * math.cos(phi))


def film_force(x, y, vx, vy, omega, L, D, c, mu):
    """Film force (Fx, Fy) in N on a journal at (x, y) m moving at (vx, vy) m/s.

    Parameters
    ----------
    x, y : float or array_like
        Journal centre relative to the bearing centre [m], bearing frame (module doc);
        the eccentricity √(x²+y²) must stay below ``c``.
    vx, vy : float or array_like
        Velocity of the journal centre [m/s].
    omega : float or array_like
        Journal speed [rad/s].
    L, D, c : float
        Bearing length, journal diameter and radial clearance [m].
    mu : float
        Dynamic viscosity [Pa·s].

    Returns
    -------
    Fx, Fy : ndarray
        Cavitated (π-film) force on the journal [N], the broadcast shape of the state
        arguments.
    """
    args = [np.asarray(v, dtype=float) for v in (x, y, vx, vy, omega)]
    return _film_force(_NP, *args, L, D, c, mu)


def dimensionless_coefficients(eps):
    """K̄ (2×2), C̄ (2×2) at equilibrium ε: K̄ = K c/W, C̄ = C c ω/W.

    Parameters
    ----------
    eps : float
        Equilibrium eccentricity ratio [-], in (0, 1) (the formulas divide by ε and
        √(1-ε²)).

    Returns
    -------
    Kbar, Cbar : ndarray, shape (2, 2)
        Dimensionless stiffness and damping in (x, y), rows (xx, xy), (yx, yy).
    """
    v = _dimensionless_coefficients(_NP, float(eps))
    return np.array(v[:4]).reshape(2, 2), np.array(v[4:]).reshape(2, 2)


def dynamic_coefficients(W, L, D, c, mu, omega):
    """Stiffness K (N/m) and damping C (N·s/m), 2×2 in (x, y), about the equilibrium
    for the static load W (N) at speed ω (rad/s); ΔF = -K Δq - C Δq̇.

    Parameters
    ----------
    W : float
        Static load on the journal in -y [N]. Below the load at :data:`EPS_FLOOR` the
        coefficients are those of the floor equilibrium (scaled by its load, not W).
    L, D, c : float
        Bearing length, journal diameter and radial clearance [m].
    mu : float
        Dynamic viscosity [Pa·s].
    omega : float
        Journal speed [rad/s], > 0.

    Returns
    -------
    K : ndarray, shape (2, 2)
        Stiffness [N/m], rows (xx, xy), (yx, yy).
    C : ndarray, shape (2, 2)
        Damping [N·s/m].
    """
    eps = float(eccentricity_from_load(W, L, D, c, mu, omega))
    W_eff = float(load_capacity(eps, L, D, c, mu, omega))  # = W unless W < floor load
    Kb, Cb = dimensionless_coefficients(eps)
    return Kb * W_eff / c, Cb * W_eff / (c * omega)


# ---- CasADi ---------------------------------------------------------------------------
def casadi_functions():
    """CasADi Functions built from the same formulas (SX graphs, code-generatable):

    * ``force(q[4], omega, p[4]) -> F[2]`` with q = (x, y, vx, vy), p = (L, D, c, mu)
    * ``force_jac(q[4], omega, p[4]) -> (F[2], K[4], C[4])``: force and its local
      linearisation K = -∂F/∂(x, y), C = -∂F/∂(vx, vy), row-major (xx, xy, yx, yy)
    * ``equilibrium(W, omega, p[4]) -> (eps, attitude, x0, y0, Kb[4], Cb[4], W_eff)``
      with the closed-form dimensionless coefficients at the equilibrium.

    Arguments in SI units as in :func:`film_force` and :func:`equilibrium`: q in m and
    m/s, omega in rad/s, p = (L [m], D [m], c [m], mu [Pa·s]), W in N; outputs F, W_eff
    in N, K in N/m, C in N·s/m, x0, y0 in m, attitude in rad, Kb, Cb dimensionless.

    Returns
    -------
    dict of str to casadi.Function
        ``"force"``, ``"force_jac"`` and ``"equilibrium"`` as above.
    """
    import casadi as ca
    m = _casadi_backend()
    q = ca.SX.sym("q", 4)
    om = ca.SX.sym("omega")
    p = ca.SX.sym("p", 4)
    W = ca.SX.sym("W")
    L, D, c, mu = p[0], p[1], p[2], p[3]
    Fx, Fy = _film_force(m, q[0], q[1], q[2], q[3], om, L, D, c, mu)
    F = ca.vertcat(Fx, Fy)
    J = ca.jacobian(F, q)
    K = -ca.vertcat(J[0, 0], J[0, 1], J[1, 0], J[1, 1])
    C = -ca.vertcat(J[0, 2], J[0, 3], J[1, 2], J[1, 3])
    force = ca.Function("force", [q, om, p], [F], ["q", "omega", "p"], ["F"])
    force_jac = ca.Function("force_jac", [q, om, p], [F, K, C],
                            ["q", "omega", "p"], ["F", "K", "C"])
    scale = mu * om * (0.5 * D) * L**3 / (4.0 * c**2)
    eps = ca.fmax(_bisect_eps(m, W / scale), EPS_FLOOR)
    phi = _attitude(m, eps)
    coef = _dimensionless_coefficients(m, eps)
    eqm = ca.Function("equilibrium", [W, om, p],
                      [eps, phi, eps * c * ca.sin(phi), -eps * c * ca.cos(phi),
                       ca.vertcat(*coef[:4]), ca.vertcat(*coef[4:]), scale * _load_number(m, eps)],
                      ["W", "omega", "p"], ["eps", "attitude", "x0", "y0", "Kb", "Cb", "W_eff"])
    return {"force": force, "force_jac": force_jac, "equilibrium": eqm}
