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

from cosimshaft.cosim.master import _LOADED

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


@pytest.mark.parametrize("model", ["GasForce", "MotorDrive", "OilFilmBearing"])
def test_calls_in_the_wrong_state_are_errors_with_a_message(fmu_dir, tmp_path, model):
    """The FMI 2.0 co-simulation state machine, for a pythonfmu FMU (kept by its status
    shim; pythonfmu itself accepts any order) and the native ones (their wrapper):
    every call outside its states answers fmi2Error, logs why, and changes nothing."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmuhost import logging_slave

    path = str(fmu_dir / f"{model}.fmu")
    md = read_model_description(path)
    out = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    param = next(v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real")
    s, log, cb = logging_slave(md, extract(path, unzipdir=tmp_path / "unz"), "states")
    _LOADED.append(s.dll._handle)            # unloaded once at exit, as the master does
    c = s.component

    def refused(fn, *args):
        n = len(log)
        with pytest.raises(FMICallException) as exc:
            fn(*args)
        assert exc.value.status == 3, exc.value
        assert len(log) > n and all(st == 3 for st, _ in log[n:]), log[n:]
        return log[-1][1]

    assert "fmi2DoStep" in refused(s.fmi2DoStep, c, 0.0, 1e-4, 1)                 # before initialisation
    refused(s.fmi2ExitInitializationMode, c)                                     # without entering it
    s.enterInitializationMode()
    refused(s.fmi2EnterInitializationMode, c)                                    # twice
    refused(s.fmi2DoStep, c, 0.0, 1e-4, 1)                                       # in initialisation mode
    s.exitInitializationMode()
    refused(s.fmi2EnterInitializationMode, c)                                    # after initialisation
    s.doStep(0.0, 1e-4)
    y = s.getReal(out)
    s.terminate()
    refused(s.fmi2DoStep, c, 1e-4, 1e-4, 1)                                      # after terminate
    refused(s.setReal, [param.valueReference], [1.0])
    assert s.getReal(out) == y                                                   # refused calls changed nothing
    s.reset()                                                                    # back to instantiated
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 1e-4)
    assert s.getReal(out) == y                                                   # the same first step again
    s.terminate()
    s.fmi2FreeInstance(c)
    del cb


@pytest.mark.parametrize("model, status", [("OilFilmBearing", 2), ("MotorDrive", 2), ("GasForce", 2), ("CrankTrain", 2)])
def test_status_queries_not_provided_say_so(fmu_dir, tmp_path, model, status):
    """fmi2GetStatus (asynchronous steps are not supported): fmi2Discard from the native
    wrapper, fmi2Error from pythonfmu — each with a message, like every non-OK status."""
    import ctypes

    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2Status
    from fmuhost import logging_slave

    path = str(fmu_dir / f"{model}.fmu")
    md = read_model_description(path)
    s, log, cb = logging_slave(md, extract(path, unzipdir=tmp_path / "unz"), "status")
    _LOADED.append(s.dll._handle)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 1e-4)
    value = fmi2Status()
    with pytest.raises(FMICallException) as exc:
        s.fmi2GetStatus(s.component, 0, ctypes.byref(value))
    assert exc.value.status == status
    assert log and log[-1][0] == status and "fmi2GetStatus" in log[-1][1], log
    s.terminate()
    s.fmi2FreeInstance(s.component)
    del cb
