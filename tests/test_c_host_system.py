"""The whole system, as SSP, in a plain C host with an empty environment (no Python in the
process, no LD_PRELOAD), against our Master.

tests/c_host/fmi2_system.c (C99, dlopen) is a fixed-step Jacobi master with inputs held
over the step; tests/c_host/system_file.py turns the SSP that ``write_ssp`` exports into
its plain system file. The host is run with ``env={}`` on the embedded scenarios whose FMUs
are all native C (rigid, sbc) for 0.1 s at their own step, every Real output of every
component recorded at every communication point.

Reference: our Master on the same System with algorithm = "jacobi" and no extrapolation,
its own initialisation (init_propagation = True), which the host implements: parameters
set in initialisation mode, the FMUs leaving it in the connection-graph order, each first
given the outputs of those already initialised. (The other hosts' initialisation — outputs
copied to inputs in initialisation mode, tests/test_ssp.py::host_initial_inputs — is not
needed here.) Both then make the same FMI calls with the same arguments (one fmi2SetReal,
fmi2DoStep(t_k = start + k*h, h), one fmi2GetReal per FMU and step), so the records agree
to round-off: asserted ≤ 1e-9 of each signal's range (peak-to-peak; its magnitude for a
constant signal, exactly for an all-zero one); measured: bit-identical. That the
comparison discriminates is checked too: our Master without the initialisation propagation
differs from the host by ≥ 1e-3 of the range.

The wall times of the host process and of ``Master.run`` (same system, same test) are
printed, not asserted.
"""
import copy
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402

from cosimshaft.cli import load_system  # noqa: E402
from cosimshaft.cosim.master import Master  # noqa: E402

sys.path.insert(0, str(Path(__file__).with_name("c_host")))
from c_host_build import compile_host  # noqa: E402
from system_file import write_system_file  # noqa: E402

STOP = 0.1          # s
RTOL = 1e-9         # of each signal's range
SCENARIOS = ["rigid", "sbc"]


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    exe = compile_host("fmi2_system", tmp_path_factory.mktemp("c_host"))
    if exe is None:
        pytest.skip("gcc not found: the C host cannot be compiled")
    return exe


def _jacobi(name: str, fmu_dir):
    """The scenario for 0.1 s at its own step, Jacobi with inputs held, every step recorded."""
    s = copy.deepcopy(load_system(name))
    for comp in s.components.values():
        fmu = Path(fmu_dir) / f"{comp.fmu}.fmu"
        if not fmu.exists():
            pytest.fail(f"{fmu} missing")
        tool = read_model_description(str(fmu)).generationTool or ""
        assert not tool.lower().startswith("pythonfmu"), f"{name}: {comp.fmu} is not a native FMU"
    s.experiment.stop_time = STOP
    s.experiment.algorithm, s.experiment.extrapolation = "jacobi", 0
    s.experiment.record_interval = None
    for c in s.connections:
        c.extrapolation = None
    return s


def run_host(exe, system_file, out_csv):
    """(return code, stderr, process wall time); env={}: no PATH, PYTHONHOME, LD_PRELOAD."""
    t0 = time.perf_counter()
    p = subprocess.run([str(exe), str(system_file), str(out_csv)], capture_output=True, text=True,
                       env={}, timeout=60)
    return p.returncode, p.stderr, time.perf_counter() - t0


def read_csv(path):
    lines = Path(path).read_text().splitlines()
    head = lines[0].split(",")
    rows = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]]).reshape(-1, len(head))
    return head, rows


def process_report(stderr):
    """(number of environment variables, shared objects, libpython verdict) from the host."""
    lines = stderr.splitlines()
    env = [ln for ln in lines if ln.startswith("environment variables: ")]
    objects = [ln.split(": ", 1)[1] for ln in lines if ln.startswith("shared object: ")]
    verdict = [ln.split(": ", 1)[1] for ln in lines if ln.startswith("libpython: ")]
    assert len(env) == 1 and len(verdict) == 1, stderr
    return int(env[0].split(": ")[1]), objects, verdict[0]


def assert_no_python(stderr, work, system):
    n_env, objects, verdict = process_report(stderr)
    assert n_env == 0, stderr
    # the report is real: it lists every FMU's own binary, loaded by dlopen
    for model in {c.fmu for c in system.components.values()}:
        so = (work / "fmus" / model / "binaries" / "linux64" / f"{model}.so").resolve()
        assert str(so) in objects, (so, objects)
    assert verdict == "absent" and not any("python" in o.lower() for o in objects), objects


def worst_differences(names, got, ref):
    """[(|d| / range, |d|, signal, first row over the tolerance or -1)], largest first."""
    out = []
    for j, name in enumerate(names):
        r, d = ref[name], np.abs(got[:, j + 1] - ref[name])
        scale = np.ptp(r) or np.abs(r).max()
        over = np.flatnonzero(d > RTOL * scale)
        out.append((d.max() / scale if scale else (np.inf if d.max() else 0.0), d.max(), name,
                    int(over[0]) if over.size else -1))
    return sorted(out, key=lambda w: w[:2], reverse=True)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_system_in_c_host_without_python_equals_our_master(host, fmu_dir, tmp_path, scenario, capsys):
    s = _jacobi(scenario, fmu_dir)
    work = tmp_path / "work"
    labels = write_system_file(s, fmu_dir, tmp_path / "system.txt", work)
    rc, err, wall_host = run_host(host, tmp_path / "system.txt", tmp_path / "host.csv")
    assert rc == 0, err
    assert not [ln for ln in err.splitlines() if ln.startswith(("log ", "fmi2_system:"))], err
    assert_no_python(err, work, s)

    t0 = time.perf_counter()
    ref = Master(s, fmu_dir, progress=False).run()
    wall_master = time.perf_counter() - t0

    head, got = read_csv(tmp_path / "host.csv")
    assert head == ["time"] + labels and labels == ref.names     # every output, the Master's order
    n = int(round(STOP / s.experiment.step_size)) + 1
    assert got.shape == (n, len(head)) and ref.n == n
    np.testing.assert_array_equal(got[:, 0], ref.time)
    worst = worst_differences(labels, got, ref)
    for rel, d, name, row in worst:
        assert rel <= RTOL, (f"{scenario}: {name} differs by {d:.3g} ({rel:.3g} of its range), first "
                             f"over the tolerance at t = {ref.time[row]:.6g} s")
    # a non-trivial run: the crank turns and the torques move
    assert np.ptp(ref["crank.omegaj_1"]) > 0 and np.ptp(ref["crank.T_crank_end"]) > 100.0
    assert np.ptp(ref["motor.phi"]) > 10.0

    # the comparison discriminates: the Master's other initialisation (inputs at the FMUs'
    # start values when they leave initialisation) is far off the host
    other = Master(s, fmu_dir, progress=False, init_propagation=False).run()
    assert worst_differences(labels, got, other)[0][0] > 1e-3

    loop = [ln for ln in err.splitlines() if ln.startswith("seconds: ")]
    with capsys.disabled():
        print(f"\n{scenario}: C host vs Master (jacobi, {n - 1} steps, {len(s.components)} FMUs): "
              + ("every signal bit-identical; " if worst[0][1] == 0 else
                 f"worst |d| {worst[0][1]:.3g} ({worst[0][0]:.3g} of the range of {worst[0][2]}); ")
              + f"wall time: host process {wall_host:.3f} s ({loop[0] if loop else 'no loop time'}), "
              f"Master.run {wall_master:.3f} s (in FMU calls {sum(ref.fmu_seconds.values()):.3f} s)")


def test_bad_parameter_stops_the_host_naming_fmu_call_and_time(host, fmu_dir, tmp_path):
    s = _jacobi("rigid", fmu_dir)
    s.set("gas.n_expansion", 2.5)                     # outside [1, 2]: refused when initialisation ends
    work = tmp_path / "work"
    write_system_file(s, fmu_dir, tmp_path / "system.txt", work)
    rc, err, _ = run_host(host, tmp_path / "system.txt", tmp_path / "host.csv")
    assert rc == 1, err
    lines = err.splitlines()
    assert [ln for ln in lines if ln.startswith("fmi2_system:")] == [
        "fmi2_system: gas: fmi2ExitInitializationMode at t = 0 returned fmi2Error"], err
    assert any(ln.startswith("log fmi2Error gas") and "n_expansion" in ln for ln in lines), err
    assert (tmp_path / "host.csv").read_text() == ""    # no rows after a failure
    assert_no_python(err, work, s)


def test_system_file_refuses_what_the_host_does_not_do(fmu_dir, tmp_path):
    s = _jacobi("rigid", fmu_dir)
    s.experiment.algorithm = "gauss-seidel"
    with pytest.raises(ValueError, match="runs Jacobi with inputs held"):
        write_system_file(s, fmu_dir, tmp_path / "a.txt", tmp_path / "a")
    s = _jacobi("rigid", fmu_dir)
    s.connections[0].extrapolation = 1
    with pytest.raises(ValueError, match="asks for extrapolation"):
        write_system_file(s, fmu_dir, tmp_path / "b.txt", tmp_path / "b")
