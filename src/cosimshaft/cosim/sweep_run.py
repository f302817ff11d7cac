"""The execution of a sweep and its case store: one case's run, the run of a planned grid
(:func:`run_sweep`) in this process or on a dask.distributed cluster, and the files the
finished cases are kept in, so a rerun resumes from the cases already written.

Each worker process runs its cases one after the other with the master's per-process
FMU cache (every FMU unzipped and its library loaded once, never unloaded: pythonfmu
cannot be reloaded in one process), so workers must run one thread each — the FMUs are
not thread-safe.
"""
from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .sweep_plan import Axis, Case, SweepError
from .system import System


# ---- one case ------------------------------------------------------------------------------
def run_case(system_dict: dict, fmu_dir: str | None, key: str, params: dict,
             metrics: Callable | None = None, analysis_start: float | None = None) -> dict:
    """Run one case and return its record; never raises for a failed run (MasterError,
    an FMU error, a blow-up, a metric that cannot be computed): the record then has
    ``status = "failed"`` and the message. Runs on a dask worker or in this process.

    Parameters
    ----------
    system_dict : dict
        The case's resolved system (:attr:`Case.system`).
    fmu_dir : str or None
        Absolute folder of the built FMUs (None: the master's default lookup).
    key : str
        The case key, stored in the record.
    params : dict
        The case's axis values, stored in the record.
    metrics : callable, optional
        ``metrics(result, system) -> dict`` (called with ``analysis_start=`` when that is
        given); defaults to :func:`cosimshaft.analysis.case.case_metrics`, whose window
        warnings then go into the record.
    analysis_start : float, optional
        Start of the analysis window [s] (:func:`~cosimshaft.analysis.case.case_details`);
        None: the last 10 whole revolutions, never before the run settled.

    Returns
    -------
    dict
        ``key``, ``params``, ``status`` ("ok" or "failed"), ``error``, ``metrics``
        (JSON-safe), ``warnings`` (the analysis window's, one string each),
        ``analysis_start``, ``worker`` (host:pid), ``started``, ``finished``,
        ``wall_time_s``, ``cpu_s`` and, after a finished run, ``sim_wall_time_s``.
    """
    import socket

    rec = {"key": key, "params": params, "status": "ok", "error": "", "metrics": {}, "warnings": [],
           "analysis_start": analysis_start, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    with _ONE_CASE_PER_PROCESS:
        rec["started"] = time.time()
        t0, cpu0 = time.perf_counter(), time.process_time()
        _run_into(rec, system_dict, fmu_dir, metrics, analysis_start)
        rec["wall_time_s"] = time.perf_counter() - t0
        rec["cpu_s"] = time.process_time() - cpu0     # this process's CPU (one case at a time)
        rec["finished"] = time.time()
    return rec


#: FMUs are not thread-safe and pythonfmu shares one interpreter per process: a worker of
#: an existing cluster started with several threads still runs one case at a time
_ONE_CASE_PER_PROCESS = threading.Lock()


def _run_into(rec: dict, system_dict: dict, fmu_dir: str | None, metrics: Callable | None,
              analysis_start: float | None = None) -> None:
    from .master import Master
    try:
        system = System.from_dict(system_dict, source=str(system_dict["scenario"].get("name", "case")))
        result = Master(system, fmu_dir, progress=False).run()
        rec["sim_wall_time_s"] = float(result.wall_time_s)
        if metrics is None:
            from cosimshaft.analysis.case import case_details
            det = case_details(result, system, analysis_start=analysis_start)
            got, rec["warnings"] = det["metrics"], [str(w) for w in det["warnings"]]
        else:
            got = metrics(result, system) if analysis_start is None else \
                metrics(result, system, analysis_start=analysis_start)
        rec["metrics"] = {k: _plain(v) for k, v in got.items()}
    except Exception as exc:   # recorded, not fatal: the sweep goes on
        rec["status"] = "failed"
        rec["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"


def _plain(v):
    """JSON-safe numbers (numpy scalars, NaN as null)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (bool, str)) or v is None:
        return v
    if isinstance(v, int) or getattr(getattr(v, "dtype", None), "kind", "") in ("i", "u"):
        return int(v)
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return f if math.isfinite(f) else None


# ---- case store (resume) -------------------------------------------------------------------
def _record_problem(rec: dict) -> str:
    """Why a stored case cannot be used ('' when it can): ``params`` and ``metrics``
    mappings; each metric a number, null, or a list/mapping (structured metrics)."""
    if not isinstance(rec.get("params", {}), dict):
        return f"params is {type(rec['params']).__name__}, not a mapping"
    metrics = rec.get("metrics")
    if not isinstance(metrics, dict):
        return f"metrics is {type(metrics).__name__}, not a mapping"
    for name, v in metrics.items():
        if isinstance(v, bool) or not (v is None or isinstance(v, (int, float, list, dict))):
            return f"metric {name} = {v!r} is not a number"
    return ""


class CaseStore:
    """One JSON file per finished case, ``<dir>/<key>.json``, written atomically (a
    temporary file renamed into place) so an interrupted sweep never leaves half a case."""

    def __init__(self, directory: str | Path):
        self.dir = Path(directory)

    def path(self, key: str) -> Path:
        """The file of case ``key``, ``<dir>/<key>.json``."""
        return self.dir / f"{key}.json"

    def load(self, key: str) -> dict | None:
        """The stored record of one case.

        Parameters
        ----------
        key : str
            The case key.

        Returns
        -------
        dict or None
            The record; None if absent, unreadable, under another key, not finished or
            malformed (a malformed one is named on stderr) — then the case runs again.
        """
        p = self.path(key)
        try:
            rec = json.loads(p.read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(rec, dict) or rec.get("key") != key or rec.get("status") not in ("ok", "failed"):
            return None
        problem = _record_problem(rec)
        if problem:
            print(f"sweep: {p}: {problem}; running the case again", file=sys.stderr)
            return None
        return rec

    def write(self, rec: dict) -> Path:
        """Write one record atomically.

        Parameters
        ----------
        rec : dict
            A case record (:func:`run_case`), stored under ``rec["key"]``.

        Returns
        -------
        Path
            The file written.
        """
        self.dir.mkdir(parents=True, exist_ok=True)
        p = self.path(rec["key"])
        tmp = p.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(rec, indent=1, sort_keys=True) + "\n")
        os.replace(tmp, p)
        return p


# ---- the grid ------------------------------------------------------------------------------
@dataclass
class SweepResult:
    """A finished sweep: the axes, the cases and one record per case, in grid order."""
    axes: list[Axis]
    cases: list[Case]
    records: list[dict]          # one per case, grid order
    reused: int = 0
    ran: int = 0
    wall_time_s: float = 0.0

    @property
    def failed(self) -> int:
        """Number of cases recorded as failed."""
        return sum(r["status"] == "failed" for r in self.records)


def reusable(rec: dict | None, retry_failed: bool = False, analysis_start: float | None = None) -> bool:
    """Whether a stored record stands for its case: finished ("ok", or "failed" unless
    ``retry_failed``) and analysed over the same window (its ``analysis_start``, None in a
    record written before the option, equals ``analysis_start``)."""
    return (rec is not None and rec.get("status") in (("ok",) if retry_failed else ("ok", "failed"))
            and rec.get("analysis_start") == analysis_start)


def _pending(cases: list[Case], store: CaseStore, retry_failed: bool,
             analysis_start: float | None = None) -> tuple[dict, list[Case]]:
    """The stored records by key (None: to run) and the cases to run, each key once."""
    done = {c.key: store.load(c.key) for c in cases}
    done = {k: (r if reusable(r, retry_failed, analysis_start) else None) for k, r in done.items()}
    todo, seen = [], set()
    for c in cases:
        if done[c.key] is None and c.key not in seen:
            todo.append(c)
            seen.add(c.key)
    return done, todo


def _run_on_client(client, todo: list[Case], fmu: str | None, metrics: Callable | None,
                   finish: Callable[[dict], None], analysis_start: float | None = None) -> None:
    """Submit every case to ``client`` and ``finish`` each record as it completes."""
    import uuid

    from dask.distributed import as_completed
    # a fresh task key per submission: the scheduler may still hold an earlier
    # sweep's result under the case key and would hand it back without running
    token = uuid.uuid4().hex[:8]
    futs = {client.submit(run_case, c.system, fmu, c.key, c.params, metrics, analysis_start,
                          key=f"sweep-case-{c.key}-{token}", pure=False): c for c in todo}
    for fut in as_completed(futs):
        c = futs[fut]
        try:
            rec = fut.result()
        except Exception as exc:   # e.g. the worker process died (KilledWorker)
            rec = {"key": c.key, "params": c.params, "status": "failed", "metrics": {}, "warnings": [],
                   "analysis_start": analysis_start,
                   "error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
        finish(rec)


def run_sweep(cases: list[Case], axes: list[Axis], store: CaseStore, fmu_dir: str | Path | None,
              client=None, progress: bool | None = None, retry_failed: bool = False,
              on_record: Callable[[dict], None] | None = None,
              metrics: Callable | None = None, analysis_start: float | None = None) -> SweepResult:
    """Run the cases not yet in ``store``, writing each record the moment it arrives.

    Parameters
    ----------
    cases : list of Case
        The planned grid (:func:`~cosimshaft.cosim.sweep_plan.plan`).
    axes : list of Axis
        Its axes, as :func:`plan` left them.
    store : CaseStore
        Where finished cases are read from and written to.
    fmu_dir : str or Path or None
        Folder of built FMUs.
    client : dask.distributed.Client, optional
        Runs the cases on its workers; None runs them in this process.
    progress : bool or None, optional
        Progress bar: True, False, or None (shown on a terminal only).
    retry_failed : bool, optional
        Also rerun the cases recorded as failed.
    on_record : callable, optional
        Called with each new record after it is written.
    metrics : callable, optional
        ``metrics(result, system) -> dict`` (see :func:`run_case`).
    analysis_start : float, optional
        Start of every case's analysis window [s] (see :func:`run_case`); a stored case
        analysed from another start (or without one) runs again (:func:`reusable`).

    Returns
    -------
    SweepResult
        One record per case in grid order, how many were reused and run, the wall time.
    """
    t0 = time.perf_counter()
    fmu = str(Path(fmu_dir).resolve()) if fmu_dir else None
    done, todo = _pending(cases, store, retry_failed, analysis_start)
    reused = len(cases) - len(todo)
    bar = _bar(len(todo), progress)

    def finish(rec):
        store.write(rec)
        done[rec["key"]] = rec
        if on_record is not None:
            on_record(rec)
        if bar is not None:
            bar.update(1)

    try:
        if client is None:
            for c in todo:
                finish(run_case(c.system, fmu, c.key, c.params, metrics, analysis_start))
        else:
            _run_on_client(client, todo, fmu, metrics, finish, analysis_start)
    finally:
        if bar is not None:
            bar.close()
    return SweepResult(axes, cases, [done[c.key] for c in cases], reused, len(todo),
                       time.perf_counter() - t0)


def _bar(n: int, progress: bool | None):
    if progress is False or n == 0:
        return None
    from tqdm import tqdm
    return tqdm(total=n, unit="case", desc="sweep", disable=None if progress is None else not progress)


# ---- a local cluster -----------------------------------------------------------------------
def _installed_package_first() -> None:
    """Worker processes are spawned with this process's sys.path. A pythonfmu FMU run here
    puts its resources/ folder (holding the FMU's bundled copy of cosimshaft) in front of
    it, so without this a worker started after an in-process run would import that copy
    instead of the installed package (measured: ImportError of this module in the worker)."""
    import cosimshaft
    root = str(Path(cosimshaft.__file__).resolve().parents[1])
    if sys.path[:1] != [root]:
        sys.path.insert(0, root)


def local_client(workers: int):
    """A LocalCluster of ``workers`` processes with one thread each (FMUs are not
    thread-safe; one process per worker keeps each pythonfmu interpreter to itself).

    Parameters
    ----------
    workers : int
        Number of worker processes, >= 1.

    Returns
    -------
    dask.distributed.Client
        Connected to the new cluster (``client.cluster``; close both when done).

    Raises
    ------
    SweepError
        ``workers < 1``.
    """
    from dask.distributed import Client, LocalCluster
    if workers < 1:
        raise SweepError(f"--workers {workers}: must be >= 1 (0 runs in this process)")
    _installed_package_first()
    # no dashboard; the scheduler's HTTP endpoints on a free port (8787 may be taken)
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                           silence_logs=40)
    return Client(cluster)
