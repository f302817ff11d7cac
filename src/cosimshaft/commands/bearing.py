"""``cosimshaft bearing coefficients | table``: the plain journal bearing on its own."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from cosimshaft.commands import length

KEYS = ("W", "S", "eps", "attitude_deg", "K", "C", "Kbar", "Cbar", "frame")


class BearingInputError(ValueError):
    pass


def _finite_positive(name, v):
    if v is None or not math.isfinite(v) or v <= 0:
        raise BearingInputError(f"--{name} = {v}: must be positive and finite")


def compute(L, D, c, mu, rpm, eps=None, load=None, grid="60x40", method="fd") -> dict:
    """One operating point: the dictionary printed by ``bearing coefficients``."""
    from cosimshaft.physics import bearing_short as bs
    from cosimshaft.physics import reynolds_perturbation as rp
    from cosimshaft.physics import reynolds_sor as rs

    for name, v in (("L", L), ("D", D), ("c", c), ("mu", mu), ("rpm", rpm)):
        _finite_positive(name, v)
    if c >= 0.5 * D:
        raise BearingInputError(f"--c = {c} m must be smaller than the bore radius D/2 = {0.5 * D} m")
    if (eps is None) == (load is None):
        raise BearingInputError("give exactly one of --eps and --load")
    if eps is not None and not (math.isfinite(eps) and 0 < eps < 1):
        raise BearingInputError(f"--eps = {eps}: the eccentricity ratio must be in (0, 1)")
    if load is not None:
        _finite_positive("load", load)
    omega = rpm * 2 * math.pi / 60
    if method == "short":
        if eps is None:
            eps = float(bs.eccentricity_from_load(load, L, D, c, mu, omega))
        W = float(bs.load_capacity(eps, L, D, c, mu, omega))
        Kb, Cb = bs.dimensionless_coefficients(eps)
        att = float(bs.attitude_angle(eps))
    elif method == "fd":
        try:
            st = rs.Settings.parse_grid(grid)
        except ValueError as exc:
            raise BearingInputError(str(exc)) from None
        ld = L / D
        if eps is None:
            try:
                eps = rs.eccentricity_for_load(load, L, D, c, mu, omega, st, eps_max=0.98).eps
            except ValueError as exc:
                raise BearingInputError(str(exc)) from None
        co = rp.coefficients(eps, ld, st)
        W = co.Wbar * rs.force_scale(L, D, c, mu, omega)
        Kb, Cb, att = co.Kbar, co.Cbar, co.attitude
    else:
        raise BearingInputError(f"--method {method!r}: fd or short")
    K, C = Kb * W / c, Cb * W / (c * omega)
    return {"W": float(W), "S": float(rs.sommerfeld_number(W, L, D, c, mu, omega)), "eps": float(eps),
            "attitude_deg": math.degrees(att), "K": K.tolist(), "C": C.tolist(),
            "Kbar": np.asarray(Kb).tolist(), "Cbar": np.asarray(Cb).tolist(),
            "frame": ("x horizontal (cylinder axis), y vertical up, static load on the journal in -y, "
                      "rotation from +x to +y; dF = -K dq - C dq'; Kbar = K c/W, Cbar = C c omega/W")}


def _mat(name, M, unit):
    return (f"{name} [{unit}]  (rows x, y; columns x, y)\n"
            + "\n".join("    " + "  ".join(f"{v:+.6e}" for v in row) for row in M))


def cmd_coefficients(a) -> int:
    try:
        r = compute(a.L, a.D, a.c, a.mu, a.rpm, a.eps, a.load, a.grid, a.method)
    except BearingInputError as exc:
        print(f"cosimshaft bearing: error: {exc}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps({k: r[k] for k in KEYS}))
        return 0
    print(f"method {a.method}" + (f", grid {a.grid}" if a.method == "fd" else ""))
    print(f"W = {r['W']:.6g} N   S = {r['S']:.6g}   eps = {r['eps']:.6g}   attitude = {r['attitude_deg']:.4f} deg")
    print(_mat("K", r["K"], "N/m"))
    print(_mat("C", r["C"], "N.s/m"))
    print(_mat("Kbar = K c/W", r["Kbar"], "-"))
    print(_mat("Cbar = C c omega/W", r["Cbar"], "-"))
    print(f"frame: {r['frame']}")
    return 0


def cmd_table(a) -> int:
    from cosimshaft.physics import bearing_tables as bt

    kw = {}
    try:
        if a.grid:
            from cosimshaft.physics.reynolds_sor import Settings
            s = Settings.parse_grid(a.grid)
            kw.update(m=s.m, n=s.n)
        if a.ld:
            kw["ld"] = tuple(float(v) for v in a.ld.split(","))
            if any(not (math.isfinite(v) and v > 0) for v in kw["ld"]):
                raise ValueError("--ld values must be positive")
    except ValueError as exc:
        print(f"cosimshaft bearing: error: {exc}", file=sys.stderr)
        return 2
    spec = bt.TableSpec(**kw)
    path = bt.table_path(spec)
    if a.info and not path.exists():
        print(f"no table cached for these settings (would be {path})")
        return 1
    t = bt.get_tables(spec, rebuild=a.rebuild)
    print(f"tables: {t.path}")
    print(f"  built in {t.build_seconds:.1f} s; grid {spec.m}x{spec.n}, tol {spec.tol:g}")
    print(f"  L/D: {', '.join(f'{v:g}' for v in t.ld)}")
    print(f"  coefficients: eps {t.eps_coef[0]:g} .. {t.eps_coef[-1]:g} ({len(t.eps_coef)} points)")
    print(f"  force: eps {t.eps_force[0]:g} .. {t.eps_force[-1]:g} ({len(t.eps_force)}) x psi "
          f"{len(t.psi) - 1} intervals over 360 deg")
    ld = a.show if a.show is not None else float(t.ld[len(t.ld) // 2])
    try:
        t.check_ld(ld)
    except ValueError as exc:
        print(f"cosimshaft bearing: error: {exc}", file=sys.stderr)
        return 2
    print(f"\n  L/D = {ld:g} (cosimshaft frame; Kbar = K c/W, Cbar = C c omega/W)")
    print("   eps      S        att_deg   Kxx      Kxy      Kyx      Kyy      Cxx      Cxy      Cyx      Cyy")
    for e in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9):
        v = t.coefficients_at(ld, e)
        vals = np.concatenate([v["Kbar"].ravel(), v["Cbar"].ravel()])
        print(f"   {e:4.2f}  {1 / (math.pi * v['Wbar']):8.4g}  {math.degrees(v['attitude']):7.3f}  "
              + "  ".join(f"{x:7.3f}" for x in vals))
    if a.plots:
        from cosimshaft.analysis.bearing_plots import bearing_plots
        for p in bearing_plots(t, Path(a.plots), ld):
            print(f"wrote {p}")
    return 0


def register(sub) -> None:
    b = sub.add_parser("bearing", help="plain journal bearing: coefficients, tables, plots")
    bs = b.add_subparsers(dest="bearing_cmd", required=True)
    c = bs.add_parser("coefficients", help="load, Sommerfeld number, attitude, K and C at one point",
                      description="Load, Sommerfeld number, attitude angle, stiffness K and damping C of "
                                  "the plain journal bearing at one operating point. Lengths (--L, --D, "
                                  "--c) are in metres, or take a unit: m, cm, mm, um (µm), e.g. "
                                  "--L 48.2mm --D 89mm --c 0.1mm.")
    c.add_argument("--L", type=length, required=True, metavar="LENGTH",
                   help="land length [m; or with a unit: 48.2mm]")
    c.add_argument("--D", type=length, required=True, metavar="LENGTH",
                   help="bore diameter [m; or with a unit: 89mm]")
    c.add_argument("--c", type=length, required=True, metavar="LENGTH",
                   help="radial clearance [m; or with a unit: 0.1mm, 100um]")
    c.add_argument("--mu", type=float, required=True, help="dynamic viscosity [Pa.s]")
    c.add_argument("--rpm", type=float, required=True, help="journal speed [rev/min]")
    g = c.add_mutually_exclusive_group(required=True)
    g.add_argument("--eps", type=float, help="eccentricity ratio e/c")
    g.add_argument("--load", type=float, help="static load [N] (on the journal in -y)")
    c.add_argument("--grid", default="60x40", help="FD grid MxN (circumferential x axial), default 60x40")
    c.add_argument("--method", choices=("fd", "short"), default="fd",
                   help="fd: finite bearing (FD + SOR, Reynolds BC); short: closed form")
    c.add_argument("--json", action="store_true", help="one JSON object: " + ", ".join(KEYS))
    c.set_defaults(fn=cmd_coefficients)
    t = bs.add_parser("table", help="build (if needed) and inspect the cached bearing tables")
    t.add_argument("--rebuild", action="store_true", help="rebuild even if cached")
    t.add_argument("--info", action="store_true", help="only inspect; do not build")
    t.add_argument("--grid", default=None, help="FD grid MxN (default 60x40)")
    t.add_argument("--ld", default=None, help="comma-separated L/D values (default: the FMU's set)")
    t.add_argument("--show", type=float, default=None, help="L/D whose coefficients to print")
    t.add_argument("--plots", default=None, help="folder for the pressure/coefficient/locus plots")
    t.set_defaults(fn=cmd_table)
