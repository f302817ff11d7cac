"""How an FMU's inputs are computed from the outputs: the one input gathering.

An input connected with extrapolation 0 holds its source's value; with extrapolation 1
it gets the source's *mid-step* value over the consumer's step: of the interpolant
when the source has already stepped to t + h (a Gauss–Seidel source stepped earlier in
the sweep, or every source in an iterative corrector), else of the line through the
source's last two points. Every algorithm writes an FMU's ``in_buf`` through
:func:`gather` (single-rate: fixed step, iterative, variable step) or
:func:`gather_multirate` (per-output step times).

The arithmetic of each rule is kept exactly as the algorithms had it (``1.5·y − 0.5·y_prev``
for equal steps, which the compiled loop repeats in C, ``y + (y − y_prev)·r`` for unequal
ones, the multi-rate time weights), so the records stay bit-identical; algebraically
equal forms would differ in the last bit.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .instance import Instance


def gather(inst: Instance, Y: np.ndarray, Y_start: np.ndarray, Y_prev: np.ndarray, *, have_prev: bool,
           gauss_seidel: bool = False, ratio: float | None = None, stepped: bool = False) -> None:
    """Write the inputs of ``inst`` for a step from t to t + h into ``inst.in_buf``.

    Parameters
    ----------
    inst : Instance
        The consumer.
    Y : ndarray
        The outputs now: at t, or at t + h for the sources that already stepped.
    Y_start, Y_prev : ndarray
        The outputs at t (the step start) and at the previous communication point.
    have_prev : bool
        ``Y_prev`` holds a previous point (not on the first step): without it an
        extrapolated input from a source at t holds its value.
    gauss_seidel : bool
        Sources marked ``inst.in_fresh`` already stepped in this sweep (their value in
        ``Y`` is at t + h).
    ratio : float, optional
        Unequal steps (variable step): ``0.5·h / h_prev``, the extrapolant
        ``y + (y − y_prev)·ratio``. None: equal steps, ``1.5·y − 0.5·y_prev``.
    stepped : bool
        Every source is at t + h (an iterative corrector sweep): held inputs take the
        value at t, extrapolated ones the interpolant's mid-step value.
    """
    if not inst.n_in:
        return
    src = inst.in_src
    if stepped:
        y0 = Y_start[src]
        if inst.any_extrap:
            y0 = np.where(inst.in_extrap, 0.5 * (y0 + Y[src]), y0)
        inst.in_buf[:] = y0
        return
    y = Y[src]
    if inst.any_extrap:
        if ratio is not None:
            y0 = Y_start[src]
            ext = y0 + (y0 - Y_prev[src]) * ratio if have_prev else y0
            mid = np.where(inst.in_fresh, 0.5 * (y + y0), ext) if gauss_seidel else ext
            y = np.where(inst.in_extrap, mid, y)
        elif gauss_seidel and inst.in_fresh.any():
            ys = Y_start[src]
            yp = Y_prev[src] if have_prev else ys
            mid = np.where(inst.in_fresh, 0.5 * (y + ys), 1.5 * y - 0.5 * yp)
            y = np.where(inst.in_extrap, mid, y)
        elif have_prev:
            y = np.where(inst.in_extrap, 1.5 * y - 0.5 * Y_prev[src], y)
    inst.in_buf[:] = y


def gather_multirate(inst: Instance, Y: np.ndarray, Y_a: np.ndarray, t_a: np.ndarray, t_b: np.ndarray,
                     t: float, H: float) -> None:
    """Write the inputs of ``inst`` for its step from t over H when every output has its
    own step times: ``Y`` holds each output at ``t_b``, ``Y_a`` at ``t_a`` (its source's
    last step start).

    A source already past t is interpolated between its two points at the middle of the
    consumer's step (at most at ``t_b``); a source at t is held (extrapolation 0) or
    extrapolated from its own last two points to the middle of the step (1).
    """
    if not inst.n_in:
        return
    S = inst.in_src
    yb, ya, ta, tb = Y[S], Y_a[S], t_a[S], t_b[S]
    span = tb - ta
    eps = 1e-12 * max(1.0, abs(t))
    ahead = tb > t + eps
    tau = np.where(ahead, np.minimum(t + 0.5 * H, tb), t + 0.5 * H)
    use = (ahead | inst.in_extrap) & (span > 0)
    w = np.where(use, (tau - tb) / np.where(span > 0, span, 1.0), 0.0)
    inst.in_buf[:] = yb + (yb - ya) * w
