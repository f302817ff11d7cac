r"""Finite-bearing Reynolds equation: half-step finite differences + projected SOR.

This is the paper's §4.1 (eqs. 15-19) for a plain, aligned, 360° journal bearing.

Coordinates and scaling (solver frame = the eccentricity frame)
---------------------------------------------------------------
θ is measured from the line of centres (the direction of the journal-centre
displacement e, i.e. the minimum film) in the direction of rotation; λ = 2z/L ∈ [-1, 1].
The film thickness is

    H = h/c = 1 - ε cos θ                                  (eq. 14 with θ_paper = θ + π)

and the pressure is scaled as in the paper, p = 2 μ ω (R/c)² P, so that the steady
equation is exactly eq. 15,

    ∂θ(H³ ∂θP) + (D/L)² ∂λ(H³ ∂λP) = 3 ∂θH  (+ 6 ∂τH, τ = ωt, for a moving journal, eq. 19).

A moving journal (line of centres at φ_e, ε̇, φ̇_e) gives
∂θH/2 + ∂τH = (a sin θ + b cos θ)/ω with a = ε(ω/2 - φ̇_e), b = -ε̇ (the same a, b as
:mod:`cosimshaft.physics.bearing_short`), so every right-hand side used here is

    rhs = 3 (s sin θ + k cos θ),   steady: s = ε, k = 0;   moving: s = 2a/ω, k = 2b/ω.

Discretisation (eqs. 16-17): m circumferential intervals (periodic, m nodes), n axial
intervals (n+1 nodes, P = 0 on both ends). H³ is taken at the half nodes i ± 1/2, and
the right-hand side is the half-step difference of its antiderivative
(sin θ ≈ (cos θ_{i-1/2} - cos θ_{i+1/2})/Δθ, likewise for cos θ), so the steady term is
exactly 3 (H_{i+1/2} - H_{i-1/2})/Δθ of eq. 16. (Eq. 17 prints F with H³; eq. 16 has H,
which is what is used.) Each node is updated as

    P_ij ← max(0, P_ij + ω_SOR ((A P_{i+1,j} + B P_{i-1,j} + C (P_{i,j+1} + P_{i,j-1}) - F)/E - P_ij))

with A = H³_{i+1/2}/Δθ², B = H³_{i-1/2}/Δθ², C = (D/L)² H³_i/Δλ², E = A + B + 2C.

Reynolds boundary conditions (eq. 18): P = 0 at λ = ±1; film rupture where
P = ∂P/∂θ = 0 is the complementarity P ≥ 0 (projected SOR; the free boundary comes out
of the iteration, the rupture and the reformation both with zero slope). Convergence
(eq. 18): Σ|P - P'| / Σ|P| ≤ ε0 over the inner nodes, the summed form of eq. 18's
Σ|(P - P')/P| (which is undefined in the cavitated zone where P = 0).

ω_SOR defaults to the optimum of the model problem (constant H), 2/(1 + √(1 - ρ²)),
ρ = (a + c cos(π/n))/(a + c), a = 1/Δθ², c = (D/L)²/Δλ².

Force on the journal (dimensionless, scale F_s = μ ω R³ L / c²), Simpson's rule in θ
(periodic) and λ:

    F̄_r = -∫∫ P cos θ dθ dλ   (along the line of centres, outward),
    F̄_t = -∫∫ P sin θ dθ dλ   (perpendicular, in the direction of rotation).

Steady: W̄ = |F̄| = W c²/(μωR³L), attitude angle φ = atan2(F̄_t, -F̄_r) between the load
line and the line of centres, Sommerfeld number S = μ N L D (R/c)²/W = 1/(π W̄).

Backends: a small C kernel (lexicographic projected SOR, ``physics/c/reynolds_sor.c``,
compiled with the system C compiler on first use and cached under ``build/``) or a
vectorised numpy red-black sweep (no per-node Python loop); ``backend="auto"`` takes C
when a compiler is found.
"""
from __future__ import annotations

import ctypes
import math
import os
import shutil
from pathlib import Path
from dataclasses import dataclass, field

import numpy as np

# cache_root lives in cbuild.cache; re-exported here, where callers have imported it from
from ..cbuild.cache import cache_root, compile_cached  # noqa: F401

PI = math.pi

#: the C kernel (lexicographic projected SOR) and its flags, compiled on first use
SOR_SOURCE = Path(__file__).with_name("c") / "reynolds_sor.c"
SOR_FLAGS = ("-O3", "-fPIC", "-shared", "-std=c99")


# ---- the compiled kernel ----------------------------------------------------------------
_LIB = None


def _compiler() -> str | None:
    """$CC, else gcc, else cc (None: no C compiler, the numpy sweep is used)."""
    return os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")


def _load_kernel():
    """ctypes handle of the compiled SOR kernel (built once per source, flags and
    compiler into ``cache_root()/reynolds``), or None without a working C compiler."""
    global _LIB
    if _LIB is None:
        _LIB = _build_kernel() or False
    return _LIB or None


def _build_kernel():
    """The kernel compiled and declared to ctypes; None when it cannot be built."""
    cc = _compiler()
    if not cc:
        return None
    try:
        lib = ctypes.CDLL(str(compile_cached("reynolds", "reynolds_sor", [SOR_SOURCE], flags=SOR_FLAGS, cc=cc)))
    except (OSError, RuntimeError):
        return None
    dp = ctypes.POINTER(ctypes.c_double)
    lib.reynolds_sor.argtypes = [ctypes.c_int, ctypes.c_int, dp, dp, dp, dp, dp,
                                 ctypes.POINTER(ctypes.c_ubyte), ctypes.c_int, ctypes.c_double,
                                 ctypes.c_double, ctypes.c_int, dp, dp]
    lib.reynolds_sor.restype = ctypes.c_int
    return lib


# ---- settings and grid ---------------------------------------------------------------
@dataclass(frozen=True)
class Settings:
    """Grid and iteration settings. ``m`` circumferential intervals (even), ``n`` axial
    intervals (even, Simpson), ``tol`` the ε0 of eq. 18."""
    m: int = 60
    n: int = 40
    tol: float = 1e-7
    max_iter: int = 50000
    omega_sor: float | None = None
    backend: str = "auto"          # "auto" | "c" | "numpy"

    def __post_init__(self):
        if self.m < 8 or self.m % 2 or self.n < 4 or self.n % 2:
            raise ValueError(f"grid {self.m}x{self.n}: both counts must be even (m >= 8, n >= 4)")
        if not (self.tol > 0):
            raise ValueError("tol must be positive")
        if self.backend not in ("auto", "c", "numpy"):
            raise ValueError(f"backend {self.backend!r}")

    @classmethod
    def parse_grid(cls, text: str, **kw) -> "Settings":
        """``"60x40"`` -> Settings(m=60, n=40)."""
        try:
            m, n = (int(v) for v in text.lower().split("x"))
        except ValueError:
            raise ValueError(f"grid {text!r}: expected MxN, e.g. 60x40") from None
        return cls(m=m, n=n, **kw)


@dataclass(frozen=True)
class Grid:
    ld: float                 #: L/D
    s: Settings
    theta: np.ndarray = field(repr=False)
    lam: np.ndarray = field(repr=False)
    wts: np.ndarray = field(repr=False)    #: Simpson weights (n+1, m), sum = 4π

    @classmethod
    def make(cls, ld: float, s: Settings = Settings()) -> "Grid":
        if not (ld > 0 and math.isfinite(ld)):
            raise ValueError(f"L/D = {ld} must be positive and finite")
        m, n = s.m, s.n
        th = np.arange(m) * (2 * PI / m)
        lam = np.linspace(-1.0, 1.0, n + 1)
        wt = np.where(np.arange(m) % 2 == 0, 2.0, 4.0) * (2 * PI / m) / 3.0       # periodic Simpson
        wl = np.ones(n + 1)
        wl[1:-1:2], wl[2:-1:2] = 4.0, 2.0
        wl *= (2.0 / n) / 3.0
        return cls(ld, s, th, lam, np.outer(wl, wt))

    @property
    def dth(self) -> float:
        return 2 * PI / self.s.m

    @property
    def dlam(self) -> float:
        return 2.0 / self.s.n

    def half_nodes(self):
        """θ at i + 1/2 and i - 1/2."""
        return self.theta + 0.5 * self.dth, self.theta - 0.5 * self.dth

    def sin_cos(self):
        """Half-step (conservative) sin θ and cos θ at the nodes (see module doc)."""
        tp, tm = self.half_nodes()
        return (np.cos(tm) - np.cos(tp)) / self.dth, (np.sin(tp) - np.sin(tm)) / self.dth

    def omega_opt(self) -> float:
        a = 1.0 / self.dth**2
        c = (1.0 / self.ld) ** 2 / self.dlam**2
        rho = (a + c * math.cos(PI / self.s.n)) / (a + c)
        return 2.0 / (1.0 + math.sqrt(max(1.0 - rho * rho, 0.0)))


@dataclass
class Operator:
    """Coefficients A, B, C (per θ node) of the discrete operator for one film H."""
    grid: Grid
    eps: float
    H: np.ndarray
    Hp: np.ndarray        # H at i + 1/2
    Hm: np.ndarray        # H at i - 1/2
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @classmethod
    def make(cls, grid: Grid, eps: float) -> "Operator":
        if not (0.0 <= eps < 1.0):
            raise ValueError(f"eccentricity ratio {eps} must be in [0, 1)")
        tp, tm = grid.half_nodes()
        H = 1.0 - eps * np.cos(grid.theta)
        Hp, Hm = 1.0 - eps * np.cos(tp), 1.0 - eps * np.cos(tm)
        A = Hp**3 / grid.dth**2
        B = Hm**3 / grid.dth**2
        C = (1.0 / grid.ld) ** 2 * H**3 / grid.dlam**2
        return cls(grid, eps, H, Hp, Hm, A, B, C)

    def apply(self, P: np.ndarray) -> np.ndarray:
        """Discrete left-hand side at the inner rows (rows 0, n are returned as 0)."""
        out = np.zeros_like(P)
        Pi = P[1:-1]
        out[1:-1] = (self.A * (np.roll(Pi, -1, axis=1) - Pi) + self.B * (np.roll(Pi, 1, axis=1) - Pi)
                     + self.C * (P[2:] + P[:-2] - 2 * Pi))
        return out


@dataclass
class SolveInfo:
    iterations: int
    residual: float
    converged: bool
    backend: str


def sor(op: Operator, F: np.ndarray, P0: np.ndarray | None = None, clamp: bool = True,
        active: np.ndarray | None = None, settings: Settings | None = None) -> tuple[np.ndarray, SolveInfo]:
    """Solve op[P] = F (shape (n+1, m)) by (projected) SOR; P = 0 on the end rows and,
    when ``active`` is given, at the nodes where it is False."""
    s = settings or op.grid.s
    g = op.grid
    m, n1 = s.m, s.n + 1
    P = np.zeros((n1, m)) if P0 is None else np.array(P0, dtype=float, copy=True)
    P[0] = P[-1] = 0.0
    if active is not None:
        P[~active] = 0.0
    F = np.ascontiguousarray(F, dtype=float)
    w = s.omega_sor or g.omega_opt()
    E = op.A + op.B + 2 * op.C
    backend = s.backend
    lib = _load_kernel() if backend in ("auto", "c") else None
    if backend == "c" and lib is None:
        raise RuntimeError("no C compiler found for the SOR kernel (use backend='numpy')")
    if lib is not None:
        dp = ctypes.POINTER(ctypes.c_double)
        arrs = [np.ascontiguousarray(a, dtype=float) for a in (op.A, op.B, op.C, 1.0 / E)]
        act = None if active is None else np.ascontiguousarray(active, dtype=np.uint8)
        res = ctypes.c_double(0.0)
        it = lib.reynolds_sor(m, n1, *[a.ctypes.data_as(dp) for a in arrs], F.ctypes.data_as(dp),
                              None if act is None else act.ctypes.data_as(ctypes.POINTER(ctypes.c_ubyte)),
                              int(clamp), w, s.tol, s.max_iter, P.ctypes.data_as(dp), ctypes.byref(res))
        return P, SolveInfo(abs(it), res.value, it > 0, "c")
    return _sor_numpy(op, F, P, clamp, active, w, s)


def _sor_numpy(op, F, P, clamp, active, w, s):
    """Red-black projected SOR, vectorised (m is even, so the periodic θ neighbours of a
    node always have the other colour)."""
    m, n1 = s.m, s.n + 1
    jj, ii = np.meshgrid(np.arange(1, n1 - 1), np.arange(m), indexing="ij")
    colour = (ii + jj) % 2
    E = op.A + op.B + 2 * op.C
    sets = []
    for col in (0, 1):
        sel = colour == col
        if active is not None:
            sel &= active[1:-1]
        j, i = jj[sel], ii[sel]
        ip, im = (i + 1) % m, (i - 1) % m
        sets.append((j, i, j * m + ip, j * m + im, (j + 1) * m + i, (j - 1) * m + i, j * m + i,
                     op.A[i], op.B[i], op.C[i], 1.0 / E[i], F[j, i]))
    flat = P.reshape(-1)
    res = 0.0
    for it in range(1, s.max_iter + 1):
        dsum = psum = 0.0
        for (j, i, kp, km, ku, kd, k, A, B, C, Ei, f) in sets:
            old = flat[k]
            gs = (A * flat[kp] + B * flat[km] + C * (flat[ku] + flat[kd]) - f) * Ei
            new = old + w * (gs - old)
            if clamp:
                np.maximum(new, 0.0, out=new)
            flat[k] = new
            dsum += np.abs(new - old).sum()
            psum += np.abs(new).sum()
        res = dsum / psum if psum > 0 else dsum
        if (dsum <= s.tol * psum) if psum > 0 else dsum == 0.0:
            return P, SolveInfo(it, res, True, "numpy")
    return P, SolveInfo(s.max_iter, res, False, "numpy")


# ---- pressure fields and forces ----------------------------------------------------------
@dataclass
class Film:
    """A solved pressure field (solver frame) and its force."""
    grid: Grid
    op: Operator
    P: np.ndarray            #: (n+1, m) dimensionless pressure, p = 2μω(R/c)² P
    Fr: float                #: force along the line of centres (outward), / (μωR³L/c²)
    Ft: float                #: force in the direction of rotation, / (μωR³L/c²)
    info: SolveInfo

    @property
    def eps(self) -> float:
        return self.op.eps

    @property
    def active(self) -> np.ndarray:
        return self.P > 0.0


def rhs(grid: Grid, s: float, k: float) -> np.ndarray:
    """F of eq. 17 for the right-hand side 3 (s sin θ + k cos θ), shape (n+1, m)."""
    sn, cs = grid.sin_cos()
    return np.broadcast_to(3.0 * (s * sn + k * cs), (grid.s.n + 1, grid.s.m)).copy()


def integrate(grid: Grid, f: np.ndarray) -> float:
    """Simpson's rule over θ ∈ [0, 2π) (periodic) and λ ∈ [-1, 1]."""
    return float(np.sum(grid.wts * f))


def force(grid: Grid, P: np.ndarray) -> tuple[float, float]:
    """(F̄_r, F̄_t) = -∫∫ P (cos θ, sin θ) dθ dλ."""
    return -integrate(grid, P * np.cos(grid.theta)), -integrate(grid, P * np.sin(grid.theta))


def solve_film(eps: float, ld: float, s: float | None = None, k: float = 0.0,
               settings: Settings = Settings(), P0: np.ndarray | None = None,
               grid: Grid | None = None) -> Film:
    """Reynolds-BC pressure for H = 1 - ε cos θ and rhs 3 (s sin θ + k cos θ);
    steady (s = ε, k = 0) by default."""
    grid = grid or Grid.make(ld, settings)
    op = Operator.make(grid, eps)
    P, info = sor(op, rhs(grid, eps if s is None else s, k), P0)
    Fr, Ft = force(grid, P)
    return Film(grid, op, P, Fr, Ft, info)


# ---- steady operating point -------------------------------------------------------------------
@dataclass(frozen=True)
class SteadyPoint:
    eps: float
    attitude: float     #: rad, from the load line to the line of centres, in the ω direction
    Wbar: float         #: W c² / (μ ω R³ L)
    S: float            #: Sommerfeld number μ N L D (R/c)² / W


def steady(eps: float, ld: float, settings: Settings = Settings(), film: Film | None = None) -> SteadyPoint:
    f = film or solve_film(eps, ld, settings=settings)
    W = math.hypot(f.Fr, f.Ft)
    return SteadyPoint(eps, math.atan2(f.Ft, -f.Fr), W, 1.0 / (PI * W) if W > 0 else math.inf)


def force_scale(L: float, D: float, c: float, mu: float, omega: float) -> float:
    """μ ω R³ L / c² (N): the unit of the dimensionless forces."""
    return mu * omega * (0.5 * D) ** 3 * L / c**2


def sommerfeld_number(W, L, D, c, mu, omega):
    """S = μ N L D (R/c)² / W with N = ω/2π (rev/s)."""
    return mu * omega / (2 * PI) * L * D * (0.5 * D / c) ** 2 / W


def check_geometry(L, D, c, mu, omega=1.0):
    for name, v in (("L", L), ("D", D), ("c", c), ("mu", mu), ("omega", omega)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v} must be positive and finite")
    if c >= 0.5 * D:
        raise ValueError(f"clearance c = {c} must be smaller than the bore radius D/2 = {0.5 * D}")


def eccentricity_for_load(W: float, L: float, D: float, c: float, mu: float, omega: float,
                          settings: Settings = Settings(), eps_max: float = 0.97,
                          xtol: float = 1e-10) -> SteadyPoint:
    """Static equilibrium ε (and attitude) carrying the load W (N)."""
    from scipy.optimize import brentq
    check_geometry(L, D, c, mu, omega)
    if not (math.isfinite(W) and W > 0):
        raise ValueError(f"load W = {W} must be positive and finite")
    ld = L / D
    wbar = W / force_scale(L, D, c, mu, omega)
    grid = Grid.make(ld, settings)
    cache = {}

    def g(e):
        sp = steady(e, ld, settings, solve_film(e, ld, settings=settings, grid=grid))
        cache[e] = sp
        return math.log(sp.Wbar / wbar)

    lo, hi = 1e-3, eps_max
    if g(hi) < 0:
        raise ValueError(f"load W = {W} N needs an eccentricity ratio above {eps_max} "
                         f"(W̄ = {wbar:.4g} > {cache[hi].Wbar:.4g})")
    if g(lo) > 0:
        return cache[lo]
    e = brentq(g, lo, hi, xtol=xtol)
    return cache.get(e) or steady(e, ld, settings)
