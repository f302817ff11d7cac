"""Whole co-simulation runs, lumped crankshaft against the spinning FE body, side by side.

Each round runs a scenario on the lumped shaft and then the same scenario on the FE body
(``shaft_model`` set on its CrankTrain), in one process on the same FMUs, and prints the
wall time per simulated second of each and the fe / lumped ratio of every round and their
median (the issue's target: ≤ 2×). Scenarios: ``default`` (MC: pin clearance, linear
films) and ``sbc`` (the nonlinear finite-difference films).

Measured (6 rounds of 1 s, this 2-core machine): default 1.96× (farm-bench on the CLI
runs: median 1.96, 1.73…2.09); the nonlinear films cost more on the body (its journals'
apparent mass, 9–17 kg against the lumped 40 kg, sets the substeps): sbc ≈ 3.6×.

Usage: python bench/bench_shaft_runs.py [--fmus build/fmus] [--stop-time 1.0] [--rounds 3]
       [--scenarios default,sbc]
"""
import argparse
import statistics
import time

from cosimshaft.cosim.master import Master
from cosimshaft.cosim.scenarios import load_system


def wall_per_second(name, shaft_model, fmus, stop):
    s = load_system(name)
    for comp, c in s.components.items():
        if c.fmu == "CrankTrain":
            s.set(f"{comp}.shaft_model", shaft_model)
    s.experiment.stop_time = stop
    t0 = time.perf_counter()
    Master(s, fmus, progress=False).run()
    return (time.perf_counter() - t0) / stop


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmus", default="build/fmus")
    ap.add_argument("--stop-time", type=float, default=1.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--scenarios", default="default,sbc")
    a = ap.parse_args()
    for name in a.scenarios.split(","):
        ratios = []
        for r in range(a.rounds):
            lu = wall_per_second(name, "lumped", a.fmus, a.stop_time)
            fe = wall_per_second(name, "fe", a.fmus, a.stop_time)
            ratios.append(fe / lu)
            print(f"{name} round {r + 1}: lumped {lu:6.2f} s/s, fe {fe:6.2f} s/s, fe / lumped {fe / lu:.2f}×")
        print(f"{name}: median fe / lumped {statistics.median(ratios):.2f}× over {a.rounds} rounds (target ≤ 2×)")


if __name__ == "__main__":
    main()
