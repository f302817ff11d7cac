"""Whole co-simulation runs, lumped crankshaft against the spinning FE body, side by side.

Each round runs a scenario on the lumped shaft, then the same scenario on the FE body
(``shaft_model`` set on its CrankTrain, ``fe_stepper`` auto: the films' damping implicit
where that is cheaper), then on the FE body all-RK4 (``fe_stepper = rk4``), in one process
on the same FMUs, and prints the wall time per simulated second of each, the fe / lumped
ratio of every round and their median (target ≤ 2×), and fe-rk4 / fe. Scenarios:
``default`` (MC: pin clearance, linear films) and ``sbc`` (the nonlinear
finite-difference films).

Measured (2 rounds of 1 s, this 2-core machine): default 0.81× (lumped 3.55–3.62 s/s, fe
2.70–3.10, fe all-RK4 8.92–9.23: 3.0–3.3× fe), sbc 0.61× (lumped 3.12–3.21, fe 1.87–1.98,
fe all-RK4 9.35–9.52: 4.7–5.1× fe). An earlier run of 3 rounds without the rk4 column:
0.76× and 0.59×. All-RK4 had been 1.96× on default (farm-bench on the CLI runs) and
2.6–3.6× on sbc: the films' damping on the journals' 9–17 kg set the substeps.

Usage: python bench/bench_shaft_runs.py [--fmus build/fmus] [--stop-time 1.0] [--rounds 3]
       [--scenarios default,sbc]
"""
import argparse
import statistics
import time

from cosimshaft.cosim.master import Master
from cosimshaft.cosim.scenarios import load_system


def wall_per_second(name, shaft_model, fmus, stop, fe_stepper="auto"):
    s = load_system(name)
    for comp, c in s.components.items():
        if c.fmu == "CrankTrain":
            s.set(f"{comp}.shaft_model", shaft_model)
            s.set(f"{comp}.fe_stepper", fe_stepper)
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
            fe_rk4 = wall_per_second(name, "fe", a.fmus, a.stop_time, "rk4")
            ratios.append(fe / lu)
            print(f"{name} round {r + 1}: lumped {lu:6.2f} s/s, fe {fe:6.2f} s/s, fe / lumped {fe / lu:.2f}×; "
                  f"fe all-RK4 {fe_rk4:6.2f} s/s, {fe_rk4 / fe:.2f}× fe")
        print(f"{name}: median fe / lumped {statistics.median(ratios):.2f}× over {a.rounds} rounds (target ≤ 2×)")


if __name__ == "__main__":
    main()
