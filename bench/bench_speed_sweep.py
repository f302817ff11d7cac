"""The speed sweep's cost: 71 speeds (1300…1650 rpm by 5) of the default scenario's
linearised train, against one simulated second of the same scenario co-simulated, side by
side in one process (issue target: the 71 speeds in ≤ 5 s).

Measured (this 2-core machine, two runs): 2.0–2.2 s for the 71 speeds first in a process
(with building the linearisation), 0.9 s for a second sweep; one co-simulated second
4.0–5.6 s (ratios 0.39–0.49 first, 0.16–0.22 again). The lumped chain needs no film law;
on the spinning FE body a speed takes ≈ 0.7 s and its films' law builds the tables'
interpolants once (≈ 3.7 s).

Usage: python bench/bench_speed_sweep.py [--fmus build/fmus] [--scenario default]
"""
import argparse
import time

import numpy as np

from cosimshaft.analysis import speed_sweep as ss
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.scenarios import load_system


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmus", default="build/fmus")
    ap.add_argument("--scenario", default="default")
    a = ap.parse_args()
    rpms = np.arange(1300.0, 1651.0, 5.0)
    s = load_system(a.scenario)
    t0 = time.perf_counter()
    ss.speed_sweep(s, rpms)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    ss.speed_sweep(s, rpms)
    again = time.perf_counter() - t0
    s.experiment.stop_time = 1.0
    t0 = time.perf_counter()
    Master(s, a.fmus, progress=False).run()
    cosim = time.perf_counter() - t0
    print(f"{a.scenario}: speed sweep of {len(rpms)} speeds {first:.2f} s (first in the process), "
          f"{again:.2f} s (again); one co-simulated second {cosim:.2f} s; "
          f"sweep / co-simulated second {first / cosim:.2f} (first), {again / cosim:.2f} (again); target ≤ 5 s")


if __name__ == "__main__":
    main()
