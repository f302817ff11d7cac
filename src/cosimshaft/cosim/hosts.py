"""Run an exported SSP in the other masters: libcosim (fixed step or ECCO) and Ecos.

Used by ``bench/bench_time_to_accuracy.py`` and the tests; each returns a
:class:`~cosimshaft.cosim.results.Result` of the requested ``signals``
(``component.variable``) sampled after every ``record_every`` communication steps.

libcosim's ECCO algorithm takes its power bonds through the C API (or its own
OspSystemStructure.xml), not from an SSP: :func:`run_libcosim_ecco` builds the execution
with libcosimpy from the SSP's components, parameter bindings and connections, and the
``org.cosimshaft.powerbonds`` annotation (:func:`~cosimshaft.cosim.ssp.power_bonds_of`).
What the installed libcosim (libcosimpy 0.0.x wheel) does with them, read from its
ecco_algorithm.cpp: the step-size controller evaluates one bond only, built from the
*first outgoing connection* of each of the first two simulators (the registered bonds are
not consulted), with power_a − power_b = y_a·u_a − y_b·u_b (our sign convention), and
prints a line per step to stdout. A system therefore maps onto it only with exactly two
components and one bond; the bond's connections are made first so they are the ones it
reads. libcosimpy's EccoParams defaults (change rate clamped to [0.01, 0.2]) shrink every
step; pass min_change_rate ≈ 0.2, max_change_rate ≈ 1.5 as libcosim's own tests do.
The hosts' initialisation differs from our Master's (they copy outputs to inputs during
initialisation; see tests/test_ssp.py).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .results import Result
from .ssp import PARAMETER_SET, SSD_NAME, power_bonds_of, read_ssp


def _result(name: str, signals: list[str], rows: list, times: list, wall: float, steps: int) -> Result:
    r = Result(name, signals, [""] * len(signals), len(rows))
    for t, row in zip(times, rows):
        r.record(t, np.asarray(row, dtype=float))
    r.wall_time_s = wall
    r.macro_steps = steps
    return r


def run_libcosim(ssp: str | Path, step_size: float, stop_time: float, signals: list[str],
                 record_every: int = 1) -> Result:
    """libcosim's fixed-step algorithm on the SSP (``CosimExecution.from_ssp_file``)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    wall0 = time.perf_counter()
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(step_size * 1e9)))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    probes = _probes(ex, signals)
    n = int(round(stop_time / step_size))
    rows, times = [], []
    for k in range(1, n + 1):
        if not ex.step():
            raise RuntimeError(f"libcosim step {k} failed")
        if k % record_every == 0 or k == n:
            rows.append([obs.last_real_values(si, [vr])[0] for si, vr in probes])
            times.append(k * step_size)
    wall = time.perf_counter() - wall0
    del ex, obs
    return _result("libcosim", signals, rows, times, wall, n)


def _probes(ex, signals):
    index = {i.name.decode(): i.index for i in ex.slave_infos()}
    refs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for n, i in index.items()}
    return [(index[s.split(".")[0]], refs[s.split(".")[0]][s.split(".", 1)[1]]) for s in signals]


def run_libcosim_ecco(ssp: str | Path, stop_time: float, signals: list[str], params=None,
                      record_interval: float | None = None) -> Result:
    """libcosim's ECCO (energy-conservation-based step control) on the SSP's system with
    its annotated power bonds; ``params``: a libcosimpy ``EccoParams``."""
    import zipfile

    from libcosimpy.CosimAlgorithm import CosimAlgorithm, EccoParams
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    from fmpy import read_model_description

    from .fmu_loading import resolve_fmu

    log_output_level(CosimLogLevel.ERROR)
    with zipfile.ZipFile(ssp) as z:
        bonds = power_bonds_of(z.read(SSD_NAME))
    if not bonds:
        raise ValueError(f"{ssp}: no power bonds annotated; ECCO needs at least one")
    system = read_ssp(ssp)
    if len(system.components) != 2 or len(bonds) != 1:
        raise ValueError(f"{ssp}: {len(system.components)} components, {len(bonds)} power bonds: libcosim's "
                         "ECCO evaluates one bond between the first two simulators only (see module docstring)")
    wall0 = time.perf_counter()
    algo = CosimAlgorithm.create_ecco_algorithm(params or EccoParams())
    ex = CosimExecution.from_algorithm(algo)
    index, variables = {}, {}
    for name, comp in system.components.items():
        path = resolve_fmu(comp.fmu, system.fmu_dir)
        index[name] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
        md = read_model_description(str(path))
        variables[name] = {v.name: v for v in md.modelVariables}
        for pname, value in comp.parameters.items():
            var = variables[name][pname]
            vr = var.valueReference
            if var.type == "Real":
                ex.real_initial_value(index[name], vr, float(value))
            elif var.type in ("Integer", "Enumeration"):
                ex.integer_initial_value(index[name], vr, int(value))
            elif var.type == "Boolean":
                ex.boolean_initial_value(index[name], vr, bool(value))
            else:
                ex.string_initial_value(index[name], vr, str(value))

    def ref(s):
        c, v = s.split(".", 1)
        return index[c], variables[c][v].valueReference

    b = bonds[0]
    first = {b["flow"]: b["flowInput"], b["effort"]: b["effortInput"]}
    ordered = [c for c in system.connections if first.get(c.src) == c.dst]
    ordered += [c for c in system.connections if c not in ordered]
    for c in ordered:
        (si, sv), (di, dv) = ref(c.src), ref(c.dst)
        ex.connect_real_variables(si, sv, di, dv)
    for b in bonds:
        (s1, out1), (_, in1) = ref(b["effort"]), ref(b["flowInput"])
        (s2, out2), (_, in2) = ref(b["flow"]), ref(b["effortInput"])
        if algo.add_power_bond(s1, out1, in1, s2, out2, in2) != 0:
            raise RuntimeError(f"libcosim rejected power bond {b['name']!r}")
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    probes = [ref(s) for s in signals]
    rows, times, steps = [], [], 0
    next_rec = record_interval
    stop_ns = int(round(stop_time * 1e9))
    with _quiet_stdout():
        steps = _ecco_loop(ex, obs, probes, rows, times, record_interval, next_rec, stop_ns)
    wall = time.perf_counter() - wall0
    del ex, obs, algo
    return _result("libcosim-ecco", signals, rows, times, wall, steps)


class _quiet_stdout:
    """Silence the C-level stdout (libcosim's ECCO prints every step)."""

    def __enter__(self):
        import os
        import sys
        sys.stdout.flush()
        self._saved = os.dup(1)
        self._null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self._null, 1)

    def __exit__(self, *exc):
        import ctypes
        import os
        try:
            ctypes.CDLL(None).fflush(None)
        except Exception:
            pass
        os.dup2(self._saved, 1)
        os.close(self._saved)
        os.close(self._null)


def _ecco_loop(ex, obs, probes, rows, times, record_interval, next_rec, stop_ns) -> int:
    steps = 0
    while True:
        if not ex.step():
            raise RuntimeError(f"libcosim ECCO step {steps + 1} failed")
        steps += 1
        t = ex.status().current_time
        if record_interval is None or t * 1e-9 >= next_rec - 1e-12 or t >= stop_ns:
            rows.append([obs.last_real_values(si, [vr])[0] for si, vr in probes])
            times.append(t * 1e-9)
            if record_interval is not None:
                while next_rec <= t * 1e-9 + 1e-12:
                    next_rec += record_interval
        if t >= stop_ns:
            return steps


def run_ecos(ssp: str | Path, step_size: float, stop_time: float, signals: list[str],
             record_every: int = 1) -> Result:
    """Ecos' fixed-step master on the SSP (its parameter set named at init)."""
    from ecospy import EcosSimulation

    wall0 = time.perf_counter()
    sim = EcosSimulation(ssp_path=str(ssp), step_size=step_size)
    ids = [s.replace(".", "::", 1) for s in signals]
    rows, times = [], []
    n = int(round(stop_time / step_size))
    try:
        if not sim.init(start_time=0.0, parameter_set=PARAMETER_SET):
            raise RuntimeError("Ecos initialisation failed")
        for k in range(1, n + 1):
            sim.step()
            if k % record_every == 0 or k == n:
                rows.append([sim.get_real(i) for i in ids])
                times.append(k * step_size)
        sim.terminate()
    finally:
        sim.free()
    return _result("ecos", signals, rows, times, time.perf_counter() - wall0, n)


# ---- the `ecos` command-line host --------------------------------------------------------
def c_host_python_env(base: dict | None = None) -> dict[str, str]:
    """The environment a C/C++ host needs to run our pythonfmu FMUs with this interpreter:
    libpython preloaded (pythonfmu's library does not link it), PYTHONHOME the base
    interpreter (not the venv; the embedded Python otherwise finds no standard library)
    and PYTHONPATH the venv's site-packages (numpy, scipy, casadi, cosimshaft). Without
    them ecos segfaults on the first pythonfmu FMU (measured)."""
    import os
    import site
    import sys
    import sysconfig

    lib = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    env = dict(os.environ if base is None else base)
    env.update(LD_PRELOAD=str(lib), PYTHONHOME=sys.base_prefix, PYTHONPATH=site.getsitepackages()[0])
    return env


def ecos_cli_executable(dest_dir: str | Path) -> Path:
    """The `ecos` program shipped inside the ecospy wheel, copied to ``dest_dir`` with the
    executable bit (the wheel ships it without). Raises FileNotFoundError if absent."""
    import shutil

    import ecospy

    src = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not src.is_file():
        raise FileNotFoundError(f"this ecospy wheel ships no ecos executable ({src})")
    exe = Path(dest_dir) / "ecos"
    shutil.copy(src, exe)
    exe.chmod(0o755)
    return exe


class EcosCliError(RuntimeError):
    """The ecos command-line host failed; the message carries the end of its log."""


def run_ecos_cli(ssp: str | Path, step_size: float, stop_time: float, signals: list[str],
                 workdir: str | Path | None = None, timeout: float = 600.0,
                 env: dict[str, str] | None = None) -> Result:
    """Run an SSP (or a single FMU) in the `ecos` command-line host with the parameter set
    applied, and read its CSV back as a :class:`Result` of ``signals``.

    Ecos writes one row per communication point from t = 0 up to the stop time (the last
    one included or not, as its accumulated time rounds), with 6 decimals (fixed point: values below 5e-7 in magnitude are 0). ``stats``
    holds the host's exit code and whether it crashed only *after* writing a complete
    CSV: pythonfmu's Py_Finalize at process exit can crash in libcasadi (SIGSEGV, or
    SIGABRT on a corrupted heap) once the results are on disk; that is reported, not
    treated as a failed run. ``env``: the
    host's environment (default :func:`c_host_python_env`, which the pythonfmu FMUs need;
    native FMUs run with an empty one).

    Where it writes: ecos has no option for its output file and writes ``<stem>.csv``
    (the SSP's or FMU's stem, e.g. ``rigid.csv``) into its working folder, ``workdir``
    (default: a new temporary folder, left in place), beside the copy of the ``ecos``
    executable; ``stats["csv"]`` is that file's path and ``stats["workdir"]`` the folder."""
    import subprocess
    import tempfile

    ssp = Path(ssp).resolve()
    workdir = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="cosimshaft_ecos_"))
    workdir.mkdir(parents=True, exist_ok=True)
    exe = ecos_cli_executable(workdir)
    cmd = [str(exe), "simulate", "--path", str(ssp), "--stepSize", repr(step_size),
           "--stopTime", repr(stop_time), "--logLevel", "warn"]
    if ssp.suffix == ".ssp":
        cmd += ["--parameterSet", PARAMETER_SET]
    wall0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=workdir,
                       env=c_host_python_env() if env is None else env, timeout=timeout)
    wall = time.perf_counter() - wall0
    log = (p.stdout + p.stderr)[-3000:]
    csv_path = workdir / f"{ssp.stem}.csv"
    n_steps = int(round(stop_time / step_size))
    if not csv_path.is_file():
        raise EcosCliError(f"ecos wrote no {csv_path.name} (exit code {p.returncode}): {log}")
    lines = csv_path.read_text().splitlines()
    head = [h.strip() for h in lines[0].split(",")]
    try:
        cols = [head.index(s.replace(".", "::", 1) + "[REAL]") for s in signals]
    except ValueError:
        missing = [s for s in signals if s.replace(".", "::", 1) + "[REAL]" not in head]
        raise EcosCliError(f"{csv_path.name}: no column for {', '.join(missing)}") from None
    t_col = head.index("time")
    rows, times = [], []
    for line in lines[1:]:
        cells = line.split(",")
        times.append(float(cells[t_col]))
        rows.append([float(cells[c]) for c in cols])
    # Ecos stops when its accumulated time reaches stop_time: with round-off that is
    # after the last step (n rows from t = 0) or one row later
    if len(rows) not in (n_steps, n_steps + 1):
        raise EcosCliError(f"{csv_path.name}: {len(rows)} rows, expected {n_steps} "
                           f"(exit code {p.returncode}): {log}")
    # SIGSEGV or SIGABRT ("corrupted double-linked list") once the CSV is complete:
    # pythonfmu's teardown at the host's exit (seen for every pythonfmu FMU alone, rarely)
    crashed_at_exit = p.returncode in (-11, -6)
    if p.returncode != 0 and not crashed_at_exit:
        raise EcosCliError(f"ecos exit code {p.returncode}: {log}")
    r = _result("ecos-cli", signals, rows, times, wall, n_steps)
    r.stats = {"returncode": p.returncode, "crashed_at_exit": crashed_at_exit, "log": log,
               "csv": str(csv_path), "workdir": str(workdir)}
    return r
