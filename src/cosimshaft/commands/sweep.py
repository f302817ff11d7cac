"""``cosimshaft sweep --cpc 0.07,0.10,0.13 --sbc 0.07,0.10,0.13 [--scenario S] [--ps LIST]
[--pd LIST] [--rpm LIST] [--set comp.param=v1,v2,...] [--scheduler ADDRESS] [--workers N]
[--stop-time S] [--analysis-start S] [--fmus DIR] [--out DIR]``: a clearance / operating-point
grid run on dask.distributed, with a table, a heat map and the ranking by the paper's criteria.

Units: --cpc, --sbc in mm; --ps, --pd in MPa (absolute); --rpm in rpm; --set values in the
parameter's SI unit. The grid is the Cartesian product of every list given. By default a
LocalCluster of --workers processes (one thread each) runs it; --scheduler ADDRESS uses an
existing cluster (its workers must see the FMU folder at the same path); --workers 0 runs
in this process. Each finished case is written at once to OUT/sweep/cases/<key>.json, so a
rerun skips the cases already there (--retry-failed reruns the failed ones; a case analysed
from another --analysis-start runs again). Each case's analysis-window warnings are
printed, one line each.
"""
from __future__ import annotations

import sys
from pathlib import Path

from cosimshaft.commands import MACHINE_HELP, add_analysis_start, analysis_start_problem


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="clearance and operating-point sweep on dask.distributed, ranked by the paper's criteria",
        description=__doc__.split("\n\n", 1)[1])
    p.add_argument("--scenario", default=None, help="scenario .toml or embedded name (default: default = MC)")
    p.add_argument("--machine", help=MACHINE_HELP)
    p.add_argument("--cpc", help="crosshead-pin clearances [mm], e.g. 0.07,0.10,0.13")
    p.add_argument("--sbc", help="main-bearing radial clearances [mm], e.g. 0.07,0.10,0.13")
    p.add_argument("--ps", help="suction pressures [MPa, absolute]")
    p.add_argument("--pd", help="discharge pressures [MPa, absolute]")
    p.add_argument("--rpm", help="running speeds [rpm]")
    p.add_argument("--set", action="append", default=[], metavar="COMP.PARAM=V1,V2",
                   help="sweep any numeric FMU parameter (SI values); repeatable")
    p.add_argument("--scheduler", default=None, help="address of an existing dask scheduler")
    p.add_argument("--workers", type=int, default=None,
                   help="LocalCluster worker processes (default: the usable CPUs, at most one per "
                        "case to run; 0: run in this process)")
    p.add_argument("--stop-time", type=float, default=None, help="simulated time per case [s]")
    add_analysis_start(p)
    p.add_argument("--rank", choices=("rank-sum", "lexicographic"), default="rank-sum",
                   help="how the criteria combine (default rank-sum)")
    p.add_argument("--retry-failed", action="store_true", help="rerun cases recorded as failed")
    p.add_argument("--fmus", default=str(Path("build") / "fmus"), help="folder of built FMUs")
    p.add_argument("--out", default="out", help="results go to OUT/sweep/ (default out)")
    p.add_argument("--no-plots", action="store_true", help="skip the heat map")
    p.set_defaults(fn=run)


def _usable_cpus() -> int:
    import os
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def axes_from_args(a) -> list:
    from cosimshaft.cosim.sweep_plan import Axis, parse_set, parse_values

    axes = []
    for name in ("cpc", "sbc", "ps", "pd", "rpm"):
        text = getattr(a, name)
        if text is not None:
            axes.append(Axis(name, parse_values(text, f"--{name}")))
    axes += [parse_set(s) for s in a.set]
    return axes


def run(a) -> int:
    from cosimshaft.analysis.sweep_plots import plot_sweep
    from cosimshaft.analysis.sweep_ranking import CRITERIA, format_ranking, rank, write_tables
    from cosimshaft.cosim.scenarios import load_system
    from cosimshaft.cosim.sweep_plan import SweepError, plan
    from cosimshaft.cosim.sweep_run import CaseStore, local_client, reusable, run_sweep
    from cosimshaft.cosim.system import ScenarioError, System

    out = Path(a.out) / "sweep"
    try:
        axes = axes_from_args(a)
        system = load_system(a.scenario, a.machine)
        cases = plan(system, axes, a.fmus, a.stop_time)
        if a.scheduler is None and a.workers is not None and a.workers < 0:
            raise SweepError(f"--workers {a.workers}: must be >= 0")
        start = getattr(a, "analysis_start", None)
        for c in cases if start is not None else ():
            problem = analysis_start_problem(a, System.from_dict(c.system))
            if problem:
                raise SweepError(problem + (f" (case {c.params})" if c.params else ""))
    except ScenarioError as exc:     # SweepError, a bad scenario, FMUs not built
        print(f"cosimshaft sweep: error: {exc}", file=sys.stderr)
        return 2
    store = CaseStore(out / "cases")
    n_done = sum(reusable(store.load(c.key), a.retry_failed, start) for c in cases)
    if a.workers is None:
        a.workers = max(1, min(_usable_cpus(), len(cases) - n_done))
    where = (f"scheduler {a.scheduler}" if a.scheduler else
             "this process" if a.workers == 0 else f"LocalCluster of {a.workers} worker(s)")
    print(f"sweep: {len(cases)} case(s) over {' × '.join(f'{x.label} {len(x.values)}' for x in axes)}, "
          f"scenario {system.name}; {n_done} already in {store.dir}"
          + (f", running the rest on {where}" if n_done < len(cases) else ", nothing to run"), flush=True)
    client = None
    try:
        if a.scheduler and n_done < len(cases):
            from dask.distributed import Client
            try:
                client = Client(a.scheduler, timeout=20)
            except (OSError, ValueError) as exc:    # unreachable, or not a scheduler address
                print(f"cosimshaft sweep: error: --scheduler {a.scheduler}: {exc}", file=sys.stderr)
                return 2
            multi = {w: n for w, n in client.nthreads().items() if n > 1}
            if multi:
                print(f"sweep: {len(multi)} worker(s) have more than one thread; each runs one case at "
                      "a time (FMUs are not thread-safe): start workers with --nthreads 1", flush=True)
        elif a.workers > 0 and n_done < len(cases):
            client = local_client(a.workers)
        res = run_sweep(cases, axes, store, a.fmus, client=client, retry_failed=a.retry_failed,
                        analysis_start=start)
    except KeyboardInterrupt:
        n = sum(store.load(c.key) is not None for c in cases)   # ok or failed: both are kept
        print(f"sweep interrupted: {n} of {len(cases)} case(s) are in {store.dir}; the same command "
              "resumes from there", file=sys.stderr)
        raise
    finally:
        if client is not None:
            cluster = getattr(client, "cluster", None) if not a.scheduler else None
            client.close()
            if cluster is not None:
                cluster.close()
    ranking = rank(res.records, a.rank)
    csv_path, md_path = write_tables(res, ranking, out)
    shown = [c for c in CRITERIA if c[0] in ranking.criteria]
    png = None if a.no_plots else plot_sweep(res, shown, out / "heatmap.png")
    print(f"sweep: {res.ran} case(s) run, {res.reused} reused, {res.failed} failed "
          f"({res.wall_time_s:.1f} s)")
    for i in ranking.failed:
        print(f"  failed {res.cases[i].params}: {res.records[i]['error']}")
    for c, rec in zip(res.cases, res.records):
        for w in rec.get("warnings") or ():
            print(f"warning: {c.params}: {w}")
    print()
    print(format_ranking(res, ranking))
    print()
    print(f"results in {out}/: {csv_path.name}, {md_path.name}" + (f", {png.name}" if png else "")
          + f", cases/ ({len(cases)} case files)")
    if png is None and not a.no_plots:
        print(f"no heat map: the grid has {len(axes)} axes (plots are drawn for 1 or 2)")
    return 0 if len(ranking.order) else 1
