"""Master overhead on the default system, measured side by side in one run.

For the same FMU instances, blocks of macro steps are timed alternately
  (a) through Master.do_step (gather inputs, extrapolation, set/doStep/get per FMU,
      per-FMU timing, finite check), and
  (b) as the bare FMU calls the master makes: one fmi2SetReal, fmi2DoStep, fmi2GetReal
      per FMU with the same preallocated arrays, plus the one value copy any host must
      do (outputs → inputs, a numpy gather per FMU) so that both kinds of block simulate
      the same, physically consistent system;
and the ratio (a)/(b) is printed. Target: ≤ 1.3.

Usage: python bench/bench_master.py [--fmus build/fmus] [--steps 3000] [--blocks 6]
"""
import argparse
import time
from pathlib import Path

from cosimshaft.cli import DEFAULT_SCENARIO
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.system import System


def bare_step(Y, insts, t, h):
    for inst in insts:                      # Jacobi: all inputs from the previous point
        if inst.n_in:
            inst.in_buf[:] = Y[inst.in_src]
    for inst in insts:
        fmu = inst.fmu
        if inst.n_in:
            fmu.fmi2SetReal(fmu.component, inst.in_vr_c, inst.n_in, inst.in_c)
        fmu.fmi2DoStep(fmu.component, t, h, 1)
        if inst.n_out:
            fmu.fmi2GetReal(fmu.component, inst.out_vr_c, inst.n_out, inst.out_c)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmus", default="build/fmus")
    ap.add_argument("--steps", type=int, default=2000, help="macro steps per block")
    ap.add_argument("--blocks", type=int, default=6, help="blocks of each kind, interleaved")
    a = ap.parse_args()
    system = System.from_toml(DEFAULT_SCENARIO)
    h = system.experiment.step_size
    system.experiment.stop_time = 2 * a.blocks * a.steps * h + 1.0
    m = Master(system, Path(a.fmus), progress=False)
    m.initialize()
    insts = m._stepping
    t = 0.0
    for _ in range(200):                    # warm-up: start transient, caches
        m.do_step(t, h)
        t += h
    master_s = bare_s = 0.0
    for _ in range(a.blocks):
        t0 = time.perf_counter()
        for _ in range(a.steps):
            m.do_step(t, h)
            t += h
        master_s += time.perf_counter() - t0
        t0 = time.perf_counter()
        for _ in range(a.steps):
            bare_step(m.Y, insts, t, h)
            t += h
        bare_s += time.perf_counter() - t0
    m._terminate()
    n = a.blocks * a.steps
    per_master, per_bare = master_s / n * 1e6, bare_s / n * 1e6
    print(f"default system, {len(insts)} FMUs, {n} macro steps of each kind, step {h:g} s")
    print(f"  master      {per_master:8.1f} us per macro step")
    print(f"  bare calls  {per_bare:8.1f} us per macro step")
    print(f"  ratio master/bare = {per_master / per_bare:.3f}  (target <= 1.3)")


if __name__ == "__main__":
    main()
