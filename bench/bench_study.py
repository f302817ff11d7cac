"""Wall time of `cosimshaft study` (ideal, CPC, SBC, MC in one process) and its parts.

Runs the study once (default: the scenarios' 1 s per case), then re-reads each case's
results.csv and times the analysis alone (case_details: metrics, stress, Campbell count),
so simulation and analysis are measured side by side in one run.

Usage: python bench/bench_study.py [--fmus build/fmus] [--out out/bench_study] [--stop-time S]
"""
import argparse
import json
import time
from pathlib import Path

from cosimshaft.analysis.case import case_details
from cosimshaft.cli import load_system, main as cli_main
from cosimshaft.cosim.results import Result


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmus", default="build/fmus")
    ap.add_argument("--out", default="out/bench_study")
    ap.add_argument("--stop-time", type=float, default=None)
    a = ap.parse_args()
    argv = ["study", "--out", a.out, "--fmus", a.fmus]
    if a.stop_time is not None:
        argv += ["--stop-time", str(a.stop_time)]
    t0 = time.perf_counter()
    rc = cli_main(argv)
    wall = time.perf_counter() - t0
    out = Path(a.out) / "study"
    doc = json.loads((out / "study.json").read_text())
    print(f"\nstudy wall time: {wall:.1f} s (exit {rc}), {len(doc['cases'])} cases")
    print(f"{'case':6s} {'simulated [s]':>13s} {'run + analysis [s]':>23s} {'analysis alone [s]':>19s} "
          f"{'analysis share':>15s}")
    for c, s in doc["cases"].items():
        r = Result.from_csv(out / c / "results.csv")
        t1 = time.perf_counter()
        case_details(r, load_system(c))
        t_an = time.perf_counter() - t1
        print(f"{c:6s} {s['sim_time_s']:13.3g} {s['wall_time_s']:23.2f} {t_an:19.2f} "
              f"{t_an / s['wall_time_s']:15.1%}")


if __name__ == "__main__":
    main()
