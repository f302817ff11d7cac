"""Bad input, second round: each case failed before (a silent wrong answer, a success that
meant nothing, or a traceback) and is now one clear line or the right answer.

References: the same run started at t = 0 (start time), and the experiment's own numbers
(the messages name the key and its value)."""
import math
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from cosimshaft.cli import DATA, main
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.results import Result
from cosimshaft.cosim.system import ScenarioError, System


def _ideal(start, stop):
    s = System.from_toml(DATA / "ideal.toml")
    s.experiment.start_time, s.experiment.stop_time = start, stop
    return s


def test_a_run_from_a_negative_start_time_is_the_run_from_zero_shifted(fmu_dir):
    """Before: a run from t = -0.01 s reported a motor-end peak of 1292 kN·m (the motor's
    angle was omega·t of absolute time, the crank train started at angle 0)."""
    ref = Master(_ideal(0.0, 0.02), fmu_dir, progress=False).run()
    got = Master(_ideal(-0.01, 0.01), fmu_dir, progress=False).run()
    np.testing.assert_allclose(got.time, ref.time - 0.01, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(got.data, ref.data)
    assert np.abs(ref["crank.T_motor_end"]).max() < 2e4          # a few kN·m, not MN·m


def test_a_run_from_a_positive_start_time_is_summarised(fmu_dir):
    from cosimshaft.analysis.summary import summarize

    ref = summarize(Master(_ideal(0.0, 0.5), fmu_dir, progress=False).run(), "ideal")
    got = summarize(Master(_ideal(0.25, 0.75), fmu_dir, progress=False).run(), "ideal")
    assert got["peak_T_crank_end"] == pytest.approx(ref["peak_T_crank_end"], rel=1e-12)


@pytest.mark.parametrize("key, value, says", [
    ("step_size", 0.5, "step_size = 0.5 s is longer than the run"),
    ("record_interval", 0.5, "record_interval = 0.5 s is longer than the run"),
    ("stop_time", 0.01005, "is not a multiple of step_size"),
    ("step_size", math.inf, "step_size = inf; must be a finite number"),
    ("stop_time", math.inf, "stop_time = inf; must be a finite number"),
    ("stop_time", 1e12, "asks 1e+16 macro steps (at most 1e+09)"),
])
def test_experiments_that_cannot_mean_anything_are_refused(key, value, says):
    s = _ideal(0.0, 0.02)
    setattr(s.experiment, key, value)
    with pytest.raises(ScenarioError, match=".*" + "".join("\\" + c if c in ".+()[]" else c for c in says)):
        s.validate()


@pytest.mark.parametrize("stop", ["1e-9", "inf", "1e12", "nan"])
def test_cli_stop_time_out_of_reason_is_one_line(fmu_dir, tmp_path, capsys, stop):
    rc = main(["run", "ideal", "--fmus", str(fmu_dir), "--out", str(tmp_path), "--stop-time", stop, "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("cosimshaft: error: experiment: "), err
    assert not (tmp_path / "results.csv").exists()


def test_an_extends_cycle_is_one_line_naming_the_chain(tmp_path, capsys):
    (tmp_path / "a.toml").write_text('[scenario]\nextends = "b"\n')
    (tmp_path / "b.toml").write_text('[scenario]\nextends = "a"\n')
    with pytest.raises(ScenarioError, match=r"a\.toml:2: extends = 'b' closes a cycle: a\.toml -> b\.toml -> a\.toml"):
        System.from_toml(tmp_path / "a.toml")
    assert main(["run", str(tmp_path / "a.toml")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_a_scenario_that_is_not_utf8_is_one_line_with_its_line(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes(b'[scenario]\nname = "x"\ndescription = "Verdichter f\xfcr Gas"\n')
    with pytest.raises(ScenarioError, match=r"latin1\.toml:3: not UTF-8 text \(byte 0xfc\)"):
        System.from_toml(p)


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04 truncated", b"not a zip at all"])
def test_a_broken_fmu_file_is_one_line_naming_it(fmu_dir, tmp_path, capsys, content):
    fmus = tmp_path / "fmus"
    fmus.mkdir()
    for f in fmu_dir.glob("*.fmu"):
        (fmus / f.name).symlink_to(f)
    (fmus / "GasForce.fmu").unlink()
    (fmus / "GasForce.fmu").write_bytes(content)
    rc = main(["run", "ideal", "--fmus", str(fmus), "--out", str(tmp_path / "out"), "--stop-time", "0.01"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "GasForce.fmu: not a readable FMU" in err[0], err


def test_an_unexpected_error_is_one_line_and_the_traceback_only_with_debug(monkeypatch, capsys):
    from cosimshaft import cli
    from cosimshaft.commands import build

    def boom(args):
        raise RuntimeError("something nobody foresaw")
    monkeypatch.setattr(build, "cmd_build", boom)
    assert cli.main(["build"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["cosimshaft: error: RuntimeError: something nobody foresaw (--debug shows the traceback)"]
    with pytest.raises(RuntimeError, match="nobody foresaw"):
        cli.main(["--debug", "build"])


@pytest.mark.parametrize("model", ["GasForce", "CrankTrain", "MotorDrive", "OilFilmBearing"])
def test_a_step_from_another_time_than_the_fmus_is_refused(fmu_dir, tmp_path, model):
    """FMI 2.0: a step starts where the previous one ended. Before, the pythonfmu FMUs
    accepted t = -5 after a step from 0; the native ones refused it. Now all refuse."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmuhost import logging_slave

    path = str(fmu_dir / f"{model}.fmu")
    md = read_model_description(path)
    s, log, cb = logging_slave(md, extract(path, unzipdir=tmp_path / "unz"), "time")
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 1e-4)
    with pytest.raises(FMICallException):
        s.doStep(-5.0, 1e-4)
    assert any(st == 3 and "fmi2DoStep from t = -5 s but the FMU is at t = 0.0001 s" in m for st, m in log), log
    s.doStep(1e-4, 1e-4)                     # the right time still steps
    s.terminate()
    s.fmi2FreeInstance(s.component)
    del cb


def test_sigterm_during_a_long_run_writes_what_was_computed(fmu_dir, tmp_path):
    """SIGTERM (what `timeout` and batch schedulers send) is taken like Ctrl-C: exit code
    143, one line saying when, and every recorded row in results.csv. Before: rc 143 and
    nothing written."""
    from test_hardening_faults import signal_a_long_run

    returncode, stderr, out = signal_a_long_run(fmu_dir, tmp_path, signal.SIGTERM)
    assert returncode == 143, stderr
    line = stderr.strip().splitlines()[-1]
    assert line.startswith("cosimshaft: interrupted by SIGTERM at t = "), stderr
    r = Result.from_csv(out / "results.csv")
    t_last = float(line.split("results up to t = ")[1].split(" s")[0])
    assert r.time[-1] == pytest.approx(t_last, abs=1e-9) and 0.005 < t_last < 60
    assert np.isfinite(r.data).all()


@pytest.mark.parametrize("where, says", [("file", "exists and is not a folder"),
                                         ("/proc/cosimshaft-out", "cannot create the results folder"),
                                         ("readonly", "cannot write there")])
def test_an_unusable_results_folder_is_one_line_before_the_run(fmu_dir, tmp_path, capsys, where, says):
    """Before: a traceback before the run."""
    if where == "file":
        out = tmp_path / "results.txt"
        out.write_text("not a folder")
    elif where == "readonly":
        if os.geteuid() == 0:
            pytest.skip("root writes into read-only folders")
        out = tmp_path / "ro"
        out.mkdir(mode=0o500)
    else:
        out = Path(where)
    rc = main(["run", "ideal", "--fmus", str(fmu_dir), "--out", str(out), "--stop-time", "0.01", "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith(f"cosimshaft: error: --out {out}: "), err
    assert says in err[0], err


def test_a_boolean_for_a_real_parameter_is_refused(fmu_dir):
    """Before: `r = true` was read as 1.0 and the error then blamed l."""
    s = _ideal(0.0, 0.01)
    s.set("crank.r", True)
    with pytest.raises(ScenarioError, match=r"crank\.r = True; expected a Real"):
        Master(s, fmu_dir, progress=False).run()


def test_ctrl_c_during_initialisation_keeps_the_old_results_file(fmu_dir, tmp_path):
    """Before: the old results.csv was replaced by a one-row file."""
    from cosimshaft.cosim.master import RunInterrupted

    out = tmp_path / "results.csv"
    Master(_ideal(0.0, 0.01), fmu_dir, progress=False).run(out)
    before = out.read_bytes()

    class CtrlCInInit(Master):
        def initialize(self):
            super().initialize()
            self._on_sigint(signal.SIGINT, None)      # Ctrl-C arrives while initialising

    with pytest.raises(RunInterrupted, match="during initialisation .* left as it was"):
        CtrlCInInit(_ideal(0.0, 0.02), fmu_dir, progress=False).run(out)
    assert out.read_bytes() == before


@pytest.mark.parametrize("param, value, says", [
    ("gas.bore_1", 1e300, "GasForce: parameter bore_1 = 1e+300 m is outside its range [0, 10]"),
    ("motor.rpm_set", 1e300, "parameter rpm_set = 1e+300 rpm is outside its range [0, 1e+06]"),
])
def test_a_parameter_beyond_its_physics_names_itself(fmu_dir, param, value, says):
    """Before: bore_1 = 1e300 failed with "(34, 'Numerical result out of range')", naming
    no parameter; rpm_set = 1e300 was blamed on the crank train's contact stiffness."""
    from cosimshaft.cosim.master import MasterError

    s = _ideal(0.0, 0.01)
    s.set(param, value)
    with pytest.raises(MasterError) as exc:
        Master(s, fmu_dir, progress=False).run()
    assert says in str(exc.value), str(exc.value)


def test_a_record_larger_than_the_machine_is_refused_before_it_is_allocated(fmu_dir):
    """1e9 macro steps recorded at every step: hundreds of GiB. Refused with one line
    before the record is allocated (before: MemoryError "3.16 EiB" tracebacks); the
    bound is this machine's own memory."""
    s = _ideal(0.0, 1.0)
    s.experiment.step_size, s.experiment.record_interval = 1e-9, None
    with pytest.raises(ScenarioError, match=r"ideal: the record would need [0-9.]+ GiB \(1000000001 rows of \d+ "
                                            r"outputs\), more than this machine's memory"):
        Master(s, fmu_dir, progress=False).run()


# ---- a very long record through `validate` ----------------------------------------------------
#: the child that measures one `cosimshaft validate --record FILE`: the peak of its resident
#: set (VmHWM, restarted from the current RSS through /proc/self/clear_refs) over the RSS just
#: before; with warm = 1 after one validate of the shipped sample, which loads what does not
#: depend on the record (the FMU libraries, matplotlib, the fonts)
_VALIDATE_MEMORY_CHILD = r"""
import json, os, sys
from cosimshaft.cli import main
import cosimshaft.analysis.validation, cosimshaft.commands.validate  # noqa: F401


def status(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024      # the kernel gives kB


record, fmus, out, warm = sys.argv[1:5]
common = ["--fmus", fmus, "--stop-time", "0.3"]
rc_warm = main(["validate", "--out", out + "_warm"] + common) if warm == "1" else 0
with open("/proc/self/clear_refs", "w") as fh:
    fh.write("5")
base = status("VmRSS")
rc = main(["validate", "--record", record, "--out", out] + common)
print(json.dumps({"rc": [rc_warm, rc], "growth": status("VmHWM") - base}))
sys.stdout.flush()
os._exit(0)
"""


def _long_record(path: Path, rows: int) -> int:
    """``rows`` samples at 2 kHz of a torque with orders 1, 2, 4, 6 at 1470 rpm, written as
    the shipped sample is (≈ 27 B a row). Returns the file's size [B]."""
    t = 7.3125 + np.arange(rows) / 2000.0
    theta = 1470.0 * math.pi / 30.0 * (t - t[0])
    T = (2000.0 + 300.0 * np.sin(theta + 0.3) + 800.0 * np.sin(2 * theta + 1.1)
         + 500.0 * np.sin(4 * theta - 0.7) + 120.0 * np.sin(6 * theta + 2.0))
    with open(path, "w") as fh:
        fh.write("# a long record (orders 1, 2, 4, 6 at 1470 rpm)\n"
                 "time [s], T_meas [N.m], omega_meas [rpm]\n")
        np.savetxt(fh, np.column_stack([t, T, np.full(rows, 1470.0)]), fmt="%.4f, %.2f, %.3f")
    return path.stat().st_size


def _validate_peak_growth(fmu_dir, tmp_path, rows: int, warm: bool) -> tuple[int, int]:
    """(peak RSS growth of one validate of a ``rows``-row record [B], the file's size [B]),
    measured in a fresh child process (a long test process hides growth in memory it
    freed before)."""
    import json
    import subprocess
    import sys

    if not os.access("/proc/self/clear_refs", os.W_OK):
        pytest.skip("needs Linux /proc/self/clear_refs to restart the peak RSS")
    rec = tmp_path / "long.csv"
    size = _long_record(rec, rows)
    p = subprocess.run([sys.executable, "-c", _VALIDATE_MEMORY_CHILD, str(rec), str(fmu_dir),
                        str(tmp_path / "val"), "1" if warm else "0"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    rep = json.loads(p.stdout.strip().splitlines()[-1])
    assert rep["rc"] == [0, 0], p.stdout[-3000:] + p.stderr[-3000:]
    return rep["growth"], size


def test_validate_on_a_long_record_takes_memory_of_the_order_of_the_file(fmu_dir, tmp_path):
    """500 000 rows: the peak memory the whole `validate --record` adds, beyond what a
    validate of the shipped sample has loaded, stays within 3x the record file's size.
    Before: the CSV parsed again by the TorqueReplay FMU and two cubic splines over the
    whole record there. Measured: 9.7x before, 1.6x after (the parse; the run keeps only
    the record's summary)."""
    growth, size = _validate_peak_growth(fmu_dir, tmp_path, 500_000, warm=True)
    assert growth <= 3 * size, (growth, size)


@pytest.mark.slow
def test_validate_on_two_million_rows_within_three_times_the_file(fmu_dir, tmp_path):
    """The issue's case, everything counted from the imports on (FMU libraries and
    matplotlib as well): 2 million rows. Measured: 9.3x the file before, 1.4x after."""
    growth, size = _validate_peak_growth(fmu_dir, tmp_path, 2_000_000, warm=False)
    assert growth <= 3 * size, (growth, size)


def test_validate_parses_the_record_once_and_the_replay_gets_the_parsed_rows(fmu_dir, tmp_path,
                                                                            monkeypatch):
    """One CSV parse per validate (before: two, the TorqueReplay FMU parsed the file again);
    the FMU reads the played rows in binary form from a temporary file removed after the
    run. The pythonfmu FMU runs in this interpreter, so its calls are counted here too."""
    import sys

    from cosimshaft.commands.validate import SAMPLE_RECORD
    from cosimshaft.physics import torque_record as tr

    parsed, loaded = [], []
    read_csv = tr.read_csv_columns

    def counting_read_csv(path, *args, **kwargs):
        parsed.append(str(path))
        return read_csv(path, *args, **kwargs)

    active = [True]

    def npz_reads(event, args):
        # the FMU runs its own copy of torque_record (its bundle), not the module patched
        # here: its reads are seen as .npz files opened for reading (the replay's own
        # temporary files: the report's forced response reads the bearing tables' too)
        if active[0] and event == "open" and str(args[0]).endswith(".npz") and "cosimshaft_replay_" in str(args[0]):
            mode = str(args[1] or "r")
            if "r" in mode and "+" not in mode:
                loaded.append(str(args[0]))

    monkeypatch.setattr(tr, "read_csv_columns", counting_read_csv)
    sys.addaudithook(npz_reads)
    try:
        rc = main(["validate", "--fmus", str(fmu_dir), "--out", str(tmp_path / "val"), "--stop-time", "0.3"])
    finally:
        active[0] = False           # the hook stays installed for the process: make it inert
    assert rc == 0
    assert parsed == [str(SAMPLE_RECORD)]
    assert len(set(loaded)) == 1, loaded       # one file (the zip member reader opens it anew)
    assert not Path(loaded[0]).exists()


def test_the_replay_plays_the_parsed_rows_bit_for_bit_as_the_csv(fmu_dir, tmp_path):
    """TorqueReplay given the binary form of the rows a 0.3 s run plays (what validate
    hands it: 0.3 s of the 1 s shipped sample and the margin) and given the CSV itself:
    the same outputs, bit for bit, for every interpolation."""
    from cosimshaft.commands.validate import SAMPLE_RECORD
    from cosimshaft.physics.torque_record import TorqueRecord

    rec = TorqueRecord.from_csv(SAMPLE_RECORD)
    s = System(name="replays")
    s.experiment.stop_time = 0.3
    offset = 0.3 - rec.t_last
    rows = rec.rows_covering(-offset, 0.3 - offset)
    assert 0 < rows.start and rows.stop == rec.time.size          # a part of the record
    played = rec.save_npz(tmp_path / "played.npz", rows)
    for interp in ("cubic", "linear", "hold"):
        for name, file in (("csv", SAMPLE_RECORD), ("npz", played)):
            s.add(f"{name}_{interp}", "TorqueReplay", file=str(file), interpolation=interp,
                  end="hold", time_offset=offset)
    r = Master(s, fmu_dir, progress=False).run()
    for interp in ("cubic", "linear", "hold"):
        for out in ("T_meas", "omega_meas"):
            np.testing.assert_array_equal(r[f"npz_{interp}.{out}"], r[f"csv_{interp}.{out}"])
    assert np.ptp(r["npz_cubic.T_meas"]) > 1000.0


@pytest.mark.parametrize("arrays, says", [
    ({"T_meas": [1.0, 2.0]}, "lacks the array 'time'"),
    ({"time": [0.0, 1.0], "T_meas": [1.0, np.nan]}, "array 'T_meas', sample 1: nan is not finite"),
    ({"time": [[0.0, 1.0]], "T_meas": [1.0, 2.0]}, "array 'time' is not a 1-D array of numbers"),
    ({"time": [0.0, 0.0], "T_meas": [1.0, 2.0]}, "time is not strictly increasing"),
    (None, "cannot read torque record file (not an .npz archive)"),
])
def test_a_bad_binary_record_is_one_line_naming_the_file(tmp_path, arrays, says):
    from cosimshaft.physics.torque_record import TorqueRecord

    p = tmp_path / "bad.npz"
    if arrays is None:
        p.write_text("time,T_meas\n0,1\n1,2\n")
    else:
        np.savez(p, **{k: np.array(v) for k, v in arrays.items()})
    with pytest.raises(ValueError) as exc:
        TorqueRecord.from_file(p)
    msg = str(exc.value)
    assert msg.startswith(str(p)) and says in msg and "\n" not in msg, msg


def test_the_rows_covering_a_span_evaluate_bit_for_bit_as_the_whole_record():
    """Property behind handing the replay only the rows it plays: on random records
    (uneven sampling up to 10:1, any values) and random spans, a record built from
    ``rows_covering(span)`` evaluates over the span exactly as the whole record, cubic
    (the not-a-knot end condition of the shorter rows has died out within the margin)
    and linear."""
    from hypothesis import given, strategies as st

    from cosimshaft.physics.torque_record import TorqueRecord

    @given(n=st.integers(600, 3000), seed=st.integers(0, 2**32 - 1),
           span=st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 0.3)))
    def check(n, seed, span):
        rng = np.random.default_rng(seed)
        t = np.cumsum(rng.uniform(0.1, 1.0, n)) * 1e-3
        T = rng.normal(2000.0, 500.0, n)
        w = rng.normal(155.0, 1.0, n)
        tau0 = t[0] + span[0] * (t[-1] - t[0])
        tau1 = min(tau0 + span[1] * (t[-1] - t[0]), t[-1])
        tau = np.linspace(tau0, tau1, 257)
        for interp in ("cubic", "linear"):
            whole = TorqueRecord(t, T, w, interpolation=interp)
            rows = whole.rows_covering(tau0, tau1)
            part = TorqueRecord(t[rows], T[rows], w[rows], interpolation=interp)
            np.testing.assert_array_equal(part.torque(tau), whole.torque(tau))
            np.testing.assert_array_equal(part.omega(tau), whole.omega(tau))

    check()
