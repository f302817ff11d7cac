"""Per-revolution statistics on signals whose per-revolution answer is known by hand."""
import numpy as np
import pytest

from cosimshaft.analysis.metrics import revolution_stats

W0 = 2 * np.pi * 25.0          # rad/s: 25 rev/s, period 0.04 s


def _record(n_rev=20, samples_per_rev=400):
    t = np.arange(n_rev * samples_per_rev + 1) * (1 / 25.0 / samples_per_rev)
    # speed ripple at order 2, amplitude A: per revolution ζ = 2A / W0 (the mean is W0)
    A = 0.01 * W0
    omega = W0 + A * np.sin(2 * W0 * t)     # extremes fall on samples (t = T/8 + k T/4)
    # torque whose amplitude steps up every revolution: revolution k (from the start)
    # peaks at 1000 + 10 k
    k = np.floor(t * 25.0 - 1e-9)
    torque = (1000.0 + 10.0 * k) * np.cos(W0 * t)
    return t, omega, torque, 2 * A / W0


def test_revolution_stats_known_peaks_and_zeta():
    t, omega, torque, zeta = _record()
    s = revolution_stats(t, omega, {"T": torque}, n_rev=16)
    # the last 16 revolutions are k = 4..19: mean peak 1000 + 10·11.5
    assert s["T"] == pytest.approx(1000 + 10 * 11.5, rel=1e-6)
    assert s["zeta"] == pytest.approx(zeta, rel=1e-4)


def test_revolution_stats_refuses_a_short_record():
    t, omega, torque, _ = _record(n_rev=10)
    with pytest.raises(ValueError, match="fewer than 16 revolutions"):
        revolution_stats(t, omega, {"T": torque}, n_rev=16)
