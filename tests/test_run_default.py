"""End to end: `cosimshaft run` on the embedded default scenario.

Reference: the paper's fundamental f0 = 24.77 Hz (1486 rpm) and the keys promised
for summary.json.
"""
import json
import textwrap

import pytest

from cosimshaft.cli import main
from cosimshaft.cosim.results import Result

KEYS = {"f0_hz", "omega_mean", "omega_min", "omega_max", "zeta", "peak_T_motor_end",
        "peak_T_crank_end", "harmonics", "sim_time_s", "wall_time_s", "macro_steps", "scenario"}


@pytest.fixture(scope="module")
def default_run(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    assert main(["run", "--fmus", str(fmu_dir), "--out", str(out), "--stop-time", "0.6"]) == 0
    return out


def test_summary_has_the_promised_keys_and_paper_f0(default_run):
    s = json.loads((default_run / "summary.json").read_text())
    assert KEYS <= set(s)
    assert s["scenario"] == "default"
    assert s["f0_hz"] == pytest.approx(24.77, abs=0.02)
    assert s["macro_steps"] == 6000
    assert s["omega_min"] < s["omega_mean"] < s["omega_max"]
    assert s["zeta"] == pytest.approx((s["omega_max"] - s["omega_min"]) / s["omega_mean"], rel=1e-12)
    # torque harmonics in N·m for orders 1..10, all finite and the train is loaded
    assert sorted(map(int, s["harmonics"])) == list(range(1, 11))
    assert s["peak_T_crank_end"] > 1000.0


def test_results_and_plots_written(default_run):
    r = Result.from_csv(default_run / "results.csv")
    assert r.time[-1] == pytest.approx(0.6)
    assert "crank.T_motor_end" in r and "bearing4.Fy" in r and "gas.F_gas_2" in r
    for png in ("torque_time.png", "torque_angle.png", "torque_spectrum.png", "crank_speed.png"):
        assert (default_run / png).stat().st_size > 10_000


def test_bad_scenario_prints_one_line(tmp_path, capsys, fmu_dir):
    bad = tmp_path / "bad.toml"
    bad.write_text('[experiment]\nstep = 1e-4\n[components.m]\nfmu = "MotorDrive"\n')
    assert main(["run", str(bad), "--fmus", str(fmu_dir), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{bad}:2:" in err and "'step'" in err and "step_size" in err


def test_two_runs_write_identical_results(fmu_dir, tmp_path):
    """Determinism: the same scenario twice gives byte-identical results files."""
    files = []
    for k in range(2):
        out = tmp_path / f"r{k}"
        assert main(["run", "--fmus", str(fmu_dir), "--out", str(out), "--stop-time", "0.05",
                     "--no-plots"]) == 0
        files.append((out / "results.csv").read_bytes())
    assert len(files[0]) > 10_000 and files[0] == files[1]


def test_console_entry_exit_status_and_results(fmu_dir, tmp_path):
    """The console script (cli.entry) leaves with main()'s status — 0 after a run, whose
    files are complete, 2 for a bad scenario — also when it skips the C finalisers after
    pythonfmu FMUs were loaded (see cli.entry)."""
    import subprocess
    import sys
    out = tmp_path / "out"
    temp = tmp_path / "tmpdir"              # the run's own temporary folder: what it leaves there
    temp.mkdir()
    env = {**__import__("os").environ, "TMPDIR": str(temp)}
    code = "import sys; from cosimshaft.cli import entry; sys.argv[1:] = {!r}; entry()"
    ok = subprocess.run([sys.executable, "-c", code.format(["run", "--fmus", str(fmu_dir), "--out", str(out),
                                                              "--stop-time", "0.02", "--no-plots"])],
                        capture_output=True, text=True, timeout=300, env=env)
    assert ok.returncode == 0, ok.stderr
    assert not list(temp.iterdir()), list(temp.iterdir())    # no extracted FMU folders left behind
    assert "results in" in ok.stdout            # stdout flushed before leaving
    r = Result.from_csv(out / "results.csv")
    assert r.time[-1] == pytest.approx(0.02) and json.loads((out / "summary.json").read_text())["sim_time_s"] > 0
    bad = subprocess.run([sys.executable, "-c", code.format(["run", str(tmp_path / "missing.toml")])],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "missing.toml" in bad.stderr


def test_console_entry_leaves_no_temporary_folders_after_an_ssp_run(fmu_dir, tmp_path):
    """`cosimshaft run X.ssp` unpacks the SSP and extracts its FMUs into temporary folders;
    the console entry leaves with os._exit (no atexit), so it removes them itself. Before:
    3–4 extracted FMU folders and a cosimshaft_ssp_* folder left per run."""
    import os
    import subprocess
    import sys
    ssp = tmp_path / "rigid.ssp"
    assert main(["export-ssp", "rigid", str(ssp), "--fmus", str(fmu_dir)]) == 0
    temp = tmp_path / "tmpdir"
    temp.mkdir()
    code = "import sys; from cosimshaft.cli import entry; sys.argv[1:] = {!r}; entry()"
    p = subprocess.run([sys.executable, "-c", code.format(["run", str(ssp), "--out", str(tmp_path / "out"),
                                                             "--stop-time", "0.01", "--no-plots"])],
                       capture_output=True, text=True, env={**os.environ, "TMPDIR": str(temp)})
    assert p.returncode == 0, p.stderr
    assert not list(temp.iterdir()), list(temp.iterdir())


@pytest.mark.parametrize("native_only", [True, False])
def test_console_entry_leaves_normally_when_only_native_fmus_ran(fmu_dir, tmp_path, native_only):
    """The os._exit guard (pythonfmu 0.7.0's unsafe teardown) is taken only after a
    pythonfmu FMU was loaded: a run of native FMUs alone leaves through the normal exit,
    so the interpreter's atexit handlers run (the child prints from one)."""
    import subprocess
    import sys
    scenario = tmp_path / "s.toml"
    record = tmp_path / "record.csv"               # TorqueReplay: the set's pythonfmu FMU
    record.write_text("time,T_meas\n0,1000\n0.02,1100\n")
    scenario.write_text(textwrap.dedent(f"""
        [experiment]
        stop_time = 0.01
        step_size = 1e-4
        [components.motor]
        fmu = "MotorDrive"
        [components.bearing]
        fmu = "OilFilmBearing"
        {'' if native_only else '[components.replay]' + chr(10) + 'fmu = "TorqueReplay"' + chr(10)
         + '[components.replay.parameters]' + chr(10) + f'file = "{record}"'}
    """))
    code = ("import atexit, sys; atexit.register(print, 'normal exit'); from cosimshaft.cli import entry; "
            "sys.argv[1:] = {!r}; entry()")
    p = subprocess.run([sys.executable, "-c", code.format(["run", str(scenario), "--fmus", str(fmu_dir), "--out",
                                                             str(tmp_path / "out"), "--no-plots"])],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert ("normal exit" in p.stdout) == native_only, p.stdout[-500:]
