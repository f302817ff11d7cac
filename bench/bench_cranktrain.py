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
varies with the load), where the stepping time goes (per FMU from the master's timers,
master overhead = the rest), the wall-time ratio co-simulation / monolithic (stepping
only, set-up excluded on both sides) and the error of peak coupling torques and ζ
against the monolithic reference at h = 5 µs — per-revolution statistics (means over the
last 16 revolutions of each revolution's peak and ζ, analysis.metrics.revolution_stats)
on the 2e-4 s record grid: with pin clearance one window's extremes are chaotic.

Then, per step, the overhead of our master: the same system with Jacobi coupling (inputs
held, no extrapolation) run by our master and by a plain C master
(``tests/c_host/fmi2_system.c``: the same FMUs, the same FMI calls, the same rows, in a
C loop with no Python in the process) one after the other; "compiled physics alone" is
that C loop's stepping time. The C host writes 3 signals per recorded row as text, our
master stores every output; both record on the same grid. The last line is the ratio
at 1e-4 s, the default scenario's step.

Usage: python bench/bench_cranktrain.py [--fmus build/fmus] [--stop-time 1.0]
                                        [--steps 1e-4,2e-4,5e-4]
"""
import argparse
import copy
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cosimshaft import reference as mono
from cosimshaft.analysis.metrics import revolution_stats
from cosimshaft.cli import load_system
from cosimshaft.cosim.master import Master, MasterError
from cosimshaft.cosim.results import Result

C_HOST = Path(__file__).resolve().parents[1] / "tests" / "c_host"
sys.path.insert(0, str(C_HOST))
from c_host_build import compile_host  # noqa: E402
from system_file import write_system_file  # noqa: E402

KEYS = (("crank.T_motor_end", "T_me"), ("crank.T_crank_end", "T_ce"), ("zeta", "zeta"))
GRID = 2e-4      # s: common grid of the statistics (ζ depends on where a spiky speed is sampled)


def stats(r, T: float) -> dict:
    t = np.arange(0.0, T + 0.5 * GRID, GRID)
    t = t[t <= r.time[-1] + 1e-12]
    sig = {k: np.interp(t, r.time, r[k]) for k, _ in KEYS[:2]}
    return revolution_stats(t, np.interp(t, r.time, r["crank.omegaj_1"]), sig, 16)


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


def cosim(s, fmu_dir):
    """Run with set-up and stepping timed apart; (result, stepping wall s, set-up s)."""
    ex = s.experiment
    m = Master(s, fmu_dir, progress=False)
    t0 = time.perf_counter()
    m.initialize()
    setup = time.perf_counter() - t0
    n = int(round((ex.stop_time - ex.start_time) / ex.step_size))
    every = int(round(ex.record_interval / ex.step_size))
    m.progress = False
    res = Result(s.name, m.out_names, m.out_units, n // every + 1)
    res.record(ex.start_time, m.Y)
    t0, c0 = time.perf_counter(), time.process_time()
    m._loop(res)                        # the master's own loop (the compiled one)
    wall = time.perf_counter() - t0
    res.cpu_s = time.process_time() - c0
    res.wall_time_s = wall
    res.macro_steps = n
    res.fmu_seconds = {name: i.seconds for name, i in m.instances.items()}
    m._terminate()
    return res, wall, setup


def jacobi(s):
    """The system with Jacobi coupling, inputs held (what the C host does)."""
    s = copy.deepcopy(s)
    s.experiment.algorithm, s.experiment.extrapolation = "jacobi", 0
    for c in s.connections:
        c.extrapolation = None
    return s


def c_host_seconds(exe: Path, s, fmu_dir: Path, work: Path) -> float:
    """Stepping seconds of the C host on system s (its own clock around the step loop)."""
    sys_file = work / f"{s.name}.txt"
    write_system_file(s, fmu_dir, sys_file, work, records=["crank.T_motor_end", "crank.T_crank_end",
                                                            "crank.omegaj_1"])
    p = subprocess.run([str(exe), str(sys_file), str(work / "c_host.csv")], capture_output=True, text=True,
                       env={})
    if p.returncode != 0:
        raise RuntimeError(p.stderr[-2000:])
    return float(re.search(r"seconds: initialisation [0-9.]+, steps ([0-9.]+)", p.stderr).group(1))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmus", default="build/fmus")
    ap.add_argument("--stop-time", type=float, default=1.0)
    ap.add_argument("--steps", default="1e-4,2e-4,5e-4", help="communication steps [s]")
    a = ap.parse_args()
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
    head = (f"{'step':>7} {'coupling':>10} {'RTF':>6} {'CPU RTF':>7} {'co/mono':>7} "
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
                res, wall, setup = cosim(system(T, h, tuned), Path(a.fmus))
            except MasterError as exc:
                print(f"{h:7.0e} {label:>10}   failed: {str(exc)[:150]}")
                continue
            s = stats(res, T)
            errs = " ".join(f"{s[k] / ref_s[k] - 1:+9.2%}" for k, _ in KEYS)
            fmu = dict(sorted(res.fmu_seconds.items(), key=lambda kv: -kv[1]))
            overhead = wall - sum(fmu.values())
            br = sum(v for k, v in fmu.items() if k.startswith("bearing"))
            parts = [f"crank {fmu.get('crank', 0) / wall:.0%}",
                     f"gas {fmu.get('gas', 0) / wall:.0%}", f"motor {fmu.get('motor', 0) / wall:.0%}",
                     f"bearings {br / wall:.0%}", f"master {overhead / wall:.0%}"]
            print(f"{h:7.0e} {label:>10} {wall / T:6.3f} {res.cpu_s / T:7.3f} "
                  f"{wall / mono_wall:7.2f} {errs}   " + ", ".join(parts) + f"; set-up {setup:.2f} s")
    print("RTF = stepping wall / simulated time (< 1: faster than real time); CPU RTF = the "
          "same with the process's CPU time; co/mono = stepping wall "
          "time ratio; err = co-simulation vs monolithic reference")
    overhead = {}
    if shutil.which("gcc") is None:
        print("no gcc: the C host cannot be built, no overhead ratio")
        return
    with tempfile.TemporaryDirectory(prefix="bench_c_host_") as tmp:
        work = Path(tmp)
        exe = compile_host("fmi2_system", work)
        print(f"{'step':>7} {'master s/s':>11} {'C host s/s':>11} {'ratio':>6}   (Jacobi, inputs held; "
              "stepping wall per simulated second, one after the other)")
        for h in steps:
            s = jacobi(system(T, h, False))
            _, wall, _ = cosim(s, Path(a.fmus))
            c_wall = c_host_seconds(exe, s, Path(a.fmus), work)
            overhead[h] = wall / c_wall
            print(f"{h:7.0e} {wall / T:11.3f} {c_wall / T:11.3f} {overhead[h]:6.2f}")
    if 1e-4 in overhead:
        print(f"overhead ratio at 1e-4 s (co-simulation wall / compiled physics alone): {overhead[1e-4]:.2f}")


if __name__ == "__main__":
    main()
