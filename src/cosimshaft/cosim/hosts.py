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

    from .master import resolve_fmu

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
