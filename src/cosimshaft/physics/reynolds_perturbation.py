r"""Perturbation equations (paper eqs. 20-22): the 8 dynamic coefficients of a finite bearing.

Frames. The solver works in the eccentricity frame of :mod:`reynolds_sor` (r along the
line of centres, t in the direction of rotation; θ from the line of centres). A small
displacement (Δr, Δt)·c and velocity (ṙ, ṫ)·cω of the journal centre change the film as

    H = H0 - Δr cos θ - Δt sin θ,     ∂τH = -ṙ cos θ - ṫ sin θ          (eq. 20)

and P = P0 + P_r Δr + P_t Δt + P_r' ṙ + P_t' ṫ. Linearising eq. 19 gives four linear
problems with the operator of eq. 15 on the steady film (eq. 21):

    L0[P_j]  = 3 ∂θ g_j - ∂θ(3 H0² g_j ∂θP0) - (D/L)² 3 H0² g_j ∂λλP0,   g_r = -cos θ, g_t = -sin θ
    L0[P_j'] = 6 g_j

(eq. 21 of the paper is the same with the paper's own angle origin and axis names; the
H0³ ∂θ(g/H0) form there follows from this one with eq. 15). Here they are the exact
linearisation of the *discrete* equations (differentiate A, B, C, F of eq. 17 with
respect to H), so the coefficients equal finite differences of the discrete film
force with the film extent frozen. The perturbation pressures live on the pressurised
zone of the steady film and vanish on its boundary (Reynolds condition: the boundary
moves, but p = 0 there, so the force changes only to second order). They are solved by
the same SOR kernel without the projection.

Coefficients (eq. 22, Simpson's rule over the film), ΔF = -K Δq - C Δq̇:

    K̂_ij = ∫∫ P_j n_i dθ dλ,   Ĉ_ij = ∫∫ P_j' n_i dθ dλ,   n_r = cos θ, n_t = sin θ

in units of μωR³L/c³ (K) and μR³L/c³ (C); divided by the load number W̄ this gives
K̄ = K c/W and C̄ = C c ω/W. They are rotated to the cosimshaft bearing frame (x
horizontal, y up, load in -y, rotation from +x to +y) with the line of centres at
φ_e = attitude - π/2.

The paper's Table 2 (L/D = 48.2/89, ε = 0.6): what the solution shows
----------------------------------------------------------------------
From :func:`paper_comparison` / :func:`frames` (60×40 grid, the paper's; 120×80 moves no
entry by more than 1.5 % of the largest one). The solution: W̄ = 1.1297 (S = 0.2818),
attitude 48.53°, and in the cosimshaft frame

    K̄ = [[2.068, 0.463], [-3.696, 3.204]],   C̄ = [[2.509, -2.217], [-2.221, 6.411]].

* Damping agrees with Table 2 once x is reversed (rotation from y to x, as the paper's
  Fig. 9 is drawn): Cxx 2.509 / 2.469 (+1.6 %), Cxy 2.217 / 2.138 (+3.7 %), Cyx 2.221 /
  2.257 (-1.6 %), Cyy 6.411 / 6.297 (+1.8 %); trace 8.92 vs 8.77. So Table 2 does use
  C̄ = C c ω / W and the load frame.
* Stiffness does not. In the load frame (either handedness) our Kxy, Kyx are 0.46 and
  -3.70 where the table has -2.70 and 1.09. The sign pattern of the table is that of the
  line-of-centres frame of eq. 20 (y along the eccentricity, x 90° ahead of it), where we
  get 1.102, -2.842, 1.317, 4.170 against 1.213, -2.700, 1.090, 3.556 (-9 %, +5 %, +21 %,
  +17 %) — but in that frame our Cxy, Cyx are negative where the table's are positive, so
  one frame cannot serve both halves of the table. Decisively, the invariants of K̄
  under any rotation or reflection of the axes differ: trace 5.27 vs 4.77 (-9.5 %),
  determinant 8.34 vs 7.26 (-13 %), skew part (Kxy - Kyx)/2 ∓2.08 vs ∓1.90 (-9 %); no
  single ε reproduces them (trace matches near ε 0.53, skew near 0.75, our determinant
  stays above 8.3 for ε 0.4-0.8).
* Not explained either by: the short-bearing closed form (line-of-centres frame at 0.6:
  1.151, -3.239, 1.205, 4.892); the half-Sommerfeld (Gümbel) condition (ROSS FluidFlow at
  the same point is within 2.2 % of our K); eq. 21 itself — its rows 1-2 re-derived from
  eq. 15 are exactly what is solved here, and solving them literally (nodal differences)
  gives the same K to 0.2 %; dropping or flipping its P0 term or its 9 sin θ H0'/H0 term
  moves the entries in directions that do not reach the table.
* The damping rows of eq. 21 (6 sin θ, 6 cos θ) do not involve P0, the stiffness rows do
  (through ∂P0/∂θ and the film extent). The table's damping matching and its stiffness
  not matching points to the steady-film part of their stiffness computation (or to a
  different operating point for K), which the paper does not document. The solver is
  not tuned to it; the tests pin the damping within 5 % and record the stiffness
  invariants' disagreement.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import reynolds_sor as rs

FRAME = ("cosimshaft bearing frame: x horizontal along the cylinder axis, y vertical up, "
         "static load on the journal in -y, rotation from +x to +y; dF = -K dq - C dq'")

#: Table 2 of the paper (dimensionless), keys as printed
PAPER_TABLE2 = {"Kxx": 1.213, "Kxy": -2.700, "Kyx": 1.090, "Kyy": 3.556,
                "Cxx": 2.469, "Cxy": 2.138, "Cyx": 2.257, "Cyy": 6.297}


@dataclass
class Coefficients:
    eps: float
    ld: float
    attitude: float        #: rad
    Wbar: float            #: W c²/(μωR³L)
    S: float               #: Sommerfeld number
    K_loc: np.ndarray      #: K̂ in the (r, t) frame, units μωR³L/c³
    C_loc: np.ndarray      #: Ĉ in the (r, t) frame, units μR³L/c³
    Kbar: np.ndarray       #: K c / W, cosimshaft frame (x, y)
    Cbar: np.ndarray       #: C c ω / W, cosimshaft frame
    iterations: int = 0

    def dimensional(self, W: float, c: float, omega: float) -> tuple[np.ndarray, np.ndarray]:
        """K (N/m), C (N·s/m) for the load W (N).

        Parameters
        ----------
        W : float
            Static load on the bearing [N] (the load of this eccentricity, W̄ μωR³L/c²,
            for consistent numbers).
        c : float
            Radial clearance [m].
        omega : float
            Journal speed [rad/s].

        Returns
        -------
        K : ndarray, shape (2, 2)
            Stiffness K̄ W/c [N/m], cosimshaft frame.
        C : ndarray, shape (2, 2)
            Damping C̄ W/(c ω) [N·s/m].
        """
        return self.Kbar * W / c, self.Cbar * W / (c * omega)

    def as_vector(self) -> np.ndarray:
        """(K̄xx, K̄xy, K̄yx, K̄yy, C̄xx, C̄xy, C̄yx, C̄yy).

        Returns
        -------
        ndarray, shape (8,)
            The dimensionless coefficients K c/W, C c ω/W, cosimshaft frame, row-major.
        """
        return np.concatenate([self.Kbar.ravel(), self.Cbar.ravel()])


def rotation(attitude: float) -> np.ndarray:
    """Q = [e_r e_t] in the cosimshaft frame for the equilibrium with this attitude.

    Parameters
    ----------
    attitude : float
        Attitude angle [rad], from the load line (-y) to the line of centres in the
        direction of rotation (line of centres at φ_e = attitude - π/2).

    Returns
    -------
    ndarray, shape (2, 2)
        Columns e_r (along the line of centres) and e_t (direction of rotation); a
        tensor A in the (r, t) frame is Q A Qᵀ in (x, y).
    """
    phi_e = attitude - 0.5 * math.pi
    return np.array([[math.cos(phi_e), -math.sin(phi_e)], [math.sin(phi_e), math.cos(phi_e)]])


def perturbation_pressures(film: rs.Film) -> dict[str, np.ndarray]:
    """P_r, P_t, P_r', P_t' (each (n+1, m)) about the steady film.

    Parameters
    ----------
    film : reynolds_sor.Film
        The steady Reynolds-BC film (:func:`reynolds_sor.solve_film`); its grid and
        operator are used.

    Returns
    -------
    dict of str to ndarray
        ``"r"``, ``"t"``: ∂P/∂Δr, ∂P/∂Δt (displacement in units of c); ``"r'"``,
        ``"t'"``: ∂P/∂ṙ, ∂P/∂ṫ (velocity in units of cω). Dimensionless like the film's
        P, each shape (n+1, m), zero outside the pressurised zone.
    """
    g, op, P0 = film.grid, film.op, film.P
    eps = op.eps
    tp, tm = g.half_nodes()
    th = g.theta
    kap = (1.0 / g.ld) ** 2
    act = P0 > 0.0
    act[0] = act[-1] = False
    dP_p = np.roll(P0, -1, axis=1) - P0          # P_{i+1} - P_i
    dP_m = np.roll(P0, 1, axis=1) - P0
    dP_z = np.zeros_like(P0)
    dP_z[1:-1] = P0[2:] + P0[:-2] - 2 * P0[1:-1]
    sn, cs = g.sin_cos()
    out = {}
    for name, gf in (("r", np.cos), ("t", np.sin)):
        gp, gm, g0 = -gf(tp), -gf(tm), -gf(th)
        dA = 3 * op.Hp**2 * gp / g.dth**2
        dB = 3 * op.Hm**2 * gm / g.dth**2
        dC = kap * 3 * op.H**2 * g0 / g.dlam**2
        dF = 3 * (gp - gm) / g.dth
        F = dF - (dA * dP_p + dB * dP_m + dC * dP_z)
        out[name], _ = rs.sor(op, F, clamp=False, active=act)
    for name, base in (("r'", cs), ("t'", sn)):
        F = np.broadcast_to(-6.0 * base, P0.shape).copy()
        out[name], _ = rs.sor(op, F, clamp=False, active=act)
    assert eps == op.eps
    return out


def coefficients(eps: float, ld: float, settings: rs.Settings = rs.Settings(),
                 film: rs.Film | None = None) -> Coefficients:
    """The 8 dynamic coefficients of the finite bearing at eccentricity ratio ε.

    Parameters
    ----------
    eps : float
        Eccentricity ratio [-] (stored as given; not checked against ``film``).
    ld : float
        L/D [-].
    settings : reynolds_sor.Settings
        FD grid and tolerance when the film is solved here (unused with ``film``).
    film : reynolds_sor.Film, optional
        The steady film at ``eps`` and ``ld`` if already solved; None: solved here.

    Returns
    -------
    Coefficients
        W̄, S, attitude [rad], K̂, Ĉ in the (r, t) frame and K̄ = K c/W, C̄ = C c ω/W in
        the cosimshaft frame, and the SOR iterations of the steady film.
    """
    film = film or rs.solve_film(eps, ld, settings=settings)
    sp = rs.steady(eps, ld, settings, film)
    pp = perturbation_pressures(film)
    n = (np.cos(film.grid.theta), np.sin(film.grid.theta))
    K = np.array([[rs.integrate(film.grid, pp[j] * n[i]) for j in ("r", "t")] for i in range(2)])
    C = np.array([[rs.integrate(film.grid, pp[j] * n[i]) for j in ("r'", "t'")] for i in range(2)])
    Q = rotation(sp.attitude)
    return Coefficients(eps, ld, sp.attitude, sp.Wbar, sp.S, K, C,
                        Q @ K @ Q.T / sp.Wbar, Q @ C @ Q.T / sp.Wbar, film.info.iterations)


def short_coefficients(eps: float) -> Coefficients:
    """The closed-form infinitely-short bearing values in the same container (no load
    number: Wbar, S are per (L/D)² and left NaN).

    Parameters
    ----------
    eps : float
        Eccentricity ratio [-], in (0, 1).

    Returns
    -------
    Coefficients
        ``Kbar``, ``Cbar`` of :func:`bearing_short.dimensionless_coefficients`, the
        short-bearing attitude [rad]; ``ld``, ``Wbar``, ``S``, ``K_loc``, ``C_loc`` NaN.
    """
    from . import bearing_short as bs
    Kb, Cb = bs.dimensionless_coefficients(eps)
    nan = float("nan")
    return Coefficients(eps, nan, float(bs.attitude_angle(eps)), nan, nan,
                        np.full((2, 2), nan), np.full((2, 2), nan), Kb, Cb)


# ---- the paper's Table 2 -----------------------------------------------------------------
def frames(c: Coefficients) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The coefficients (K, C) in the frames a reader of the paper may have meant.

    * ``xy``: cosimshaft frame (x horizontal, y up; rotation x -> y), K c/W, C c ω/W;
    * ``xy_mirror``: x reversed (rotation y -> x, the paper's Fig. 9 drawing), same scaling;
    * ``rt``: line-of-centres frame (r = e direction, t = rotation direction), scaled by W;
    * ``paper_eq20``: eq. 20's axes (y along the line of centres, x 90° ahead of it in
      the rotation direction), scaled by W;
    * ``*_Fs``: the same, scaled by μωR³L/c² instead of W (eq. 22 taken literally).

    Parameters
    ----------
    c : Coefficients
        A finite-bearing solution (:func:`coefficients`; needs ``K_loc``, ``C_loc``).

    Returns
    -------
    dict of str to (ndarray, ndarray)
        Frame name → (K, C), each shape (2, 2), dimensionless as listed above.
    """
    K, C, W = c.K_loc, c.C_loc, c.Wbar
    swap = np.array([[0, 1], [1, 0]])
    mir = np.diag([-1.0, 1.0])
    out = {"xy": (c.Kbar, c.Cbar),
           "xy_mirror": (mir @ c.Kbar @ mir, mir @ c.Cbar @ mir),
           "rt": (K / W, C / W),
           "paper_eq20": (swap @ K @ swap / W, swap @ C @ swap / W)}
    for k in list(out):
        Kk, Ck = out[k]
        out[k + "_Fs"] = (Kk * W, Ck * W)
    return out


def paper_comparison(settings: rs.Settings = rs.Settings()) -> dict[str, dict[str, float]]:
    """Percent deviation of Table 2 from the solution in every frame of :func:`frames`.

    Parameters
    ----------
    settings : reynolds_sor.Settings
        FD grid and tolerance of the solution (at ε = 0.6, L/D = 48.2/89).

    Returns
    -------
    dict of str to dict of str to float
        Frame name → the solution's eight coefficients in that frame under the keys of
        :data:`PAPER_TABLE2` (``Kxx`` … ``Cyy``). These are the solved values, not
        deviations: the comparison with :data:`PAPER_TABLE2` is left to the caller.
    """
    c = coefficients(0.6, 48.2 / 89.0, settings)
    res = {}
    for name, (K, C) in frames(c).items():
        vals = dict(zip(PAPER_TABLE2, np.concatenate([K.ravel(), C.ravel()])))
        res[name] = {k: float(vals[k]) for k in PAPER_TABLE2}
    return res
