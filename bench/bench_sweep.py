"""The paper's 9-configuration CPC × SBC sweep (Table 6: 0.07 / 0.10 / 0.13 mm each, the
default MC scenario), serial in this process vs on a LocalCluster of Dask workers, in one
run; prints both wall times and their ratio. Target: ≥ 1.8× with 2 workers.

Both runs do the same work from an empty case store: every case simulated and its
metrics computed (cosimshaft.analysis.case.case_metrics, including its modal resonance
count). The cluster starts first — before this process has run any FMU, as `cosimshaft
sweep` does — then this process and every worker run one short warm-up case (imports, FMU
unzip and load, first modal analysis: paid once per process in a long sweep); start-up
and warm-up are printed apart, the timed runs are steady state. With --repeat the
serial and Dask runs alternate so both see the same machine load. The CPU count, load
average and the CPU seconds each mode spent are printed because on a shared machine the
ratio follows the cores that are free, not only the work.

Usage: python bench/bench_sweep.py [--fmus build/fmus] [--stop-time 1.0] [--workers 2]
                                   [--values 0.07,0.10,0.13] [--repeat 1]
"""
import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from cosimshaft.cli import load_system
from cosimshaft.cosim import sweep as sw


def run(cases, axes, fmus, store_dir, client):
    t0 = time.perf_counter()
    res = sw.run_sweep(cases, axes, sw.CaseStore(store_dir), fmus, client=client, progress=False)
    return time.perf_counter() - t0, res


def cpu(res) -> float:
    """CPU seconds the cases took, summed over the processes that ran them."""
    return sum(r.get("cpu_s", 0.0) for r in res.records)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmus", default="build/fmus")
    ap.add_argument("--stop-time", type=float, default=None,
                    help="simulated time per case [s] (default: the scenario's, 1 s)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--values", default="0.07,0.10,0.13", help="CPC and SBC values [mm]")
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--repeat", type=int, default=1, help="serial/dask pairs, alternated (default 1)")
    a = ap.parse_args()

    vals = sw.parse_values(a.values, "--values")
    axes = [sw.Axis("cpc", vals), sw.Axis("sbc", vals)]
    cases = sw.plan(load_system(a.scenario), axes, a.fmus, a.stop_time)
    stop = cases[0].system["experiment"]["stop_time"]
    cpus = os.cpu_count()
    free = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else cpus
    print(f"{len(cases)} cases (CPC × SBC = {a.values} mm, scenario {a.scenario}), {stop:g} s simulated "
          f"each; CPUs: {cpus} ({free} usable); load average {os.getloadavg()[0]:.2f}")

    ratios = []
    t0 = time.perf_counter()
    client = sw.local_client(a.workers)
    start_s = time.perf_counter() - t0
    print(f"cluster of {a.workers} workers started in {start_s:.2f} s")
    # warm-up outside the timing, once per process: imports, FMU unzip and library load,
    # the first modal analysis (a long sweep pays this once per worker)
    short = json.loads(json.dumps(cases[0].system))
    short["experiment"]["stop_time"] = 0.05
    t0 = time.perf_counter()
    futs = [client.submit(sw.run_case, short, str(Path(a.fmus).resolve()), "warm-up", {}, workers=[w],
                          pure=False) for w in client.scheduler_info()["workers"]]
    warm = [f.result() for f in futs] + [sw.run_case(short, str(Path(a.fmus).resolve()), "warm-up", {})]
    bad = [r["error"] for r in warm if r["status"] != "ok"]
    if bad:
        raise SystemExit(f"warm-up case failed: {bad[0]}")
    print(f"warm-up (this process and each worker, one 0.05 s case): {time.perf_counter() - t0:.2f} s")
    try:
        with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
            for k in range(a.repeat):
                serial_s, serial = run(cases, axes, a.fmus, Path(tmp) / f"serial{k}", None)
                dask_s, par = run(cases, axes, a.fmus, Path(tmp) / f"dask{k}", client)
                ratios.append(serial_s / dask_s)
                same = all(s["metrics"] == p["metrics"] for s, p in zip(serial.records, par.records))
                # cores used = CPU seconds / wall seconds: what each mode got of the machine
                print(f"[{k + 1}] serial {serial_s:7.2f} s (CPU {cpu(serial):6.1f} s, cores used "
                      f"{cpu(serial) / serial_s:.2f}, {serial.failed} failed) | dask {dask_s:7.2f} s (CPU "
                      f"{cpu(par):6.1f} s over the workers, cores used {cpu(par) / dask_s:.2f}, "
                      f"{par.failed} failed) | ratio {ratios[-1]:.2f}x | metrics identical: {same} | "
                      f"load {os.getloadavg()[0]:.2f}", flush=True)
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    ratios.sort()
    print(f"ratio serial / dask ({a.workers} workers): {statistics.median(ratios):.2f}x median of {len(ratios)} "
          f"(range {ratios[0]:.2f}-{ratios[-1]:.2f}); target >= 1.8x; cluster start {start_s:.2f} s not "
          "included (it runs before the first case)")
    ranking = sw.rank(serial.records)
    print()
    print(sw.format_ranking(serial, ranking))


if __name__ == "__main__":
    main()
