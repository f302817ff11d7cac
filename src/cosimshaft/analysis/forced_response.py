"""The crank-end torque orders of a run predicted by the frequency-domain forced response
of the linearised spinning FE body (:mod:`cosimshaft.physics.body_modal`) under the run's
own loads: each throw's rod force on its pin, g·(F_gas − m_rec·a_piston) (g = ∂s/∂P of
the slider-crank at the rigidly turning pin), turned into the body frame and split into
orders over the run's last whole revolutions; the order-0 load adds the body's unbalance
and drag; Hill's method keeps the films' anisotropy (:func:`body_modal.periodic_forced_response`).

What it leaves out: the reciprocating masses' variable inertia (the train carries their
mean), gravity and the films' static forces. With m_rec = 0 the prediction of each order
is within a few % of the co-simulation; with the machine's m_rec the amplitudes near the
second torsional mode are off by up to 2× (variable inertia), while the films' *change* of
each order (film run over rigid-journal run) still holds (README, "Modes of the spinning
FE body").
"""
from __future__ import annotations

import math

import numpy as np

from cosimshaft.physics import body_modal as bm

from .metrics import order_phasors

N_REV = 10


def _orders(t, y, f0, max_order) -> np.ndarray:
    """Complex amplitudes of orders 0…max_order over the last N_REV revolutions."""
    orders, Y = order_phasors(t, y, f0, N_REV)
    return Y[[int(np.argmin(np.abs(orders - k))) for k in range(max_order + 1)]]


def _rot(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]]) if np.ndim(a) == 0 else np.moveaxis(np.array([[c, -s], [s, c]]), -1, 0)


def _time(result) -> np.ndarray:
    """A Result's time axis, or a mapping's ``time`` column."""
    return np.asarray(result.time if hasattr(result, "time") else result["time"])


def rigid_frame_angle(result, crank: str, p, f0: float) -> np.ndarray:
    """The frame angle of the rigid rotation the body is linearised about: Ωt plus the
    mean phase of the crank's ``theta_1`` output (less throw 1's phase) over the last
    N_REV revolutions [rad] — the vibration left out, it is the response."""
    t = _time(result)
    omega = 2 * math.pi * f0
    th = np.asarray(result[f"{crank}.theta_1"]) - math.radians(p.crank_phase_deg[0] - p.cylinder_angle_deg[0])
    win = t >= t[-1] - N_REV / f0 - 1e-12
    phase = np.angle(np.mean(np.exp(1j * (th[win] - omega * t[win]))))
    return omega * t + phase


def pin_loads_body_frame(result, crank: str, gas: str, builder: bm.BodyTrainBuilder, throw: int, f0: float):
    """The rod force on crank pin ``throw`` (0-based) over the run, in the body frame
    [N], shape (len(time), 2), the pin turning rigidly (:func:`rigid_frame_angle`)."""
    p = builder.spec.crank
    th = rigid_frame_angle(result, crank, p, f0)
    cyl = math.radians(p.cylinder_angle_deg[throw])
    x0 = builder.body.pin_x0[builder.pins[throw]]
    R = _rot(th - cyl)                                        # cylinder frame ← body frame
    P = R @ x0
    g = np.stack([np.ones(len(th)), -P[:, 1] / np.sqrt(p.l ** 2 - P[:, 1] ** 2)], axis=1)
    F = g * (np.asarray(result[f"{gas}.F_gas_{throw + 1}"])
             - p.m_rec[throw] * np.asarray(result[f"{crank}.a_{throw + 1}"]))[:, None]
    return np.einsum("nji,nj->ni", R, F)


def predicted_crank_end_orders(result, crank: str, gas: str, builder: bm.BodyTrainBuilder, case: str,
                               rpm: float, max_order: int = 12, n_harmonics: int = 14) -> dict:
    """Predicted and co-simulated crank-end torque orders of a run.

    Parameters
    ----------
    result : cosim Result, or mapping of str to ndarray
        The run (its time axis, ``{crank}.theta_1``, ``{crank}.a_i``,
        ``{crank}.T_crank_end``, ``{gas}.F_gas_i``).
    crank, gas : str
        The CrankTrain and GasForce component names.
    builder : body_modal.BodyTrainBuilder
        The body train builder of the run's parameters.
    case : str
        The run's case (rigid, SBC, …; the pins must be ideal: rigid or SBC).
    rpm : float
        The running speed [rpm].
    max_order, n_harmonics : int
        Orders returned; harmonics of the Hill solve.

    Returns
    -------
    dict
        ``predicted`` and ``simulated``: complex amplitudes [N·m] of orders 1…max_order
        (phase at the window's start), ``window``: (start, end) [s].
    """
    if bm.CASES[case][1]:
        raise ValueError(f"case {case}: the prediction takes ideal pins (rigid or SBC)")
    t = _time(result)
    f0 = rpm / 60.0
    tr = builder.train(case, rpm)
    loads = {0: builder.running_load(tr)}
    for i in range(len(builder.pins)):
        Fb = pin_loads_body_frame(result, crank, gas, builder, i, f0)
        Yx, Yy = _orders(t, Fb[:, 0], f0, n_harmonics), _orders(t, Fb[:, 1], f0, n_harmonics)
        for k in range(n_harmonics + 1):
            v = bm.pin_load(builder, tr, i, [Yx[k], Yy[k]])
            loads[k] = loads.get(k, 0) + (v.real if k == 0 else v)
    t0 = t[-1] - N_REV / f0
    theta0 = float(np.interp(t0, t, rigid_frame_angle(result, crank, builder.spec.crank, f0)))
    z = bm.periodic_forced_response(builder, tr, loads, theta0, n_harmonics)
    omega = 2 * math.pi * f0
    pred = np.array([bm.crank_end_torque(builder.spec, tr, k * omega, z[k]) for k in range(1, max_order + 1)])
    Y = _orders(t, np.asarray(result[f"{crank}.T_crank_end"]), f0, max_order)
    return {"predicted": pred, "simulated": Y[1:], "window": (t0, float(t[-1]))}
