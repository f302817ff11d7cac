r"""Tables of the finite-bearing (FD/SOR, Reynolds BC) solution, cached under ``build/tables``.

Two tables per L/D value of :attr:`TableSpec.ld`:

* **coefficients** over the eccentricity ratio ``eps_coef`` (0.05 … 0.95): the load
  number W̄ = W c²/(μωR³L), the attitude angle, and K̂, Ĉ (8 values) in the cosimshaft
  bearing frame (x horizontal, y up, load in -y, rotation x -> y) in units of the force
  scale, K = K̂ μωR³L/c³, C = Ĉ μR³L/c³ (finite down to ε -> 0; K̄ = K̂/W̄, C̄ = Ĉ/W̄);
* **force** over (ε, ψ), ε ∈ ``eps_force`` (0 … 0.97), ψ ∈ [0, 2π] (periodic, ψ = 2π
  repeats ψ = 0): the film force for the right-hand side 3 sin(θ + ψ), i.e. for any
  journal motion whose combined rotation + squeeze velocity (a, b) of
  :mod:`reynolds_sor` has the direction ψ = atan2(b, a). The Reynolds-BC film is
  positively homogeneous in that velocity, so the force of any state is

      F = 2 μ R³ L √(a² + b²)/c² · (F̂_r(ε, ψ) e_r + F̂_t(ε, ψ) e_t).

  F̂ is stored multiplied by (1 - ε²)² (smooth up to the table edge); steady running is
  ψ = 0 (F̂ = F̄/ε there).

The cache file is keyed by a hash of the solver code (reynolds_sor, reynolds_perturbation,
this module; docstrings and comments excluded) and the :class:`TableSpec`, so any change
of either rebuilds it on the next use.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import reynolds_perturbation as rp
from . import reynolds_sor as rs

_HERE = Path(__file__).resolve().parent
_SOURCES = ("reynolds_sor.py", "reynolds_perturbation.py", "bearing_tables.py")


def _eps_force_default():
    # denser towards ε -> 1, where the force grows fastest
    u = np.linspace(0.0, 1.0, 29)
    return tuple(float(v) for v in np.round(0.97 * np.sin(0.5 * np.pi * u), 6))


#: the parts of this module that make the numbers (the rest: I/O, look-ups, CasADi)
_TABLE_CODE = ("_eps_force_default", "TableSpec", "force_table_row", "_build_one_ld", "build_tables")


def _code_fingerprint(text: str, only: tuple[str, ...] | None = None) -> str:
    import ast
    tree = ast.parse(text)
    if only is not None:
        tree.body = [n for n in tree.body if getattr(n, "name", None) in only]
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
                and body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


@dataclass(frozen=True)
class TableSpec:
    """What the tables are solved for (part of the cache key, :meth:`key`).

    Attributes
    ----------
    ld : tuple of float
        L/D values [-], ascending: one pair of tables each.
    eps_coef : tuple of float
        Eccentricity ratios [-] of the coefficient table, ascending.
    eps_force : tuple of float
        Eccentricity ratios [-] of the force table, ascending (0 … 0.97).
    n_psi : int
        ψ intervals over 2π of the force table.
    m, n : int
        Circumferential and axial grid intervals of the FD solver (even).
    tol : float
        SOR convergence tolerance (ε0 of eq. 18 of :mod:`reynolds_sor`).
    """
    ld: tuple[float, ...] = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.85, 1.0, 1.25, 1.5)
    eps_coef: tuple[float, ...] = tuple(float(v) for v in np.round(np.linspace(0.05, 0.95, 37), 6))
    eps_force: tuple[float, ...] = field(default_factory=_eps_force_default)
    n_psi: int = 48                   #: ψ intervals over 2π
    m: int = 60
    n: int = 40
    tol: float = 1e-7

    def settings(self) -> rs.Settings:
        """The solver settings of the spec.

        Returns
        -------
        reynolds_sor.Settings
            Grid ``m`` × ``n`` and ``tol`` of this spec, the other settings at their defaults.
        """
        return rs.Settings(m=self.m, n=self.n, tol=self.tol)

    @property
    def psi(self) -> np.ndarray:
        """The ψ grid of the force table.

        Returns
        -------
        ndarray, shape (n_psi + 1,)
            ψ [rad], equally spaced over [0, 2π] (both ends included).
        """
        return np.linspace(0.0, 2 * np.pi, self.n_psi + 1)

    def key(self) -> str:
        """Hash of the solver code (the sources' syntax trees without docstrings, so that
        comments and documentation do not invalidate the cache) and of the spec.

        Returns
        -------
        str
            The first 16 hex digits of the SHA-256 (the cache file's name, :func:`table_path`).
        """
        h = hashlib.sha256()
        for name in _SOURCES:
            only = _TABLE_CODE if name == "bearing_tables.py" else None
            h.update(_code_fingerprint((_HERE / name).read_text(), only).encode())
        h.update(json.dumps(asdict(self), sort_keys=True).encode())
        return h.hexdigest()[:16]


@dataclass
class Tables:
    spec: TableSpec
    ld: np.ndarray            #: (nL,)
    eps_coef: np.ndarray      #: (nE,)
    Wbar: np.ndarray          #: (nL, nE)
    attitude: np.ndarray      #: (nL, nE) rad
    Khat: np.ndarray          #: (nL, nE, 4) cosimshaft frame, xx, xy, yx, yy
    Chat: np.ndarray          #: (nL, nE, 4)
    eps_force: np.ndarray     #: (nF,)
    psi: np.ndarray           #: (nP+1,)
    Fr: np.ndarray            #: (nL, nF, nP+1) F̂_r (1 - ε²)²
    Ft: np.ndarray            #: (nL, nF, nP+1) F̂_t (1 - ε²)²
    build_seconds: float = 0.0
    path: Path | None = None

    # ---- numpy look-ups (linear interpolation; the FMU has its own CasADi ones) ----
    def coefficients_at(self, ld: float, eps: float) -> dict:
        """The coefficient table at one point, linearly interpolated (in ε along each L/D
        row, then in L/D; W̄ through its logarithm).

        Parameters
        ----------
        ld : float
            L/D [-], inside the tables' L/D range.
        eps : float
            Eccentricity ratio [-], inside ``eps_coef``.

        Returns
        -------
        dict
            ``"Wbar"`` load number W c²/(μωR³L) [-], ``"attitude"`` [rad], ``"Kbar"``
            K c/W and ``"Cbar"`` C c ω/W (ndarray, shape (2, 2), cosimshaft frame, rows
            (xx, xy), (yx, yy)).

        Raises
        ------
        ValueError
            ``ld`` or ``eps`` outside the tables.
        """
        self.check_ld(ld)
        if not (self.eps_coef[0] <= eps <= self.eps_coef[-1]):
            raise ValueError(f"eps = {eps} outside the table [{self.eps_coef[0]}, {self.eps_coef[-1]}]")
        def at(arr):
            rows = np.array([np.interp(eps, self.eps_coef, arr[i]) for i in range(len(self.ld))])
            return float(np.interp(ld, self.ld, rows))
        Wb = math.exp(at(np.log(self.Wbar)))
        K = np.array([at(self.Khat[..., k]) for k in range(4)]).reshape(2, 2)
        C = np.array([at(self.Chat[..., k]) for k in range(4)]).reshape(2, 2)
        return {"Wbar": Wb, "attitude": at(self.attitude), "Kbar": K / Wb, "Cbar": C / Wb}

    def check_ld(self, ld: float) -> None:
        """Refuse an L/D outside the tables.

        Parameters
        ----------
        ld : float
            L/D [-].

        Raises
        ------
        ValueError
            ``ld`` outside [ld[0], ld[-1]].
        """
        if not (self.ld[0] <= ld <= self.ld[-1]):
            raise ValueError(f"L/D = {ld:.4g} outside the tables [{self.ld[0]}, {self.ld[-1]}]")


def force_table_row(eps: float, ld: float, psi: np.ndarray, settings: rs.Settings,
                    grid: rs.Grid | None = None) -> tuple[np.ndarray, np.ndarray]:
    """F̂_r, F̂_t (not scaled) at one ε for every ψ (warm-started along ψ).

    Parameters
    ----------
    eps : float
        Eccentricity ratio [-].
    ld : float
        L/D [-].
    psi : ndarray, shape (k,)
        Directions ψ = atan2(b, a) [rad] of the right-hand side 3 sin(θ + ψ).
    settings : reynolds_sor.Settings
        FD grid and tolerance.
    grid : reynolds_sor.Grid, optional
        The grid of ``ld`` and ``settings`` (None: made here).

    Returns
    -------
    fr, ft : ndarray, shape (k,)
        Dimensionless film force along the line of centres and in the direction of
        rotation (not multiplied by (1 - ε²)² as stored in the tables).
    """
    grid = grid or rs.Grid.make(ld, settings)
    op = rs.Operator.make(grid, eps)
    fr, ft = np.empty(len(psi)), np.empty(len(psi))
    P = None
    for k, ps in enumerate(psi):
        P, _ = rs.sor(op, rs.rhs(grid, math.cos(ps), math.sin(ps)), P)
        fr[k], ft[k] = rs.force(grid, P)
    return fr, ft


def _build_one_ld(args):
    ld, spec = args
    st = spec.settings()
    grid = rs.Grid.make(ld, st)
    nE = len(spec.eps_coef)
    W, att = np.empty(nE), np.empty(nE)
    K, C = np.empty((nE, 4)), np.empty((nE, 4))
    for i, e in enumerate(spec.eps_coef):
        film = rs.solve_film(e, ld, settings=st, grid=grid)
        c = rp.coefficients(e, ld, st, film)
        W[i], att[i] = c.Wbar, c.attitude
        K[i], C[i] = (c.Kbar * c.Wbar).ravel(), (c.Cbar * c.Wbar).ravel()
    psi = spec.psi
    Fr = np.empty((len(spec.eps_force), len(psi)))
    Ft = np.empty_like(Fr)
    for i, e in enumerate(spec.eps_force):
        fr, ft = force_table_row(e, ld, psi[:-1], st, grid)
        scale = (1.0 - e * e) ** 2
        Fr[i, :-1], Ft[i, :-1] = fr * scale, ft * scale
        Fr[i, -1], Ft[i, -1] = Fr[i, 0], Ft[i, 0]
    return W, att, K, C, Fr, Ft


def build_tables(spec: TableSpec = TableSpec(), workers: int | None = None, progress=None) -> Tables:
    """Solve every table of ``spec`` (in ``workers`` processes, default: the CPU count).

    Parameters
    ----------
    spec : TableSpec
        What to solve.
    workers : int, optional
        Processes (one L/D each, at most ``len(spec.ld)``); None: the CPU count. More
        than one forks a :mod:`multiprocessing` pool.
    progress : callable, optional
        Called with each L/D value when its tables are done; only in the single-process
        path (``workers`` 1, or a single L/D).

    Returns
    -------
    Tables
        The tables, with ``build_seconds`` the wall time [s] and no ``path``.
    """
    t0 = time.perf_counter()
    jobs = [(ld, spec) for ld in spec.ld]
    workers = min(len(jobs), workers or os.cpu_count() or 1)
    if workers > 1:
        import multiprocessing as mp
        rs._load_kernel()   # compile once before forking
        with mp.get_context("fork").Pool(workers) as pool:
            parts = pool.map(_build_one_ld, jobs)
    else:
        parts = []
        for j in jobs:
            parts.append(_build_one_ld(j))
            if progress:
                progress(j[0])
    W, att, K, C, Fr, Ft = (np.array([p[k] for p in parts]) for k in range(6))
    return Tables(spec, np.array(spec.ld), np.array(spec.eps_coef), W, att, K, C,
                  np.array(spec.eps_force), spec.psi, Fr, Ft, time.perf_counter() - t0)


def table_path(spec: TableSpec = TableSpec()) -> Path:
    """Where the tables of ``spec`` are cached.

    Parameters
    ----------
    spec : TableSpec
        The spec (its :meth:`TableSpec.key` names the file).

    Returns
    -------
    Path
        ``cache_root()/tables/bearing_<key>.npz`` (the file need not exist).
    """
    return rs.cache_root() / "tables" / f"bearing_{spec.key()}.npz"


def save(t: Tables, path: Path) -> Path:
    """Write tables to a compressed ``.npz``, atomically (a temporary file in the same
    folder, renamed over ``path``); the folder is created if needed.

    Parameters
    ----------
    t : Tables
        The tables (their ``path`` is not written).
    path : Path
        The file.

    Returns
    -------
    Path
        ``path``.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
    os.close(fd)
    np.savez_compressed(tmp, spec=json.dumps(asdict(t.spec)), ld=t.ld, eps_coef=t.eps_coef, Wbar=t.Wbar,
                        attitude=t.attitude, Khat=t.Khat, Chat=t.Chat, eps_force=t.eps_force, psi=t.psi,
                        Fr=t.Fr, Ft=t.Ft, build_seconds=t.build_seconds)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    return path


def load(path: Path) -> Tables:
    """Read tables written by :func:`save`.

    Parameters
    ----------
    path : Path
        The ``.npz`` file.

    Returns
    -------
    Tables
        The tables, with ``path`` set to ``path``.

    Raises
    ------
    OSError, ValueError, KeyError
        From :func:`numpy.load` and the look-up of the arrays: the file is missing,
        unreadable, or not such a table file.
    """
    with np.load(path) as z:
        d = json.loads(str(z["spec"]))
        spec = TableSpec(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})
        return Tables(spec, z["ld"], z["eps_coef"], z["Wbar"], z["attitude"], z["Khat"], z["Chat"],
                      z["eps_force"], z["psi"], z["Fr"], z["Ft"], float(z["build_seconds"]), Path(path))


def get_tables(spec: TableSpec = TableSpec(), rebuild: bool = False, progress=None) -> Tables:
    """The cached tables for ``spec``, built (and saved) when missing or stale.

    Parameters
    ----------
    spec : TableSpec
        What the tables are for.
    rebuild : bool
        Build and save even when a readable cache file exists.
    progress : callable, optional
        Passed to :func:`build_tables` (called there only in the single-process path).

    Returns
    -------
    Tables
        Loaded from :func:`table_path`, or built with the default workers and saved
        there (an unreadable file is rebuilt); ``path`` set in both cases.
    """
    path = table_path(spec)
    if path.exists() and not rebuild:
        try:
            return load(path)
        except (OSError, ValueError, KeyError):
            pass   # unreadable: rebuild
    t = build_tables(spec, progress=progress)
    t.path = save(t, path)
    return t


# ---- CasADi look-ups (code-generated into the OilFilmBearing FMU) ----------------------------
N_BISECT = 60


def casadi_functions(t: Tables, interp: str = "bspline", ld_degree: int = 3) -> dict:
    """CasADi Functions on the tables (``interp``: "linear" or "bspline"), SI units,
    cosimshaft frame, p = (L, D, c, mu):

    * ``equilibrium(W, omega, p) -> (eps, attitude, x0, y0, K[4], C[4], status)``: the
      static equilibrium for the load W (N, on the journal in -y) and its coefficients
      (row-major xx, xy, yx, yy); status 0 ok, 1 L/D outside the tables, 2 ε above the
      table (W too large). Below the table's smallest ε the equilibrium is held there.
    * ``force(q[4], omega, p) -> F[2]`` and ``force_jac(q, omega, p) -> (F, K[4], C[4])``:
      the tabulated Reynolds-BC film force at the state q = (x, y, vx, vy) and its local
      linearisation K = -∂F/∂(x, y), C = -∂F/∂(vx, vy); ε is clamped to the table edge
      (the caller reports contact).

    W in N, omega in rad/s, p = (L [m], D [m], c [m], mu [Pa·s]), q in m and m/s;
    outputs eps [-], attitude [rad], x0, y0 [m], F [N], K [N/m], C [N·s/m].

    Parameters
    ----------
    t : Tables
        The tables (:func:`get_tables`).
    interp : str
        ``"linear"`` or ``"bspline"`` (casadi.interpolant).
    ld_degree : int
        B-spline degree along L/D (``bspline`` only; ε and ψ use degree 3).

    Returns
    -------
    dict of str to casadi.Function
        ``"equilibrium"``, ``"force"``, ``"force_jac"`` as above and the raw
        interpolants ``"coef"`` ((ε, L/D) → (ln W̄, attitude, K̂[4], Ĉ[4])) and
        ``"ftab"`` ((ε, ψ, L/D) → (F̂_r, F̂_t)·(1 - ε²)²).
    """
    import casadi as ca
    ld, ec = [float(v) for v in t.ld], [float(v) for v in t.eps_coef]
    coef_vals = np.concatenate([np.log(t.Wbar)[..., None], t.attitude[..., None], t.Khat, t.Chat], axis=2)
    # grid order (ε, L/D): first dimension fastest in CasADi's flattening
    opts = lambda n: {"degree": [3] * n + [ld_degree]} if interp == "bspline" else {}
    coef = ca.interpolant("bearing_coef", interp, [ec, ld], _flatten(coef_vals, (1, 0)), opts(1))
    fvals = np.stack([t.Fr, t.Ft], axis=-1)       # (nL, nF, nP+1, 2)
    ftab = ca.interpolant("bearing_force", interp, [[float(v) for v in t.eps_force], [float(v) for v in t.psi], ld],
                          _flatten(fvals, (1, 2, 0)), opts(2))

    W = ca.SX.sym("W")
    om = ca.SX.sym("omega")
    p = ca.SX.sym("p", 4)
    L, D, c, mu = p[0], p[1], p[2], p[3]
    R = 0.5 * D
    r_ld = L / D
    in_ld = ca.logic_and(r_ld >= ld[0], r_ld <= ld[-1])
    ldc = ca.fmin(ca.fmax(r_ld, ld[0]), ld[-1])
    Fs = mu * om * R**3 * L / c**2
    target = ca.log(ca.fmax(W / Fs, 1e-300))
    lo, hi = 0.0 * W + ec[0], 0.0 * W + ec[-1]
    too_big = coef(ca.vertcat(hi, ldc))[0] < target
    for _ in range(N_BISECT):
        mid = 0.5 * (lo + hi)
        below = coef(ca.vertcat(mid, ldc))[0] < target
        lo = ca.if_else(below, mid, lo)
        hi = ca.if_else(below, hi, mid)
    eps = 0.5 * (lo + hi)
    v = coef(ca.vertcat(eps, ldc))
    att = v[1]
    K = v[2:6] * Fs / c
    C = v[6:10] * Fs / (c * om)
    status = ca.if_else(in_ld, ca.if_else(too_big, 2, 0), 1)
    e = eps * c
    eqm = ca.Function("fd_equilibrium", [W, om, p], [eps, att, e * ca.sin(att), -e * ca.cos(att), K, C, status],
                      ["W", "omega", "p"], ["eps", "attitude", "x0", "y0", "K", "C", "status"])

    q = ca.SX.sym("q", 4)
    x, y, vx, vy = q[0], q[1], q[2], q[3]
    x = x + ca.if_else(x * x + y * y > (1e-9 * c) ** 2, 0.0, 1e-9 * c)   # as in bearing_short
    ecc = ca.sqrt(x * x + y * y)
    epsq = ca.fmin(ecc / c, float(t.eps_force[-1]))
    phi = ca.atan2(y, x)
    cp, sp = ca.cos(phi), ca.sin(phi)
    gs = 0.5 * om * x - vy
    gc = -0.5 * om * y - vx
    a = (gs * cp - gc * sp) / c
    b = (gs * sp + gc * cp) / c
    a = a + ca.if_else(a * a + b * b > 1e-30, 0.0, 1e-15)
    psi = ca.atan2(b, a)
    psi = psi + ca.if_else(psi < 0, 2 * np.pi, 0.0)
    fv = ftab(ca.vertcat(epsq, psi, ldc))
    scale = 2.0 * mu * R**3 * L * ca.sqrt(a * a + b * b) / c**2 / (1.0 - epsq * epsq) ** 2
    Fr, Ft = fv[0] * scale, fv[1] * scale
    F = ca.vertcat(Fr * cp - Ft * sp, Fr * sp + Ft * cp)
    J = ca.jacobian(F, q)
    Kq = -ca.vertcat(J[0, 0], J[0, 1], J[1, 0], J[1, 1])
    Cq = -ca.vertcat(J[0, 2], J[0, 3], J[1, 2], J[1, 3])
    force = ca.Function("fd_force", [q, om, p], [F], ["q", "omega", "p"], ["F"])
    force_jac = ca.Function("fd_force_jac", [q, om, p], [F, Kq, Cq], ["q", "omega", "p"], ["F", "K", "C"])
    return {"equilibrium": eqm, "force": force, "force_jac": force_jac, "coef": coef, "ftab": ftab}


def _flatten(vals: np.ndarray, grid_axes: tuple[int, ...]) -> list[float]:
    """Values for casadi.interpolant: ``vals`` has the grid axes first and the output
    axis last; ``grid_axes`` lists them in the interpolant's grid order. CasADi wants the
    first grid dimension fastest and the outputs contiguous per point."""
    nout = vals.shape[-1]
    v = np.transpose(vals, tuple(reversed(grid_axes)) + (vals.ndim - 1,))
    return v.reshape(-1, nout).reshape(-1).tolist()
