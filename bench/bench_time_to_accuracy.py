"""Time to accuracy on the default train: the wall time each master needs to get the peak
motor-end coupling torque and ζ (speed non-uniformity, eq. 13) within 1 % of the
monolithic reference, all on the same FMUs in one run, printed as ratios to ours.

Masters: our fixed step (the scenario's Gauss–Seidel, crank train first), our fixed step
with Jacobi (the hosts' algorithm: shows the hosts' errors are the algorithm's), our variable step, our iterative (Gauss–Seidel
sweeps), libcosim fixed step, libcosim ECCO (only where the system maps onto it: the
installed libcosim's ECCO evaluates one bond between the first two simulators, so the
seven-FMU train does not — reported as n/a), Ecos fixed step. Each master runs a ladder
of settings from cheap to expensive (communication step, or tolerance for the variable
step); its time to accuracy is the wall time of the cheapest setting that meets both 1 %
criteria (the ladder stops there). Every run is sampled onto one common time grid before
the metrics are computed.

Metrics: with crosshead-pin clearance the motion is chaotic — one window's extremes move
by several % under a 1e-9 N·m change of the initial torque — so the peak torque and ζ
are per-revolution statistics: the mean over the last ``--revs`` (16) revolutions of each
revolution's peak |T_motor_end| and each revolution's ζ. A revolution's ζ scatters by
≈ 4 % (its peak by ≈ 0.15 %) and successive revolutions are nearly uncorrelated, so over
16 revolutions one run's ζ mean is known to ≈ ±1.1 %: the 1 % ζ criterion is at the
chaos' own spread, the peak criterion is not (the co-simulation-vs-monolithic test
therefore averages 110 revolutions of 5 s runs).

Reference: ``cosimshaft.reference.run_monolithic`` (the whole train as one ODE) at
``--ref-step`` (5 µs; over 123 revolutions its ζ is 0.0159–0.0160 for 2.5 … 25 µs);
``--reference fine`` uses our fixed-step master at ``--fine-step`` instead.

Usage: python bench/bench_time_to_accuracy.py [--fmus build/fmus] [--stop 1.0]
       [--scenario default] [--skip libcosim,ecos] [--max-run 60]
Targets: ours ≤ 0.5 × libcosim fixed step and ≤ 1 × Ecos.
"""
from __future__ import annotations

import argparse
import copy
import tempfile
import time
from pathlib import Path

import numpy as np

from cosimshaft.analysis import metrics
from cosimshaft.analysis.summary import OMEGA, T_MOTOR
from cosimshaft.cli import load_system
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.results import Result
from cosimshaft.cosim.system import System

SIGNALS = [OMEGA, T_MOTOR, "crank.T_crank_end"]
# s: common sampling grid of every result for the metrics — the default scenario's record
# interval. ζ is a max − min of a speed with impact spikes, so it depends on where it is
# sampled (measured: our 2e-4 s run against the reference is +0.07 % on this grid, 1.15 %
# if the reference alone is sampled at 1e-4 s, 1.65 % on a 4e-4 s grid); every run is
# therefore sampled at the same instants, and no step coarser than the grid is tried.
GRID = 2e-4
STEPS = (2e-4, 1e-4, 5e-5, 2.5e-5)
TOLERANCES = (3e-2, 1e-2, 3e-3, 1e-3, 3e-4)


def measures(r: Result, stop: float, revs: int) -> dict:
    """Per-revolution statistics on the common grid (see the module docstring)."""
    t = np.arange(0.0, stop + 0.5 * GRID, GRID)
    t = t[t <= r.time[-1] + 1e-12]
    om = np.interp(t, r.time, r[OMEGA])
    T = np.abs(np.interp(t, r.time, r[T_MOTOR]))
    T0 = 2 * np.pi / float(np.mean(om[t > t[-1] / 2]))
    peaks, zetas = [], []
    for k in range(revs):
        m = (t > t[-1] - (k + 1) * T0) & (t <= t[-1] - k * T0)
        peaks.append(T[m].max())
        zetas.append(metrics.nonuniformity(om[m]))
    return {"peak_T": float(np.mean(peaks)), "zeta": float(np.mean(zetas))}


def rel_errors(m: dict, ref: dict) -> tuple[float, float]:
    return abs(m["peak_T"] / ref["peak_T"] - 1), abs(m["zeta"] / ref["zeta"] - 1)


def base_system(scenario: str, stop: float) -> System:
    s = load_system(scenario)
    s.experiment.stop_time = stop
    s.experiment.record_interval = None
    return s


def ours(system: System, fmu_dir, **experiment) -> Result:
    s = copy.deepcopy(system)
    for k, v in experiment.items():
        setattr(s.experiment, k, v)
    if s.experiment.extrapolation:
        for c in s.connections:           # the motor angle is extrapolated by the train itself
            if c.dst == "crank.phi_motor":
                c.extrapolation = 0
    return Master(s, fmu_dir, progress=False).run()


MAX_RUN = [60.0]      # s: a master's ladder stops after a run longer than this (--max-run)


def ladder(name, runs, ref, stop, revs, log):
    """Run ``runs`` (label, callable) cheapest first until both errors are ≤ 1 %.
    Returns (wall, label) of the first accurate setting, or (None, why, longest wall):
    a master that never got there needs more than the longest run it made."""
    longest = 0.0
    for label, fn in runs:
        t0 = time.perf_counter()
        try:
            r = fn()
        except Exception as exc:              # a setting that fails counts as not accurate
            log.append(f"  {name:22s} {label:22s} failed: {str(exc).splitlines()[0][:80]}")
            continue
        wall = time.perf_counter() - t0
        longest = max(longest, wall)
        eT, ez = rel_errors(measures(r, stop, revs), ref)
        extra = ""
        st = getattr(r, "stats", {}) or {}
        if "accepted" in st:
            extra = f"  accepted {st['accepted']}, rejected {st['rejected']}, h {st['h_min']:.2g}…{st['h_max']:.2g} s"
        elif "iterations" in st:
            extra = f"  {st['iterations'] / max(st['steps'], 1):.2f} sweeps/step"
        ok = eT <= 0.01 and ez <= 0.01
        log.append(f"  {name:22s} {label:22s} {wall:7.2f} s  peak T {eT * 100:6.2f} %  zeta {ez * 100:6.2f} %"
                   f"  {'ok' if ok else '--'}{extra}")
        if ok:
            return wall, label
        if wall > MAX_RUN[0]:
            return None, f"not reached (stopped after a {wall:.0f} s run)", longest
    return None, f"not reached down to {label}", longest


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmus", default="build/fmus")
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--stop", type=float, default=1.0, help="simulated time [s]")
    ap.add_argument("--revs", type=int, default=16, help="revolutions of the per-revolution statistics")
    ap.add_argument("--ref-step", type=float, default=5e-6, help="monolithic reference step [s]")
    ap.add_argument("--reference", choices=("monolithic", "fine"), default="monolithic")
    ap.add_argument("--fine-step", type=float, default=2.5e-5)
    ap.add_argument("--max-run", type=float, default=60.0, help="stop a ladder after a run this long [s]")
    ap.add_argument("--skip", default="", help="comma list of: fixed,jacobi,variable,iterative,libcosim,ecco,ecos")
    a = ap.parse_args()
    skip = set(filter(None, a.skip.split(",")))
    MAX_RUN[0] = a.max_run
    fmu_dir = Path(a.fmus)
    system = base_system(a.scenario, a.stop)
    log: list[str] = []

    t0 = time.perf_counter()
    if a.reference == "monolithic":
        from cosimshaft.reference import run_monolithic
        rs = copy.deepcopy(system)
        rs.experiment.record_interval = GRID
        rs.experiment.step_size = GRID
        ref_r = run_monolithic(rs, step=a.ref_step)
        ref_name = f"monolithic (run_monolithic, h = {a.ref_step:g} s)"
    else:
        ref_r = ours(system, fmu_dir, step_size=a.fine_step)
        ref_name = f"our fixed step at {a.fine_step:g} s"
    ref = measures(ref_r, a.stop, a.revs)
    print(f"reference: {ref_name}, {time.perf_counter() - t0:.1f} s: peak motor-end torque "
          f"{ref['peak_T']:.1f} N·m, zeta {ref['zeta']:.5f}")

    results: dict[str, tuple] = {}
    if "fixed" not in skip:
        results["ours fixed step"] = ladder("ours fixed step", [
            (f"h = {h:g}", lambda h=h: ours(system, fmu_dir, step_size=h)) for h in STEPS], ref, a.stop, a.revs, log)
    if "jacobi" not in skip:   # the hosts' algorithm, on our master: same accuracy as theirs
        results["ours Jacobi"] = ladder("ours Jacobi", [
            (f"h = {h:g}", lambda h=h: ours(system, fmu_dir, step_size=h, algorithm="jacobi"))
            for h in STEPS], ref, a.stop, a.revs, log)
    if "variable" not in skip:
        results["ours variable step"] = ladder("ours variable step", [
            (f"tol = {tol:g}", lambda tol=tol: ours(system, fmu_dir, algorithm="variable-step", tolerance=tol,
                                                    extrapolation=1, step_size=1e-4, step_min=1e-6, step_max=1e-3))
            for tol in TOLERANCES], ref, a.stop, a.revs, log)
    if "iterative" not in skip:
        results["ours iterative"] = ladder("ours iterative", [
            (f"h = {h:g}", lambda h=h: ours(system, fmu_dir, algorithm="iterative", step_size=h, extrapolation=1,
                                            tolerance=1e-3, max_iterations=4)) for h in STEPS], ref, a.stop, a.revs, log)
    with tempfile.TemporaryDirectory(prefix="tta_") as tmp:
        if "libcosim" not in skip or "ecos" not in skip or "ecco" not in skip:
            from cosimshaft.cosim.ssp import write_ssp
        def host_ladder(label, runner, tag):
            """The same SSP export of the system at each step, run by another host."""
            def run(h):
                s = copy.deepcopy(system)
                s.experiment.step_size = h
                return runner(write_ssp(s, Path(tmp) / f"{tag}_{h:g}.ssp", fmu_dir), h, a.stop, SIGNALS)
            results[label] = ladder(label, [(f"h = {h:g}", lambda h=h: run(h)) for h in STEPS],
                                    ref, a.stop, a.revs, log)

        if "libcosim" not in skip:
            from cosimshaft.cosim.hosts import run_libcosim
            host_ladder("libcosim fixed step", run_libcosim, "lc")
        if "ecco" not in skip:
            n = len(system.components)
            results["libcosim ECCO"] = (None, f"n/a: {n} FMUs; libcosim's ECCO evaluates one bond between "
                                              "the first two simulators")
        if "ecos" not in skip:
            from cosimshaft.cosim.hosts import run_ecos
            host_ladder("Ecos fixed step", run_ecos, "ec")

    print("\nruns (cheapest setting first; errors relative to the reference):")
    print("\n".join(log))
    times = {k: v[0] for k, v in results.items() if v[0] is not None}
    best = min((times[k] for k in ("ours fixed step", "ours variable step", "ours iterative") if k in times),
               default=None)
    print(f"\ntime to 1 % on peak motor-end torque and zeta ({a.scenario}, {a.stop:g} s simulated):")
    for k, (wall, label, *longest) in results.items():
        if wall is None:
            more = f" (> {longest[0]:.2f} s)" if longest and longest[0] else ""
            print(f"  {k:22s}      —     {label}{more}")
        else:
            ratio = f"{wall / best:6.2f}× ours" if best else ""
            print(f"  {k:22s} {wall:7.2f} s  {label:14s} {ratio}")
    if best is not None:
        for k, target in (("libcosim fixed step", 0.5), ("Ecos fixed step", 1.0)):
            if k in times:
                print(f"  ours / {k}: {best / times[k]:.2f}  (target <= {target})")
            elif k in results and len(results[k]) > 2 and results[k][2]:
                # never accurate: its time to accuracy exceeds its longest run
                print(f"  ours / {k}: < {best / results[k][2]:.2f}  (target <= {target}; {k} "
                      f"never reached 1 %, bound from its longest run)")


if __name__ == "__main__":
    main()
