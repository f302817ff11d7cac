"""Fixed-step master on the project's FMUs: wiring, algorithms, recording, errors."""
import csv
import math

import numpy as np
import pytest

from cosimshaft.cosim.master import Master, MasterError
from cosimshaft.cosim.results import Result
from cosimshaft.cosim.system import ScenarioError, System


def motor_crank(stop=0.01, algorithm="jacobi", record=None, **motor):
    s = System(name="mc")
    s.experiment.stop_time = stop
    s.experiment.step_size = 1e-4
    s.experiment.algorithm = algorithm
    s.experiment.record_interval = record
    s.add("motor", "MotorDrive", **{"mode": "prescribed", **motor})
    s.add("crank", "CrankTrain", journal_support="rigid", T_initial=0.0)
    s.connect("motor.phi", "crank.phi_motor")
    s.connect("motor.omega", "crank.omega_motor")
    s.connect("crank.T_motor_end", "motor.T_load")
    return s


def test_prescribed_motor_drives_the_train(fmu_dir):
    r = Master(motor_crank(), fmu_dir, progress=False).run()
    w = 1486 * math.pi / 30
    assert r.macro_steps == 100
    np.testing.assert_allclose(r["motor.phi"], w * r.time, rtol=1e-12, atol=1e-12)
    # the motor reports the shaft torque it supplies (ZOH of the previous step's T_motor_end)
    np.testing.assert_allclose(r["motor.T_em"][1:], r["crank.T_motor_end"][:-1], rtol=1e-12)
    assert set(r.fmu_seconds) == {"motor", "crank"} and all(v > 0 for v in r.fmu_seconds.values())


def test_gauss_seidel_differs_from_jacobi_by_one_step_of_coupling(fmu_dir):
    rj = Master(motor_crank(algorithm="jacobi"), fmu_dir, progress=False).run()
    rg = Master(motor_crank(algorithm="gauss-seidel"), fmu_dir, progress=False).run()
    # the motor is prescribed, so the crank train sees the same φ(t) either way, but in
    # Gauss–Seidel the motor (source of the cycle: most outputs consumed) steps first and
    # the crank train receives phi(t+h) instead of phi(t)
    d = np.max(np.abs(rj["crank.T_motor_end"] - rg["crank.T_motor_end"]))
    assert d > 1.0
    m = Master(motor_crank(algorithm="gauss-seidel"), fmu_dir, progress=False)
    m._instantiate()
    m._wire()
    assert m.order == ["motor", "crank"]
    m._terminate()


def test_record_interval_and_csv_units(fmu_dir, tmp_path):
    out = tmp_path / "r.csv"
    r = Master(motor_crank(record=5e-4), fmu_dir, progress=False).run(out)
    assert r.n == 100 // 5 + 1
    with open(out) as fh:
        header = next(csv.reader(fh))
    assert header[0] == "time [s]"
    assert "crank.T_motor_end [N.m]" in header and "motor.omega [rad/s]" in header
    back = Result.from_csv(out)
    np.testing.assert_allclose(back["crank.T_crank_end"], r["crank.T_crank_end"], rtol=1e-11)


@pytest.mark.parametrize("params,words", [
    ({"J_rotor": -1.0, "mode": "induction"}, ["motor", "J_rotor"]),
    ({"mode": "warp"}, ["motor", "mode", "prescribed", "induction", "vfd"]),
])
def test_invalid_fmu_parameter_stops_at_initialisation(fmu_dir, params, words):
    with pytest.raises(MasterError) as exc:
        Master(motor_crank(**params), fmu_dir, progress=False).run()
    for w in words:
        assert w in str(exc.value), str(exc.value)


def test_unknown_parameter_and_port_are_named(fmu_dir):
    s = motor_crank(J_rotr=2.0)
    with pytest.raises(ScenarioError, match="no parameter 'J_rotr'.*J_rotor"):
        Master(s, fmu_dir, progress=False).run()
    s = motor_crank()
    s.connect("crank.T_motor_en", "motor.rpm_set")
    with pytest.raises(ScenarioError, match="crank.T_motor_en is not a Real output.*T_motor_end"):
        Master(s, fmu_dir, progress=False).run()


def test_fmu_error_mid_run_stops_and_keeps_results(fmu_dir, tmp_path):
    """A record that ends at 5 ms with end = error: the master stops naming FMU and time,
    and the rows recorded before the failure are on disk and parseable."""
    rec = tmp_path / "rec.csv"
    rec.write_text("time,T_meas\n" + "".join(f"{k * 1e-3:.3f},{1000 + k}\n" for k in range(6)))
    s = motor_crank(stop=0.02)
    s.add("replay", "TorqueReplay", file=str(rec), end="error")
    out = tmp_path / "results.csv"
    with pytest.raises(MasterError) as exc:
        Master(s, fmu_dir, progress=False).run(out)
    msg = str(exc.value)
    assert msg.startswith("replay failed at t = 0.005"), msg
    assert "results up to the failure written" in msg
    back = Result.from_csv(out)
    assert 0.004 <= back.time[-1] <= 0.0051
    assert back["replay.T_meas"][10] == pytest.approx(1001.0)
    assert exc.value.result.macro_steps == len(back.time) - 1


def test_linear_extrapolation_reduces_the_coupling_error(fmu_dir):
    """Induction motor + train: against a 4× finer step, extrapolating the torque
    feedback (order 1) must beat holding it (order 0)."""
    def run(h, order):
        s = motor_crank(stop=0.02, mode="induction")
        s.experiment.step_size = h
        s.experiment.record_interval = 1e-3
        s.experiment.extrapolation = order
        # the crank train extrapolates the motor angle with omega itself
        for c in s.connections:
            if c.dst == "crank.phi_motor":
                c.extrapolation = 0
        return Master(s, fmu_dir, progress=False).run()
    ref = run(2.5e-5, 1)["crank.T_motor_end"]
    e0 = np.max(np.abs(run(2e-4, 0)["crank.T_motor_end"] - ref))
    e1 = np.max(np.abs(run(2e-4, 1)["crank.T_motor_end"] - ref))
    assert e1 < 0.7 * e0, (e0, e1)
