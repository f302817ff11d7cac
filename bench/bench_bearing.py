"""Bearing benchmarks, side by side in one run (the issue's performance targets).

    python bench/bench_bearing.py [--no-ross] [--no-table]

1. one 60×40 Reynolds-BC solve (projected SOR; C kernel and numpy red-black)   ≤ 5 ms
2. force + 8 coefficients at one ε vs ROSS ``FluidFlow`` at an equal grid (60 × 41 nodes,
   ``calculate_oil_film_force`` + ``calculate_stiffness_and_damping_coefficients``) ≥ 20×
   (ROSS is a bench-only extra: ``pip install -e '.[bench]'``)
3. the full default table set, rebuilt from scratch in a temporary cache  ≤ 60 s
4. the OilFilmBearing FMU through fmpy, per set + doStep + get               ≤ 10 µs
   (FMU2Slave methods, and fmpy's raw fmi2* ctypes calls with prebuilt arrays)
"""
from __future__ import annotations

import argparse
import ctypes
import math
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

from cosimshaft.physics import bearing_tables as bt
from cosimshaft.physics import reynolds_perturbation as rp
from cosimshaft.physics import reynolds_sor as rs

L, D, C_R, MU, RPM = 0.0482, 0.089, 0.10e-3, 0.018, 1486.0
OM = RPM * math.pi / 30
LD = L / D
EPS = 0.6


def best(fn, n=20):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def bench_solve(rows):
    for backend in ("c", "numpy"):
        st = rs.Settings(backend=backend)
        rs.solve_film(EPS, LD, settings=st)
        t = best(lambda: rs.solve_film(EPS, LD, settings=st), 20 if backend == "c" else 5)
        f = rs.solve_film(EPS, LD, settings=st)
        rows.append((f"60x40 Reynolds-BC solve ({backend}, {f.info.iterations} sweeps)", t * 1e3, "ms",
                     "<= 5 ms" if backend == "c" else "(fallback)"))
    t = best(lambda: rp.coefficients(EPS, LD), 10)
    rows.append(("force + 8 coefficients at one eps (60x40)", t * 1e3, "ms", ""))
    return t


def bench_ross(rows, t_ours):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import contextlib
            import io
            with contextlib.redirect_stdout(io.StringIO()):
                from ross.bearings.fluid_flow import FluidFlow
                from ross.bearings.fluid_flow_coefficients import (
                    calculate_oil_film_force, calculate_stiffness_and_damping_coefficients)
    except Exception as exc:  # noqa: BLE001 - optional extra
        rows.append(("ROSS FluidFlow", float("nan"), "", f"not available ({type(exc).__name__})"))
        return
    att = rp.coefficients(EPS, LD).attitude
    R = 0.5 * D

    def ross():
        ff = FluidFlow(nz=41, ntheta=60, length=L, omega=OM, p_in=0.0, p_out=0.0, radius_rotor=R - C_R,
                       radius_stator=R, viscosity=MU, density=860.0, eccentricity=EPS * C_R,
                       attitude_angle=att, immediately_calculate_pressure_matrix_numerically=True)
        calculate_oil_film_force(ff)
        return calculate_stiffness_and_damping_coefficients(ff)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t = best(ross, 3)
        K, C = ross()
    rows.append(("ROSS FluidFlow force + K, C (60 x 41 nodes)", t * 1e3, "ms",
                 f"ours {t / t_ours:.0f}x faster (>= 20x)"))
    ours = rp.coefficients(EPS, LD)
    W = ours.Wbar * rs.force_scale(L, D, C_R, MU, OM)
    Ko, Co = ours.dimensional(W, C_R, OM)
    dK = max(abs(a - b) for a, b in zip(K, Ko.ravel())) / abs(Ko).max()
    dC = max(abs(a - b) for a, b in zip(C, Co.ravel())) / abs(Co).max()
    rows.append(("  ROSS (Gumbel condition) vs ours: max |dK|, |dC|", 100 * dK, "%",
                 f"C {100 * dC:.1f} % of the largest entry"))


def bench_tables(rows):
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["COSIMSHAFT_CACHE"] = tmp
        try:
            t0 = time.perf_counter()
            t = bt.get_tables(bt.TableSpec())
            dt = time.perf_counter() - t0
        finally:
            del os.environ["COSIMSHAFT_CACHE"]
    n = len(t.ld) * (len(t.eps_coef) * 5 + len(t.eps_force) * (len(t.psi) - 1))
    rows.append((f"full table set ({len(t.ld)} L/D, {n} solves, {os.cpu_count()} cores)", dt, "s", "<= 60 s"))


def bench_fmu(rows):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from cosimshaft.commands.build import build_definition
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_definition("oilfilm_bearing", Path(tmp))
        md = read_model_description(fmu)
        d = extract(fmu, unzipdir=Path(tmp) / "unz")
        vr = {v.name: v.valueReference for v in md.modelVariables}
        outs = ["Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy", "eps", "attitude", "h_min"]
        ins = ["x", "y", "vx", "vy", "omega"]
        for mode in ("linear", "nonlinear"):
            s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName="b")
            s.instantiate()
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.setString([vr["mode"]], [mode])
            s.exitInitializationMode()
            vi, vo = [vr[k] for k in ins], [vr[k] for k in outs]
            n = 20000
            u = [2.8e-5, -4.0e-5, 1e-3, 0.0, OM]
            t0 = time.perf_counter()
            for k in range(n):
                u[0] = 2.8e-5 + 1e-12 * k
                s.setReal(vi, u)
                s.doStep(k * 1e-4, 1e-4)
                s.getReal(vo)
            t_hi = (time.perf_counter() - t0) / n
            cvi = (ctypes.c_uint * 5)(*vi)
            cu = (ctypes.c_double * 5)(*u)
            cvo = (ctypes.c_uint * len(vo))(*vo)
            cy = (ctypes.c_double * len(vo))()
            comp = s.component
            t0 = time.perf_counter()
            for k in range(n, 2 * n):
                cu[0] = 2.8e-5 + 1e-12 * k
                s.fmi2SetReal(comp, cvi, 5, cu)
                s.fmi2DoStep(comp, k * 1e-4, 1e-4, 1)
                s.fmi2GetReal(comp, cvo, len(vo), cy)
            t_raw = (time.perf_counter() - t0) / n
            t0 = time.perf_counter()
            for k in range(2 * n, 3 * n):
                s.fmi2DoStep(comp, k * 1e-4, 1e-4, 1)
            t_step = (time.perf_counter() - t0) / n
            s.terminate()
            s.freeInstance()
            rows.append((f"FMU {mode} (fd) set+doStep+get, fmpy FMU2Slave", t_hi * 1e6, "us", "<= 10 us"))
            rows.append((f"FMU {mode} (fd) set+doStep+get, fmpy raw fmi2*", t_raw * 1e6, "us", "<= 10 us"))
            rows.append((f"FMU {mode} (fd) doStep alone (raw)", t_step * 1e6, "us", ""))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-ross", action="store_true")
    ap.add_argument("--no-table", action="store_true")
    a = ap.parse_args(argv)
    rows = []
    t_ours = bench_solve(rows)
    if not a.no_ross:
        bench_ross(rows, t_ours)
    if not a.no_table:
        bench_tables(rows)
    bench_fmu(rows)
    w = max(len(r[0]) for r in rows)
    print(f"bearing bench: L {L} m, D {D} m, c {C_R} m, mu {MU} Pa.s, {RPM:g} rpm, eps {EPS}")
    for name, v, unit, note in rows:
        print(f"  {name:<{w}}  {v:10.3f} {unit:<3} {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
