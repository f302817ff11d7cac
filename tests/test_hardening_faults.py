"""Faults in the middle of a run: an FMU discarding a step (fmi2Discard) with and without
retries, Ctrl-C (SIGINT) during a long run through the command line, the input files of
the replay and the gas table deleted during a run, a results path that cannot be written.
In each case the run stops (or retries) as configured, every result recorded so far is on
disk as a parseable CSV, and the message says what happened, at which time and where the
results are. References: a probe FMU with a known output y = rate · t, the same run
uninterrupted, and the master's own in-memory result. (An FMU answering fmi2Error mid-run
is tests/test_master.py::test_fmu_error_mid_run_stops_and_keeps_results.)
"""
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from cosimshaft.cosim.master import Master, MasterError, RunInterrupted, StepDiscarded
from cosimshaft.cosim.results import Result
from cosimshaft.cosim.system import ScenarioError, System
from cosimshaft.fmubuild.pyfmu import build_python_fmu

# module name unique in the process: pythonfmu loads slaves by module name
FLAKY = textwrap.dedent('''
    from cosimshaft.fmubuild.slave import CosimSlave, StepRejected


    class CosimshaftFlakyProbe(CosimSlave):
        """y = rate * t; a step longer than max_step_in_window inside
        [window_start, window_end) is discarded (fmi2Discard), like a contact blowing up."""
        state_attrs = ("_acc",)

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.parameter("rate", 2.0, "growth rate of y", unit="N")
            self.parameter("window_start", 0.005, "start of the fragile window", unit="s")
            self.parameter("window_end", 0.006, "end of the fragile window", unit="s")
            self.parameter("max_step_in_window", 0.6e-4, "longest step accepted in the window", unit="s")
            self.output("y", 0.0, "rate * t", unit="N", getter=lambda: self._acc)
            self._acc = 0.0

        def step(self, t, dt):
            if self.window_start <= t < self.window_end and dt > self.max_step_in_window:
                raise StepRejected(f"step {dt:.3g} s too long in the fragile window")
            self._acc += self.rate * dt
''')


@pytest.fixture(scope="module")
def flaky(tmp_path_factory):
    src = tmp_path_factory.mktemp("flaky")
    script = src / "cosimshaft_flaky_probe_slave.py"
    script.write_text(FLAKY)
    return build_python_fmu(script, tmp_path_factory.mktemp("flaky_fmu"))


def _flaky_system(fmu, **params):
    s = System(name="flaky")
    s.experiment.stop_time, s.experiment.step_size = 0.01, 1e-4
    s.add("probe", str(fmu), **params)
    return s


def test_discard_without_retries_stops_and_keeps_results(flaky, tmp_path):
    out = tmp_path / "r.csv"
    with pytest.raises(StepDiscarded) as exc:
        Master(_flaky_system(flaky), progress=False).run(out)
    msg = str(exc.value)
    assert msg.startswith("probe discarded the step at t = 0.005 s (step 0.0001 s, fmi2Discard)"), msg
    assert "too long in the fragile window" in msg and "discard_retries" in msg
    assert f"written to {out}" in msg
    back = Result.from_csv(out)
    assert back.time[-1] == pytest.approx(0.005)
    np.testing.assert_allclose(back["probe.y"], 2.0 * back.time, rtol=1e-12, atol=1e-15)
    assert exc.value.component == "probe" and exc.value.time == pytest.approx(0.005)


def test_discard_retried_with_halved_steps_completes_exactly(flaky):
    r = Master(_flaky_system(flaky), progress=False, discard_retries=2).run()
    assert r.time[-1] == pytest.approx(0.01) and r.macro_steps == 100
    np.testing.assert_allclose(r["probe.y"], 2.0 * r.time, rtol=1e-12, atol=1e-15)
    retried = r.stats["discard_retries"]
    # the ten steps starting in [5, 6) ms, each redone once as two 50 µs substeps
    assert [round(t * 1e4) for t, _, _ in retried] == list(range(50, 60))
    assert {(c, n) for _, c, n in retried} == {("probe", 2)}


def test_discard_still_failing_after_the_retries_names_them(flaky, tmp_path):
    out = tmp_path / "r.csv"
    s = _flaky_system(flaky, max_step_in_window=1e-5)      # needs 1e-4 / 16: 4 halvings
    with pytest.raises(StepDiscarded, match=r"t = 0\.005 s \(step 2\.5e-05 s.*still discarded after 2 "
                                            r"halvings.*written to"):
        Master(s, progress=False, discard_retries=2).run(out)
    assert Result.from_csv(out).time[-1] == pytest.approx(0.005)
    with pytest.raises(ScenarioError, match="discard_retries = -1"):
        Master(s, progress=False, discard_retries=-1)
    s.experiment.algorithm = "multirate"
    with pytest.raises(ScenarioError, match="discard_retries applies to .* not algorithm = 'multirate'"):
        Master(s, progress=False, discard_retries=1)


def test_crank_train_pin_blowup_is_a_discard_naming_the_joint(fmu_dir, tmp_path):
    """A pin penetration beyond blowup_factor × clearance: the crank train discards the
    step (its documented fmi2Discard); the master says who, when and why."""
    s = System(name="blowup")
    s.experiment.stop_time, s.experiment.step_size = 0.05, 1e-4
    s.add("motor", "MotorDrive", mode="prescribed")
    s.add("crank", "CrankTrain", journal_support="rigid", blowup_factor=0.01,
          **{f"clearance_{i}": 1e-4 for i in range(1, 5)})
    s.connect("motor.phi", "crank.phi_motor")
    s.connect("motor.omega", "crank.omega_motor")
    out = tmp_path / "r.csv"
    with pytest.raises(StepDiscarded) as exc:
        Master(s, fmu_dir, progress=False).run(out)
    msg = str(exc.value)
    assert msg.startswith("crank discarded the step at t = ") and "fmi2Discard" in msg, msg
    assert "discarded" in msg.split("):", 1)[1], msg          # the FMU's own reason follows
    back = Result.from_csv(out)
    assert 0 < back.time[-1] <= exc.value.time + 1e-12
    assert np.isfinite(back.data).all()


CHILD = textwrap.dedent('''
    import sys
    from pathlib import Path
    import cosimshaft.cosim.master as m
    from cosimshaft.cli import main

    marker = Path(sys.argv[1])
    loop = m.Master._loop

    def _loop(self, result):          # tells the parent that stepping begins
        marker.touch()
        return loop(self, result)

    m.Master._loop = _loop
    sys.exit(main(sys.argv[2:]))
''')


def signal_a_long_run(fmu_dir, tmp_path, sig):
    """`cosimshaft run` of the default system for 60 s simulated, sent ``sig`` once
    stepping has begun: (return code, stderr, results folder)."""
    child = tmp_path / "child.py"
    child.write_text(CHILD)
    marker, out = tmp_path / "stepping", tmp_path / "out"
    p = subprocess.Popen([sys.executable, str(child), str(marker), "run", "--fmus", str(fmu_dir),
                          "--out", str(out), "--stop-time", "60", "--no-plots"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while not marker.exists() and p.poll() is None:      # bounded by the 60 s run itself
            time.sleep(0.05)
        assert marker.exists(), p.communicate()
        time.sleep(0.5)
        p.send_signal(sig)
        _, stderr = p.communicate()
    finally:
        if p.poll() is None:
            p.kill()
    return p.returncode, stderr, out


def test_sigint_during_a_long_run_writes_what_was_computed(fmu_dir, tmp_path):
    """Ctrl-C once stepping has begun: exit code 130, one line saying at which time it
    stopped and where the results are, and results.csv parseable with every recorded row
    up to then."""
    returncode, stderr, out = signal_a_long_run(fmu_dir, tmp_path, signal.SIGINT)
    assert returncode == 130, stderr
    line = stderr.strip().splitlines()[-1]
    assert line.startswith("cosimshaft: interrupted at t = ") and "macro steps of 'default'" in line, stderr
    assert f"written to {out / 'results.csv'}" in line, line
    r = Result.from_csv(out / "results.csv")
    t_stop = float(line.split("at t = ")[1].split(" s")[0])
    t_last = float(line.split("results up to t = ")[1].split(" s")[0])
    assert r.time[-1] == pytest.approx(t_last, abs=1e-9) and 0.005 < t_last <= t_stop < 60
    assert np.all(np.diff(r.time) > 0) and np.isfinite(r.data).all()
    assert not list(out.glob(".*.part"))                    # no half-written leftovers


def test_sigint_in_python_raises_run_interrupted_with_the_result(flaky):
    """In a Python session Ctrl-C is a KeyboardInterrupt (RunInterrupted) carrying the
    result, taken at the next FMU call (never inside a slave's Python code)."""
    s = _flaky_system(flaky)
    s.experiment.stop_time = 1.0

    class Interrupting(Master):
        def do_step(self, t, h):
            if abs(t - 0.003) < 1e-9:
                os.kill(os.getpid(), signal.SIGINT)
            super().do_step(t, h)

    # whatever the process inherited (a shell's background job has SIGINT ignored)
    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)      # Ctrl-C as in a session
    try:
        with pytest.raises(KeyboardInterrupt) as exc:
            Interrupting(s, progress=False).run()
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler    # handler restored
        assert signal.getsignal(signal.SIGTERM) is before[signal.SIGTERM]
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)
    assert isinstance(exc.value, RunInterrupted)
    assert str(exc.value).startswith("interrupted at t = 0.003"), str(exc.value)
    r = exc.value.result
    assert r.time[-1] == pytest.approx(0.003)
    np.testing.assert_allclose(r["probe.y"], 2.0 * r.time, rtol=1e-12, atol=1e-15)


def _files_system(record, table):
    s = System(name="files")
    s.experiment.stop_time, s.experiment.step_size = 0.01, 1e-4
    s.add("motor", "MotorDrive", mode="prescribed")
    s.add("crank", "CrankTrain", journal_support="rigid")
    s.add("gas", "GasForce", mode="table", table_file=str(table))
    s.add("replay", "TorqueReplay", file=str(record))
    s.connect("motor.phi", "crank.phi_motor")
    s.connect("motor.omega", "crank.omega_motor")
    for i in range(1, 5):
        s.connect(f"crank.theta_{i}", f"gas.theta_{i}")
        s.connect(f"crank.x_{i}", f"gas.x_{i}")
        s.connect(f"gas.F_gas_{i}", f"crank.F_gas_{i}")
    return s


def test_input_files_deleted_during_the_run_change_nothing(fmu_dir, tmp_path):
    """The replay's record and the gas table are read once, at initialisation: deleting
    both after 50 steps leaves the run identical to the undisturbed one."""
    import math
    record, table = tmp_path / "rec.csv", tmp_path / "table.csv"
    record.write_text("time,T_meas\n" + "".join(f"{k * 1e-3:.3f},{1000 + 30 * k}\n" for k in range(12)))
    cols = ",".join(f"p_he_{i},p_ce_{i}" for i in range(1, 5))
    table.write_text(f"theta_deg,{cols}\n" + "".join(
        f"{d}," + ",".join(f"{1.6e6 + 0.9e6 * math.cos(math.radians(d))},"
                           f"{1.6e6 - 0.8e6 * math.cos(math.radians(d))}" for _ in range(4)) + "\n"
        for d in range(0, 360, 10)))
    ref = Master(_files_system(record, table), fmu_dir, progress=False).run()

    class Deleting(Master):
        def do_step(self, t, h):
            if abs(t - 50 * h) < 1e-12:
                record.unlink()
                table.unlink()
            super().do_step(t, h)

    got = Deleting(_files_system(record, table), fmu_dir, progress=False).run(tmp_path / "r.csv")
    assert not record.exists() and not table.exists()
    np.testing.assert_array_equal(got.data, ref.data)
    assert np.ptp(got["replay.T_meas"]) > 100 and np.ptp(got["gas.F_gas_1"]) > 1e3


def test_unwritable_results_path_keeps_the_results(flaky, tmp_path):
    """The results path is a folder: the run's results go to a temporary file, named."""
    target = tmp_path / "results.csv"
    target.mkdir()
    with pytest.raises(MasterError, match=r"cannot write results to .*results\.csv: .*written to (\S+) instead") as exc:
        Master(_flaky_system(flaky, window_start=1.0), progress=False).run(target)
    alt = Path(str(exc.value).rsplit("written to ", 1)[1].split(" instead")[0])
    try:
        back = Result.from_csv(alt)
        assert back.time[-1] == pytest.approx(0.01)
        np.testing.assert_allclose(back["probe.y"], exc.value.result["probe.y"], rtol=1e-11)
    finally:
        alt.unlink(missing_ok=True)


@pytest.mark.parametrize("params, named", [
    # within every bound, yet a torsional mode of 3e10 rad/s: ~3e6 substeps asked
    ({"k_coupling": 1e12, "J_hub_motor": 1e-9}, "by the torsional chain (its stiffest section among"),
    ({"max_substep": 1e-12}, "max_substep asks more RK4 substeps"),      # 1e8 substeps asked
])
def test_crank_train_refuses_more_substeps_than_its_cap_naming_the_cause(fmu_dir, tmp_path, params, named):
    """Parameters asking more RK4 substeps per step than MAX_SUBSTEPS: fmi2Error at the
    first step, naming the cause; before, k_coupling = 1e300 froze the train with rc 0
    (ctypes truncated the count to 0; now beyond its upper bound, refused at
    initialisation) and max_substep = 1e-12 hung in the C call."""
    from cosimshaft.physics.crank_train import MAX_SUBSTEPS

    s = System(name="substeps")
    s.experiment.stop_time, s.experiment.step_size = 0.01, 1e-4
    s.add("motor", "MotorDrive", mode="prescribed")
    s.add("crank", "CrankTrain", journal_support="rigid", **params)
    s.connect("motor.phi", "crank.phi_motor")
    s.connect("motor.omega", "crank.omega_motor")
    with pytest.raises(MasterError) as exc:
        Master(s, fmu_dir, progress=False).run(tmp_path / "r.csv")
    msg = str(exc.value)
    assert named in msg and f"at most {MAX_SUBSTEPS}" in msg and "t = 0" in msg, msg


def test_crank_train_parameter_beyond_its_upper_bound_is_refused_at_initialisation(fmu_dir, tmp_path):
    s = System(name="bound")
    s.experiment.stop_time, s.experiment.step_size = 0.01, 1e-4
    s.add("crank", "CrankTrain", journal_support="rigid", k_coupling=1e300)
    with pytest.raises(MasterError, match=r"CrankTrain: parameter k_coupling = 1e\+300 N.m/rad is outside its "
                       r"range \[0, 1e\+12\]"):
        Master(s, fmu_dir, progress=False).run(tmp_path / "r.csv")
