"""Each native FMU (OilFilmBearing, MotorDrive, GasForce) alone in a plain C host with an
empty environment: no Python in the process, no LD_PRELOAD, no PATH.

tests/c_host/fmi2_host.c (C99, dlopen) is compiled once per module and run in a
subprocess with ``env={}``; it prints a CSV of the outputs after the initialisation and
after every step, then, on stderr, its environment size and every shared object mapped
into it (/proc/self/maps).

References: the same unzipped binary driven by ``fmpy.simulate_fmu`` in the test process
with the same parameters, the same constant inputs and the same communication grid
(expected bit-identical; asserted to 1e-12 relative); for a bad parameter, the message
the FMU gives fmpy's logger for the same values, word for word.
"""
import math
import sys
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmuhost import logging_slave  # noqa: E402

sys.path.insert(0, str(Path(__file__).with_name("c_host")))
from c_host_build import compile_host  # noqa: E402
STOP = 0.05
THROW_PHASE = np.array([0.0, 0.5, 1.0, 1.5]) * math.pi
_KEEP = []  # fmpy slaves and their callbacks stay referenced while the binary is loaded


def _gas_inputs(theta1=1.1, stroke=0.0889, conrod=0.30):
    """theta_i, x_i of four throws 90 deg apart at crank angle ``theta1`` (slider crank)."""
    from cosimshaft.physics.gas_force import slider_crank
    th = theta1 + THROW_PHASE
    x, _ = slider_crank(th, stroke, conrod)
    return {**{f"theta_{i + 1}": float(th[i]) for i in range(4)},
            **{f"x_{i + 1}": float(x[i]) for i in range(4)}}


def _gas_table(path):
    """A valid GasTable CSV (format: GasTable.from_csv): smooth periodic pressures in bar."""
    rad = np.radians(np.arange(0.0, 360.0, 5.0))
    cols = {}
    for i in range(1, 5):
        cols[f"p_he_{i} [bar]"] = 17 + 8 * np.sin(rad + 0.2 * i)
        cols[f"p_ce_{i} [bar]"] = 16 - 7 * np.sin(rad - 0.1 * i)
    lines = ["# synthetic indicator diagrams", "theta_deg [deg], " + ", ".join(cols)]
    lines += [", ".join([f"{a:g}"] + [f"{cols[c][k]:.12g}" for c in cols])
              for k, a in enumerate(np.degrees(rad))]
    path.write_text("\n".join(lines) + "\n")
    return path


# model -> case -> (parameters, constant inputs); "table" is filled in with a file path
CASES = {
    ("OilFilmBearing", "nonlinear short"): (
        {"mode": "nonlinear", "method": "short", "mu": 0.02, "L": 0.05},
        {"x": 2.5e-5, "y": -5.0e-5, "vx": 2e-3, "vy": -1e-3, "omega": 150.0}),
    ("OilFilmBearing", "nonlinear fd"): (
        {"mode": "nonlinear", "c": 1.2e-4},
        {"x": -1.0e-5, "y": -6.0e-5, "vx": 0.0, "vy": 5e-4, "omega": 160.0}),
    ("OilFilmBearing", "linear fd"): (
        {"W_static": 2000.0, "omega_nominal": 150.0}, {}),
    ("MotorDrive", "vfd"): (
        {"mode": "vfd", "J_rotor": 4.0, "Kp": 800.0, "rpm_set": 1200.0, "phi0": 0.3},
        {"T_load": 1500.0}),
    ("MotorDrive", "induction"): (
        {"mode": "induction", "poles": 6, "f_grid": 60.0, "rpm_rated": 1185.0, "tau_em": 0.02},
        {"T_load": 1800.0}),
    ("GasForce", "indicator"): (
        {"stroke": 0.095, "Pd_2": 2.8e6, "Ps_4": 0.8e6, "n_expansion": 1.2, "clearance_he_1": 0.12},
        _gas_inputs(1.1, stroke=0.095)),
    ("GasForce", "table"): (
        {"mode": "table", "bore_3": 0.15},
        _gas_inputs(4.0)),                              # x_i: unused in table mode
}

# model, parameters, the parameter the message names: refused by fmi2SetString (not a
# choice), by the wrapper's range check or by the model's own check (both in
# fmi2ExitInitializationMode), or by the table reader
BAD = {
    "bearing clearance out of range": ("OilFilmBearing", {"c": -1e-4}, "c"),
    "bearing method not a choice": ("OilFilmBearing", {"method": "fdm"}, "method"),
    "motor odd pole count": ("MotorDrive", {"mode": "induction", "poles": 5}, "poles"),
    "gas exponent out of range": ("GasForce", {"n_expansion": 2.5}, "n_expansion"),
    "gas discharge below suction": ("GasForce", {"Pd_3": 0.5e6}, "Pd_3"),
    "gas table missing": ("GasForce", {"mode": "table", "table_file": "/nonexistent/indicator.csv"},
                          "table_file"),
}


# ---- fixtures -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def host(tmp_path_factory):
    exe = compile_host("fmi2_host", tmp_path_factory.mktemp("c_host"))
    if exe is None:
        pytest.skip("gcc not found: the C host cannot be compiled")
    return exe


@pytest.fixture(scope="module")
def native(fmu_dir, tmp_path_factory):
    """model -> (unzipped directory, model description); one extraction per module (a
    binary fmpy has loaded is never overwritten)."""
    out = {}
    root = tmp_path_factory.mktemp("native")
    for model in ("OilFilmBearing", "MotorDrive", "GasForce"):
        fmu = Path(fmu_dir) / f"{model}.fmu"
        if not fmu.exists():
            pytest.fail(f"{fmu} missing")
        with zipfile.ZipFile(fmu) as z:
            z.extractall(root / model)
        out[model] = (root / model, read_model_description(str(fmu)))
    return out


@pytest.fixture(scope="module")
def table_file(tmp_path_factory):
    return _gas_table(tmp_path_factory.mktemp("gas_table") / "indicator.csv").resolve()


# ---- the host -----------------------------------------------------------------------------
def run_host(exe, unzipped, md, stop, step, params, inputs, outputs):
    """The host's (return code, outputs by name as float arrays incl. time, stderr)."""
    var = {v.name: v for v in md.modelVariables}
    args = [str(exe), str(unzipped), md.coSimulation.modelIdentifier, md.guid, repr(stop), repr(step)]
    for name, value in params.items():
        kind = {"Real": "--real", "Integer": "--integer", "String": "--string"}[var[name].type]
        args += [kind, f"{var[name].valueReference}={value if kind == '--string' else repr(value)}"]
    for name, value in inputs.items():
        assert var[name].causality == "input", name
        args += ["--input", f"{var[name].valueReference}={float(value)!r}"]
    if outputs:
        args += ["--out", ",".join(str(var[n].valueReference) for n in outputs)]
    # env={}: no PATH, no PYTHONHOME, no LD_PRELOAD, no LD_LIBRARY_PATH
    p = subprocess.run(args, capture_output=True, text=True, env={}, timeout=60)
    table = {}
    lines = p.stdout.splitlines()
    if lines:
        by_vr = {str(v.valueReference): v.name for v in md.modelVariables if v.type == "Real"}
        head = [by_vr.get(h, h) for h in lines[0].split(",")]
        rows = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]]).reshape(-1, len(head))
        table = {h: rows[:, k] for k, h in enumerate(head)}
    return p.returncode, table, p.stderr


def process_report(stderr):
    """(number of environment variables, shared objects, libpython verdict) from the host."""
    env = [ln for ln in stderr.splitlines() if ln.startswith("environment variables: ")]
    objects = [ln.split(": ", 1)[1] for ln in stderr.splitlines() if ln.startswith("shared object: ")]
    verdict = [ln.split(": ", 1)[1] for ln in stderr.splitlines() if ln.startswith("libpython: ")]
    assert len(env) == 1 and len(verdict) == 1, stderr
    return int(env[0].split(": ")[1]), objects, verdict[0]


def assert_no_python(stderr, unzipped, model):
    n_env, objects, verdict = process_report(stderr)
    assert n_env == 0, stderr
    # the report is real: it lists the FMU's own binary, loaded by dlopen
    so = (Path(unzipped) / "binaries" / "linux64" / f"{model}.so").resolve()
    assert str(so) in objects, objects
    assert verdict == "absent" and not any("python" in o.lower() for o in objects), objects


def _params_for(model, case, table_file):
    params, inputs = CASES[model, case]
    if model == "GasForce" and case == "table":
        params = {**params, "table_file": str(table_file)}
    return params, inputs


# ---- tests ----------------------------------------------------------------------------------
@pytest.mark.parametrize("model, case", list(CASES), ids=[f"{m}-{c}" for m, c in CASES])
def test_host_without_python_equals_fmpy(host, native, table_file, model, case):
    unzipped, md = native[model]
    step = float(md.defaultExperiment.stepSize)
    params, inputs = _params_for(model, case, table_file)
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    rc, got, err = run_host(host, unzipped, md, STOP, step, params, inputs, outputs)
    assert rc == 0, err
    assert_no_python(err, unzipped, model)
    assert not [ln for ln in err.splitlines() if ln.startswith("log ")], err   # nothing to report

    inp = None
    if inputs:
        inp = np.zeros(1, dtype=[("time", float)] + [(n, float) for n in inputs])
        for n, v in inputs.items():
            inp[n] = v
    ref = simulate_fmu(str(unzipped), start_values=params, input=inp, output=outputs,
                       stop_time=STOP, output_interval=step)
    n = int(round(STOP / step)) + 1
    assert len(ref) == n and got["time"].size == n
    np.testing.assert_array_equal(got["time"], ref["time"])
    for name in outputs:
        scale = np.abs(ref[name]).max()
        np.testing.assert_allclose(got[name], ref[name], rtol=1e-12, atol=1e-12 * scale, err_msg=name)
    # a non-trivial run: forces / torques / pressures are not all zero
    assert any(np.abs(ref[o]).max() > 0 for o in outputs)
    if model == "MotorDrive":
        assert np.ptp(ref["phi"]) > 0                       # the rotor turns over the run
    if model == "GasForce" and case == "table":
        # the table was really used: its spline at the input angles (GasTable, scipy)
        from cosimshaft.physics.gas_force import GasTable
        th = np.array([inputs[f"theta_{i}"] for i in range(1, 5)])
        he, ce = GasTable.from_csv(table_file, n_cylinders=4).pressures(th)
        got_p = np.array([got[f"p_{e}_{i}"][-1] for e in ("he", "ce") for i in range(1, 5)])
        np.testing.assert_allclose(got_p, np.concatenate([he, ce]), rtol=1e-10)


@pytest.mark.parametrize("case", list(BAD))
def test_host_bad_parameter_fails_with_the_fmu_message(host, native, case):
    # Reference: the message fmpy's logger receives from the same binary for the same values.
    model, params, name = BAD[case]
    unzipped, md = native[model]
    var = {v.name: v for v in md.modelVariables}
    s, log, cb = logging_slave(md, str(unzipped), "ref")
    _KEEP.append((s, cb))
    with pytest.raises(FMICallException):
        for k, v in params.items():
            call = f"fmi2Set{var[k].type}"
            getattr(s, f"set{var[k].type}")([var[k].valueReference], [v])
        call = "fmi2EnterInitializationMode"
        s.enterInitializationMode()
        call = "fmi2ExitInitializationMode"
        s.exitInitializationMode()
    s.fmi2FreeInstance(s.component)
    assert len(log) == 1 and f"parameter {name}" in log[0][1], log
    want = log[0][1]

    rc, got, err = run_host(host, unzipped, md, STOP, float(md.defaultExperiment.stepSize), params, {}, [])
    assert rc == 1, err
    msgs = [ln for ln in err.splitlines() if ln.startswith("log ")]
    assert msgs == [f"log fmi2Error host [logStatusError]: {want}"], err
    assert f"fmi2_host: {call} returned fmi2Error" in err.splitlines(), err   # the same call failed
    assert "time" not in got                                 # no result rows after a failure
    assert_no_python(err, unzipped, model)
