"""The fmi2Fatal -> fmi2Error status shim around pythonfmu, with a tiny CosimSlave.

Reference: the FMI 2.0 status codes (3 = fmi2Error, 4 = fmi2Fatal) as returned
through fmpy, the slave's own law y = gain * u, and ``fmpy validate``.
"""
import textwrap
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.validation import validate_fmu

from cosimshaft.fmubuild.pyfmu import build_python_fmu
from fmuhost import logging_slave

# module name unique in the process: pythonfmu loads slaves by module name
SCRIPT = textwrap.dedent('''
    from cosimshaft.fmubuild.slave import CosimSlave


    class CosimshaftShimProbe(CosimSlave):
        """y = gain * u; gain must be positive."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.parameter("gain", 2.0, "gain of the probe", unit="N", display_unit="kN")
            self.input("u", 1.0, "input")
            self.output("y", 0.0, "gain * u", unit="N")

        def check_parameters(self):
            self.require(self.gain > 0, "gain", "must be positive")

        def step(self, t, dt):
            self.y = self.gain * self.u
''')
IDENT = "CosimshaftShimProbe"


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    src = tmp_path_factory.mktemp("src")
    script = src / "cosimshaft_shim_probe_slave.py"
    script.write_text(SCRIPT)
    return build_python_fmu(script, tmp_path_factory.mktemp("fmu"))


class Probe:
    def __init__(self, fmu, tmpdir):
        md = read_model_description(fmu)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.s, self.log, self._cb = logging_slave(md, extract(fmu, unzipdir=tmpdir), "probe", IDENT)
        self.s.enterInitializationMode()


def test_archive_layout(fmu):
    names = zipfile.ZipFile(fmu).namelist()
    assert f"binaries/linux64/{IDENT}.so" in names
    assert f"binaries/linux64/{IDENT}_pythonfmu.so" in names
    assert "sources/pyfmu_status_shim.c" in names
    # carries the modules it imports, as a package of its own name
    assert any(n.startswith("resources/cosimshaft_fmu_cosimshaft_shim_probe_slave_")
               and n.endswith("/fmubuild/slave.py") for n in names), names
    assert not any(n.startswith("resources/cosimshaft/") for n in names)
    assert not any("__pycache__" in n for n in names)


def test_fmpy_validate(fmu):
    assert validate_fmu(str(fmu)) == []


def test_bad_parameter_is_error_not_fatal(fmu, tmp_path):
    p = Probe(fmu, tmp_path)
    p.s.setReal([p.vr["gain"]], [-1.0])
    with pytest.raises(FMICallException) as exc:
        p.s.exitInitializationMode()
    assert exc.value.status == 3                      # fmi2Error (pythonfmu alone: 4 or 0)
    assert any(st == 3 and "parameter gain" in m and "must be positive" in m for st, m in p.log), p.log
    # the instance is still usable: fix the parameter and carry on
    p.s.setReal([p.vr["gain"]], [3.0])
    p.s.exitInitializationMode()
    p.s.setReal([p.vr["u"]], [2.0])
    p.s.doStep(0.0, 0.1)
    assert p.s.getReal([p.vr["y"]]) == [6.0]
    # a fixed parameter after initialisation: error, value kept
    with pytest.raises(FMICallException) as exc:
        p.s.setReal([p.vr["gain"]], [5.0])
    assert exc.value.status == 3
    assert p.s.getReal([p.vr["gain"]]) == [3.0]
    p.s.terminate()
    p.s.freeInstance()


def test_good_parameter_simulates(fmu):
    t = np.linspace(0, 1, 11)
    inp = np.array(list(zip(t, t)), dtype=[("time", float), ("u", float)])
    res = simulate_fmu(fmu, stop_time=1.0, output_interval=0.1, input=inp,
                       start_values={"gain": 4.0}, output=["y"])
    # output at t_k from the input set at t_(k-1) (co-simulation step)
    np.testing.assert_allclose(res["y"][1:], 4.0 * t[:-1], rtol=1e-12)


# A bare pythonfmu slave that raises: pythonfmu itself answers fmi2Fatal (4).
RAISING = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


    class CosimshaftRaisingProbe(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.k = 1.0
            self.y = 0.0
            self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def exit_initialization_mode(self):
            if self.k < 0:
                raise ValueError("k must be >= 0")

        def do_step(self, t, dt):
            self.y = self.k
            return True
''')


CHILD = textwrap.dedent('''
    import os, shutil, sys
    from pathlib import Path
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    fmu, unz, shimmed = sys.argv[1], Path(sys.argv[2]), sys.argv[3] == "1"
    ident = "CosimshaftRaisingProbe"
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    extract(fmu, unzipdir=unz)
    if not shimmed:  # pythonfmu's own binary in place of the shim: the reference behaviour
        b = unz / "binaries" / "linux64"
        shutil.copy(b / f"{ident}_pythonfmu.so", b / f"{ident}.so")
    log = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, st, cat, msg: log.append(msg.decode()))
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(unz), modelIdentifier=ident, instanceName="r")
    s.instantiate(callbacks=cb)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr["k"]], [-1.0])
    try:
        s.exitInitializationMode()
        print("STATUS 0")
    except FMICallException as exc:
        print("STATUS", exc.status)
    print("LOGGED", any("k must be >= 0" in m for m in log))
    s.setReal([vr["k"]], [2.0])      # the Python object survived: retry works
    s.exitInitializationMode()
    s.doStep(0.0, 0.1)
    print("Y", s.getReal([vr["y"]])[0], flush=True)
    os._exit(0)                      # skip interpreter teardown (see the test's docstring)
''')


@pytest.mark.parametrize("shimmed, status", [(True, 3), (False, 4)])
def test_fatal_from_python_exception_becomes_error(tmp_path, shimmed, status):
    """Run in a child process: after a slave raised, pythonfmu 0.7.0 leaves the
    interpreter with corrupted reference counts (measured: a segfault in a later garbage
    collection), which would take the test session down."""
    import subprocess
    import sys

    script = tmp_path / "cosimshaft_raising_probe_slave.py"
    script.write_text(RAISING)
    fmu = build_python_fmu(script, tmp_path / "out")
    child = tmp_path / "child.py"
    child.write_text(CHILD)
    proc = subprocess.run([sys.executable, str(child), str(fmu), str(tmp_path / "unz"), str(int(shimmed))],
                          capture_output=True, text=True, timeout=120)
    out = dict(line.split(" ", 1) for line in proc.stdout.splitlines() if " " in line)
    assert out.get("STATUS") == str(status), proc.stdout + proc.stderr
    assert out.get("Y") == "2.0", proc.stdout + proc.stderr
    if shimmed:  # the shim also delivers pythonfmu's message with logging off
        assert out.get("LOGGED") == "True"
