"""Validation of the simulated motor-end coupling torque against a measured record.

The paper's field test (§5.2) measured the dynamic torque at the motor-shaft/coupling
section and compared it with the simulated torque there by two numbers:

* **maximum-amplitude error** -- the largest absolute torque in the compared window,
  simulation against record, relative to the *record*:
  ``(max|T_sim| - max|T_meas|) / max|T_meas|``. The paper's 7.49 % is this with
  3674.22 N·m simulated and 3971.81 N·m measured: (3674.22 - 3971.81) / 3971.81 =
  -7.49 % (relative to the simulation it would be 8.10 %); it reports the magnitude.
* **mean-speed error** -- the paper gives 1.2 % without a formula; we use the same form,
  ``(mean ω_sim - mean ω_meas) / mean ω_meas``, the mean speed of each taken as its
  crank-angle advance over the window divided by the window's length.

Added here: the RMS of the aligned difference (in N·m and relative to the record's RMS
about its mean: 100 % means no better than a constant) and the amplitude error of each
order of the running speed (order 0 = the mean torque).

Alignment. A record never shares the simulation's clock, and rarely its exact speed. Two
modes, both "coarse then fine": the caller plays the record next to the simulation with
a coarse time offset (the record's end at the run's end); the fine shift is the one that
maximises the correlation coefficient of the two traces over the window, searched over
half a period either side (the traces are periodic per revolution, so a shift is only
defined modulo one period):

* ``time``  -- the record is shifted in time; a speed difference makes the traces drift
  apart across the window (over 10 revolutions at 1 % off by a tenth of a revolution);
* ``angle`` -- both traces are put on their own crank angle (simulation: throw 1's crank
  angle; record: the integral of its measured speed, or its torque fundamental when it has
  no speed column) and the record is shifted in angle: a speed difference no longer
  drifts.

Spectra are taken per signal in its own crank angle over whole revolutions (order
tracking), so each order falls on a bin whatever the two speeds are.

Everything here is pure numpy on sampled series (SI: s, N·m, rad/s, rad).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar

from .figures import pyplot as _plt, save as _save

ALIGNMENTS = ("time", "angle")
#: orders below this fraction of the record's largest alternating order get no relative error
ORDER_FLOOR = 0.02
#: the paper's field result (§5.2 and the abstract), for side-by-side reports
PAPER = {"max_amplitude_error_pct": 7.49, "mean_speed_error_pct": 1.2,
         "peak_T_meas": 3971.81, "peak_T_sim": 3674.22}


class ValidationError(ValueError):
    """The record and the simulation cannot be compared (too short an overlap, …)."""


@dataclass
class Trace:
    """A sampled torque trace with the speed (and optionally the crank angle) it ran at.

    ``time`` [s] strictly rising, ``torque`` [N·m], ``omega`` [rad/s] (a scalar is a
    constant speed), ``angle`` [rad] unwrapped crank angle; default ∫omega dt (from 0 at
    the first sample: an arbitrary origin, found by the angle alignment).
    """
    time: np.ndarray
    torque: np.ndarray
    omega: np.ndarray | float
    angle: np.ndarray | None = None

    def __post_init__(self):
        self.time = np.asarray(self.time, dtype=float)
        self.torque = np.asarray(self.torque, dtype=float)
        if np.ndim(self.omega) == 0:
            self.omega = np.full(self.time.shape, float(self.omega))
        self.omega = np.asarray(self.omega, dtype=float)
        if self.time.ndim != 1 or self.time.size < 2 or not np.all(np.diff(self.time) > 0):
            raise ValidationError("a trace needs at least 2 samples at strictly rising times")
        if self.torque.shape != self.time.shape or self.omega.shape != self.time.shape:
            raise ValidationError("time, torque and omega of a trace must have the same length")
        if self.angle is None:
            self.angle = cumulative_trapezoid(self.omega, self.time, initial=0.0)
        else:
            self.angle = np.unwrap(np.asarray(self.angle, dtype=float))
        if not np.all(np.diff(self.angle) > 0):
            raise ValidationError("the crank angle of a trace must rise (speed > 0)")

    def mean_speed(self, t0: float, t1: float) -> float:
        """Mean speed [rad/s] over [t0, t1]: angle advance / duration."""
        a = np.interp([t0, t1], self.time, self.angle)
        return float((a[1] - a[0]) / (t1 - t0))


def _resampler(x, y):
    """Cubic (not-a-knot) interpolant of samples y(x): linear interpolation of a record at
    13 samples per cycle (6th order at 2 kHz) would cut that order's amplitude by 2 %."""
    return CubicSpline(np.asarray(x, dtype=float), np.asarray(y, dtype=float), extrapolate=False)


# ---- the paper's two numbers --------------------------------------------------------------
def max_amplitude_error(T_meas, T_sim) -> tuple[float, float, float]:
    """``(peak_meas, peak_sim, error %)`` with peak = max |T| and error relative to the
    record (the paper's §5.2 definition; signed: negative when the simulation is lower)."""
    pm = float(np.max(np.abs(T_meas)))
    ps = float(np.max(np.abs(T_sim)))
    if not pm > 0:
        raise ValidationError("the record's torque is zero over the window")
    return pm, ps, 100.0 * (ps - pm) / pm


def mean_speed_error(omega_meas: float, omega_sim: float) -> float:
    """Signed mean-speed error [%] relative to the record."""
    if not omega_meas > 0:
        raise ValidationError(f"the record's mean speed {omega_meas!r} rad/s is not positive")
    return 100.0 * (omega_sim - omega_meas) / omega_meas


def rms_error(T_meas, T_sim) -> tuple[float, float]:
    """``(RMS of T_sim - T_meas [N·m], that relative to the record's RMS about its mean [%])``."""
    T_meas = np.asarray(T_meas, dtype=float)
    d = np.asarray(T_sim, dtype=float) - T_meas
    rms = float(np.sqrt(np.mean(d ** 2)))
    ac = float(np.sqrt(np.mean((T_meas - T_meas.mean()) ** 2)))
    return rms, (100.0 * rms / ac if ac > 0 else math.inf)


# ---- spectra in orders of the running speed ------------------------------------------------
def order_amplitudes(angle, y, n_rev: int | None = None, samples_per_rev: int = 256,
                     max_order: int = 12) -> tuple[np.ndarray, np.ndarray, int]:
    """Single-sided amplitude spectrum of ``y`` over the last ``n_rev`` whole revolutions
    of ``angle`` [rad] (default: all whole revolutions), resampled uniformly in angle.

    Returns ``(orders, amplitudes, n_rev)``; order 0 is the mean, the others are peak
    amplitudes in the unit of y; bins every 1/n_rev order up to ``max_order``.
    """
    angle = np.asarray(angle, dtype=float)
    avail = int(math.floor((angle[-1] - angle[0]) / (2 * math.pi) + 1e-9))
    if avail < 1:
        raise ValidationError(f"less than one revolution ({(angle[-1] - angle[0]) / (2 * math.pi):.2f}) "
                              "to take an order spectrum over")
    n = avail if n_rev is None else min(int(n_rev), avail)
    a_u = angle[-1] - 2 * math.pi * n + np.arange(n * samples_per_rev) * (2 * math.pi / samples_per_rev)
    yu = _resampler(angle, y)(np.clip(a_u, angle[0], angle[-1]))
    Y = np.fft.rfft(yu) / yu.size
    amp = np.abs(Y)
    amp[1:] *= 2.0
    orders = np.arange(amp.size) / n
    keep = orders <= max_order + 1e-9
    return orders[keep], amp[keep], n


def integer_orders(orders, amp, max_order: int) -> dict[int, float]:
    """Amplitudes at the integer orders 0..max_order."""
    return {k: float(amp[int(np.argmin(np.abs(orders - k)))]) for k in range(max_order + 1)}


def estimate_speed(time, y, omega_guess: float, rel_range: float = 0.1, n_orders: int = 10) -> float:
    """Mean speed [rad/s] of a torque trace from its own periodicity: the fundamental f
    within ±rel_range of the guess that maximises the energy at orders 1..n_orders
    (for records without a speed column)."""
    t = np.asarray(time, dtype=float)
    # a Hann taper: without it the leakage of the other orders (the span is not a whole
    # number of revolutions) biases the peak by ~1e-4
    taper = np.sin(math.pi * (t - t[0]) / (t[-1] - t[0])) ** 2
    yc = (np.asarray(y, dtype=float) - np.mean(y)) * taper
    k = np.arange(1, n_orders + 1)[:, None]

    def energy(f):
        ph = np.exp(-2j * math.pi * f * k * t[None, :])
        return float(np.sum(np.abs(ph @ yc) ** 2))

    f_g = omega_guess / (2 * math.pi)
    span = t[-1] - t[0]
    # grid finer than the order-1 peak width 1/(span * n_orders), then a bounded refinement
    df = 0.25 / (span * n_orders)
    grid = np.arange(f_g * (1 - rel_range), f_g * (1 + rel_range) + df, df)
    e = np.array([energy(f) for f in grid])
    i = int(np.argmax(e))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    best = minimize_scalar(lambda f: -energy(f), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-9 * f_g})
    return 2 * math.pi * float(best.x)


# ---- alignment ------------------------------------------------------------------------------
def _corr(a: np.ndarray, b: np.ndarray) -> float:
    a = a - a.mean()
    b = b - b.mean()
    den = math.sqrt(float(np.dot(a, a) * np.dot(b, b)))
    return float(np.dot(a, b) / den) if den > 0 else 0.0


def best_shift(x_grid, y_ref, x, y, half_range: float, n_coarse: int = 200) -> tuple[float, float]:
    """The delay d in [-half_range, half_range] of ``y`` behind ``y_ref`` (on ``x_grid``):
    the one maximising the correlation coefficient of ``y_ref`` with ``y`` evaluated at
    ``x_grid + d``, so ``y(x + d)`` is the aligned trace. Coarse grid, then a bounded
    refinement. Returns ``(d, correlation)``."""
    x_grid = np.asarray(x_grid, dtype=float)
    y_ref = np.asarray(y_ref, dtype=float)
    f = _resampler(x, y)
    x_lo, x_hi = float(x[0]), float(x[-1])

    def c(d):
        return _corr(y_ref, f(np.clip(x_grid + d, x_lo, x_hi)))

    ds = np.linspace(-half_range, half_range, 2 * n_coarse + 1)
    cs = np.array([c(d) for d in ds])
    i = int(np.argmax(cs))
    lo, hi = ds[max(i - 1, 0)], ds[min(i + 1, ds.size - 1)]
    r = minimize_scalar(lambda d: -c(d), bounds=(lo, hi), method="bounded",
                        options={"xatol": 1e-7 * half_range})
    d = float(r.x) if -r.fun >= cs[i] else float(ds[i])
    return d, c(d)


@dataclass
class Comparison:
    """The outcome of :func:`compare`: metrics, and the aligned traces for the plots."""
    align: str
    window: tuple[float, float]          # s, simulation time
    revolutions: int
    delay: float                         # s (time) or rad (angle): the record is late by this
    correlation: float
    peak_T_meas: float
    peak_T_sim: float
    max_amplitude_error_pct: float       # signed, relative to the record
    omega_mean_meas: float
    omega_mean_sim: float
    mean_speed_error_pct: float          # signed, relative to the record
    rms_error: float                     # N·m
    rms_error_pct: float                 # of the record's RMS about its mean
    orders: dict[int, dict[str, float]]
    x: np.ndarray = field(repr=False)    # common axis: time [s] or crank angle [rad] from window start
    T_sim: np.ndarray = field(repr=False)
    T_meas: np.ndarray = field(repr=False)
    spectrum_sim: tuple[np.ndarray, np.ndarray] = field(repr=False)
    spectrum_meas: tuple[np.ndarray, np.ndarray] = field(repr=False)

    def as_dict(self) -> dict:
        return {
            "align": self.align,
            "window_s": list(self.window),
            "revolutions": self.revolutions,
            ("record_delay_s" if self.align == "time" else "record_delay_deg"):
                self.delay if self.align == "time" else math.degrees(self.delay),
            "correlation": self.correlation,
            "peak_T_meas": self.peak_T_meas,
            "peak_T_sim": self.peak_T_sim,
            "max_amplitude_error_pct": abs(self.max_amplitude_error_pct),
            "max_amplitude_error_signed_pct": self.max_amplitude_error_pct,
            "omega_mean_meas": self.omega_mean_meas,
            "omega_mean_sim": self.omega_mean_sim,
            "rpm_mean_meas": self.omega_mean_meas * 30 / math.pi,
            "rpm_mean_sim": self.omega_mean_sim * 30 / math.pi,
            "mean_speed_error_pct": abs(self.mean_speed_error_pct),
            "mean_speed_error_signed_pct": self.mean_speed_error_pct,
            "rms_error_Nm": self.rms_error,
            "rms_error_pct": self.rms_error_pct,
            "orders": {str(k): v for k, v in self.orders.items()},
        }


def comparison_window(sim: Trace, rec: Trace, n_rev: int = 10) -> tuple[float, float, int]:
    """The last ``n_rev`` whole simulated revolutions in the second half of the run (the
    first is left to the start transient) and inside the record's span, kept half a
    revolution clear of its ends so the fine shift has room. Returns (t0, t1, n)."""
    half = sim.time[0] + 0.5 * (sim.time[-1] - sim.time[0])
    T0 = 2 * math.pi / sim.mean_speed(half, sim.time[-1])
    lo = max(half, rec.time[0] + 0.5 * T0)
    hi = min(sim.time[-1], rec.time[-1] - 0.5 * T0)
    if hi <= lo:
        raise ValidationError(f"the record ({rec.time[0]:.6g} … {rec.time[-1]:.6g} s as played) and "
                              f"the run ({sim.time[0]:.6g} … {sim.time[-1]:.6g} s) do not overlap by more "
                              f"than one revolution ({T0:.4g} s)")
    # whole revolutions of the simulated crank angle, ending at hi
    a_hi = float(np.interp(hi, sim.time, sim.angle))
    a_lo = float(np.interp(lo, sim.time, sim.angle))
    n = min(int(n_rev), int(math.floor((a_hi - a_lo) / (2 * math.pi) + 1e-9)))
    if n < 1:
        raise ValidationError(f"the record and the run overlap by less than one revolution "
                              f"(+ half a revolution either side for the alignment): "
                              f"{lo:.6g} … {hi:.6g} s")
    t0 = float(np.interp(a_hi - 2 * math.pi * n, sim.angle, sim.time))
    return t0, hi, n


def compare(sim: Trace, rec: Trace, align: str = "angle", n_rev: int = 10,
            window: tuple[float, float] | None = None, samples_per_rev: int = 256,
            max_order: int = 12) -> Comparison:
    """Align ``rec`` with ``sim`` (both in simulation time, the record already coarsely
    placed) and compute the metrics of the module docstring over the window (default
    :func:`comparison_window`)."""
    if align not in ALIGNMENTS:
        raise ValidationError(f"align = {align!r}; allowed: {' | '.join(ALIGNMENTS)}")
    if window is None:
        t0, t1, n = comparison_window(sim, rec, n_rev)
    else:
        t0, t1 = map(float, window)
        n = max(1, int(round(sim.mean_speed(t0, t1) * (t1 - t0) / (2 * math.pi))))
    a0, a1 = np.interp([t0, t1], sim.time, sim.angle)
    m = n * samples_per_rev
    if align == "time":
        x = t0 + np.arange(m) * ((t1 - t0) / m)
        T_sim = _resampler(sim.time, sim.torque)(x)
        delay, corr = best_shift(x, T_sim, rec.time, rec.torque, 0.5 * (t1 - t0) / n)
        T_meas = _resampler(rec.time, rec.torque)(x + delay)
        x_axis = x
    else:
        alpha = a0 + np.arange(m) * ((a1 - a0) / m)
        T_sim = _resampler(sim.angle, sim.torque)(alpha)
        # record angle on the simulation's: equal at the window start (the coarse placement)
        beta = rec.angle - float(np.interp(t0, rec.time, rec.angle)) + a0
        delay, corr = best_shift(alpha, T_sim, beta, rec.torque, math.pi)
        T_meas = _resampler(beta, rec.torque)(alpha + delay)
        x_axis = alpha - a0
    pm, ps, amp_err = max_amplitude_error(T_meas, T_sim)
    om_s = sim.mean_speed(t0, t1)
    # the record's speed over the same stretch of its own signal (shifted by the alignment)
    dt = delay if align == "time" else delay / om_s
    om_m = rec.mean_speed(t0 + dt, t1 + dt)
    rms, rms_pct = rms_error(T_meas, T_sim)
    # order spectra per signal in its own angle, whole revolutions of the compared stretch
    sel_s = (sim.time >= t0 - 1e-12) & (sim.time <= t1 + 1e-12)
    sel_r = (rec.time >= t0 + dt - 1e-12) & (rec.time <= t1 + dt + 1e-12)
    osim, asim, _ = order_amplitudes(sim.angle[sel_s], sim.torque[sel_s], None, samples_per_rev, max_order)
    omeas, ameas, _ = order_amplitudes(rec.angle[sel_r], rec.torque[sel_r], None, samples_per_rev, max_order)
    hs, hm = integer_orders(osim, asim, max_order), integer_orders(omeas, ameas, max_order)
    # an order's relative error means something only where the record carries that order:
    # at least ORDER_FLOOR of its largest alternating order (else error_pct is None)
    floor = ORDER_FLOOR * max(hm[k] for k in range(1, max_order + 1))
    orders = {k: {"meas": hm[k], "sim": hs[k],
                  "error_pct": (100.0 * (hs[k] - hm[k]) / hm[k]) if hm[k] > floor else None}
              for k in range(max_order + 1)}
    return Comparison(align=align, window=(t0, t1), revolutions=n, delay=delay, correlation=corr,
                      peak_T_meas=pm, peak_T_sim=ps, max_amplitude_error_pct=amp_err,
                      omega_mean_meas=om_m, omega_mean_sim=om_s,
                      mean_speed_error_pct=mean_speed_error(om_m, om_s),
                      rms_error=rms, rms_error_pct=rms_pct, orders=orders,
                      x=x_axis, T_sim=T_sim, T_meas=T_meas,
                      spectrum_sim=(osim, asim), spectrum_meas=(omeas, ameas))


# ---- plausibility of a record's units against the run ----------------------------------------
def check_units(record, omega_sim: float, T_mean_sim: float | None = None) -> None:
    """Catch a units header that does not match the numbers (the usual slips: time in ms
    labelled s, speed in rpm labelled rad/s, torque in kN·m labelled N·m) by comparing the
    record with the run; raises ``ValueError("<file>, line <header line>: …")``.

    ``record`` is a :class:`~cosimshaft.physics.torque_record.TorqueRecord` read from a
    file, or its :class:`~cosimshaft.physics.torque_record.RecordSummary` (all this needs).
    The speed and the time base are checked against ``omega_sim`` [rad/s] (before a
    run: the scenario's set speed), the mean torque against ``T_mean_sim`` [N·m] when given.
    Bounds: a factor 2 on the speed, 5 on the mean torque, ≥ 8 samples and ≥ 1 revolution
    -- far wider than any model error, far narrower than the unit factors 9.55 and 1000.
    """
    if hasattr(record, "summary"):
        record = record.summary()
    where = f"{record.source}, line {record.header_line}"
    if record.has_omega:
        w = record.omega_mean
        if not (0.5 <= w / omega_sim <= 2.0):
            raise ValueError(f"{where}: the record's mean speed {w:.6g} rad/s (column omega_meas "
                             f"[{record.units.get('omega_meas', 'rad/s')}]) is {w / omega_sim:.3g}× the "
                             f"simulated {omega_sim:.6g} rad/s: wrong unit in the header?")
    T0 = 2 * math.pi / omega_sim
    dt = record.interval_median
    if dt > T0 / 8 or record.duration < T0:
        raise ValueError(f"{where}: the record's time column [{record.units.get('time', 's')}] gives a "
                         f"sample interval {dt:.6g} s and a length {record.duration:.6g} s against a "
                         f"revolution of {T0:.4g} s (need ≥ 8 samples per revolution and ≥ 1 "
                         "revolution): wrong unit in the header?")
    if T_mean_sim is not None and T_mean_sim != 0:
        T_mean = record.T_mean
        if not (0.2 <= abs(T_mean) / abs(T_mean_sim) <= 5.0):
            raise ValueError(f"{where}: the record's mean torque {T_mean:.6g} N·m (column T_meas "
                             f"[{record.units.get('T_meas', 'N.m')}]) is {abs(T_mean / T_mean_sim):.3g}× "
                             f"the simulated mean {T_mean_sim:.6g} N·m: wrong unit in the header?")


# ---- report ----------------------------------------------------------------------------------
def format_text(rep: dict) -> str:
    """The short human-readable form of a validation report (``validation.json``)."""
    pa = rep["paper"]
    lines = [
        f"validation of {rep['compared']} ({rep['scenario']}, {rep['stop_time_s']:g} s) against "
        f"{'the SYNTHETIC record' if rep['record_synthetic'] else 'the record'} {rep['record']}",
        f"  aligned by {rep['align']} over {rep['revolutions']} revolutions "
        f"({rep['window_s'][0]:.4f} … {rep['window_s'][1]:.4f} s), correlation {rep['correlation']:.4f}, "
        f"TorqueReplay time_offset {rep['time_offset_s']:.6g} s",
        f"  max amplitude: record {rep['peak_T_meas']:.1f} N·m, simulation {rep['peak_T_sim']:.1f} N·m "
        f"-> error {rep['max_amplitude_error_signed_pct']:+.2f} % (paper {pa['max_amplitude_error_pct']} %)",
        f"  mean speed: record {rep['rpm_mean_meas']:.2f} rpm, simulation {rep['rpm_mean_sim']:.2f} rpm "
        f"-> error {rep['mean_speed_error_signed_pct']:+.2f} % (paper {pa['mean_speed_error_pct']} %; "
        f"record speed from the {rep['mean_speed_source']})",
        f"  RMS error {rep['rms_error_Nm']:.1f} N·m = {rep['rms_error_pct']:.1f} % of the record's RMS "
        "about its mean",
        "  orders (record / simulation N·m, error): " + ", ".join(
            f"{k}× {o['meas']:.0f}/{o['sim']:.0f} {o['error_pct']:+.1f} %"
            for k, o in rep["orders"].items() if o["error_pct"] is not None and k != "0"),
    ]
    return "\n".join(lines)


def plot_overlay(path, c: Comparison, label: str = "record"):
    """Record and simulation over the compared window (time or crank angle) and their
    difference."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    if c.align == "time":
        x, xl = c.x, "time [s]"
    else:
        x, xl = np.degrees(c.x), "crank angle of throw 1 from the window start [deg]"
    ax.plot(x, c.T_meas / 1e3, lw=0.8, color="0.35", label=label)
    ax.plot(x, c.T_sim / 1e3, lw=0.9, color="C0", label="simulation (motor end)")
    ax.set(ylabel="coupling torque [kN·m]",
           title=f"Motor-end torque, aligned by {c.align}: max-amplitude error "
                 f"{c.max_amplitude_error_pct:+.2f} %, mean-speed error {c.mean_speed_error_pct:+.2f} %")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    ax2.plot(x, (c.T_sim - c.T_meas) / 1e3, lw=0.7, color="C3")
    ax2.set(xlabel=xl, ylabel="sim − rec [kN·m]")
    ax2.grid(alpha=0.3)
    if c.align == "angle":
        ax2.set_xticks(np.arange(0, x[-1] + 1, 360.0))
    return _save(fig, path)


def plot_spectrum(path, c: Comparison, label: str = "record"):
    """Order spectra of record and simulation (each in its own crank angle): the full
    spectra (log scale) and the integer orders side by side with their errors."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10, 7))
    for (o, a), lab, col in ((c.spectrum_meas, label, "0.35"), (c.spectrum_sim, "simulation (motor end)", "C0")):
        keep = o > 0.25
        ax.semilogy(o[keep], np.maximum(a[keep], 1e-3), lw=0.9, color=col, label=lab)
    ks = [k for k in c.orders if k > 0]
    ax.set(xlabel="order of the running speed", ylabel="amplitude [N·m]", xticks=ks,
           title="Motor-end torque spectrum in orders of each signal's own running speed")
    ax.set_ylim(bottom=max(1e-1, ax.get_ylim()[0]))
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    w = 0.38
    ax2.bar(np.array(ks) - w / 2, [c.orders[k]["meas"] for k in ks], w, color="0.55", label=label)
    ax2.bar(np.array(ks) + w / 2, [c.orders[k]["sim"] for k in ks], w, color="C0", label="simulation")
    for k in ks:
        e = c.orders[k]["error_pct"]
        if e is not None:
            top = max(c.orders[k]["meas"], c.orders[k]["sim"])
            ax2.annotate(f"{e:+.0f} %", (k, top), ha="center", va="bottom", fontsize=8)
    ax2.set(xlabel="order", ylabel="amplitude [N·m]", xticks=ks,
            title="Integer orders (label: simulation against record)")
    ax2.grid(alpha=0.3, axis="y")
    ax2.legend()
    return _save(fig, path)
