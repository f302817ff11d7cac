r"""The analysis window of a run: when the start-up has settled, and the whole revolutions
every metric is taken over (issue 17).

**Steady-state criterion** (:func:`settle`). The record is cut into whole revolutions on
the crank angle ``<crank>.theta_1`` (revolution k from the instant the angle has turned
k·2π past its first value; without a recorded angle, the integral of ``<crank>.omegaj_1``).
Each revolution gives its peak |coupling torque| at both ends (``<crank>.T_motor_end``,
``<crank>.T_crank_end``) and its time-mean crankshaft speed. The references are the
means over the record's last :data:`N_REF` whole revolutions. A revolution is *settled*
when each peak is within :data:`SETTLE_TOL` of its reference and its mean speed within
:data:`SPEED_TOL` of the reference revolutions' speed ripple ω_max − ω_min. The run is
settled from the first revolution after which every revolution is settled
(``settled_at_s``: that revolution's start); it has *not settled* (``None``) when one of
the reference revolutions themselves fails (the end of the record still drifts) or the
record holds fewer than :data:`N_REF` whole revolutions.

**Window** (:func:`analysis_window`). The last ``n_rev`` whole revolutions of the mean
speed's period T0 (:func:`metrics.steady_window`, bit for bit) when the run settled
before them; otherwise the whole revolutions from the settled start to the end of the
record; for a run that has not settled, its last :data:`N_REF` revolutions (the
reference, the closest to steady state: a run just short of settling gets about the
window of one just settled, not one reaching back into the start-up; a record of fewer
than N_REF whole revolutions keeps :func:`metrics.steady_window`'s). An explicit
``analysis_start`` T gives all whole revolutions from T on (the window starts at T).
The window's :attr:`Window.warnings` say when it overlaps the start-up (it starts before
the settled point, or the run has not settled), when it was shortened, and when it holds
fewer revolutions than ζ of a train with pin clearance needs (:data:`ZETA_MIN_REVS`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import metrics

#: Tolerance of a revolution's peak |coupling torque| against the mean over the last
#: N_REF revolutions, relative. Why 2.5 %: above the chaotic scatter of a settled run,
#: below the start-up's bias. Measured per revolution (2e-4 s record): with pin clearance
#: (cpc, default) a single revolution's crank-end peak scatters with σ 0.57–0.62 % (up to
#: 1.9 %) about the steady mean, the motor-end peak with σ 0.18 %; without clearance
#: (ideal, sbc) both σ ≤ 0.08 %. Against a 5-revolution reference (itself ± 0.28 %) a 2 %
#: tolerance called 7 of 244 settled records "not settled" or settled late (2–5 s runs of
#: default, ideal, sbc, cpc, mc-linear cut at every revolution end from 1.2 s on; 6 of
#: them cpc: a +1.5 % revolution against a reference 0.5 % low); 2.5 % (≈ 3.7 σ) none.
#: The start-up lifts the motor-end peak 36–44 % in the first three revolutions, 8–12 %
#: at 0.16–0.28 s and still 2.1–3.3 % at 0.36–0.44 s in every embedded case; with 2.5 %
#: those runs settle at 0.40–0.44 s.
SETTLE_TOL = 0.025

#: Tolerance of a revolution's mean speed against the mean over the last N_REF
#: revolutions, as a share of those revolutions' mean speed ripple ω_max − ω_min (not of
#: the speed: a drift of the mean speed across the window adds to ω_max − ω_min, so a
#: drift within ± 2 % of the ripple adds at most ≈ 4 % to ζ = (ω_max − ω_min)/ω_mean, no
#: more than one window's chaotic scatter with pin clearance). Measured on the
#: default train: the start-up moves a revolution's mean speed by up to 0.11 rad/s (twice
#: the 0.05 rad/s this allows; the speed settles by 0.2 s, before the torques), a settled
#: run's by < 0.005 rad/s.
SPEED_TOL = 0.02

#: Revolutions of the reference at the end of the record: five average the chaotic scatter
#: of the pin-clearance train (a 5-revolution mean of the crank-end peak is known to
#: ≈ 0.28 %, well inside SETTLE_TOL) and still leave a 0.3 s run (7 revolutions) two
#: revolutions before the reference to judge.
N_REF = 5

#: Whole revolutions ζ of a train with pin clearance (any CrankTrain clearance_i > 0)
#: needs: the motion is chaotic, one revolution's ζ scatters ≈ 4 % and one 10-revolution
#: window's ζ by several % (README "Reading ζ"); over 100 revolutions the mean is known to
#: ≈ 0.45 %.
ZETA_MIN_REVS = 100

#: The criterion in words (summary.json ``window.criterion``)
CRITERION = (f"settled from the first whole revolution (counted on the crank angle) after which every "
             f"revolution's peak |T_motor_end| and peak |T_crank_end| are within {100 * SETTLE_TOL:g} % of their means "
             f"over the record's last {N_REF} whole revolutions and its mean crankshaft speed is off those "
             f"revolutions' mean speed by at most {100 * SPEED_TOL:g} % of their speed ripple (omega_max - omega_min)")


class WindowError(ValueError):
    """An analysis start that leaves no window (names the start and the record)."""


@dataclass
class Settling:
    """What :func:`settle` found."""
    settled_at_s: float | None      # start of the first settled revolution; None: not settled
    revolution: int | None          # its index (0: the record's first revolution)
    n_revolutions: int              # whole revolutions of the record
    reason: str = ""                # why not settled ('' when settled)


@dataclass
class Window:
    """The analysis window of a run."""
    t_u: np.ndarray                 # uniform samples over the window, samples_per_rev per revolution
    f0: float                       # Hz, fundamental from the mean speed of the record's second half
    mask: np.ndarray                # the raw samples inside the window
    start_s: float
    end_s: float
    revolutions: int
    settling: Settling
    explicit: bool = False          # the start was given (analysis_start)
    shortened: bool = False         # fewer than the last n_rev revolutions: settled late, or not settled
    warnings: list[str] = field(default_factory=list)

    @property
    def settled_at_s(self) -> float | None:
        return self.settling.settled_at_s

    def as_dict(self) -> dict:
        """``start_s``, ``end_s`` [s], ``revolutions``, ``settled_at_s`` [s] or None,
        ``criterion`` (text) — summary.json's ``window``."""
        s = self.settling.settled_at_s
        return {"start_s": float(self.start_s), "end_s": float(self.end_s), "revolutions": int(self.revolutions),
                "settled_at_s": None if s is None else float(s), "criterion": CRITERION}


#: units of :meth:`Window.as_dict`'s numeric keys
WINDOW_UNITS = {"start_s": "s", "end_s": "s", "revolutions": "-", "settled_at_s": "s"}


def _angle_from_speed(time: np.ndarray, omega: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(0.5 * (omega[1:] + omega[:-1]) * np.diff(time))])


def revolution_bounds(time: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Start times of the record's whole revolutions and the end of the last, shape (N + 1,):
    revolution k runs from the instant the angle has turned k·2π past ``angle[0]``
    (linear interpolation between samples; either sense of rotation)."""
    time = np.asarray(time, dtype=float)
    turn = (np.asarray(angle, dtype=float) - angle[0]) / (2 * np.pi)
    if turn[-1] < 0:
        turn = -turn
    turn = np.maximum.accumulate(turn)
    n = math.floor(turn[-1] + 1e-9)
    return np.interp(np.arange(n + 1, dtype=float), turn, time)


def per_revolution(time, bounds, omega, signals: dict) -> tuple[dict, np.ndarray, np.ndarray]:
    """Per revolution of ``bounds``: the peak |y| of each signal (over the samples in
    [start, end]), the time-mean speed (the integral of the piecewise-linear speed over
    the revolution / its duration) and the speed ripple max − min of its samples."""
    time = np.asarray(time, dtype=float)
    omega = np.asarray(omega, dtype=float)
    n = len(bounds) - 1
    i0 = np.searchsorted(time, bounds[:-1] - 1e-12, side="left")
    i1 = np.maximum(np.searchsorted(time, bounds[1:] + 1e-12, side="right"), i0 + 1)
    peaks = {name: np.array([np.max(np.abs(np.asarray(y)[a:b])) for a, b in zip(i0, i1)])
             for name, y in signals.items()}
    cum = _angle_from_speed(time, omega)
    c = np.interp(bounds, time, cum)
    mean = (c[1:] - c[:-1]) / np.diff(bounds) if n else np.zeros(0)
    ripple = np.array([np.ptp(omega[a:b]) for a, b in zip(i0, i1)])
    return peaks, mean, ripple


def settle(time, angle, omega, torques: dict) -> Settling:
    """The steady-state criterion of the module docstring on one record.

    Parameters
    ----------
    time : ndarray
        Sample times [s], increasing.
    angle : ndarray
        Crank angle [rad] (unwrapped), e.g. ``crank.theta_1``.
    omega : ndarray
        Crankshaft speed [rad/s], e.g. ``crank.omegaj_1``.
    torques : dict of str to ndarray
        The coupling torques [N·m] by name (each revolution's peak |T| is judged).

    Returns
    -------
    Settling
        The settled start (None: not settled, with the reason).
    """
    time = np.asarray(time, dtype=float)
    b = revolution_bounds(time, angle)
    n = len(b) - 1
    if n < N_REF:
        return Settling(None, None, n, f"the record holds {n} whole revolution(s), fewer than the {N_REF} "
                                       "the criterion compares against")
    peaks, mean, ripple = per_revolution(time, b, omega, torques)
    last_bad, why = -1, ""
    for name, p in peaks.items():
        ref = float(np.mean(p[-N_REF:]))
        dev = p / ref - 1.0 if ref > 0 else np.where(p > 0, np.inf, 0.0)
        bad = np.flatnonzero(np.abs(dev) > SETTLE_TOL)
        if bad.size and bad[-1] > last_bad:
            k = int(bad[-1])
            last_bad, why = k, (f"peak |{name}| of the revolution at {b[k]:.3f} s is {100 * dev[k]:+.1f} % off "
                                f"the mean of the last {N_REF} revolutions (tolerance {100 * SETTLE_TOL:g} %)")
    ref = float(np.mean(mean[-N_REF:]))
    tol = SPEED_TOL * max(float(np.mean(ripple[-N_REF:])), 1e-9 * abs(ref))
    bad = np.flatnonzero(np.abs(mean - ref) > tol)
    if bad.size and bad[-1] > last_bad:
        k = int(bad[-1])
        last_bad, why = k, (f"the mean speed of the revolution at {b[k]:.3f} s is {mean[k] - ref:+.3f} rad/s off "
                            f"the mean of the last {N_REF} revolutions (tolerance {tol:.3f} rad/s, "
                            f"{100 * SPEED_TOL:g} % of their speed ripple)")
    first = last_bad + 1
    if first > n - N_REF:
        return Settling(None, None, n, why)
    return Settling(float(b[first]), first, n)


def has_clearance(system) -> bool:
    """Whether a CrankTrain component of ``system`` has a crosshead-pin clearance_i > 0
    (the FMU's default is the ideal joint)."""
    for comp in getattr(system, "components", {}).values():
        if str(getattr(comp, "fmu", "")).removesuffix(".fmu").rsplit("/", 1)[-1] != "CrankTrain":
            continue
        for k, v in comp.parameters.items():
            if k == "clearance" or k.startswith("clearance_"):
                for x in (v if isinstance(v, (list, tuple)) else [v]):
                    try:
                        if float(x) > 0:
                            return True
                    except (TypeError, ValueError):
                        pass
    return False


def _uniform(start: float, n: int, T0: float, samples_per_rev: int) -> np.ndarray:
    return start + np.arange(n * samples_per_rev) * (T0 / samples_per_rev)


def check_start(analysis_start, time: np.ndarray, T0: float) -> tuple[float, int]:
    """``analysis_start`` [s] and the whole revolutions of period ``T0`` from it to the end of
    ``time``; WindowError when it is not a number, before the record, at or past its end,
    or leaves less than one revolution."""
    try:
        T = float(analysis_start)
    except (TypeError, ValueError):
        raise WindowError(f"analysis start {analysis_start!r}: not a number of seconds") from None
    t0, t1 = float(time[0]), float(time[-1])
    if not math.isfinite(T) or T < t0:
        raise WindowError(f"analysis start {T:g} s: must be a time of the record, {t0:g} s or later")
    if T >= t1:
        raise WindowError(f"analysis start {T:g} s: at or after the end of the record ({t1:g} s)")
    n = math.floor((t1 - T) / T0 + 1e-9)
    if n < 1:
        raise WindowError(f"analysis start {T:g} s leaves {t1 - T:.4g} s to the end of the record ({t1:g} s), "
                          f"less than one revolution ({T0:.4g} s)")
    return T, n


def window_of(time, omega, angle, torques: dict, n_rev: int = 10, analysis_start: float | None = None,
              samples_per_rev: int = 256, clearance: bool = False) -> Window:
    """The analysis window of one record (arrays; :func:`analysis_window` takes a Result).

    Parameters
    ----------
    time, omega, angle : ndarray
        Sample times [s], crankshaft speed [rad/s], crank angle [rad] (None: the integral
        of ``omega``).
    torques : dict of str to ndarray
        The coupling torques [N·m] the criterion judges.
    n_rev : int
        Revolutions of the default window (the last ``n_rev`` whole ones).
    analysis_start : float, optional
        Start of the window [s]: all whole revolutions from it to the end.
    samples_per_rev : int
        Uniform samples per revolution of :attr:`Window.t_u`.
    clearance : bool
        The train has pin clearance (ζ needs :data:`ZETA_MIN_REVS` revolutions).

    Raises
    ------
    WindowError
        ``analysis_start`` leaves no whole revolution (:func:`check_start`).
    """
    time = np.asarray(time, dtype=float)
    omega = np.asarray(omega, dtype=float)
    angle = _angle_from_speed(time, omega) if angle is None else np.asarray(angle, dtype=float)
    st = settle(time, angle, omega, torques)
    t_u, f0, mask = metrics.steady_window(time, omega, n_rev, samples_per_rev)
    T0 = 1.0 / f0
    explicit, shortened = analysis_start is not None, False
    end = float(time[-1])
    if explicit:
        start, n = check_start(analysis_start, time, T0)
        t_u = _uniform(start, n, T0, samples_per_rev)
        end = start + n * T0
        mask = (time >= start - 1e-12) & (time <= end + 1e-12)
    elif st.settled_at_s is not None and st.settled_at_s > t_u[0] + 1e-12:
        n = max(1, math.floor((end - st.settled_at_s) / T0 + 1e-9))
        start = end - n * T0
        t_u = _uniform(start, n, T0, samples_per_rev)
        mask = time >= start - 1e-12
        shortened = True
    elif st.settled_at_s is None and st.n_revolutions >= N_REF and len(t_u) > N_REF * samples_per_rev:
        # not settled: the revolutions closest to steady state, the criterion's reference
        # (a run just short of settling then gets about the window of one just settled,
        # not one reaching back into the start-up)
        start = end - N_REF * T0
        t_u = _uniform(start, N_REF, T0, samples_per_rev)
        mask = time >= start - 1e-12
        shortened = True
    n = len(t_u) // samples_per_rev
    win = Window(t_u, f0, mask, float(t_u[0]), end, n, st, explicit, shortened)
    win.warnings = _warnings(win, n_rev, clearance)
    return win


def analysis_window(result, prefix: str = "crank", n_rev: int = 10, analysis_start: float | None = None,
                    samples_per_rev: int = 256, clearance: bool = False) -> Window:
    """:func:`window_of` on a Result (or anything with ``.time``, ``[name]`` and ``in``): the
    speed ``<prefix>.omegaj_1``, the angle ``<prefix>.theta_1`` (if recorded) and the
    torques ``<prefix>.T_motor_end``, ``<prefix>.T_crank_end``."""
    om = result[f"{prefix}.omegaj_1"]
    angle = result[f"{prefix}.theta_1"] if f"{prefix}.theta_1" in result else None
    torques = {n: result[f"{prefix}.{n}"] for n in ("T_motor_end", "T_crank_end")}
    return window_of(result.time, om, angle, torques, n_rev, analysis_start, samples_per_rev, clearance)


def _warnings(w: Window, n_rev: int, clearance: bool) -> list[str]:
    out = []
    s = w.settling
    span = f"{w.start_s:.3f}–{w.end_s:.3f} s"
    if s.settled_at_s is None:
        cut = (f"; the window is cut to the last {w.revolutions} revolutions (of {n_rev}), the closest to steady "
               "state" if w.shortened else "")
        out.append(f"the analysis window {span} overlaps the start-up: the run has not settled ({s.reason}); "
                   f"its metrics include the start-up transient{cut} (run longer: --stop-time)")
    elif w.start_s < s.settled_at_s:
        out.append(f"the analysis window {span} starts before the run settled at {s.settled_at_s:.3f} s: "
                   "its metrics include the start-up transient")
    if w.shortened and s.settled_at_s is not None:
        out.append(f"the analysis window {span} holds {w.revolutions} revolutions, not the last {n_rev}: it "
                   f"starts where the run settled ({s.settled_at_s:.3f} s)")
    if clearance and w.revolutions < ZETA_MIN_REVS:
        out.append(f"zeta over {w.revolutions} revolutions: with pin clearance the motion is chaotic and one "
                   f"window's zeta scatters by several % (README \"Reading ζ\"); compare zeta over "
                   f">= {ZETA_MIN_REVS} revolutions (a longer run with --analysis-start)")
    return out


def from_dict(time: np.ndarray, window: dict, f0: float, samples_per_rev: int = 256):
    """(t_u, mask) of a window given as :meth:`Window.as_dict` (e.g. summary.json's)."""
    time = np.asarray(time, dtype=float)
    n = int(window["revolutions"])
    t_u = _uniform(float(window["start_s"]), n, 1.0 / f0, samples_per_rev)
    mask = (time >= window["start_s"] - 1e-12) & (time <= window["end_s"] + 1e-12)
    return t_u, mask


def start_problem(analysis_start: float, start_time: float, stop_time: float, rpm: float) -> str | None:
    """Why ``analysis_start`` [s] cannot open a window in a run from ``start_time`` to
    ``stop_time`` [s] at about ``rpm`` (a revolution 60/rpm s), or None when it can —
    checked before the run; :func:`check_start` checks against the record after it."""
    T = float(analysis_start)
    if not math.isfinite(T):
        return "must be a finite number of seconds"
    if T < max(0.0, start_time):
        return f"must be >= {max(0.0, start_time):g} s (the run starts at {start_time:g} s)"
    if T >= stop_time:
        return f"must be before the stop time, {stop_time:g} s"
    rev = 60.0 / rpm if rpm > 0 else math.inf
    if stop_time - T < rev:
        return (f"leaves {stop_time - T:.4g} s before the stop time {stop_time:g} s, less than one revolution "
                f"({rev:.4g} s at {rpm:g} rpm)")
    return None
