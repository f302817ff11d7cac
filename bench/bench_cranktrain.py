"""Crank-train performance: co-simulation vs the monolithic reference, side by side in one run.

The default train (4 throws, crosshead-pin clearance 0.10 mm at every pin — set here if
the scenario does not — main journals on the oil films). For each communication step
(1e-4, 2e-4, 5e-4 s by default) the co-simulation is run twice:

* ``scenario``: as the scenario says (Gauss–Seidel, crank train first; the gas force
  coupled with its slope dF/dx; consistent start);
* ``held F``: the same with the slope connections dropped (gas force held over the
  step), to show what the slope coupling buys;

and for each run printed: real-time factor (stepping wall time / simulated time;
< 1 is faster than real time) and the same with the process's CPU time (what a quiet
2-core machine's wall time would be; this machine is shared, so the wall-time RTF
varies with the load), the compiled stepper's cost per simulated second (time
inside ``CompiledStepper.step``, measured in this process: the pythonfmu CrankTrain runs
in this interpreter), where the stepping time goes (per FMU from the master's timers,
master overhead = the rest), the wall-time ratio co-simulation / monolithic (stepping
only, set-up excluded on both sides) and the error of peak coupling torques and ζ
against the monolithic reference at h = 5 µs — per-revolution statistics (means over the
last 16 revolutions of each revolution's peak and ζ, analysis.metrics.revolution_stats)
on the 2e-4 s record grid: with pin clearance one window's extremes are chaotic.

Usage: python bench/bench_cranktrain.py [--fmus build/fmus] [--stop-time 1.0]
                                        [--steps 1e-4,2e-4,5e-4]
"""
import argparse
import time
from pathlib import Path

import numpy as np

from cosimshaft.analysis.metrics import revolution_stats
from cosimshaft.cli import load_system
from cosimshaft.cosim import monolithic as mono
from cosimshaft.cosim.master import Master, MasterError
from cosimshaft.cosim.results import Result
from cosimshaft.fmubuild import cranktrain_c

KEYS = (("crank.T_motor_end", "T_me"), ("crank.T_crank_end", "T_ce"), ("zeta", "zeta"))
GRID = 2e-4      # s: common grid of the statistics (ζ depends on where a spiky speed is sampled)


def stats(r, T: float) -> dict:
    t = np.arange(0.0, T + 0.5 * GRID, GRID)
    t = t[t <= r.time[-1] + 1e-12]
    sig = {k: np.interp(t, r.time, r[k]) for k, _ in KEYS[:2]}
    return revolution_stats(t, np.interp(t, r.time, r["crank.omegaj_1"]), sig, 16)


class StepperClock:
    """Accumulates the time spent in CompiledStepper.step (every instance in the process)."""

    def __init__(self):
        self.seconds, self.calls, self.substeps = 0.0, 0, 0
        orig = cranktrain_c.CompiledStepper.step

        def step(inner, x, u, p, h, n):
            t0 = time.perf_counter()
            try:
                return orig(inner, x, u, p, h, n)
            finally:
                self.seconds += time.perf_counter() - t0
                self.calls += 1
                self.substeps += n

        cranktrain_c.CompiledStepper.step = step

    def reset(self):
        self.seconds, self.calls, self.substeps = 0.0, 0, 0


def system(stop: float, h: float, tuned: bool):
    s = load_system("default")
    for i in range(1, 5):
        if not s.components["crank"].parameters.get(f"clearance_{i}"):
            s.set(f"crank.clearance_{i}", 1e-4)
    ex = s.experiment
    ex.stop_time, ex.step_size = stop, h
    k = max(1, round(2e-4 / h))
    ex.record_interval = h * k
    if tuned:   # the comparison row: gas force held over the step (slope connections dropped)
        s.connections = [c for c in s.connections if not c.src.startswith("gas.dFdx")]
    return s


def cosim(s, fmu_dir, clock: StepperClock):
    """Run with set-up and stepping timed apart; (result, stepping wall s, set-up s)."""
    ex = s.experiment
    m = Master(s, fmu_dir, progress=False)
    t0 = time.perf_counter()
    m.initialize()
    setup = time.perf_counter() - t0
    n = int(round((ex.stop_time - ex.start_time) / ex.step_size))
    every = int(round(ex.record_interval / ex.step_size))
    res = Result(s.name, m.out_names, m.out_units, n // every + 1)
    res.record(ex.start_time, m.Y)
    clock.reset()
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(n):
        m.do_step(ex.start_time + k * ex.step_size, ex.step_size)
        if (k + 1) % every == 0:
            res.record(ex.start_time + (k + 1) * ex.step_size, m.Y)
    wall = time.perf_counter() - t0
    res.cpu_s = time.process_time() - c0
    res.wall_time_s = wall
    res.macro_steps = n
    res.fmu_seconds = {name: i.seconds for name, i in m.instances.items()}
    m._terminate()
    return res, wall, setup


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmus", default="build/fmus")
    ap.add_argument("--stop-time", type=float, default=1.0)
    ap.add_argument("--steps", default="1e-4,2e-4,5e-4", help="communication steps [s]")
    a = ap.parse_args()
    clock = StepperClock()
    steps = [float(v) for v in a.steps.split(",")]
    T = a.stop_time

    ref_sys = system(T, steps[0], False)
    ref_sys.experiment.record_interval = GRID
    t0 = time.perf_counter()
    ref = mono.run_monolithic(ref_sys, step=5e-6)
    mono_total = time.perf_counter() - t0
    mono_wall = ref.fmu_seconds["monolithic"]
    ref_s = stats(ref, T)
    print(f"default train, 4 throws, pin clearance 0.10 mm, bearings "
          f"{'in' if 'bearing1.Fx' in ref else 'OUT'}; {T:g} s simulated")
    print(f"monolithic reference: RK4 h = {ref.step:.3g} s, {ref.macro_steps} steps, "
          f"integration {mono_wall:.2f} s (RTF {mono_wall / T:.3f}), set-up {mono_total - mono_wall:.2f} s; "
          f"per-revolution peaks {ref_s['crank.T_motor_end']:.1f} / {ref_s['crank.T_crank_end']:.1f} N·m, "
          f"zeta {ref_s['zeta']:.5f}")
    head = (f"{'step':>7} {'coupling':>10} {'RTF':>6} {'CPU RTF':>7} {'stepper/s':>9} {'co/mono':>7} "
            + " ".join(f"{lab + ' err':>9}" for _, lab in KEYS) + "   where the stepping time goes")
    half_sys = system(T, steps[0], False)
    half_sys.experiment.record_interval = GRID
    half = stats(mono.run_monolithic(half_sys, step=ref.step / 2), T)
    print(f"monolithic at h/2 = {ref.step / 2:.3g} s (the reference's own step sensitivity): "
          + ", ".join(f"{lab} {half[k] / ref_s[k] - 1:+.2%}" for k, lab in KEYS))
    print(head)
    for h in steps:
        for tuned in (False, True):
            label = "held F" if tuned else "scenario"
            try:
                res, wall, setup = cosim(system(T, h, tuned), Path(a.fmus), clock)
            except MasterError as exc:
                print(f"{h:7.0e} {label:>10}   failed: {str(exc)[:150]}")
                continue
            s = stats(res, T)
            errs = " ".join(f"{s[k] / ref_s[k] - 1:+9.2%}" for k, _ in KEYS)
            fmu = dict(sorted(res.fmu_seconds.items(), key=lambda kv: -kv[1]))
            overhead = wall - sum(fmu.values())
            br = sum(v for k, v in fmu.items() if k.startswith("bearing"))
            parts = [f"crank {fmu.get('crank', 0) / wall:.0%} (stepper {clock.seconds / wall:.0%})",
                     f"gas {fmu.get('gas', 0) / wall:.0%}", f"motor {fmu.get('motor', 0) / wall:.0%}",
                     f"bearings {br / wall:.0%}", f"master {overhead / wall:.0%}"]
            print(f"{h:7.0e} {label:>10} {wall / T:6.3f} {res.cpu_s / T:7.3f} "
                  f"{clock.seconds / T:8.3f}s {wall / mono_wall:7.2f} {errs}   " + ", ".join(parts)
                  + f"; {clock.substeps / max(clock.calls, 1):.1f} substeps/step, set-up {setup:.2f} s")
    print("RTF = stepping wall / simulated time (< 1: faster than real time); CPU RTF = the "
          "same with the process's CPU time; stepper/s = "
          "seconds inside CompiledStepper.step per simulated second; co/mono = stepping wall "
          "time ratio; err = co-simulation vs monolithic reference")


if __name__ == "__main__":
    main()
