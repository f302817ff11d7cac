"""Crank-train stepper cost, lumped vs FE shaft, side by side in one run.

The compiled stepper (one library serves both: the shaft's matrices are parameters) on the
default train with crosshead-pin clearance 0.10 mm at every pin, prescribed rotation at
1486 rpm, gas forces 20 kN·sin(ωt + phase), journals on fixed linear films (K, C of the
default bearing's order: Kxx 2e8, Kxy 5e7, Kyx −3e7, Kyy 3e8 N/m; Cxx 4e5, Cxy = Cyx 1e4,
Cyy 6e5 N·s/m, no force offset). For each shaft model it prints: substeps per
communication step (h·λ ≤ 1, on the FE body h·λ_bound ≤ FE_H_LAMBDA: the spinning FE body's bound on its films — its
apparent mass at the journals is 9–17 kg against the lumped 40 kg, and its shaft modes
and damping add), µs per substep and per communication step (``CrankTrain.step``, i.e.
with the Python side of a step), and the fe / lumped ratios (best of ``--rounds``
alternating rounds per model). Measured: 5.0 against 4.0 substeps (1.25×), 6.7× per
substep, 8.4× per step; whole runs: bench/bench_shaft_runs.py.

Usage: python bench/bench_shaft_models.py [--steps 2000] [--dt 1e-4] [--rounds 3]
"""
import argparse
import time
from dataclasses import replace

import numpy as np

from cosimshaft.fmubuild.cranktrain_c import CompiledStepper, cached_library
from cosimshaft.physics import crank_train as ct

FILM = [0.0, 0.0, 2e8, 5e7, -3e7, 3e8, 4e5, 1e4, 1e4, 6e5]


def run(model, lib, n_steps, dt):
    p = replace(ct.CrankTrainParams(), clearance=(1e-4,) * 4, shaft_model=model)
    m = ct.CrankTrain(p, library=lib)
    u = np.zeros(ct.NU)
    nb = len(ct.BEARING_PORTS)
    for j in range(ct.N_JOURNALS):
        u[2 + ct.N_THROWS + nb * j:2 + ct.N_THROWS + nb * (j + 1)] = FILM
    phase = np.arange(ct.N_THROWS) * np.pi / 2
    m.step(dt, u)                                   # first call: substep count, buffers
    n_sub = 0
    t0 = time.perf_counter()
    for k in range(n_steps):
        t = k * dt
        u[0], u[1] = p.omega0 * t, p.omega0
        u[2:2 + ct.N_THROWS] = 2e4 * np.sin(p.omega0 * t + phase)
        n_sub += m.step(dt, u)
    wall = time.perf_counter() - t0
    y = m.outputs()
    assert np.all(np.isfinite(y)), model
    return dict(sub=n_sub / n_steps, us_sub=1e6 * wall / n_sub, us_step=1e6 * wall / n_steps)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--dt", type=float, default=1e-4)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    lib = CompiledStepper(cached_library())
    # alternate the two models and keep each one's fastest round: the machine is shared
    res = {}
    for _ in range(a.rounds):
        for m in ("lumped", "fe"):
            r = run(m, lib, a.steps, a.dt)
            if m not in res or r["us_step"] < res[m]["us_step"]:
                res[m] = r
    print(f"compiled stepper, dt = {a.dt:g} s, {a.steps} steps, pin clearance 0.10 mm, fixed films, "
          f"best of {a.rounds} alternating rounds")
    print(f"{'shaft':>8} {'substeps/step':>14} {'µs/substep':>11} {'µs/step':>9}")
    for m, r in res.items():
        print(f"{m:>8} {r['sub']:14.1f} {r['us_sub']:11.2f} {r['us_step']:9.1f}")
    lu, f = res["lumped"], res["fe"]
    print(f"fe / lumped: substeps {f['sub'] / lu['sub']:.2f}×, per substep {f['us_sub'] / lu['us_sub']:.2f}×, "
          f"per step {f['us_step'] / lu['us_step']:.2f}×")


if __name__ == "__main__":
    main()
