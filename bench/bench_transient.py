"""A direct-on-line start against steady running, side by side (issue target: a 10 s DOL
start of the default train in ≤ 2× the wall time of 10 s of steady running).

Each round runs the embedded ``startup-dol`` (the default train, MC, from standstill: the
induction-dq motor switched on at 0 s, unloaded until 1400 rpm) and then the ``default``
scenario (prescribed speed) over the same simulated time, in one process on the same
FMUs, and prints their wall times and the ratio; the median over the rounds last.

Measured (2 rounds, this 2-core machine, idle): 65.3 / 46.2 s and 58.5 / 45.4 s, median
1.35×.

Usage: python bench/bench_transient.py [--fmus build/fmus] [--stop-time 10] [--rounds 3]
"""
import argparse
import statistics
import time

from cosimshaft.cosim.master import Master
from cosimshaft.cosim.scenarios import load_system


def wall(name, fmus, stop):
    s = load_system(name)
    s.experiment.stop_time = stop
    t0 = time.perf_counter()
    Master(s, fmus, progress=False).run()
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmus", default="build/fmus")
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    ratios = []
    for r in range(a.rounds):
        dol = wall("startup-dol", a.fmus, a.stop_time)
        steady = wall("default", a.fmus, a.stop_time)
        ratios.append(dol / steady)
        print(f"round {r + 1}: startup-dol {dol:6.1f} s, default {steady:6.1f} s, DOL / steady {dol / steady:.2f}×")
    print(f"median DOL / steady {statistics.median(ratios):.2f}× over {a.rounds} rounds (target ≤ 2×)")


if __name__ == "__main__":
    main()
