"""Flexible-crankshaft modal analysis timings and the Table-4-like table of our machine.

Times (a) FE model build + Craig–Bampton reduction + undamped and damped modal analysis
of the default train (target < 10 s) and (b) a Campbell sweep over 50 speeds (SBC, film
coefficients at each speed; target < 30 s); prints the first 10 modes for CPC, SBC and MC
(like the paper's Table 4) and the reduced-vs-full error of the free-free crankshaft.

Usage: python bench/bench_modal.py [--modes 10] [--cb-modes 24]
"""
import argparse
import time

import numpy as np
import scipy.linalg as sl

from cosimshaft.physics import craig_bampton as cbm, crankshaft_fe as fe, modal


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--modes", type=int, default=10)
    ap.add_argument("--cb-modes", type=int, default=24)
    a = ap.parse_args()

    t0 = time.perf_counter()
    model = fe.CrankshaftGeometry.default().build()
    t1 = time.perf_counter()
    shaft = cbm.reduced_crankshaft(model=model, n_modes=a.cb_modes)
    t2 = time.perf_counter()
    b = modal.TrainBuilder(modal.TrainSpec(n_modes_cb=a.cb_modes), shaft=shaft)
    res = {c: modal.analyse(c, 1486.0, a.modes, builder=b) for c in ("CPC", "SBC", "MC")}
    t3 = time.perf_counter()
    print(f"FE model: {model.ndof} DOFs, {len(model.elements)} beams, {len(model.masses)} lumped masses, "
          f"{model.mass_total():.1f} kg, {model.inertia_about_axis():.3f} kg·m² about the axis")
    print(f"timings: FE build {t1 - t0:.2f} s, Craig–Bampton ({len(shaft.dofs)} DOFs) {t2 - t1:.2f} s, "
          f"3 cases undamped + damped {t3 - t2:.2f} s; total {t3 - t0:.2f} s (target < 10 s)")

    rpms = np.linspace(0.25 * 1486, 2.0 * 1486, 50)
    t4 = time.perf_counter()
    modal.campbell_sweep(rpms, "SBC", a.modes, builder=b)
    t5 = time.perf_counter()
    print(f"Campbell sweep, 50 speeds (SBC): {t5 - t4:.2f} s (target < 30 s)")

    full = np.sqrt(np.clip(sl.eigh(model.K, model.M, eigvals_only=True), 0, None))[6:16] / (2 * np.pi)
    red = np.sqrt(np.clip(sl.eigh(shaft.K, shaft.M, eigvals_only=True), 0, None))[6:16] / (2 * np.pi)
    print("free-free crankshaft, full vs Craig–Bampton [Hz]:")
    for f, r in zip(full, red):
        print(f"  {f:9.2f} {r:9.2f}  {100 * (r / f - 1):+.3f} %")

    print("\nTable 4 for the default machine (undamped, 1486 rpm)")
    print("order | " + " | ".join(f"{c}: f [Hz], mode" for c in res))
    for i in range(a.modes):
        print(f"{i + 1:5d} | " + " | ".join(f"{res[c][0][i].f_hz:8.2f} {res[c][0][i].label:<16s}" for c in res))


if __name__ == "__main__":
    main()
