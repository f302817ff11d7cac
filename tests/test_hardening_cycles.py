"""Long runs and many instances: memory measured as the process's resident set size
(VmRSS from /proc/self/status) before and after, always against references measured in
the same process, so that the verdicts hold on any machine (allocator, page size, load).

* instantiate/free cycles of every FMU (instantiate, initialise, one step, terminate,
  free; the library stays loaded, as FMI intends), each FMU in a fresh child process
  (``cycles_driver.py``: in the long pytest process the allocator hands memory freed by
  earlier tests back to the cycles — the same bare slave measured 0 to 6 kB per cycle).
  - pythonfmu 0.7.0 compiles the slave module's source and evaluates it in a fresh
    namespace for every fmi2Instantiate (its library imports Py_CompileString and
    PyEval_EvalCode; an audit hook sees one ``compile`` per instance) and adds the
    resources folder to sys.path each time; that namespace, its class and code stay
    alive after fmi2FreeInstance. The reference of each of our pythonfmu FMUs is that
    cost measured beside it in the same process: a bare pythonfmu slave cycled as often
    (pythonfmu's runtime alone) plus the FMU's own slave module compiled and evaluated in
    a fresh, kept namespace as often (pythonfmu's per-instance compile of this source).
    Measured (150 cycles, kB per cycle, FMU / bare + compile): TorqueReplay 9.2 / 5.8 + 13.6
    (the same to 0.1 kB in repeated runs; before they went native: GasForce 19.0 / 5.8 + 28.2,
    CrankTrain 12.7 / 5.8 + 41.2, MotorDrive 15.7 / 5.8 + 16.7); the bound is the
    reference itself: an instance of ours that stayed alive would add its arrays and
    variables on top. Growth that keeps rising is checked apart: the slope over the
    second half of the cycles may exceed the first half's by no more than one reference
    cycle (measured halves: 39.6 → 1.5, 5.0 → 13.0, 14.9 → 0.0; the heap
    grows in 132 kB steps, so halves of 75 cycles scatter by a few kB per cycle).
    CI runs 150 cycles each and ``pytest -m slow`` the full 10 000. The strict xfail
    below documents the cause and turns into a failure once pythonfmu stops.
  - The native FMUs (bearing, motor drive, gas force, crank train): 10 000 cycles; their growth per cycle must
    stay below 1 % of the bare pythonfmu slave's measured in the same process (measured:
    no growth at all).
* a 60 s simulated run (motor, crank train, gas force, bearing at 1 ms): between t = 10 s
  and the end the RSS grows by at most the recorded rows (the result's preallocated array
  is touched row by row) plus half of them: a leak of 40 B per macro step (50 000 steps)
  would add that much. The bound is the run's own rows, not a figure of this machine;
  in the pytest process freed memory is reused, so the growth can stay below the rows
  (measured: 0.44–2.79 MB against 4.04 MB of rows) and only the upper bound is a verdict.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosimshaft.cosim.master import _LOADED, Master
from cosimshaft.cosim.system import System

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from cycles_driver import Cycler, rss_mb  # noqa: E402

PYTHON_FMUS = ["TorqueReplay"]
NATIVE_FMUS = ["OilFilmBearing", "MotorDrive", "GasForce", "CrankTrain"]
NATIVE_FRACTION = 0.01       # native FMU growth per cycle / bare pythonfmu slave's


def per_cycle_kb(curve) -> float:
    return curve[-1] * 1024 / (len(curve) - 1)


def half_slopes_kb(curve) -> tuple[float, float]:
    """Least-squares growth per cycle (kB) over the first and the second half."""
    c = np.asarray(curve)
    n = len(c) - 1
    h = n // 2
    k = np.arange(n + 1)
    first = np.polyfit(k[:h + 1], c[:h + 1], 1)[0]
    second = np.polyfit(k[h:], c[h:], 1)[0]
    return first * 1024, second * 1024


def cycles(fmu: Path, n: int, workdir: Path, *options: str) -> dict:
    """The child's curves (see cycles_driver.py)."""
    p = subprocess.run([sys.executable, str(HERE / "cycles_driver.py"), str(fmu), str(n), str(workdir),
                        *options], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def bare_fmu(tmp_path_factory) -> Path:
    from pythonfmu.builder import FmuBuilder

    return Path(FmuBuilder.build_FMU(HERE / "bare_pythonfmu_slave.py", dest=tmp_path_factory.mktemp("bare")))


@pytest.mark.parametrize("model", NATIVE_FMUS)
def test_native_fmu_10000_cycles_do_not_grow(fmu_dir, tmp_path, bare_fmu, model):
    c = cycles(fmu_dir / f"{model}.fmu", 10_000, tmp_path, "--bare", str(bare_fmu),
               "--reference-cycles", "150")
    own, bare = per_cycle_kb(c["fmu"]), per_cycle_kb(c["bare"])
    print(f"\n{model}: 10000 cycles, {own * 1e3:.2f} B/cycle; bare pythonfmu slave {bare:.1f} kB/cycle")
    assert bare > 0                       # the reference measured something
    assert own <= NATIVE_FRACTION * bare


def _python_cycles(fmu_dir, tmp_path, model, n, bare_fmu):
    c = cycles(fmu_dir / f"{model}.fmu", n, tmp_path, "--bare", str(bare_fmu), "--compile-reference")
    own, bare, compiled = (per_cycle_kb(c[k]) for k in ("fmu", "bare", "compile"))
    reference = bare + compiled
    first, second = half_slopes_kb(c["fmu"])
    print(f"\n{model}: {n} cycles, {own:.1f} kB/cycle (halves {first:.1f}, {second:.1f}); reference "
          f"{reference:.1f} = bare pythonfmu {bare:.1f} + own module compiled {compiled:.1f}; "
          f"ratio {own / reference:.2f}")
    assert bare > 0 and compiled > 0                   # the references measured something
    assert own <= reference
    assert second <= first + reference                 # the growth does not keep rising


@pytest.mark.parametrize("model", PYTHON_FMUS)
def test_python_fmu_cycles_stay_within_the_pythonfmu_reference(fmu_dir, tmp_path, model, bare_fmu):
    _python_cycles(fmu_dir, tmp_path, model, 150, bare_fmu)


@pytest.mark.slow
@pytest.mark.parametrize("model", PYTHON_FMUS)
def test_python_fmu_10000_cycles(fmu_dir, tmp_path, model, bare_fmu):
    _python_cycles(fmu_dir, tmp_path, model, 10_000, bare_fmu)


@pytest.mark.xfail(strict=True, reason="pythonfmu 0.7.0 compiles the slave module's source for "
                   "every fmi2Instantiate and prepends the resources folder to sys.path each time")
def test_a_second_instance_compiles_nothing(fmu_dir, tmp_path):
    c = Cycler(fmu_dir / "TorqueReplay.fmu", tmp_path)
    _LOADED.append(c.s.dll._handle)   # unloaded once at exit, as the master does
    c.cycle()
    compiled = []
    sys.addaudithook(lambda event, args: compiled.append(event) if event == "compile" and compiled is not None else None)
    n_path = len(sys.path)
    for _ in range(5):
        c.cycle()
    found, grew = compiled.count("compile"), len(sys.path) - n_path
    compiled = None    # the hook stays installed for the process: make it inert
    assert found == 0 and grew == 0, (found, grew)


@pytest.mark.slow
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
            k = round(t / h)
            if k in (10_000, 35_000):
                marks[k] = rss_mb()
            super().do_step(t, h)

    r = Sampling(s, fmu_dir, progress=False).run()
    marks[60_000] = rss_mb()
    rows_mb = (r.n - 1000) * (len(r.names) + 1) * 8 / 2**20     # rows recorded after t = 10 s
    grow = marks[60_000] - marks[10_000]
    first, second = marks[35_000] - marks[10_000], marks[60_000] - marks[35_000]
    print(f"\n60 s run: RSS growth after t = 10 s {grow:.2f} MB (10-35 s {first:.2f}, 35-60 s {second:.2f}), "
          f"recorded rows {rows_mb:.2f} MB")
    assert r.time[-1] == pytest.approx(60.0) and np.isfinite(r.data).all()
    assert grow <= 1.5 * rows_mb
    # still the loaded train at the end (the run did not degrade into nothing)
    assert np.abs(r["crank.T_crank_end"][-600:]).max() > 1000.0
