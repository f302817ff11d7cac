"""Torsional metrics on synthetic signals whose answer is known in closed form."""
import math

import numpy as np
import pytest

from cosimshaft.analysis import metrics, torsion


def _periods(n_periods=4, n=4000):
    return np.linspace(0.0, 2 * np.pi * n_periods, n * n_periods + 1)


def test_lag_rate_of_offset_sine_matches_closed_form():
    # d = c + sin t over whole periods: A+ = c(π + 2β) + 2 cos β per period, β = asin c,
    # and A+ − A− = 2πc (the mean), so A+/(A+ + A−) is known exactly
    t = _periods()
    for c in (0.0, 0.2, -0.35, 0.7):
        beta = math.asin(c)
        Ap = c * (math.pi + 2 * beta) + 2 * math.cos(beta)
        An = Ap - 2 * math.pi * c
        share = torsion.lag_rate(t, c + np.sin(t), np.zeros_like(t))
        assert share == pytest.approx(Ap / (Ap + An), abs=1e-6)


def test_lag_rate_of_zero_mean_sine_sum_is_half_and_sign_matters():
    t = _periods()
    d = np.sin(t) + 0.4 * np.sin(4 * t + 0.3)
    assert torsion.lag_rate(t, d, 0 * d) == pytest.approx(0.5, abs=1e-6)
    # motor minus crank: swapping the ends mirrors the share
    Tm, Tc = 3000 + 100 + 50 * np.sin(t), 3000 + 20 * np.sin(2 * t)
    s = torsion.lag_rate(t, Tm, Tc)
    assert s > 0.5 and torsion.lag_rate(t, Tc, Tm) == pytest.approx(1 - s, abs=1e-12)


def test_positive_area_share_is_exact_on_coarse_piecewise_linear_data():
    # the interpolant's triangles: one sample +1 then −3 over h = 1: A+ = 1/8, A− = 9/8
    assert torsion.positive_area_share(np.array([0.0, 1.0]), np.array([1.0, -3.0])) == pytest.approx(0.1)
    with pytest.raises(ValueError, match="lag rate"):
        torsion.positive_area_share(np.arange(3.0), np.arange(4.0))


def test_zeta_of_known_speed_ripple():
    # ω = Ω(1 + a sin 4θ): ζ = (ω_max − ω_min)/ω_mean = 2a (paper eq. 13)
    t = _periods(2)
    om = 155.6 * (1 + 0.0045 * np.sin(4 * t))
    assert metrics.nonuniformity(om) == pytest.approx(0.009, rel=1e-6)


def test_angular_amplitude_of_known_sinusoid_on_uniform_rotation():
    f0, n = 24.77, 10
    spr = 256
    T0 = 1 / f0
    time = np.linspace(0, 12 * T0, 12 * 400 + 1)
    A1, A4 = np.radians(0.16), np.radians(0.05)
    Om = 2 * np.pi * f0
    angle = 0.3 + Om * time + A1 * np.sin(Om * time + 0.4)
    t_u = time[-1] - n * T0 + np.arange(n * spr) * (T0 / spr)
    v = torsion.vibration_angle(t_u, time, angle)
    assert torsion.amplitude(v) == pytest.approx(A1, rel=1e-3)
    # the uniform rotation is removed exactly: what is left is the sinusoid itself, up to
    # linear interpolation of 400 samples/rev (bound h²/8·|f''| each side, h = 2π/400 rad)
    assert np.ptp(v - A1 * np.sin(Om * t_u + 0.4)) < 2 * A1 * (2 * np.pi / 400) ** 2 / 8
    angle2 = Om * time + A4 * np.sin(4 * Om * time)
    assert torsion.amplitude(torsion.vibration_angle(t_u, time, angle2)) == pytest.approx(A4, rel=1e-3)


def test_closure_periodic_orbit_vs_incommensurate_quasi_periodic():
    spr = 256
    n = 10
    th = 2 * np.pi * np.arange(n * spr) / spr
    # closed: orders 1 and 4 only — the state repeats every revolution
    ang = np.sin(th) + 0.3 * np.sin(4 * th + 1)
    om = np.cos(th) + 1.2 * np.cos(4 * th + 1)
    c = torsion.closure_test(np.column_stack([ang, om]), spr)
    assert c.periodic and c.period_revs == 1 and c.gaps[0] < 1e-12
    # period-2 (half order): closes after 2 revolutions, not after 1
    c2 = torsion.closure_test(np.column_stack([np.sin(th / 2), np.cos(th / 2)]), spr)
    assert c2.periodic and c2.period_revs == 2 and c2.gaps[0] > 0.1
    # incommensurate order √2: never closes
    q = np.sin(th) + 0.3 * np.sin(math.sqrt(2) * th)
    qd = np.cos(th) + 0.3 * math.sqrt(2) * np.cos(math.sqrt(2) * th)
    cq = torsion.closure_test(np.column_stack([q, qd]), spr)
    assert not cq.periodic and min(cq.gaps) > 0.05 and cq.verdict == "quasi-periodic"


class _Record:
    """A Result-like record: time and named columns."""

    def __init__(self, t, **cols):
        self.time, self._c = t, cols

    def __getitem__(self, name):
        return self._c[name]


def test_start_up_lag_rate_takes_exactly_the_records_second_revolution():
    # crank at 25 rev/s from θ0 = 0.3 rad; T_motor − T_crank = +1 over the first 60 % of
    # revolution 2 and −1 after it, ±1 alternating elsewhere: the share is 0.6 there only
    f0, t = 25.0, np.linspace(0.0, 0.2, 20001)
    turns = f0 * t
    frac = turns - np.floor(turns)
    dT = np.where((turns >= 1) & (turns < 2), np.where(frac < 0.6, 1.0, -1.0), np.where(frac < 0.5, 1.0, -1.0))
    rec = _Record(t, **{torsion.ANGLE: 0.3 + 2 * np.pi * turns, torsion.T_MOTOR: 3000.0 + dT,
                        torsion.T_CRANK: np.full_like(t, 3000.0)})
    assert torsion.start_up_lag_rate(rec) == pytest.approx(0.6, abs=2e-4)
    assert torsion.start_up_lag_rate(rec, revolution=3) == pytest.approx(0.5, abs=2e-4)
    with pytest.raises(ValueError, match="only 5.00 revolutions"):
        torsion.start_up_lag_rate(rec, revolution=6)
