"""The crank-end torque orders of a run predicted by the frequency-domain forced response
of the same crank train, linearised along its rigid rotation
(:func:`cosimshaft.physics.crank_train.periodic.periodic_response`: Hill's method on the
stepper's own Jacobian, the reciprocating masses' variable inertia and the films'
anisotropy kept), under the run's gas forces as functions of the crank angle.

For ideal crosshead pins on rigid journals or on linear films (the OilFilmBearing FMU's
``mode = "linear"``, rub out of reach): measured on the fe body at 1486 rpm, every order
of the crank-end torque above 2 % of the largest within 2 % of the co-simulation
(README, "Modes of the spinning FE body").
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from cosimshaft.physics.crank_train import periodic

from .metrics import integer_order_phasors

N_REV = 10
GAS_ORDERS = 40


def _time(result) -> np.ndarray:
    """A Result's time axis, or a mapping's ``time`` column."""
    return np.asarray(result.time if hasattr(result, "time") else result["time"])


def _orders(t, y, f0, max_order) -> np.ndarray:
    """Complex amplitudes of orders 0…max_order over the last N_REV revolutions."""
    return integer_order_phasors(t, y, f0, N_REV, max_order)


def rigid_frame_angle(result, crank: str, p, f0: float) -> np.ndarray:
    """The crank angle of the rigid rotation the train is linearised about: Ωt plus the
    mean phase of the crank's ``theta_1`` output (less throw 1's phase) over the last
    N_REV revolutions [rad] — the vibration left out, it is the response."""
    t = _time(result)
    omega = 2 * math.pi * f0
    th = np.asarray(result[f"{crank}.theta_1"]) - math.radians(p.crank_phase_deg[0] - p.cylinder_angle_deg[0])
    win = t >= t[-1] - N_REV / f0 - 1e-12
    return omega * t + np.angle(np.mean(np.exp(1j * (th[win] - omega * t[win]))))


def gas_force_of_angle(result, crank: str, gas: str, p, f0: float):
    """The run's gas forces as a function of the crank angle: their orders 0…GAS_ORDERS
    over the last N_REV revolutions, θ → [F_gas_i] [N]."""
    t = _time(result)
    theta0 = float(np.interp(t[-1] - N_REV / f0, t, rigid_frame_angle(result, crank, p, f0)))
    series = [_orders(t, np.asarray(result[f"{gas}.F_gas_{i + 1}"]), f0, GAS_ORDERS) for i in range(len(p.m_rec))]
    k = np.arange(GAS_ORDERS + 1)
    return lambda theta: [float(np.real(np.sum(Y * np.exp(1j * k * (theta - theta0))))) for Y in series]


def predicted_crank_end_orders(result, system, max_order: int = 12, n_harmonics: int = 14) -> dict:
    """Predicted and co-simulated crank-end torque orders of a run.

    Parameters
    ----------
    result : cosim Result, or mapping of str to ndarray
        The run (its time axis, ``{crank}.theta_1``, ``{crank}.T_crank_end``,
        ``{gas}.F_gas_i``).
    system : System
        Its scenario: one CrankTrain and one GasForce component; the journals rigid, or on
        OilFilmBearing components in ``mode = "linear"`` (one per bearing port, in order).
    max_order, n_harmonics : int
        Orders returned; harmonics of the Hill solve.

    Returns
    -------
    dict
        ``predicted`` and ``simulated``: magnitudes [N·m] of orders 1…max_order.

    Raises
    ------
    ValueError
        A bearing not in linear mode, pin clearance, or from the linearisation.
    """
    from cosimshaft.physics import modal
    from cosimshaft.physics.bearing_short import FILM_DEFAULTS as DEFAULTS

    comps = system.components
    crank = next(n for n, c in comps.items() if c.fmu == "CrankTrain")
    gas = next(n for n, c in comps.items() if c.fmu == "GasForce")
    spec, rpm = modal.spec_from_system(system)
    f0 = rpm / 60.0
    p = replace(spec.crank, omega0=2 * math.pi * f0)
    base_u = None
    if p.journal_support == "film":
        films = [c.parameters for c in comps.values() if c.fmu == "OilFilmBearing"]
        if any(str(b.get("mode", "linear")) != "linear" for b in films):
            raise ValueError("predicted_crank_end_orders: every OilFilmBearing must run mode = linear")
        base_u = periodic.linear_film_inputs([{**DEFAULTS, **{k: float(v) for k, v in b.items() if k in DEFAULTS}}
                                              for b in films], p.omega0)
    resp = periodic.periodic_response(p, gas_force_of_angle(result, crank, gas, p, f0), base_u, n_harmonics)
    pred = periodic.crank_end_torque_orders(p, resp)[1:max_order + 1]
    sim = _orders(_time(result), np.asarray(result[f"{crank}.T_crank_end"]), f0, max_order)[1:]
    return {"predicted": np.abs(pred), "simulated": np.abs(sim)}
