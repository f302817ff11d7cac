"""SSP 1.0 export/import: schema validation, round trip, `cosimshaft run X.ssp`, and the
exported system run in libcosim (libcosimpy) and Ecos (ecospy) against our Master.

Host alignment (measured, see the two host tests):

* Initialisation. libcosim and Ecos copy every connected output to its input while the FMUs
  are in initialisation mode (several passes), so an FMU's exitInitializationMode sees the
  source's initial output value. Our Master sets only the scenario parameters there; the
  inputs keep the FMU's own start values until the first step. In the rigid scenario this
  changes one thing: GasForce's `x_i` input starts at 0.0889 m (its own start) in our
  Master, but at 0 (CrankTrain's `x_i` output before initialisation) in both hosts, which
  changes the gas-force state from the first step on: 0.43 N·m of T_crank_end after one
  step, up to 590 N·m (15 % of its range) during the first 2 ms, 0.2 % of crank speed.
  The comparison therefore gives our Master each connected input's initial value as the
  hosts compute it (`host_initial_inputs`); from then on the three masters exchange the
  same values (Jacobi, zero-order hold, outputs of step k are the inputs of step k+1) and
  none lags a step.
* Step size. libcosim counts time in integer nanoseconds and hands each FMU
  dt = double(t[k+1]) - double(t[k]), which differs from 1e-4 by a few ulp and changes from
  step to step (Ecos and our Master pass 1e-4 exactly). CrankTrain picks its RK4 substeps as
  ceil(dt / max_substep); with the default 5e-5 that is exactly 2.0, so a dt one ulp above
  1e-4 gives 3 substeps, and libcosim then differs from the other two by ≈1e-6 of the signal
  range (RK4 truncation error, not round-off). The comparison sets crank.max_substep =
  4.5e-5 (ratio 2.22, 3 substeps whatever the ulp) in all three runs.

With both in place the hosts agree with our Master to round-off (measured values at RTOL
below; the host tests print them under `pytest -s`).
"""
from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from cosimshaft.cli import load_system
from cosimshaft.cosim.master import Master, resolve_fmu
from cosimshaft.cosim.ssp import (NSMAP, PARAMETER_SET, SCHEMA_DIR, SSD_NAME, SSPError, read_ssp, ssd_problems,
                                  ssd_schema, validate_ssd, validate_ssp, write_ssp)
from cosimshaft.cosim.system import System

SIGNALS = ["crank.T_motor_end", "crank.T_crank_end", "crank.omegaj_1", "motor.omega"]
HOST_STOP = 0.05          # s of simulated time in the host comparisons (500 steps)
STEP = 1e-4               # s
# Agreement with our Master, as max |difference| / max |signal| per signal. Measured
# (0.05 s, step 1e-4, aligned as in the module docstring), rigid and default scenarios:
# libcosim and Ecos both ≤ 1e-11 for the torques (≤ 3e-8 N·m), ≤ 3e-13 for omegaj_1,
# motor.omega identical. 1e-9 leaves margin for platform libm differences while still
# failing on any real misalignment (the unaligned initialisation gives 0.15, libcosim's
# substep flip 1.3e-6).
RTOL = 1e-9


def _scenarios():
    # With crosshead-pin clearance (the default MC case) trajectories are sensitive to
    # round-off: a host's time grid differing in the last bit (libcosim's ulp steps, Ecos'
    # accumulated t fed to the prescribed motor) grows to 0.1–0.3 % of the torque range
    # within 10–20 ms (measured). The round-off comparison therefore runs the film
    # system without pin clearance and the rigid one. The film system on its linear
    # films: on the nonlinear ones (sbc) the crank train's substep count follows the
    # film's K, C (its stability bound), so a last-bit difference of the journal state can
    # flip ceil(dt·λ) and move the torques by RK4 truncation, 1.2e-9 of their range in
    # libcosim (measured), which is no misalignment.
    return ["rigid", "sbc-linear"]


@pytest.fixture(params=_scenarios())
def scenario(request, fmu_dir):
    s = load_system(request.param)
    missing = sorted({c.fmu for c in s.components.values() if not (Path(fmu_dir) / f"{c.fmu}.fmu").exists()})
    if missing:
        pytest.skip(f"scenario {request.param!r} needs {', '.join(missing)}.fmu, which is not built yet")
    return s


def _key(system: System):
    comps = {n: (c.fmu, {k: (type(v), v) for k, v in c.parameters.items()}) for n, c in system.components.items()}
    conns = [(c.src, c.dst, c.extrapolation) for c in system.connections]
    return system.name, system.description, comps, conns, system.experiment


# ---- schema ---------------------------------------------------------------------------------
def test_official_schemas_are_shipped_with_their_licence():
    for f in ("SystemStructureCommon.xsd", "SystemStructureDescription.xsd", "SystemStructureParameterValues.xsd"):
        text = (SCHEMA_DIR / f).read_text()
        assert "Version: 1.0" in text and 'Modelica Association Project "SSP"' in text
        assert "Redistribution and use in source and binary forms" in text
    assert ssd_schema() is not None        # SSD + SSV schemas compile together


def test_export_is_valid_ssp(scenario, fmu_dir, tmp_path):
    path = write_ssp(scenario, tmp_path / f"{scenario.name}.ssp", fmu_dir)
    validate_ssp(path)                     # official XSDs + structural rules; raises if invalid
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        ssd = etree.fromstring(z.read(SSD_NAME))
    fmus = sorted({c.fmu for c in scenario.components.values()})
    assert sorted(names) == sorted([SSD_NAME] + [f"resources/{m}.fmu" for m in fmus])   # each FMU once
    assert ssd.get("version") == "1.0"
    comps = ssd.findall("ssd:System/ssd:Elements/ssd:Component", NSMAP)
    assert [c.get("name") for c in comps] == list(scenario.components)
    assert all(c.get("type") == "application/x-fmu-sharedlibrary" for c in comps)
    motor = next(c for c in comps if c.get("name") == "motor")
    conn = {c.get("name"): c for c in motor.findall("ssd:Connectors/ssd:Connector", NSMAP)}
    assert conn["mode"].get("kind") == "parameter" and conn["mode"].find("ssc:String", NSMAP) is not None
    assert conn["poles"].find("ssc:Integer", NSMAP) is not None
    assert conn["T_load"].get("kind") == "input"
    assert conn["omega"].get("kind") == "output" and conn["omega"].find("ssc:Real", NSMAP).get("unit") == "rad/s"
    ps = motor.find("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet", NSMAP)
    assert ps.get("name") == PARAMETER_SET
    vals = {p.get("name"): p[0] for p in ps.find("ssv:Parameters", NSMAP)}
    assert vals["mode"].tag == f"{{{NSMAP['ssv']}}}String" and vals["mode"].get("value") == "prescribed"
    assert float(vals["rpm_set"].get("value")) == scenario.components["motor"].parameters["rpm_set"]
    assert len(ssd.findall("ssd:System/ssd:Connections/ssd:Connection", NSMAP)) == len(scenario.connections)
    de = ssd.find("ssd:DefaultExperiment", NSMAP)
    assert float(de.get("startTime")) == scenario.experiment.start_time
    assert float(de.get("stopTime")) == scenario.experiment.stop_time


def test_validation_reports_schema_and_structure_errors(fmu_dir, tmp_path):
    path = write_ssp(load_system("rigid"), tmp_path / "r.ssp", fmu_dir)
    xml = zipfile.ZipFile(path).read(SSD_NAME).decode()
    assert ssd_problems(xml.encode()) == []
    bad = {
        'version="1.0" name="rigid"': ('version="2.0" name="rigid"', "pattern"),
        '<ssv:Real value="1486.0"': ('<ssv:Real value="fast"', "xs:double"),
        'startConnector="phi"': ('startConnector="phi_x"', "no connector 'phi_x'"),
        'endConnector="T_load"': ('endConnector="omega"', "has kind 'output'"),
    }
    for old, (new, msg) in bad.items():
        assert old in xml
        problems = ssd_problems(xml.replace(old, new, 1).encode())
        assert any(msg in p for p in problems), (new, problems)
    with pytest.raises(SSPError, match="not in the archive"):
        validate_ssd(xml.encode(), members={SSD_NAME})


def test_export_rejects_unknown_parameter_and_bad_value(fmu_dir, tmp_path):
    s = load_system("rigid")
    s.set("motor.rpm_sett", 1.0)
    with pytest.raises(SSPError, match="has no parameter 'rpm_sett'"):
        write_ssp(s, tmp_path / "x.ssp", fmu_dir)
    s = load_system("rigid")
    s.set("motor.poles", "four")
    with pytest.raises(SSPError, match="motor.poles = 'four'; expected a Integer"):
        write_ssp(s, tmp_path / "x.ssp", fmu_dir)
    assert not (tmp_path / "x.ssp").exists()


# ---- round trip -----------------------------------------------------------------------------
def test_round_trip(scenario, fmu_dir, tmp_path):
    back = read_ssp(write_ssp(scenario, tmp_path / "s.ssp", fmu_dir))
    assert _key(back) == _key(scenario)
    assert back.experiment == scenario.experiment
    for c in back.components.values():
        assert resolve_fmu(c.fmu, back.fmu_dir).exists()


def test_round_trip_of_every_experiment_field_and_value_type(fmu_dir, tmp_path):
    s = load_system("rigid")
    s.name, s.description = "variant", 'quotes " & <angles>, ünïcode'
    s.experiment.start_time, s.experiment.stop_time = 0.1, 0.30000000000000004
    s.experiment.step_size, s.experiment.algorithm, s.experiment.extrapolation = 1e-4 / 3, "gauss-seidel", 1
    s.experiment.record_interval = None
    s.connections[0].extrapolation = 0
    s.connections[2].extrapolation = 1
    s.set("motor.poles", 6)                          # Integer
    s.set("motor.J_rotor", 6.123456789012345)        # Real, every digit
    s.set("gas.table_file", "")                      # empty String
    s.set("crank.T_initial", -0.0)
    back = read_ssp(write_ssp(s, tmp_path / "v.ssp", fmu_dir))
    assert _key(back) == _key(s)
    assert back.experiment.record_interval is None
    # a second write of the read system gives the same SSD (apart from the date)
    again = read_ssp(write_ssp(back, tmp_path / "v2.ssp", back.fmu_dir))
    assert _key(again) == _key(s)


def test_read_ssp_into_given_folder_and_errors(fmu_dir, tmp_path):
    path = write_ssp(load_system("rigid"), tmp_path / "r.ssp", fmu_dir)
    back = read_ssp(path, fmu_dir=tmp_path / "unpacked")
    assert back.fmu_dir == tmp_path / "unpacked"
    assert sorted(p.name for p in back.fmu_dir.iterdir()) == ["CrankTrain.fmu", "GasForce.fmu", "MotorDrive.fmu"]
    (tmp_path / "junk.ssp").write_text("not a zip")
    with pytest.raises(SSPError, match="not an SSP"):
        read_ssp(tmp_path / "junk.ssp")
    with pytest.raises(SSPError, match="no such file"):
        read_ssp(tmp_path / "missing.ssp")


# ---- our CLI --------------------------------------------------------------------------------
def test_cli_exports_and_runs_ssp(fmu_dir, tmp_path):
    ssp = tmp_path / "rigid.ssp"
    cli = [sys.executable, "-m", "cosimshaft.cli"]
    r = subprocess.run(cli + ["export-ssp", "rigid", str(ssp), "--fmus", str(fmu_dir)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert ssp.exists()
    out = tmp_path / "out"
    r = subprocess.run(cli + ["run", str(ssp), "--stop-time", "0.02", "--no-plots", "--out", str(out),
                              "--fmus", str(tmp_path / "no-such-folder")],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr + r.stdout
    lines = (out / "results.csv").read_text().splitlines()
    assert lines[0].startswith("time [s]") and "crank.T_motor_end [N.m]" in lines[0]
    assert len(lines) > 50 and float(lines[-1].split(",")[0]) == pytest.approx(0.02)
    # re-export an .ssp: the FMUs come from the archive, not from --fmus
    again = tmp_path / "again.ssp"
    r = subprocess.run(cli + ["export-ssp", str(ssp), str(again), "--fmus", str(tmp_path / "no-such-folder")],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert _key(read_ssp(again)) == _key(load_system("rigid"))


def test_ssp_run_by_our_master_equals_toml_run(fmu_dir, tmp_path):
    s = _comparison_system(load_system("rigid"))
    back = read_ssp(write_ssp(s, tmp_path / "r.ssp", fmu_dir))
    a = Master(s, fmu_dir, progress=False).run()
    b = Master(back, back.fmu_dir, progress=False).run()
    for name in SIGNALS:
        assert np.array_equal(a[name], b[name]), name


# ---- other hosts ------------------------------------------------------------------------------
def _comparison_system(s: System) -> System:
    s = copy.deepcopy(s)
    s.experiment.stop_time = HOST_STOP
    s.experiment.step_size = STEP
    s.experiment.algorithm = "jacobi"
    s.experiment.extrapolation = 0
    s.experiment.record_interval = None
    for c in s.connections:
        c.extrapolation = None
    s.set("crank.max_substep", 4.5e-5)     # see the module docstring (libcosim's dt jitter)
    return s


def host_initial_inputs(system: System, fmu_dir) -> dict[str, float]:
    """The value each connected input holds when libcosim or Ecos call
    fmi2ExitInitializationMode: parameters set, then as many Jacobi passes
    (set inputs, get outputs, transfer) as there are components, in initialisation mode."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    insts, variables, tmp = {}, {}, []
    try:
        for name, comp in system.components.items():
            path = resolve_fmu(comp.fmu, fmu_dir)
            md = read_model_description(str(path))
            tmp.append(tempfile.mkdtemp(prefix="ssp_init_"))
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), unzipdir=tmp[-1]),
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
            fmu.instantiate()
            insts[name] = fmu
            variables[name] = {v.name: v for v in md.modelVariables}
            fmu.setupExperiment(startTime=system.experiment.start_time)
            for k, v in comp.parameters.items():
                var = variables[name][k]
                setter = {"Real": (fmu.setReal, float), "Integer": (fmu.setInteger, int),
                          "Boolean": (fmu.setBoolean, bool)}.get(var.type, (fmu.setString, str))
                setter[0]([var.valueReference], [setter[1](v)])
            fmu.enterInitializationMode()
        pending: dict[str, float] = {}
        held: dict[str, float] = {}
        for _ in range(len(insts)):
            for dst, value in pending.items():
                dc, dv = dst.split(".", 1)
                insts[dc].setReal([variables[dc][dv].valueReference], [value])
                held[dst] = value
            pending = {}
            for c in system.connections:
                sc, sv, dc, dv = c.split()
                pending[c.dst] = insts[sc].getReal([variables[sc][sv].valueReference])[0]
        return held
    finally:
        for fmu in insts.values():
            fmu.terminate()
            fmu.freeInstance()
        for d in tmp:
            shutil.rmtree(d, ignore_errors=True)


def _master_reference(s: System, fmu_dir) -> np.ndarray:
    """Our Master with the hosts' initial input values; rows t = 0, h, …, stop."""
    aligned = copy.deepcopy(s)
    for dst, value in host_initial_inputs(s, fmu_dir).items():
        aligned.set(dst, value)
    r = Master(aligned, fmu_dir, progress=False, init_propagation=False).run()
    assert np.allclose(r.time, STEP * np.arange(len(r.time)), rtol=0, atol=1e-15)
    return np.column_stack([r[n] for n in SIGNALS])


def _compare(host: str, ref: np.ndarray, got: np.ndarray, capsys=None) -> list[tuple]:
    assert got.shape == ref.shape, (got.shape, ref.shape)
    report = []
    for j, name in enumerate(SIGNALS):
        scale = max(np.abs(ref[:, j]).max(), 1e-300)
        diff = np.abs(got[:, j] - ref[:, j])
        report.append((name, diff.max(), diff.max() / scale))
        assert diff.max() <= RTOL * scale, (
            f"{host}: {name} differs from our Master by {diff.max():.3g} "
            f"({diff.max() / scale:.2g} of its range) first at step {int(np.argmax(diff > RTOL * scale))}")
    print(f"\n{host} vs Master: " + "; ".join(f"{n} max |d| = {a:.2e} (rel {r:.1e})" for n, a, r in report))
    return report


def test_libcosim_runs_the_ssp_like_our_master(scenario, fmu_dir, tmp_path):
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (pip install '.[test]')")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    s = _comparison_system(scenario)
    ssp = write_ssp(s, tmp_path / "host.ssp", fmu_dir)
    ref = _master_reference(s, fmu_dir)
    log_output_level(CosimLogLevel.WARNING)
    # libcosim counts time in ns; from_ssp_file without step_size crashes
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(STEP * 1e9)))
    obs = CosimObserver.create_last_value()
    assert ex.add_observer(obs)
    index = {i.name.decode(): i.index for i in ex.slave_infos()}
    refs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for n, i in index.items()}
    probes = [(index[n.split(".")[0]], refs[n.split(".")[0]][n.split(".", 1)[1]]) for n in SIGNALS]
    rows = []
    for _ in range(len(ref) - 1):
        assert ex.step(), "libcosim step failed"
        rows.append([obs.last_real_values(si, [vr])[0] for si, vr in probes])
    # libcosim initialises on the first step, so there is no sample at t = 0 to compare
    _compare(f"libcosim/{scenario.name}", ref[1:], np.array(rows))
    del ex, obs


def _ecos_available():
    try:
        import ecospy  # noqa: F401  (loads libecosc.so, which links libtbb.so.12)
    except ImportError as exc:
        return str(exc)
    except OSError as exc:
        return f"{exc} (install the Debian package libtbb12: make sysdeps)"
    return None


def test_ecos_runs_the_ssp_like_our_master(scenario, fmu_dir, tmp_path):
    why = _ecos_available()
    if why:
        pytest.skip(f"ecospy unavailable: {why}")
    from ecospy import EcosSimulation

    s = _comparison_system(scenario)
    ssp = write_ssp(s, tmp_path / "host.ssp", fmu_dir)
    ref = _master_reference(s, fmu_dir)
    sim = EcosSimulation(ssp_path=str(ssp), step_size=STEP)
    try:
        # Ecos applies a parameter set only when it is named here
        assert sim.init(start_time=s.experiment.start_time, parameter_set=PARAMETER_SET)
        ids = [n.replace(".", "::", 1) for n in SIGNALS]
        rows = [[sim.get_real(i) for i in ids]]
        for _ in range(len(ref) - 1):
            sim.step()
            rows.append([sim.get_real(i) for i in ids])
        assert sim.get_time() == pytest.approx(s.experiment.stop_time, abs=1e-12)
        _compare(f"ecos/{scenario.name}", ref, np.array(rows))
        sim.terminate()
    finally:
        sim.free()


def test_ecos_without_the_parameter_set_ignores_the_parameters(fmu_dir, tmp_path):
    """Documents the Ecos quirk: init() without parameter_set applies no ParameterBinding."""
    why = _ecos_available()
    if why:
        pytest.skip(f"ecospy unavailable: {why}")
    from ecospy import EcosSimulation

    ssp = write_ssp(_comparison_system(load_system("rigid")), tmp_path / "h.ssp", fmu_dir)
    sim = EcosSimulation(ssp_path=str(ssp), step_size=STEP)
    try:
        assert sim.init()
        assert sim.get_real("crank::T_initial") == 0.0        # FMU default, not the scenario's 1500
        assert sim.get_string("motor::mode") == "prescribed"
        sim.terminate()
    finally:
        sim.free()


def _python_env_for_c_host() -> dict[str, str]:
    """What a C host needs to run pythonfmu FMUs in this interpreter's environment."""
    import site
    import sysconfig

    lib = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    env = dict(os.environ)
    env.update(LD_PRELOAD=str(lib), PYTHONHOME=sys.base_prefix, PYTHONPATH=site.getsitepackages()[0])
    return env


def test_ecos_command_line_host_runs_the_ssp(fmu_dir, tmp_path):
    """The `ecos` executable shipped in ecospy, a C++ host: pythonfmu FMUs need libpython
    preloaded and PYTHONHOME (the base interpreter) / PYTHONPATH (the venv's site-packages);
    without them ecos segfaults on the first pythonfmu FMU."""
    why = _ecos_available()
    if why:
        pytest.skip(f"ecospy unavailable: {why}")
    import ecospy

    binaries = Path(ecospy.__file__).parent / "binaries"
    if not (binaries / "ecos").exists():
        pytest.skip("this ecospy wheel ships no ecos executable")
    exe = tmp_path / "ecos"                  # the wheel ships it without the executable bit
    shutil.copy(binaries / "ecos", exe)
    exe.chmod(0o755)
    s = _comparison_system(load_system("rigid"))
    ssp = write_ssp(s, tmp_path / "rigid.ssp", fmu_dir)
    r = subprocess.run([str(exe), "simulate", "--path", str(ssp), "--stepSize", repr(STEP),
                        "--stopTime", repr(s.experiment.stop_time), "--parameterSet", PARAMETER_SET],
                       capture_output=True, text=True, cwd=tmp_path, env=_python_env_for_c_host(), timeout=300)
    log = r.stdout[-3000:] + r.stderr[-3000:]
    assert "Wrote CSV data" in log, log
    rows = (tmp_path / "rigid.csv").read_text().splitlines()
    head = [h.strip() for h in rows[0].split(",")]
    cols = [head.index(n.replace(".", "::", 1) + "[REAL]") for n in SIGNALS]
    got = np.array([[float(line.split(",")[c]) for c in cols] for line in rows[1:]])
    ref = _master_reference(s, fmu_dir)
    # the CSV has one row per step from t = 0 (not the last one) with 6 decimals
    assert got.shape == ref[:-1].shape
    assert np.abs(got - ref[:-1]).max() <= 5.1e-7 + RTOL * np.abs(ref).max()
    if r.returncode in (-11, -6):
        # Known: the results are complete, then at process exit pythonfmu's worker thread
        # runs Py_Finalize, whose garbage collection destroys a CasADi Function still held
        # by CrankTrain objects in a reference cycle, and libcasadi crashes (null call in
        # ~BinarySX; or SIGABRT on the corrupted heap). The native FMUs alone exit with 0.
        pytest.xfail("ecos CLI: results complete, but SIGSEGV at exit when Py_Finalize "
                     "garbage-collects CrankTrain's CasADi Function")
    assert r.returncode == 0, log


def test_an_archive_member_too_large_to_read_is_refused_unread(tmp_path):
    """A small archive whose SSD unpacks to more than MAX_SSD_BYTES: refused on the
    declared size, before anything is read (before: 858 MB taken for a 400 MB SSD)."""
    import zipfile

    from cosimshaft.cosim import ssp as sspmod

    bomb = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(sspmod.SSD_NAME, b" " * (sspmod.MAX_SSD_BYTES + 1))
    assert bomb.stat().st_size < 2**20
    with pytest.raises(sspmod.SSPError, match=r"SystemStructure\.ssd unpacks to 64\.0 MiB, more than the 64 MiB"):
        sspmod.read_ssp(bomb)


def test_two_fmus_of_one_name_in_different_folders_stay_apart(tmp_path):
    """Before: the second overwrote the first and the error then blamed a parameter."""
    import zipfile

    from cosimshaft.cosim import ssp as sspmod

    arc = tmp_path / "two.zip"
    with zipfile.ZipFile(arc, "w") as z:
        z.writestr("a/M.fmu", b"first")
        z.writestr("b/M.fmu", b"second")
    out, taken = tmp_path / "fmus", {}
    out.mkdir()
    with zipfile.ZipFile(arc) as z:
        names = [sspmod._fetch(src, z, None, out, arc, taken) for src in ("a/M.fmu", "b/M.fmu", "a/M.fmu")]
    assert names == ["M", "M_2", "M"]
    assert (out / "M.fmu").read_bytes() == b"first" and (out / "M_2.fmu").read_bytes() == b"second"
