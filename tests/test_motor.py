"""Motor drive: Kloss characteristic at the rated point, induction and VFD dynamics.

References: the rated point of the default machine (4-pole, 50 Hz, 1486 rpm →
s_n = 1 − 1486/1500 = 0.933 %, T_n = P/ω_n) and Kloss' formula evaluated by hand.
"""
import math

import pytest

from cosimshaft.physics.motor import MotorDrive, MotorParams, breakdown_slip, kloss_torque


def test_rated_slip_of_default_machine():
    p = MotorParams(mode="induction")
    assert p.s_rated == pytest.approx(1 - 1486 / 1500, rel=1e-12)
    assert p.s_rated * 100 == pytest.approx(0.933, abs=5e-4)


@pytest.mark.parametrize("a", [0.0, 0.3])
def test_kloss_passes_rated_torque_at_rated_slip(a):
    p = MotorParams(mode="induction", a_stator=a)
    T_k = p.breakdown_ratio * p.T_rated
    s_k = breakdown_slip(p.s_rated, p.breakdown_ratio, a)
    assert kloss_torque(p.s_rated, T_k, s_k, a) == pytest.approx(p.T_rated, rel=1e-9)
    # maximum of the curve is T_k at s_k (classic Kloss; with a > 0 the maximum stays at s_k)
    assert kloss_torque(s_k, T_k, s_k, a) == pytest.approx(T_k, rel=1e-12)
    assert kloss_torque(s_k * 1.01, T_k, s_k, a) < T_k
    assert kloss_torque(s_k * 0.99, T_k, s_k, a) < T_k


def test_classic_breakdown_slip_closed_form():
    # s_k = s_n (m + sqrt(m² − 1)), hand value for s_n = 0.01, m = 2: 0.01·(2 + 1.7320508)
    assert breakdown_slip(0.01, 2.0) == pytest.approx(0.037320508, rel=1e-8)


def test_induction_motor_settles_at_rated_speed_under_rated_load():
    p = MotorParams(mode="induction", J_rotor=2.0)
    m = MotorDrive(p)
    m.state[1] = p.omega_sync * 0.995   # start off the operating point
    dt = 1e-3
    for k in range(3000):
        m.step(k * dt, dt, p.T_rated)
    assert m.omega * 30 / math.pi == pytest.approx(1486.0, abs=0.05)
    assert m.T_em == pytest.approx(p.T_rated, rel=1e-4)
    assert m.P_el == pytest.approx(p.P_rated / p.efficiency, rel=1e-3)


def test_vfd_holds_set_speed_and_respects_torque_limit():
    p = MotorParams(mode="vfd", rpm_set=1200.0, T_max=1000.0, J_rotor=2.0)
    m = MotorDrive(p)
    dt = 1e-3
    peak = 0.0
    for k in range(4000):
        m.step(k * dt, dt, 800.0)
        peak = max(peak, abs(m.T_em))
    assert m.omega * 30 / math.pi == pytest.approx(1200.0, abs=0.5)
    assert peak <= 1000.0 + 1e-9
    # a load above the limit cannot be held: the speed falls
    m2 = MotorDrive(p)
    for k in range(2000):
        m2.step(k * dt, dt, 1500.0)
    assert m2.omega < m2.omega_set * 0.9


def test_prescribed_motor_is_kinematic():
    p = MotorParams(mode="prescribed", rpm_set=1486.0)
    m = MotorDrive(p)
    m.step(0.0, 0.25, 1234.0)
    assert m.phi == pytest.approx(1486 * math.pi / 30 * 0.25, rel=1e-12)
    assert m.T_em == 1234.0


def test_bad_parameters_are_named():
    bad = dict(MotorParams(mode="warp", J_rotor=-1.0).check())
    assert "mode" in bad and "prescribed" in bad["mode"]
    assert "J_rotor" in bad
