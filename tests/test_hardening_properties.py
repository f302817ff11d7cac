"""Property-based robustness of every FMU (hypothesis through fmpy): random parameter and
input values (NaN, ±inf, 0, negative, huge, tiny, any double, besides sensible ones) and
random FMI call sequences (initialisation entered twice or never, steps before, after
and without initialisation, zero/negative/NaN step sizes, fixed parameters set in step
mode, terminate, get/set/serialise state). The promises checked per call are those of
FMI 2.0 towards an importing tool: no crash, no fmi2Fatal, a log message with every
status other than fmi2OK, finite outputs whenever fmi2GetReal answers fmi2OK after a
successful initialisation.

Each FMU runs in its own child process (tests/hardening_driver.py) so a crash shows up
as a failed test naming the call sequence, not as a dead pytest. Hypothesis is
derandomised: CI replays the same sequences (HARDENING_EXAMPLES raises their number).
"""
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("hypothesis")

DRIVER = Path(__file__).with_name("hardening_driver.py")
EXAMPLES = int(os.environ.get("HARDENING_EXAMPLES", "300"))
MODELS = ["OilFilmBearing", "MotorDrive", "GasForce", "TorqueReplay", "CrankTrain"]


@pytest.mark.parametrize("model", MODELS)
def test_random_calls_never_crash_and_always_explain(fmu_dir, tmp_path, model):
    p = subprocess.run([sys.executable, str(DRIVER), str(fmu_dir / f"{model}.fmu"), str(tmp_path),
                        str(EXAMPLES)], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    lines = p.stdout.splitlines()
    last = next((ln for ln in reversed(lines) if ln.startswith("EXAMPLE")), "no example started")
    verdict = next((ln for ln in lines if ln.startswith(("OK", "FAIL"))), None)
    assert p.returncode == 0 and verdict and verdict.startswith("OK"), (
        f"{model}: exit code {p.returncode}; {verdict or 'the process died during ' + last}\n"
        f"{p.stderr[-2000:]}")
    # the sequences reached both outcomes of the interesting calls (the test can fail)
    for call in ("exit_init:0", "exit_init:3", "doStep:0", "doStep:3", "getReal:0"):
        assert f'"{call}"' in verdict, f"{model}: no call {call} in {verdict}"
