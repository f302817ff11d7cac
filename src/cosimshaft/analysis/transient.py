"""The summary of a transient run (``[scenario] analysis = "transient"``: a start-up, a
drive fault, a load step): over the event (from its start to the run's end), not over
settled revolutions.

What an analyst of a motor-driven train's torsional transients reads (API 684 practice):
the peak coupling and air-gap torques and their times, the speed range and the run-up
time, each passage of an excitation through a torsional natural frequency (the running
speed's orders, and the slip frequency of an induction-dq motor's start), the peak fillet
stress and the event's fatigue damage (Miner's sum of the rainflow-counted stress of the
whole run) with the events to crack initiation.
"""
from __future__ import annotations

import math

import numpy as np

from . import stress
from .summary import OMEGA, T_CRANK, T_MOTOR, run_facts

T_AIR_GAP = "motor.T_em"
MOTOR_SPEED = "motor.omega"
#: engine orders whose passages are listed
MAX_ORDER = 12

UNITS = {"peak_T_motor_end": "N·m", "t_peak_T_motor_end": "s", "peak_T_crank_end": "N·m",
         "t_peak_T_crank_end": "s", "peak_T_air_gap": "N·m", "t_peak_T_air_gap": "s", "rpm_min": "rpm",
         "rpm_max": "rpm", "rpm_end": "rpm", "run_up_time_s": "s", "modes_hz": "Hz", "peak_stress": "Pa",
         "t_peak_stress": "s", "fatigue_damage": "-", "events_to_initiation": "-",
         "passages.t": "s", "passages.rpm": "rpm", "passages.f_hz": "Hz"}


def _peak(t, y) -> tuple[float, float]:
    """(signed value, time) of the largest |y|."""
    i = int(np.argmax(np.abs(y)))
    return float(y[i]), float(t[i])


def passages(t, rpm, freqs, max_order: int = MAX_ORDER, slip_hz=None, extra_orders=(),
             band: float = 0.02) -> list[dict]:
    """Every passage of an excitation through a natural frequency: order k of the running
    speed (k·n/60 = f), the ``extra_orders`` ((label, order): a drive's ripple) and, given
    ``slip_hz`` (the slip frequency s·f_grid per sample), the induction motor's starting
    torque pulsation. Each: time [s] and speed [rpm] at the crossing (linear between
    samples), the order (or its label), the mode number (1 = lowest) and its frequency
    [Hz]; in time order. A passage goes from ``band`` below the frequency to ``band``
    above it (or back): the ripple of the speed about a resonance is one passage."""
    out = []
    rpm = np.asarray(rpm, float)
    excitations = [(str(k), k * rpm / 60.0) for k in range(1, max_order + 1)]
    excitations += [(label, order * rpm / 60.0) for label, order in extra_orders]
    if slip_hz is not None:
        excitations.append(("slip", np.asarray(slip_hz, float)))
    for order, f_exc in excitations:
        for m, f in enumerate(freqs, start=1):
            d, rel = f_exc - f, f_exc / f - 1.0
            if not (rel.min() < -band and rel.max() > band):
                continue                       # never crosses the band: no passage (and no loop)
            for i in _crossings(rel, band):
                a = d[i] / (d[i] - d[i + 1]) if d[i] != d[i + 1] else 0.0
                out.append({"t": float(t[i] + a * (t[i + 1] - t[i])), "rpm": float(rpm[i] + a * (rpm[i + 1] - rpm[i])),
                            "order": order, "mode": m, "f_hz": float(f)})
    return sorted(out, key=lambda p: p["t"])


def _crossings(d, band: float) -> list[int]:
    """Sample indices i where d crosses 0 between i and i + 1, one per passage: a passage
    is counted when d goes from below −band to above +band (or back), at its last zero
    crossing in between; the speed's ripple about a resonance is not a new passage."""
    side, first, out = 0, None, []
    for i in range(len(d) - 1):
        if (d[i] < 0) != (d[i + 1] < 0):
            first = i
        now = -1 if d[i + 1] < -band else 1 if d[i + 1] > band else 0
        if now and now != side:
            if side and first is not None:
                out.append(first)
            side, first = now, None
        elif now == side and now:
            first = None
    return out


def run_up_time(t, rpm, fraction: float = 0.95):
    """Seconds from the record's start (the event's) until the speed first reaches
    ``fraction`` of its final mean (the last 10 % of the record); None unless the record
    starts below 10 % of it."""
    end = float(np.mean(rpm[t >= t[0] + 0.9 * (t[-1] - t[0])]))
    if not (end > 0 and rpm[0] < 0.1 * end) or not np.any(rpm >= fraction * end):
        return None
    return float(t[np.argmax(rpm >= fraction * end)] - t[0])


def _modes(system) -> tuple[list[float], str]:
    """The train's torsional natural frequencies [Hz] (as the run report's API 618 table)
    and a note (why none)."""
    from .run_report import modal_case, scenario_data, system_view, torsional_modes, train_spec

    view = system_view(scenario_data(system)[0])
    spec, rpm, note = train_spec(view)
    if spec is None:
        return [], note
    modes = torsional_modes(spec, rpm, modal_case(view))
    return modes["freqs"], modes["note"] or f"from {modes['source']}"


def _slip_hz(result, system):
    """The slip frequency s·f_grid [Hz] of an induction-dq motor per sample, else None."""
    motors = [(n, c) for n, c in system.components.items() if c.fmu == "MotorDrive"]
    if len(motors) != 1 or motors[0][1].parameters.get("mode") != "induction-dq" \
            or f"{motors[0][0]}.slip" not in result:
        return None
    return np.abs(result[f"{motors[0][0]}.slip"]) * float(motors[0][1].parameters.get("f_grid", 50.0))


class _Window:
    """A result's record from a time on (the names and columns a summary reads)."""

    def __init__(self, result, mask):
        self._r, self._m = result, mask
        self.time = result.time[mask]

    def __contains__(self, name):
        return name in self._r

    def __getitem__(self, name):
        return self._r[name][self._m]

    def __getattr__(self, name):
        return getattr(self._r, name)


def _from(result, start: float):
    """The record from ``start`` on, without the initialisation row: the outputs an FMU
    gives when initialisation ends precede its first exchange (the crank train initialised
    before the motor reads its ``omega_motor`` start value, 1486 rpm: a DOL start's first
    row showed 9.3 kN·m of coupling damping torque that no step had)."""
    t = result.time
    return _Window(result, (t >= start - 1e-12) & (t > t[0]))


def _ripple_orders(system) -> list[tuple[str, float]]:
    """(label, order of the running speed) of a vfd motor's torque-ripple harmonics."""
    from cosimshaft.physics import motor as mo

    out = []
    for c in system.components.values():
        par = c.parameters
        if c.fmu != "MotorDrive" or par.get("mode") != "vfd":
            continue
        d = mo.MotorParams()
        for k in range(1, mo.N_RIPPLE + 1):
            if float(par.get(f"A_ripple_{k}", 0.0)) != 0.0:
                n = float(par.get(f"n_ripple_{k}", getattr(d, f"n_ripple_{k}")))
                out.append((f"ripple {n:g}f", n * float(par.get("poles", d.poles)) / 2.0))
    return out


def _float(par: dict, name: str, default: float) -> float:
    return float(par.get(name, default))


def event_start(system) -> float | None:
    """The time [s] of the system's first event: a motor switched on or ramped after the
    start, a supply fault or dip, an unloader window, an unloaded start (the start), a
    pressure step; None without any."""
    from cosimshaft.physics import motor as mo

    t0, d = system.experiment.start_time, mo.MotorParams()
    times = []
    for c in system.components.values():
        par = c.parameters
        if c.fmu == "MotorDrive" and par.get("mode") in ("induction-dq", "vfd"):
            t_on = _float(par, "t_on", d.t_on)
            if t_on >= t0 and (par.get("mode") == "induction-dq" or _float(par, "ramp_time", 0.0) > 0):
                times.append(t_on)
            if par.get("mode") == "induction-dq" and par.get("fault", "none") != "none":
                times.append(_float(par, "t_fault", d.t_fault))
            if par.get("mode") == "induction-dq" and _float(par, "dip_depth", 0.0) > 0:
                times.append(_float(par, "t_dip", d.t_dip))
        if c.fmu == "GasForce":
            times += [_float(par, f"unload_from_{e}_{i}", 0.0) for e in ("he", "ce") for i in range(1, 5)
                      if _float(par, f"unload_until_{e}_{i}", 0.0) > _float(par, f"unload_from_{e}_{i}", 0.0)]
            if _float(par, "load_rpm", 0.0) > 0:
                times.append(t0)
            if (_float(par, "Ps_step_factor", 1.0), _float(par, "Pd_step_factor", 1.0)) != (1.0, 1.0):
                times.append(_float(par, "t_pressure_step", 1e9))
    times = [max(t0, x) for x in times if x < system.experiment.stop_time]
    return min(times) if times else None


def transient_summary(result, system, analysis_start: float | None = None) -> dict:
    """summary.json of a transient run (module doc) over the event: from
    ``analysis_start`` [s], else from the system's first event (:func:`event_start`; the
    run before it is the model settling into the state the event starts from), else the
    whole run. Keys: those of :data:`UNITS`, ``window`` (start_s, end_s), ``passages``,
    ``modes_note``, ``fillet_of_peak``, the run facts and ``warnings``."""
    from .case import crank_params

    start = analysis_start if analysis_start is not None else event_start(system)
    start = result.time[0] if start is None else start
    full, result = result, _from(result, start)
    t = result.time
    out = {"analysis": "transient", "window": {"start_s": float(max(start, full.time[0])), "end_s": float(t[-1])}}
    for key, name in (("T_motor_end", T_MOTOR), ("T_crank_end", T_CRANK), ("T_air_gap", T_AIR_GAP)):
        if name in result:
            out[f"peak_{key}"], out[f"t_peak_{key}"] = _peak(t, result[name])
    speed = result[MOTOR_SPEED] if MOTOR_SPEED in result else result[OMEGA]
    rpm = speed * 30.0 / math.pi
    out.update(rpm_min=float(rpm.min()), rpm_max=float(rpm.max()), rpm_end=float(rpm[-1]),
               run_up_time_s=run_up_time(t, rpm))
    freqs, out["modes_note"] = _modes(system)
    out["modes_hz"] = freqs
    out["passages"] = passages(t, rpm, freqs, slip_hz=_slip_hz(result, system), extra_orders=_ripple_orders(system))
    st = stress.stress_analysis(result, crank_params(system), None)
    out["peak_stress"] = st["peak_stress"]
    out["fillet_of_peak"] = st["fillet_of_peak"]
    out["t_peak_stress"] = st["fillets"][st["fillet_of_peak"]]["t_peak"] if st["fillet_of_peak"] else None
    out["stress_source"] = st.get("source", "")
    fat = st.get("fatigue", {})
    out["fatigue_damage"] = fat.get("damage", 0.0)
    out["fatigue_fillet"] = fat.get("fillet", "")
    out["events_to_initiation"] = (1.0 / out["fatigue_damage"]) if out["fatigue_damage"] > 0 else None
    facts = run_facts(full, system.name)
    units = UNITS | facts.pop("units")
    return {"scenario": facts.pop("scenario"), **out, **facts, "units": units}


def _excitation(order: str) -> str:
    return f"{order}×" if order.isdigit() else "slip frequency" if order == "slip" else order


def human(s: dict) -> str:
    """The printed summary of :func:`transient_summary`."""
    lines = [f"scenario {s['scenario']} (transient): {s['sim_time_s']:.3g} s simulated in {s['wall_time_s']:.2f} s "
             f"({s['macro_steps']} steps); the event from {s['window']['start_s']:.3g} s",
             f"  speed {s['rpm_min']:.0f} … {s['rpm_max']:.0f} rpm, at the end {s['rpm_end']:.0f} rpm"
             + (f"; run-up to 95 % in {s['run_up_time_s']:.2f} s" if s.get("run_up_time_s") else "")]
    for key, text in (("T_motor_end", "coupling torque, motor end"), ("T_crank_end", "coupling torque, crank end"),
                      ("T_air_gap", "air-gap torque")):
        if f"peak_{key}" in s:
            lines.append(f"  peak {text}: {s[f'peak_{key}'] / 1e3:.3f} kN·m at {s[f't_peak_{key}']:.4f} s")
    if s["peak_stress"] > 0:
        lines.append(f"  peak fillet stress ({s['stress_source']}): {s['peak_stress'] / 1e6:.1f} MPa, "
                     f"{s['fillet_of_peak']} at {s['t_peak_stress']:.4f} s")
        lines.append("  fatigue damage of this event (Miner): " + (
            f"{s['fatigue_damage']:.3g} ({s['fatigue_fillet']} fillet): crack initiation after "
            f"{s['events_to_initiation']:.3g} such events" if s["fatigue_damage"] > 0
            else "none (every cycle below the endurance limit)"))
    modes = ", ".join(f"{f:.1f}" for f in s["modes_hz"][:4])
    n = len(s["passages"])
    lines.append(f"  torsional modes {modes} Hz: {n} passage{'' if n == 1 else 's'}" + (
        ": " + "; ".join(f"{_excitation(p['order'])} through mode {p['mode']} "
                         f"at {p['t']:.2f} s, {p['rpm']:.0f} rpm" for p in s["passages"][:8])
        + (" …" if len(s["passages"]) > 8 else "") if s["passages"] else ""))
    from .summary import warning_lines
    return "\n".join(lines + warning_lines(s))
