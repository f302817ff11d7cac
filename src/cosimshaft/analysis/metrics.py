"""Torsional-vibration metrics of a run: steady window, order spectrum, ζ (eq. 13)."""
from __future__ import annotations

import numpy as np


def steady_window(time: np.ndarray, omega: np.ndarray, n_rev: int = 10,
                  samples_per_rev: int = 256):
    """Uniform resampling of the last ``n_rev`` whole revolutions.

    The fundamental f0 is taken from the mean speed of the last half of the record.
    Returns (t_uniform, f0 [Hz], index mask of the raw samples inside the window).
    """
    half = time >= time[0] + 0.5 * (time[-1] - time[0])
    f0 = float(np.mean(omega[half])) / (2 * np.pi)
    T0 = 1.0 / f0
    n_avail = int(np.floor((time[-1] - time[0]) / T0 + 1e-9))
    n = max(1, min(n_rev, n_avail - 1 if n_avail > 1 else 1))
    t_end = time[-1]
    t_start = t_end - n * T0
    t_u = t_start + np.arange(n * samples_per_rev) * (T0 / samples_per_rev)
    mask = time >= t_start - 1e-12
    return t_u, f0, mask


def order_spectrum(time: np.ndarray, y: np.ndarray, f0: float, n_rev: int,
                   samples_per_rev: int = 256, t_u: np.ndarray | None = None):
    """Single-sided amplitude spectrum in orders of f0 over whole revolutions.

    Returns (orders, amplitudes) with amplitude in the unit of y (peak, not RMS);
    order 0 is the mean. Whole periods in the window make every order fall on a bin.
    """
    orders, Y = order_phasors(time, y, f0, n_rev, samples_per_rev, t_u)
    return orders, np.abs(Y)


def order_phasors(time, y, f0: float, n_rev: int, samples_per_rev: int = 256, t_u=None):
    """Complex amplitudes Y_k of y ≈ Σ Re(Y_k e^{i2πk f0 (t − t_u[0])}) over the last
    ``n_rev`` whole revolutions (the grid ``t_u``, default uniform): (orders, Y), Y_0 the
    mean. :func:`order_spectrum` is their magnitude."""
    if t_u is None:
        T0 = 1.0 / f0
        t_u = time[-1] - n_rev * T0 + np.arange(n_rev * samples_per_rev) * (T0 / samples_per_rev)
    yu = np.interp(t_u, time, y)
    N = len(yu)
    Y = np.fft.rfft(yu) / N
    Y[1:] *= 2.0
    freqs = np.fft.rfftfreq(N, d=(t_u[1] - t_u[0]))
    return freqs / f0, Y


def integer_order_phasors(time, y, f0, n_rev, max_order=10, samples_per_rev=256, t_u=None) -> np.ndarray:
    """:func:`order_phasors` at the integer orders 0..max_order (complex, shape (max_order + 1,))."""
    orders, Y = order_phasors(time, y, f0, n_rev, samples_per_rev, t_u)
    return Y[[int(np.argmin(np.abs(orders - k))) for k in range(max_order + 1)]]


def harmonics(time, y, f0, n_rev, max_order=10, samples_per_rev=256, t_u=None) -> dict[int, float]:
    """Amplitudes of integer orders 1..max_order."""
    Y = integer_order_phasors(time, y, f0, n_rev, max_order, samples_per_rev, t_u)
    return {k: float(abs(Y[k])) for k in range(1, max_order + 1)}


def nonuniformity(omega: np.ndarray) -> float:
    """Operating non-uniformity ζ = (ω_max − ω_min) / ω_mean (paper eq. 13)."""
    return float((np.max(omega) - np.min(omega)) / np.mean(omega))


def revolution_stats(time: np.ndarray, omega: np.ndarray, signals: dict[str, np.ndarray],
                     n_rev: int = 16) -> dict[str, float]:
    """Means over the last ``n_rev`` revolutions of each revolution's peak |signal| and
    of each revolution's ζ (key ``"zeta"``).

    Why: with crosshead-pin clearance the motion is chaotic — one window's extremes move
    by several % under a 1e-9 N·m change of the initial torque. Measured on the default
    train (6 s runs): one revolution's ζ scatters by ≈ 4 % around its mean, its peak
    torque by ≈ 0.15 %, and successive revolutions are nearly uncorrelated, so a mean of
    ζ over N revolutions is known to ≈ 4.5 %/√N (±1.1 % over 16 revolutions, ±0.4 % over
    120). Compare ζ of clearance runs over ≥ 100 revolutions, on one sampling grid.
    The revolution period is taken from the mean speed of the record's second half.
    """
    T0 = 2 * np.pi / float(np.mean(omega[time > time[0] + 0.5 * (time[-1] - time[0])]))
    if (time[-1] - time[0]) < n_rev * T0 * (1 - 1e-9):
        raise ValueError(f"record of {time[-1] - time[0]:.3g} s holds fewer than {n_rev} revolutions "
                         f"of {T0:.4g} s")
    rows = []
    for k in range(n_rev):
        m = (time > time[-1] - (k + 1) * T0) & (time <= time[-1] - k * T0)
        rows.append([np.max(np.abs(y[m])) for y in signals.values()] + [nonuniformity(omega[m])])
    means = np.mean(rows, axis=0)
    return dict(zip(list(signals) + ["zeta"], map(float, means)))
