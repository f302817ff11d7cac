"""Every built FMU passes `fmpy validate`; MotorDrive and CrankTrain driven through fmpy
reproduce their physics modules called directly (the adapters add no physics)."""
import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from cosimshaft.physics import crank_train as ct
from cosimshaft.physics.motor import MotorDrive, MotorParams

MODELS = ["MotorDrive", "GasForce", "CrankTrain", "TorqueReplay", "OilFilmBearing"]


@pytest.mark.parametrize("model", MODELS)
def test_fmu_validates_with_units_and_descriptions(fmu_dir, model):
    path = fmu_dir / f"{model}.fmu"
    assert path.exists(), f"{model}.fmu was not built"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.defaultExperiment is not None and md.defaultExperiment.stepSize
    for v in md.modelVariables:
        assert v.description, f"{model}.{v.name} has no description"
        if v.causality == "output":   # computed when initialisation ends (pythonfmu: exact)
            assert v.initial == ("exact" if model == "TorqueReplay" else "calculated"), f"{model}.{v.name}"
        if v.causality == "parameter":
            assert v.variability in ("fixed", "tunable"), f"{model}.{v.name}"
    units = {u.name for u in md.unitDefinitions}
    assert units, f"{model} declares no units"
    for v in md.modelVariables:
        if v.unit:
            assert v.unit in units


def test_motor_fmu_matches_physics_in_induction_mode(fmu_dir):
    T_load = 1500.0
    res = simulate_fmu(str(fmu_dir / "MotorDrive.fmu"), stop_time=0.2, step_size=1e-3,
                       output_interval=1e-3, start_values={"mode": "induction", "J_rotor": 3.0},
                       input=np.array([(0.0, T_load)], dtype=[("time", float), ("T_load", float)]),
                       output=["omega", "T_em"])
    m = MotorDrive(MotorParams(mode="induction", J_rotor=3.0))
    for k in range(200):
        m.step(k * 1e-3, 1e-3, T_load)
    assert res["omega"][-1] == pytest.approx(m.omega, rel=1e-12)
    assert res["T_em"][-1] == pytest.approx(m.T_em, rel=1e-10)
    assert res["omega"][-1] > 1486 * math.pi / 30     # lighter than rated load: faster


@pytest.mark.parametrize("mode, params", [
    ("prescribed", {}), ("induction", {"a_stator": 0.3}), ("vfd", {"T_max": 1500.0}),
    ("vfd", {"rpm_initial": 0.0, "t_on": 0.02, "ramp_time": 0.1, "A_ripple_1": 50.0, "A_ripple_2": 20.0}),
    ("induction-dq", {"rpm_initial": 0.0, "t_on": 0.01, "J_rotor": 20.0}),
    ("induction-dq", {"fault": "2ph", "t_fault": 0.05, "t_clear": 0.12, "dip_depth": 0.3, "t_dip": 0.15,
                      "dip_duration": 0.03})])
def test_native_motor_fmu_follows_the_motor_physics_step_by_step(fmu_dir, mode, params):
    """The native C MotorDrive (CasADi code of physics.motor's formulas) against the numpy
    MotorDrive over 200 steps with a load the vfd cannot hold: every output to round-off
    (a_stator > 0: the breakdown slip by bisection in C, by brentq in numpy, 2e-12); the
    vfd ramp with ripple, the dq model's switch-on, fault, reclosing and dip included."""
    T_load = 1500.0 if mode != "vfd" else 2000.0
    dt = 1e-3 if mode != "induction-dq" else 1e-4                  # the dq model's supply period
    # (fmpy's co-simulation step is the output interval)
    res = simulate_fmu(str(fmu_dir / "MotorDrive.fmu"), stop_time=0.2, step_size=dt, output_interval=dt,
                       start_values={"mode": mode, **params},
                       input=np.array([(0.0, T_load)], dtype=[("time", float), ("T_load", float)]))
    m = MotorDrive(MotorParams(mode=mode, **params))
    want = [[m.phi, m.omega, m.T_em, m.slip, m.P_el, m.stator_current]]
    for k in range(round(0.2 / dt)):
        m.step(k * dt, dt, T_load)
        want.append([m.phi, m.omega, m.T_em, m.slip, m.P_el, m.stator_current])
    got = np.array([res[n] for n in ("phi", "omega", "T_em", "slip", "P_el", "I_s")]).T
    want = np.array(want)
    scale = np.maximum(np.abs(want).max(axis=0), 1e-300)
    if mode == "induction-dq":      # numpy has no fluxes before its first step (no time yet)
        got[0, 4:], want[0, 4:] = 0.0, 0.0
    assert np.max(np.abs(got - want) / scale) < 1e-11
    assert np.ptp(want[:, 1]) > 0 or mode == "prescribed"        # the speed moved


@pytest.mark.parametrize("params, named", [({"poles": 5}, "parameter poles: must be an even number"),
                                           ({"mode": "induction", "rpm_rated": 1600.0}, "parameter rpm_rated"),
                                           ({"tau_em": 0.0}, "parameter tau_em: must be > 0"),
                                           ({"mode": "induction-dq", "X_m": 0.0}, "parameter X_m: must be > 0"),
                                           ({"mode": "induction-dq", "t_fault": 2.0, "t_clear": 1.0},
                                            "parameter t_clear: must be >= t_fault")])
def test_native_motor_fmu_names_a_bad_parameter(fmu_dir, tmp_path, params, named):
    """The parameter rules of physics.motor, evaluated in C at initialisation: fmi2Error
    with a log message naming the parameter, no output."""
    from fmpy.fmi1 import FMICallException
    from fmpy import extract
    from fmuhost import logging_slave

    path = str(fmu_dir / "MotorDrive.fmu")
    md = read_model_description(path)
    vr = {v.name: v for v in md.modelVariables}
    s, log, cb = logging_slave(md, extract(path, unzipdir=tmp_path / "unz"), "bad")
    s.enterInitializationMode()
    for k, v in params.items():
        if vr[k].type == "String":
            s.setString([vr[k].valueReference], [v])
        elif vr[k].type == "Integer":
            s.setInteger([vr[k].valueReference], [v])
        else:
            s.setReal([vr[k].valueReference], [v])
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    assert any(st == 3 and named in msg for st, msg in log), log
    s.fmi2FreeInstance(s.component)
    del cb


def test_crank_train_fmu_matches_physics(fmu_dir):
    """Gas forces as inputs, rigid journals, prescribed motor: the same steps through the
    FMU (fmpy FMU2Slave, inputs set before each doStep) and through the physics module."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    dt, n = 1e-4, 200
    w = 1486 * math.pi / 30
    path = str(fmu_dir / "CrankTrain.fmu")
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier="CrankTrain",
                    instanceName="ct")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setString([vr["journal_support"]], ["rigid"])
    fmu.exitInitializationMode()
    model = ct.CrankTrain(ct.CrankTrainParams(journal_support="rigid"))
    names = ct.u_index()
    u = np.zeros(ct.NU)
    ins = [vr[k] for k in ("phi_motor", "omega_motor", "F_gas_1", "F_gas_3")]
    outs = [vr[k] for k in ("T_motor_end", "T_crank_end", "a_2", "theta_4")]
    for k in range(n):
        t = k * dt
        F = 20e3 * math.sin(2 * w * t)
        fmu.setReal(ins, [w * t, w, F, -F])
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        y_fmu = fmu.getReal(outs)
        u[0], u[1] = w * t, w
        u[names.index("F_gas_1")], u[names.index("F_gas_3")] = F, -F
        model.step(dt, u)
        y = model.outputs()
        y_ref = [y[0], y[1], y[ct.OUTPUT_NAMES.index("a_2")], y[ct.OUTPUT_NAMES.index("theta_4")]]
        np.testing.assert_allclose(y_fmu, y_ref, rtol=1e-12, atol=1e-9)
    assert abs(y_fmu[0]) > 100.0        # the train is loaded, not trivially zero
    fmu.terminate()
    fmu.fmi2FreeInstance(fmu.component)


@pytest.mark.parametrize("host_imports_cosimshaft", [False, True], ids=["importable", "imported"])
def test_every_fmu_of_the_set_in_one_plain_fmpy_process(fmu_dir, tmp_path, host_imports_cosimshaft):
    """`simulate_fmu` on each FMU of the set, then on each again, in one fmpy process
    where cosimshaft is importable (and, in the second case, imported by the host before
    the runs): every run succeeds, the second pass reproduces the first exactly, and the
    TorqueReplay FMU imports nothing of cosimshaft, only its own bundle. Before, the second
    pythonfmu FMU failed ("No module named 'cosimshaft.physics.gas_force'"): the first
    one's bundled package, its folder deleted by fmpy, stayed in sys.modules; and a host
    with cosimshaft imported handed the FMU that package instead of the FMU's copy."""
    import subprocess
    import sys
    from pathlib import Path

    import cosimshaft

    record = tmp_path / "rec.csv"
    record.write_text("time,T_meas\n0,1000\n0.01,1100\n")
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    args = ["--import-cosimshaft"] if host_imports_cosimshaft else []
    p = subprocess.run([sys.executable, str(Path(__file__).with_name("fmpy_set_driver.py")), str(fmu_dir),
                        str(record), *args], capture_output=True, text=True, cwd=tmp_path, env=env)
    lines = [ln.split(" ", 3) for ln in p.stdout.splitlines() if ln.split(" ")[0] in MODELS]
    assert p.returncode == 0 and len(lines) == 2 * len(MODELS), (p.stdout, p.stderr[-2000:])
    failed = [" ".join(ln) for ln in lines if ln[2] != "ok"]
    assert not failed, "\n".join(failed) + "\n" + p.stderr[-2000:]
    first = {m: v for m, run, _, v in lines if run == "1"}
    second = {m: v for m, run, _, v in lines if run == "2"}
    assert first == second
    assert all(float(v) > 0 for v in first.values()), first

    installed = Path(cosimshaft.__file__).resolve().parent
    report = [ln.split(" ", 2) for ln in p.stdout.splitlines() if ln.startswith(("importable ", "module "))]
    assert ["importable", "cosimshaft", cosimshaft.__file__] in report, p.stdout
    modules = {name: file for kind, name, file in report if kind == "module"}
    ours = {name: file for name, file in modules.items() if name.split(".")[0] == "cosimshaft"}
    bundled = [name for name in modules if name.startswith("cosimshaft_fmu_torque_replay_")]
    assert all(Path(f).resolve().is_relative_to(installed) for f in ours.values()), ours
    assert bool(ours) == host_imports_cosimshaft, ours
    assert any(name.endswith(".physics.torque_record") for name in bundled), modules


@pytest.mark.parametrize("model", MODELS)
def test_every_output_declares_its_direct_dependencies_truthfully(fmu_dir, tmp_path, model):
    """modelDescription: each output's ``dependencies`` (empty: no direct feedthrough, a
    master need not assume it). Checked against the FMU itself: setting each input after a
    step changes exactly the outputs that declare it (native FMUs: from the Jacobian
    sparsity of their output function; pythonfmu FMUs: outputs change only in doStep)."""
    import zipfile

    from fmpy import extract
    from lxml import etree
    from fmuhost import logging_slave

    path = str(fmu_dir / f"{model}.fmu")
    with zipfile.ZipFile(path) as z:
        xml = etree.fromstring(z.read("modelDescription.xml"))
    svs = xml.findall("ModelVariables/ScalarVariable")
    unknowns = xml.findall("ModelStructure/Outputs/Unknown")
    assert unknowns and all(u.get("dependencies") is not None for u in unknowns), model
    declared = {svs[int(u.get("index")) - 1].get("name"):
                {svs[int(k) - 1].get("name") for k in u.get("dependencies").split()} for u in unknowns}
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    inputs = [v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    s, log, cb = logging_slave(md, extract(path, unzipdir=tmp_path / "unz"), "deps")
    s.enterInitializationMode()
    if model == "TorqueReplay":
        rec = tmp_path / "rec.csv"
        rec.write_text("time,T_meas\n0,1000\n0.01,1100\n")
        s.setString([vr["file"]], [str(rec)])
    if model == "OilFilmBearing":                     # the state-dependent film
        s.setString([vr["mode"], vr["method"]], ["nonlinear", "short"])
    s.exitInitializationMode()
    if model == "GasForce":                 # head end compressing, on its polytrope
        s.setReal([vr[f"{q}_{i}"] for q in ("theta", "x") for i in range(1, 5)], [4.0] * 4 + [0.03] * 4)
    s.doStep(0.0, 1e-4)
    outs = list(declared)
    before = s.getReal([vr[n] for n in outs])
    moved_by = {}
    for name in inputs:
        start = s.getReal([vr[name]])[0]
        s.setReal([vr[name]], [start * 1.01 + 1e-6])
        after = s.getReal([vr[n] for n in outs])
        moved_by[name] = {n for n, a, b in zip(outs, after, before) if a != b}
        assert moved_by[name] <= {n for n in outs if name in declared[n]}, (name, moved_by[name])
        s.setReal([vr[name]], [start])
        before = s.getReal([vr[n] for n in outs])
    if model == "OilFilmBearing":         # its declared feedthrough is real: the film force moves
        assert {"Fx", "Fy"} <= moved_by["x"], moved_by
    elif model == "GasForce":             # algebraic in its inputs, cylinder by cylinder (and in the
        for i in range(1, 5):             # speed, which ends the unloaded start)
            assert declared[f"F_gas_{i}"] == {f"theta_{i}", f"x_{i}", "omega"}, declared
        assert {"F_gas_1", "p_he_1", "dFdx_1"} <= moved_by["x_1"], moved_by
    else:                                 # the others have none
        assert not any(declared.values()), declared
    s.terminate()
    s.fmi2FreeInstance(s.component)
    del cb
