"""Fatigue (physics.fatigue) against independent references: the rainflow count of ASTM
E1049's worked example, Miner's sum on constant-amplitude loading (exactly n/N), Shigley's
formulas for the endurance limit and the curve typed out here, and Goodman's line."""
import math

import numpy as np
import pytest

from cosimshaft.physics import fatigue as fa

MPA = 1e6


def test_rainflow_count_of_the_astm_e1049_example():
    """ASTM E1049-85 (2017) Fig. 6 / Table 4, the sequence −2, 1, −3, 5, −1, 3, −4, 4, −2:
    ranges 3 (½), 4 (1½), 6 (½), 8 (1), 9 (½) counted by hand in the standard."""
    c = fa.cycles([-2, 1, -3, 5, -1, 3, -4, 4, -2])
    by_range = {}
    for rng, _, n in c:
        by_range[rng] = by_range.get(rng, 0.0) + n
    assert by_range == {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}


def test_endurance_limit_and_curve_are_shigleys():
    """S_ut 900 MPa, machined, d 89 mm: k_a = 4.51·900^−0.265, k_b = 1.51·89^−0.157,
    S_e = k_a·k_b·450 MPa; f from Shigley's polynomial at 130.5 kpsi; the curve passes
    f·S_ut at 10³ and S_e at 10⁶ cycles."""
    m = fa.ShaftSteel()
    k_a, k_b = 4.51 * 900 ** -0.265, 1.51 * 89 ** -0.157
    assert m.S_e == pytest.approx(k_a * k_b * 450 * MPA, rel=1e-12)
    s = 900 / 6.894757
    assert m.f == pytest.approx(1.06 - 2.8e-3 * s + 6.9e-6 * s * s, rel=1e-12)
    assert m.cycles_to_failure(m.f * m.S_ut * (1 - 1e-12)) == pytest.approx(1e3, rel=1e-9)
    assert m.cycles_to_failure(m.S_e * (1 + 1e-12)) == pytest.approx(1e6, rel=1e-9)
    assert m.cycles_to_failure(0.99 * m.S_e) == math.inf
    assert m.check() == []
    assert fa.ShaftSteel(diameter=0.3).check()


def test_miner_sum_of_constant_amplitude_is_n_over_N():
    m = fa.ShaftSteel()
    amp, n = 0.5 * (m.S_e + m.f * m.S_ut), 250
    stress = np.r_[np.tile([amp, -amp], n), amp]            # 2n reversals: n full cycles
    N = m.cycles_to_failure(amp)
    assert fa.cycles(stress)[:, 2].sum() == n
    assert fa.miner_damage(stress, m) == pytest.approx(n / N, rel=1e-12)


def test_goodman_mean_stress_and_no_damage_below_the_endurance_limit():
    m = fa.ShaftSteel()
    sa, sm = 200 * MPA, 300 * MPA
    assert m.cycles_to_failure(sa, sm) == pytest.approx(m.cycles_to_failure(sa / (1 - sm / m.S_ut)), rel=1e-12)
    assert m.cycles_to_failure(sa, -sm) == m.cycles_to_failure(sa)          # compression not credited
    small = 0.9 * m.S_e
    assert fa.miner_damage(np.tile([small, -small], 100), m) == 0.0


def test_signed_von_mises():
    assert fa.signed_von_mises(-3.0, 0.0) == pytest.approx(-3.0)
    assert fa.signed_von_mises(0.0, 2.0) == pytest.approx(2 * math.sqrt(3))
    assert abs(fa.signed_von_mises(4.0, 1.0)) == pytest.approx(math.sqrt(16 + 3))
