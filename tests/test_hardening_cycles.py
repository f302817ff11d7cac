"""Long runs and many instances: memory measured as the process's resident set size
(VmRSS from /proc/self/status) before and after.

* instantiate/free cycles of every FMU (instantiate, initialise, one step, terminate,
  free; the library stays loaded, as FMI intends). The native bearing: 10 000 cycles,
  bound 1 MB (measured: no growth at all). The pythonfmu FMUs cost 1.5–75 ms per cycle
  on this shared machine (load-dependent), so CI runs 150 cycles each and
  ``pytest -m slow`` the full 10 000. Their bound is 48 kB per cycle (the largest
  measured, 36 kB, plus a third): pythonfmu 0.7.0 compiles the slave module's source
  and evaluates it in a fresh namespace for every fmi2Instantiate (its library imports
  Py_CompileString and PyEval_EvalCode; an audit hook sees one ``compile`` per instance)
  and adds the resources folder to sys.path each time; that namespace, its class and
  code stay alive after fmi2FreeInstance. Measured: 6–7.5 kB per cycle for a bare pythonfmu Fmi2Slave, 6–36 kB for our
  FMUs (TorqueReplay 6–16, MotorDrive 11–18, GasForce 28–35, CrankTrain 30–36). The
  strict xfail below documents the cause and turns into a failure once pythonfmu stops.
* a 60 s simulated run (motor, crank train, gas force, bearing at 1 ms): between t = 10 s
  and the end the RSS grows by no more than the recorded rows themselves plus 4 MB
  (allocator granularity; measured: growth equal to the rows, 4.0 MB).
"""
import math
import sys
import time

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosimshaft.cosim.master import Master
from cosimshaft.cosim.system import System

PYTHON_FMUS = ["MotorDrive", "GasForce", "TorqueReplay", "CrankTrain"]
PER_CYCLE_BOUND_KB = 48.0


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


class Cycler:
    """One FMU library, instantiated and freed over and over."""

    def __init__(self, path, tmp_path):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path), unzipdir=tmp_path / "unz"),
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="cycle")
        self.strings = {}
        if "file" in self.vr:          # the replay needs a record
            rec = tmp_path / "rec.csv"
            rec.write_text("time,T_meas\n0,1000\n0.01,1100\n")
            self.strings["file"] = str(rec)

    def cycle(self):
        s = self.s
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for k, v in self.strings.items():
            s.setString([self.vr[k]], [v])
        s.exitInitializationMode()
        s.doStep(0.0, 1e-4)
        y = s.getReal([v.valueReference for v in self.md.modelVariables if v.causality == "output"][:3])
        s.terminate()
        # fmi2FreeInstance only: fmpy's freeInstance() would also unload the library
        s.fmi2FreeInstance(s.component)
        return y

    def growth(self, n, warmup=30):
        for _ in range(warmup):
            self.cycle()
        m0, t0 = rss_mb(), time.perf_counter()
        for _ in range(n):
            y = self.cycle()
        assert all(math.isfinite(v) for v in y)
        return rss_mb() - m0, (time.perf_counter() - t0) / n


def test_native_bearing_10000_cycles_do_not_grow(fmu_dir, tmp_path):
    grow, dt = Cycler(fmu_dir / "OilFilmBearing.fmu", tmp_path).growth(10_000)
    print(f"\nOilFilmBearing: 10000 cycles, {dt * 1e3:.3f} ms/cycle, RSS growth {grow:.2f} MB")
    assert grow <= 1.0


def _python_cycles(fmu_dir, tmp_path, model, n):
    grow, dt = Cycler(fmu_dir / f"{model}.fmu", tmp_path).growth(n)
    per_cycle_kb = grow * 1024 / n
    print(f"\n{model}: {n} cycles, {dt * 1e3:.1f} ms/cycle, RSS growth {grow:.2f} MB = {per_cycle_kb:.1f} kB/cycle")
    assert per_cycle_kb <= PER_CYCLE_BOUND_KB


@pytest.mark.parametrize("model", PYTHON_FMUS)
def test_python_fmu_cycles_stay_within_the_pythonfmu_bound(fmu_dir, tmp_path, model):
    _python_cycles(fmu_dir, tmp_path, model, 150)


@pytest.mark.slow
@pytest.mark.parametrize("model", PYTHON_FMUS)
def test_python_fmu_10000_cycles(fmu_dir, tmp_path, model):
    _python_cycles(fmu_dir, tmp_path, model, 10_000)


@pytest.mark.xfail(strict=True, reason="pythonfmu 0.7.0 compiles the slave module's source for "
                   "every fmi2Instantiate and prepends the resources folder to sys.path each time")
def test_a_second_instance_compiles_nothing(fmu_dir, tmp_path):
    c = Cycler(fmu_dir / "MotorDrive.fmu", tmp_path)
    c.cycle()
    compiled = []
    sys.addaudithook(lambda event, args: compiled.append(event) if event == "compile" and compiled is not None else None)
    n_path = len(sys.path)
    for _ in range(5):
        c.cycle()
    found, grew = compiled.count("compile"), len(sys.path) - n_path
    compiled = None    # the hook stays installed for the process: make it inert
    assert found == 0 and grew == 0, (found, grew)


def test_60_s_run_memory_is_the_recorded_rows(fmu_dir):
    s = System(name="long")
    s.experiment.stop_time, s.experiment.step_size, s.experiment.record_interval = 60.0, 1e-3, 1e-2
    s.add("motor", "MotorDrive", mode="prescribed")
    s.add("crank", "CrankTrain", journal_support="rigid")
    s.add("gas", "GasForce")
    s.add("bearing", "OilFilmBearing")
    s.connect("motor.phi", "crank.phi_motor")
    s.connect("motor.omega", "crank.omega_motor")
    s.connect("crank.T_motor_end", "motor.T_load")
    for i in range(1, 5):
        s.connect(f"crank.theta_{i}", f"gas.theta_{i}")
        s.connect(f"crank.x_{i}", f"gas.x_{i}")
        s.connect(f"gas.F_gas_{i}", f"crank.F_gas_{i}")
        s.connect(f"gas.dFdx_{i}", f"crank.dFdx_{i}")
    s.connect("crank.omegaj_1", "bearing.omega")
    marks = {}

    class Sampling(Master):
        def do_step(self, t, h):
            if round(t / h) == 10_000:
                marks["t10"] = rss_mb()
            super().do_step(t, h)

    r = Sampling(s, fmu_dir, progress=False).run()
    grow = rss_mb() - marks["t10"]
    rows_mb = (r.n - 1000) * (len(r.names) + 1) * 8 / 2**20     # rows recorded after t = 10 s
    print(f"\n60 s run: RSS growth after t = 10 s {grow:.2f} MB, of which recorded rows {rows_mb:.2f} MB")
    assert r.time[-1] == pytest.approx(60.0) and np.isfinite(r.data).all()
    assert grow <= rows_mb + 4.0
    # still the loaded train at the end (the run did not degrade into nothing)
    assert np.abs(r["crank.T_crank_end"][-600:]).max() > 1000.0
