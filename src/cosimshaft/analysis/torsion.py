r"""Torsional metrics of the coupling and the coupling–crankshaft section (paper §3.2.2–3.2.3).

* **Coupling torque** at both ends (``T_motor_end``: the motor-shaft section, where the
  paper's strain gauge sits; ``T_crank_end``: the hub → crankshaft section) and their
  difference ΔT = T_motor_end − T_crank_end [N·m].
* **Lag rate** (§3.2.2): the share of the integral area of ΔT(t) that lies above zero,
  A₊ / (A₊ + A₋) with A₊ = ∫ max(ΔT, 0) dt, A₋ = ∫ max(−ΔT, 0) dt [-]. The paper gives
  54.5 % without and 58.4 % with pin clearance (Fig. 7c).
* **Angular displacement** of the coupling–crankshaft section: the torsional vibration
  angle, i.e. the crank angle of throw 1 minus the uniform rotation at the window's
  mean speed, φ_v(t) = θ(t) − θ(t_a) − Ω·(t − t_a) with Ω = (θ(t_b) − θ(t_a))/(t_b − t_a)
  over whole revolutions [t_a, t_b] (exact for any perturbation periodic in the
  revolution, unlike a least-squares line), taken about its window mean. Its
  **amplitude** is half its peak-to-peak value over the window [rad].
* **Phase trajectory** (Fig. 8): (φ_v, ω) over the window, ω the crankshaft speed.
* **Closure test** (periodic vs quasi-periodic): the trajectory closes after k
  revolutions when the state one k-period later is the same state:
  gap_k = RMS_t ‖(s(t + kT0) − s(t)) / range(s)‖ (each coordinate scaled by its range over
  the window). The motion is *periodic* with period k revolutions for the smallest
  k ≤ k_max with gap_k ≤ tol, else *quasi-periodic*.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import metrics
from . import window as window_mod

T_MOTOR = "crank.T_motor_end"
T_CRANK = "crank.T_crank_end"
ANGLE = "crank.theta_1"         # crank angle of throw 1 (unwrapped), next to the coupling
OMEGA = "crank.omegaj_1"        # crankshaft speed at the coupling-side journal


def positive_area_share(t: np.ndarray, y: np.ndarray) -> float:
    """A₊ / (A₊ + A₋) of a sampled signal, integrating the piecewise-linear interpolant
    exactly (each interval split at its zero crossing). 0.5 for y ≡ 0 (no area)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.shape != y.shape or t.ndim != 1 or len(t) < 2:
        raise ValueError(f"lag rate: time and signal must be 1-D of one length >= 2 "
                         f"(got {t.shape} and {y.shape})")
    h = np.diff(t)
    y0, y1 = y[:-1], y[1:]
    pos = np.zeros_like(h)
    neg = np.zeros_like(h)
    same = y0 * y1 >= 0
    # intervals without a sign change: trapezoid, to the side of the sign
    trap = 0.5 * (y0 + y1) * h
    pos[same] = np.where(trap[same] > 0, trap[same], 0.0)
    neg[same] = np.where(trap[same] < 0, -trap[same], 0.0)
    # sign change: two triangles split at the crossing
    c = ~same
    a, b, hc = y0[c], y1[c], h[c]
    ta = hc * np.abs(a) / (np.abs(a) + np.abs(b))
    tri_a = 0.5 * np.abs(a) * ta
    tri_b = 0.5 * np.abs(b) * (hc - ta)
    pos[c] = np.where(a > 0, tri_a, tri_b)
    neg[c] = np.where(a > 0, tri_b, tri_a)
    Ap, An = float(pos.sum()), float(neg.sum())
    return 0.5 if Ap + An == 0 else Ap / (Ap + An)


def lag_rate(t: np.ndarray, T_motor: np.ndarray, T_crank: np.ndarray) -> float:
    """Lag rate of the crank-end torque (§3.2.2): positive-area share of T_motor − T_crank."""
    return positive_area_share(t, np.asarray(T_motor) - np.asarray(T_crank))


#: the paper's lag-rate window (§3.2.2, Fig. 7(c)): its "second period", the record's
#: second revolution from the start — a start-up figure: in steady running only the hubs'
#: inertia torque lies between the two sections and the share is 50 %
PAPER_LAG_REVOLUTION = 2


def start_up_lag_rate(result, revolution: int = PAPER_LAG_REVOLUTION) -> float:
    """Lag rate over the record's ``revolution``-th revolution of throw 1's crank angle
    from its start (the paper's window), the window's ends interpolated.

    Parameters
    ----------
    result : Result
        A run with ``crank.theta_1`` [rad, unwrapped], ``crank.T_motor_end`` and
        ``crank.T_crank_end`` [N·m].
    revolution : int
        1-based revolution counted from the record's first sample.

    Returns
    -------
    float
        The positive-area share [-] of T_motor − T_crank over that revolution.

    Raises
    ------
    ValueError
        The record holds fewer than ``revolution`` revolutions.
    """
    t = result.time
    turns = (result[ANGLE] - result[ANGLE][0]) / (2 * np.pi)
    if not turns[-1] >= revolution:
        raise ValueError(f"lag rate over revolution {revolution}: the record holds only "
                         f"{turns[-1]:.2f} revolutions")
    t_a, t_b = np.interp([revolution - 1, revolution], turns, t)
    inside = (t > t_a) & (t < t_b)
    tw = np.concatenate([[t_a], t[inside], [t_b]])
    return lag_rate(tw, np.interp(tw, t, result[T_MOTOR]), np.interp(tw, t, result[T_CRANK]))


def vibration_angle(t_u: np.ndarray, time: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Torsional vibration angle [rad] on the uniform window ``t_u`` (whole revolutions,
    as from :func:`metrics.steady_window`): the angle minus its mean-speed rotation, about
    its mean over the window."""
    dt = t_u[1] - t_u[0]
    t_a, t_b = t_u[0], t_u[-1] + dt          # the window spans n·T0 = len(t_u)·dt
    th_a, th_b = np.interp([t_a, t_b], time, angle)
    slope = (th_b - th_a) / (t_b - t_a)
    v = np.interp(t_u, time, angle) - th_a - slope * (t_u - t_a)
    return v - np.mean(v)


def amplitude(y: np.ndarray) -> float:
    """Half the peak-to-peak value."""
    return 0.5 * float(np.max(y) - np.min(y))


@dataclass
class Closure:
    periodic: bool
    period_revs: int      # k of the closing period (0 if quasi-periodic)
    gaps: list            # gap_k for k = 1..k_max
    tol: float

    @property
    def verdict(self) -> str:
        if not self.gaps:
            return "undetermined (window shorter than 2 revolutions)"
        return (f"periodic ({self.period_revs} rev)" if self.periodic else "quasi-periodic")


def closure_test(states: np.ndarray, samples_per_rev: int, k_max: int = 3, tol: float = 0.02) -> Closure:
    """Closure of a trajectory sampled uniformly, ``samples_per_rev`` samples per revolution.

    ``states``: (N, d) array, e.g. columns (φ_v, ω). See the module docstring for gap_k."""
    s = np.asarray(states, dtype=float)
    if s.ndim == 1:
        s = s[:, None]
    rng = np.ptp(s, axis=0)
    rng[rng == 0] = 1.0
    s = s / rng
    gaps = []
    for k in range(1, k_max + 1):
        lag = k * samples_per_rev
        if lag >= len(s):
            break
        d = s[lag:] - s[:-lag]
        gaps.append(float(np.sqrt(np.mean(np.sum(d * d, axis=1)))))
    for k, g in enumerate(gaps, 1):
        if g <= tol:
            return Closure(True, k, gaps, tol)
    return Closure(False, 0, gaps, tol)


def section_analysis(result, n_rev: int = 10, samples_per_rev: int = 256, window=None,
                     analysis_start: float | None = None) -> dict:
    """Torques, lag rate, vibration angle, phase trajectory and closure of one run's
    analysis window (``window``, a :class:`~cosimshaft.analysis.window.Window`; by default
    :func:`~cosimshaft.analysis.window.analysis_window` of ``n_rev`` and
    ``analysis_start``). Returns arrays (``t_u``, ``T_motor``, ``T_crank``, ``dT``,
    ``angle_v``, ``omega_u``) and scalars (``f0``, ``n_rev``, ``lag_rate``, ``zeta``,
    ``angular_amplitude`` [rad], ``closure``) and the ``window``."""
    t = result.time
    om = result[OMEGA]
    if window is None:
        window = window_mod.analysis_window(result, "crank", n_rev, analysis_start, samples_per_rev)
    t_u, f0, mask = window.t_u, window.f0, window.mask
    n = int(round(len(t_u) / samples_per_rev))
    Tm = np.interp(t_u, t, result[T_MOTOR])
    Tc = np.interp(t_u, t, result[T_CRANK])
    om_u = np.interp(t_u, t, om)
    ang = vibration_angle(t_u, t, result[ANGLE])
    return {
        "t_u": t_u, "f0": f0, "n_rev": n, "mask": mask,
        "T_motor": Tm, "T_crank": Tc, "dT": Tm - Tc, "angle_v": ang, "omega_u": om_u,
        "lag_rate": lag_rate(t_u, Tm, Tc),
        "zeta": metrics.nonuniformity(om[mask]),
        "angular_amplitude": amplitude(ang),
        "closure": closure_test(np.column_stack([ang, om_u]), samples_per_rev),
        "window": window,
    }
