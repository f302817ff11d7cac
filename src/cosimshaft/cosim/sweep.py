"""Clearance and operating-point sweeps: the grid, the mapping of each axis onto FMU
parameters, one case's run, resume from the cases already written, and the ranking by
the paper's criteria (§6.2).

Axes and the parameters they set (values as given on the command line):

====== ====== ===================================================================
axis   unit   parameters
====== ====== ===================================================================
cpc    mm     CrankTrain ``clearance_1..4`` (crosshead-pin radial clearance;
              0 is the ideal joint)
sbc    mm     ``c`` of every OilFilmBearing component and CrankTrain
              ``c_bearing_1..4`` (film and rub limit must describe one bearing)
ps     MPa    GasForce ``Ps_1..4`` (suction, absolute)
pd     MPa    GasForce ``Pd_1..4`` (discharge, absolute)
rpm    rpm    MotorDrive ``rpm_set``; CrankTrain ``omega0`` and every bearing's
              ``omega_nominal`` follow (start at the running speed; film K, C
              linearised at it)
c.p    SI     any numeric parameter ``p`` of component ``c`` (``--set c.p=v1,v2``)
====== ====== ===================================================================

The grid is the Cartesian product of the axes. Every name is checked against the
FMUs' modelDescription before any run starts (:func:`plan`); each case is keyed by a
hash of its complete resolved system (scenario, experiment and every parameter) and of
its FMUs' GUIDs, so a case already written under ``cases/`` is reused whichever grid it
came from, and a changed scenario, stop time or rebuilt FMU never reuses a stale result.

Execution is :func:`run_sweep`: in this process (``client=None``) or on a
dask.distributed cluster. Each worker process runs its cases one after the other with
the master's per-process FMU cache (every FMU unzipped and its library loaded once,
never unloaded: pythonfmu cannot be reloaded in one process), so workers must run one
thread each — the FMUs are not thread-safe.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import Any, Callable, Iterable

from .system import ScenarioError, System

#: axes with a physical meaning: name -> (unit of the values given, description)
NAMED_AXES = {
    "cpc": ("mm", "crosshead-pin clearance"),
    "sbc": ("mm", "main-bearing radial clearance"),
    "ps": ("MPa", "suction pressure"),
    "pd": ("MPa", "discharge pressure"),
    "rpm": ("rpm", "running speed"),
}

#: the paper's ranking criteria (§6.2, Fig. 22), all "lower is better":
#: (metric key of case_metrics, label, unit, scale from SI to the unit shown)
CRITERIA = (
    ("peak_stress", "peak stress", "MPa", 1e-6),
    ("angular_amplitude", "max angular displacement", "deg", 180.0 / math.pi),
    ("max_rub", "max rub", "um", 1e6),
    ("resonance_count", "resonance points", "", 1.0),
)
RANK_METHODS = ("rank-sum", "lexicographic")

N_CYL = 4


class SweepError(ScenarioError):
    """A sweep definition is invalid (unknown name, empty grid, bad value); raised
    before any case runs."""


# ---- grid ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Axis:
    """One swept quantity: a named axis (``cpc`` …) or a raw parameter ``comp.param``."""
    name: str
    values: tuple[float, ...]
    param_unit: str = ""      # a raw parameter's unit (from its modelDescription, filled by plan)

    @property
    def unit(self) -> str:
        return NAMED_AXES[self.name][0] if self.name in NAMED_AXES else self.param_unit

    @property
    def label(self) -> str:
        return f"{self.name} [{self.unit}]" if self.unit else self.name


def parse_values(text: str, what: str) -> tuple[float, ...]:
    """``"0.07,0.10,0.13"`` -> (0.07, 0.1, 0.13); an empty list, a non-numeric or
    non-finite entry or a repeated value is a :class:`SweepError` naming ``what``."""
    items = [s.strip() for s in str(text).split(",")]
    if not any(items):
        raise SweepError(f"{what}: empty list of values")
    out = []
    for s in items:
        if not s:
            raise SweepError(f"{what} = {text!r}: empty entry in the list")
        try:
            v = float(s)
        except ValueError:
            raise SweepError(f"{what} = {text!r}: {s!r} is not a number") from None
        if not math.isfinite(v):
            raise SweepError(f"{what} = {text!r}: {s!r} is not finite")
        if v in out:
            raise SweepError(f"{what} = {text!r}: {s!r} appears twice")
        out.append(v)
    return tuple(out)


def parse_set(text: str) -> Axis:
    """``"crank.k_coupling=9e5,1.2e6"`` -> Axis("crank.k_coupling", (9e5, 1.2e6))."""
    if "=" not in text:
        raise SweepError(f"--set {text!r}: expected component.parameter=v1,v2,...")
    name, vals = text.split("=", 1)
    name = name.strip()
    if name.count(".") != 1 or not all(name.split(".")):
        raise SweepError(f"--set {text!r}: {name!r} is not component.parameter")
    return Axis(name, parse_values(vals, f"--set {name}"))


@dataclass
class Case:
    """One grid point: the axis values (in the axes' units), the parameters they set (SI)
    and the key of the resolved system."""
    params: dict[str, float]
    overrides: dict[str, float]
    key: str = ""
    system: dict = field(default_factory=dict, repr=False)


# ---- parameter mapping ---------------------------------------------------------------------
def _model(comp) -> str:
    """FMU model name of a component (``fmu`` is a model name or a path to a .fmu)."""
    return Path(comp.fmu).stem if str(comp.fmu).endswith(".fmu") else str(comp.fmu)


def _components(system: System, model: str) -> list[str]:
    return [n for n, c in system.components.items() if _model(c) == model]


def _one(system: System, model: str, axis: str) -> str:
    names = _components(system, model)
    if len(names) != 1:
        found = "none" if not names else ", ".join(names)
        raise SweepError(f"--{axis}: scenario {system.name!r} needs exactly one {model} component "
                         f"(found {found})")
    return names[0]


def _scaled(value: float, exponent: int) -> float:
    """value · 10**exponent rounded once, in decimal (0.07 mm -> 7e-05 m, not 7.000000000000001e-05)."""
    return float(Decimal(repr(float(value))).scaleb(exponent))


def axis_overrides(axis: str, value: float, system: System) -> dict[str, float]:
    """The SI parameter values one axis value stands for in ``system``."""
    if axis == "cpc":
        crank = _one(system, "CrankTrain", axis)
        return {f"{crank}.clearance_{i}": _scaled(value, -3) for i in range(1, N_CYL + 1)}
    if axis == "sbc":
        crank = _one(system, "CrankTrain", axis)
        out = {f"{b}.c": _scaled(value, -3) for b in _components(system, "OilFilmBearing")}
        out.update({f"{crank}.c_bearing_{i}": _scaled(value, -3) for i in range(1, N_CYL + 1)})
        return out
    if axis in ("ps", "pd"):
        gas = _one(system, "GasForce", axis)
        return {f"{gas}.{axis.capitalize()}_{i}": _scaled(value, 6) for i in range(1, N_CYL + 1)}
    if axis == "rpm":
        out = {f"{_one(system, 'MotorDrive', axis)}.rpm_set": value}
        omega = value * math.pi / 30.0
        out.update({f"{c}.omega0": omega for c in _components(system, "CrankTrain")})
        out.update({f"{b}.omega_nominal": omega for b in _components(system, "OilFilmBearing")})
        return out
    return {axis: value}


def _param(system: System, dotted: str, default: Any = None) -> Any:
    comp, par = dotted.split(".", 1)
    return system.components[comp].parameters.get(par, default)


def _check_axis_meaning(axis: Axis, system: System, start: Callable[[str], Any]) -> None:
    """Reject axes that would set parameters the scenario does not use."""
    v = axis.values
    if axis.name == "cpc" and min(v) < 0:
        raise SweepError(f"--cpc: {min(v)!r} mm; a clearance must be >= 0 (0: ideal joint)")
    if axis.name == "sbc":
        if min(v) <= 0:
            raise SweepError(f"--sbc: {min(v)!r} mm; a bearing clearance must be > 0")
        crank = _one(system, "CrankTrain", "sbc")
        support = _param(system, f"{crank}.journal_support", start(f"{crank}.journal_support"))
        if support != "film" or not _components(system, "OilFilmBearing"):
            raise SweepError(f"--sbc: scenario {system.name!r} has rigid main journals "
                             f"({crank}.journal_support = {support!r}, "
                             f"{len(_components(system, 'OilFilmBearing'))} OilFilmBearing components); "
                             "sweep SBC on a film scenario (sbc, mc)")
    if axis.name in ("ps", "pd"):
        if min(v) <= 0:
            raise SweepError(f"--{axis.name}: {min(v)!r} MPa; an absolute pressure must be > 0")
        gas = _one(system, "GasForce", axis.name)
        mode = _param(system, f"{gas}.mode", start(f"{gas}.mode"))
        if mode != "indicator":
            raise SweepError(f"--{axis.name}: {gas}.mode = {mode!r}; suction and discharge pressures "
                             "act only in mode 'indicator'")
    if axis.name == "rpm":
        if min(v) <= 0:
            raise SweepError(f"--rpm: {min(v)!r}; the speed must be > 0")
        motor = _one(system, "MotorDrive", "rpm")
        mode = _param(system, f"{motor}.mode", start(f"{motor}.mode"))
        if mode not in ("prescribed", "vfd"):
            raise SweepError(f"--rpm: {motor}.mode = {mode!r}; rpm_set acts only in modes "
                             "'prescribed' and 'vfd'")


class _Catalogue:
    """Parameters of each component's FMU, read from its modelDescription."""

    def __init__(self, system: System, fmu_dir: Path | None):
        from fmpy import read_model_description

        from .master import resolve_fmu
        self.system, self.vars, self.guids = system, {}, {}
        mds = {}
        for name, comp in system.components.items():
            path = resolve_fmu(comp.fmu, fmu_dir).resolve()
            if path not in mds:
                md = read_model_description(str(path))
                mds[path] = ({v.name: v for v in md.modelVariables}, md.guid)
            self.vars[name], self.guids[name] = mds[path]

    def check(self, dotted: str, source: str) -> None:
        comp, _, par = dotted.partition(".")
        if comp not in self.vars:
            raise SweepError(f"{source}: unknown component {comp!r} in {dotted!r}; scenario "
                             f"{self.system.name!r} has: {', '.join(self.vars)}")
        var = self.vars[comp].get(par)
        params = sorted(n for n, v in self.vars[comp].items() if v.causality == "parameter")
        if var is None or var.causality != "parameter":
            import difflib
            near = difflib.get_close_matches(par, params, n=3)
            hint = f"; did you mean {', '.join(near)}?" if near else f"; parameters: {', '.join(params)}"
            raise SweepError(f"{source}: {comp} ({_model(self.system.components[comp])}) has no "
                             f"parameter {par!r}{hint}")
        if var.type not in ("Real", "Integer"):
            raise SweepError(f"{source}: {dotted} is a {var.type} parameter; a sweep sets numbers only")

    def check_values(self, dotted: str, values: Iterable[float], source: str) -> None:
        comp, _, par = dotted.partition(".")
        if self.vars[comp][par].type == "Integer":
            bad = next((v for v in values if v != int(v)), None)
            if bad is not None:
                raise SweepError(f"{source}: {dotted} is an Integer parameter; {bad!r} is not an integer")

    def unit(self, dotted: str) -> str:
        comp, _, par = dotted.partition(".")
        var = self.vars[comp][par]
        return var.unit or (var.declaredType.unit if var.declaredType else "") or ""

    def start(self, dotted: str) -> Any:
        comp, _, par = dotted.partition(".")
        var = self.vars.get(comp, {}).get(par)
        if var is None or var.start is None:
            return None
        return float(var.start) if var.type in ("Real", "Integer") else var.start


def case_key(system_dict: dict) -> str:
    """Stable key of a resolved case: SHA-256 of its canonical JSON (16 hex digits)."""
    text = json.dumps(system_dict, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def plan(system: System, axes: list[Axis], fmu_dir: str | Path | None,
         stop_time: float | None = None) -> list[Case]:
    """Every case of the grid, checked before any run: each axis maps to parameters the
    scenario's FMUs have, no two axes set one parameter, Ps < Pd in every case. A raw
    parameter axis in ``axes`` is replaced by one carrying the parameter's unit."""
    if not axes:
        raise SweepError("empty grid: give at least one of --cpc, --sbc, --ps, --pd, --rpm, --set")
    names = [a.name for a in axes]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise SweepError(f"axis {dup!r} given twice")
    for a in axes:
        if not a.values:
            raise SweepError(f"{a.name}: empty list of values")
    import copy
    system = copy.deepcopy(system)     # the caller's system stays as it was
    if stop_time is not None:
        if not (isinstance(stop_time, (int, float)) and stop_time > system.experiment.start_time):
            raise SweepError(f"--stop-time {stop_time!r}: must be > start_time = "
                             f"{system.experiment.start_time!r} s")
        system.experiment.stop_time = float(stop_time)
    system.experiment.validate()
    cat = _Catalogue(system, Path(fmu_dir) if fmu_dir else None)
    owner: dict[str, str] = {}
    for k, a in enumerate(axes):
        src = f"--set {a.name}" if a.name not in NAMED_AXES else f"--{a.name}"
        if a.name not in NAMED_AXES and "." not in a.name:
            raise SweepError(f"{a.name!r}: unknown axis; named axes: {', '.join(NAMED_AXES)}, "
                             "or component.parameter")
        _check_axis_meaning(a, system, cat.start)
        for dotted in axis_overrides(a.name, a.values[0], system):
            cat.check(dotted, src)
            if dotted in owner:
                raise SweepError(f"{dotted} is set by both {owner[dotted]} and {src}")
            owner[dotted] = src
        if a.name not in NAMED_AXES:
            cat.check_values(a.name, a.values, src)
            axes[k] = Axis(a.name, a.values, cat.unit(a.name))
    base = system.to_dict()
    cases = []
    for combo in itertools.product(*(a.values for a in axes)):
        params = dict(zip(names, combo))
        over: dict[str, float] = {}
        for n, v in params.items():
            over.update(axis_overrides(n, v, system))
        _check_pressures(system, over, params, cat.start)
        sd = json.loads(json.dumps(base))
        for dotted, v in over.items():
            comp, par = dotted.split(".", 1)
            sd["components"][comp]["parameters"][par] = v
        # the FMUs' GUIDs are part of the key: a rebuilt FMU may hold another model
        cases.append(Case(params, over, case_key({"system": sd, "fmu_guids": cat.guids}), sd))
    return cases


def _check_pressures(system, over, params, start) -> None:
    gases = _components(system, "GasForce")
    if not any(k in params for k in ("ps", "pd")) or len(gases) != 1:
        return
    g = gases[0]
    for i in range(1, N_CYL + 1):
        ps = over.get(f"{g}.Ps_{i}", _param(system, f"{g}.Ps_{i}", start(f"{g}.Ps_{i}")))
        pd = over.get(f"{g}.Pd_{i}", _param(system, f"{g}.Pd_{i}", start(f"{g}.Pd_{i}")))
        if ps is not None and pd is not None and not pd > ps:
            raise SweepError(f"case {params}: cylinder {i} discharge pressure {pd / 1e6:g} MPa is not "
                             f"above its suction pressure {ps / 1e6:g} MPa")


# ---- one case ------------------------------------------------------------------------------
def run_case(system_dict: dict, fmu_dir: str | None, key: str, params: dict,
             metrics: Callable | None = None) -> dict:
    """Run one case and return its record; never raises for a failed run (MasterError,
    an FMU error, a blow-up, a metric that cannot be computed): the record then has
    ``status = "failed"`` and the message. Runs on a dask worker or in this process.
    ``metrics(result, system) -> dict`` defaults to
    :func:`cosimshaft.analysis.case.case_metrics`."""
    import socket

    rec = {"key": key, "params": params, "status": "ok", "error": "", "metrics": {},
           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    with _ONE_CASE_PER_PROCESS:
        rec["started"] = time.time()
        t0, cpu0 = time.perf_counter(), time.process_time()
        _run_into(rec, system_dict, fmu_dir, metrics)
        rec["wall_time_s"] = time.perf_counter() - t0
        rec["cpu_s"] = time.process_time() - cpu0     # this process's CPU (one case at a time)
        rec["finished"] = time.time()
    return rec


#: FMUs are not thread-safe and pythonfmu shares one interpreter per process: a worker of
#: an existing cluster started with several threads still runs one case at a time
_ONE_CASE_PER_PROCESS = threading.Lock()


def _run_into(rec: dict, system_dict: dict, fmu_dir: str | None, metrics: Callable | None) -> None:
    from .master import Master
    try:
        if metrics is None:
            from cosimshaft.analysis.case import case_metrics as metrics
        system = System.from_dict(system_dict, source=str(system_dict["scenario"].get("name", "case")))
        result = Master(system, fmu_dir, progress=False).run()
        rec["sim_wall_time_s"] = float(result.wall_time_s)
        rec["metrics"] = {k: _plain(v) for k, v in metrics(result, system).items()}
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
        return self.dir / f"{key}.json"

    def load(self, key: str) -> dict | None:
        """The stored record, or None if absent or unreadable (then the case runs again)."""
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
        self.dir.mkdir(parents=True, exist_ok=True)
        p = self.path(rec["key"])
        tmp = p.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(rec, indent=1, sort_keys=True) + "\n")
        os.replace(tmp, p)
        return p


@dataclass
class SweepResult:
    axes: list[Axis]
    cases: list[Case]
    records: list[dict]          # one per case, grid order
    reused: int = 0
    ran: int = 0
    wall_time_s: float = 0.0

    @property
    def failed(self) -> int:
        return sum(r["status"] == "failed" for r in self.records)


def run_sweep(cases: list[Case], axes: list[Axis], store: CaseStore, fmu_dir: str | Path | None,
              client=None, progress: bool | None = None, retry_failed: bool = False,
              on_record: Callable[[dict], None] | None = None,
              metrics: Callable | None = None) -> SweepResult:
    """Run the cases not yet in ``store`` (with ``retry_failed`` also those recorded as
    failed), on ``client`` (a dask.distributed Client) or in this process, writing each
    record the moment it arrives."""
    t0 = time.perf_counter()
    fmu = str(Path(fmu_dir).resolve()) if fmu_dir else None
    done = {c.key: store.load(c.key) for c in cases}
    if retry_failed:
        done = {k: (r if r and r["status"] == "ok" else None) for k, r in done.items()}
    todo, seen = [], set()
    for c in cases:
        if done[c.key] is None and c.key not in seen:
            todo.append(c)
            seen.add(c.key)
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
                finish(run_case(c.system, fmu, c.key, c.params, metrics))
        else:
            import uuid

            from dask.distributed import as_completed
            # a fresh task key per submission: the scheduler may still hold an earlier
            # sweep's result under the case key and would hand it back without running
            token = uuid.uuid4().hex[:8]
            futs = {client.submit(run_case, c.system, fmu, c.key, c.params, metrics,
                                  key=f"sweep-case-{c.key}-{token}", pure=False): c for c in todo}
            for fut in as_completed(futs):
                c = futs[fut]
                try:
                    rec = fut.result()
                except Exception as exc:   # e.g. the worker process died (KilledWorker)
                    rec = {"key": c.key, "params": c.params, "status": "failed", "metrics": {},
                           "error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
                finish(rec)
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


def _installed_package_first() -> None:
    """Worker processes are spawned with this process's sys.path. A pythonfmu FMU run here
    puts its resources/ folder (holding the FMU's bundled copy of cosimshaft) in front of
    it, so without this a worker started after an in-process run would import that copy
    instead of the installed package (measured: ImportError of this module in the worker)."""
    import sys

    import cosimshaft
    root = str(Path(cosimshaft.__file__).resolve().parents[1])
    if sys.path[:1] != [root]:
        sys.path.insert(0, root)


def local_client(workers: int):
    """A LocalCluster of ``workers`` processes with one thread each (FMUs are not
    thread-safe; one process per worker keeps each pythonfmu interpreter to itself)."""
    from dask.distributed import Client, LocalCluster
    if workers < 1:
        raise SweepError(f"--workers {workers}: must be >= 1 (0 runs in this process)")
    _installed_package_first()
    # no dashboard; the scheduler's HTTP endpoints on a free port (8787 may be taken)
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                           silence_logs=40)
    return Client(cluster)


# ---- ranking -------------------------------------------------------------------------------
@dataclass
class Ranking:
    """Configurations best first. ``order``: indices into the records; ``score``: the rank
    sum (rank-sum) or None (lexicographic); ``criteria``: the metric keys used;
    ``dropped``: criteria no case has a value for."""
    method: str
    order: list[int]
    score: dict[int, float]
    ranks: dict[int, dict[str, float]]
    criteria: list[str]
    dropped: list[str]
    failed: list[int]

    def explain(self) -> str:
        crit = ", ".join(next(l for k, l, _, _ in CRITERIA if k == c) for c in self.criteria)
        text = {"rank-sum": (f"rank sum: each configuration is ranked 1 (best, lowest) … n on each "
                             f"criterion ({crit}; ties share their mean rank); the ranks are added "
                             f"with equal weight, lowest sum first; equal sums are ordered by the "
                             f"criteria in that order"),
                "lexicographic": (f"lexicographic: ordered by {crit}, each criterion deciding only "
                                  f"between configurations equal in all those before it")}[self.method]
        if self.dropped:
            text += f"; left out (no value in any case): {', '.join(self.dropped)}"
        if self.failed:
            text += f"; {len(self.failed)} failed case(s) unranked"
        return text


def rank(records: list[dict], method: str = "rank-sum",
         criteria: Iterable[str] = tuple(k for k, *_ in CRITERIA)) -> Ranking:
    """Rank the finished cases, every criterion lower-is-better (paper §6.2: lower peak
    stress, angular displacement, rub and fewer resonance points are better). A case
    missing one criterion ranks last on it."""
    if method not in RANK_METHODS:
        raise SweepError(f"rank method {method!r}; allowed: {', '.join(RANK_METHODS)}")
    ok = [i for i, r in enumerate(records) if r["status"] == "ok"]
    failed = [i for i, r in enumerate(records) if r["status"] != "ok"]
    crit, dropped = [], []
    for c in criteria:
        (crit if any(_num(records[i]["metrics"].get(c)) is not None for i in ok) else dropped).append(c)

    def value(i, c):
        v = _num(records[i]["metrics"].get(c))
        return math.inf if v is None else v

    ranks = {i: {} for i in ok}
    for c in crit:
        vals = sorted(value(i, c) for i in ok)
        for i in ok:
            v = value(i, c)
            lo = vals.index(v)
            hi = len(vals) - 1 - vals[::-1].index(v)
            ranks[i][c] = 1 + 0.5 * (lo + hi)      # mean rank of the tie
    lex = {i: tuple(value(i, c) for c in crit) for i in ok}
    if method == "rank-sum":
        score = {i: float(sum(ranks[i].values())) for i in ok}
        order = sorted(ok, key=lambda i: (score[i], lex[i], i))
    else:
        score = {}
        order = sorted(ok, key=lambda i: (lex[i], i))
    return Ranking(method, order, score, ranks, crit, dropped, failed)


def _num(v) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


# ---- table ---------------------------------------------------------------------------------
def table_rows(result: SweepResult, ranking: Ranking) -> tuple[list[str], list[list[str]]]:
    """Header and rows (grid order): axis values, status, the metrics, rank, error."""
    keys: list[str] = []
    for r in result.records:
        for k in r.get("metrics", {}):
            if k not in keys and not isinstance(r["metrics"][k], (dict, list)):
                keys.append(k)
    position = {i: n + 1 for n, i in enumerate(ranking.order)}
    header = ([a.label for a in result.axes] + ["status", "rank"]
              + (["rank sum"] if ranking.method == "rank-sum" else []) + keys + ["error", "case"])
    rows = []
    for i, (c, r) in enumerate(zip(result.cases, result.records)):
        row = [f"{c.params[a.name]:g}" for a in result.axes] + [r["status"], str(position.get(i, ""))]
        if ranking.method == "rank-sum":
            row.append(f"{ranking.score[i]:g}" if i in ranking.score else "")
        for k in keys:
            v = r.get("metrics", {}).get(k)
            row.append("" if v is None else (f"{v:.6g}" if isinstance(v, (int, float)) else str(v)))
        row += [r.get("error", ""), c.key]
        rows.append(row)
    return header, rows


def write_tables(result: SweepResult, ranking: Ranking, out: Path) -> tuple[Path, Path]:
    import csv
    out.mkdir(parents=True, exist_ok=True)
    header, rows = table_rows(result, ranking)
    csv_path = out / "table.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    md_path = out / "table.md"
    md_path.write_text(markdown_table(header, rows) + "\n\n## Ranking\n\n" + format_ranking(result, ranking)
                       + "\n")
    return csv_path, md_path


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    esc = lambda s: str(s).replace("|", "\\|")
    lines = ["| " + " | ".join(map(esc, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(map(esc, r)) + " |" for r in rows]
    return "\n".join(lines)


def format_ranking(result: SweepResult, ranking: Ranking) -> str:
    """The ranking, best first, with the criteria in display units and how they combine."""
    lines = [f"Combined by {ranking.explain()}.", ""]
    shown = [(k, l, u, s) for k, l, u, s in CRITERIA if k in ranking.criteria]
    header = ["#"] + [a.label for a in result.axes] + [f"{l} [{u}]" if u else l for _, l, u, _ in shown]
    if ranking.method == "rank-sum":
        header.append("rank sum")
    rows = []
    for n, i in enumerate(ranking.order, start=1):
        c, r = result.cases[i], result.records[i]
        row = [str(n)] + [f"{c.params[a.name]:g}" for a in result.axes]
        for k, _, _, s in shown:
            v = _num(r["metrics"].get(k))
            row.append("—" if v is None else f"{v * s:.4g}")
        if ranking.method == "rank-sum":
            row.append(f"{ranking.score[i]:g}")
        rows.append(row)
    for i in ranking.failed:
        c, r = result.cases[i], result.records[i]
        rows.append(["—"] + [f"{c.params[a.name]:g}" for a in result.axes] + ["failed"]
                    + [""] * (len(header) - len(result.axes) - 2))
    return "\n".join(lines) + markdown_table(header, rows)
