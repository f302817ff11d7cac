"""``report.html`` of a transient run: its summary over the event (peaks and their times,
speed, run-up, stress, fatigue), the plot, every resonance passage and the scenario, on one
self-contained page as the steady run's report (:mod:`.run_report`)."""
from __future__ import annotations

from pathlib import Path

from .run_report import REPORT_NAME, _esc, _figure, _intro_html, _page, _scenario_html, _table, scenario_data
from .transient import _excitation


def _summary_rows(s: dict) -> list[tuple]:
    rows = [("event window", f"{s['window']['start_s']:.4g}–{s['window']['end_s']:.4g}", "s"),
            ("speed, least … largest", f"{s['rpm_min']:.0f} … {s['rpm_max']:.0f}", "rpm"),
            ("speed at the end", f"{s['rpm_end']:.0f}", "rpm")]
    if s.get("run_up_time_s"):
        rows.append(("run-up to 95 % of the final speed", f"{s['run_up_time_s']:.3f}", "s"))
    for key, text in (("T_motor_end", "peak coupling torque, motor end"),
                      ("T_crank_end", "peak coupling torque, crank end"), ("T_air_gap", "peak air-gap torque")):
        if f"peak_{key}" in s:
            rows.append((f"{text} (at {s[f't_peak_{key}']:.4f} s)", f"{s[f'peak_{key}'] / 1e3:.3f}", "kN·m"))
    if s["peak_stress"] > 0:
        rows.append((f"peak fillet equivalent stress ({s['stress_source']}; {s['fillet_of_peak']} at "
                     f"{s['t_peak_stress']:.4f} s)", f"{s['peak_stress'] / 1e6:.1f}", "MPa"))
        rows.append(("fatigue damage of the event (Miner, rainflow)" + (
            f"; {s['fatigue_fillet']} fillet: crack initiation after {s['events_to_initiation']:.3g} events"
            if s["fatigue_damage"] > 0 else "; every cycle below the endurance limit"),
            f"{s['fatigue_damage']:.3g}", "—"))
    rows.append((f"torsional natural frequencies ({s.get('modes_note', '')})",
                 ", ".join(f"{f:.1f}" for f in s["modes_hz"][:6]) or "—", "Hz"))
    return rows


def write_transient_report(result, summary: dict, system, out, plot: Path | None = None) -> Path:
    """Write ``out/report.html`` of a transient run (the summary of
    :func:`.transient.transient_summary`, the plot ``plot`` when drawn) and return its path."""
    data, source = scenario_data(system)
    s = summary
    body = [f"<h1>Transient run: {_esc(s['scenario'])}</h1>", _intro_html(data, source, result, s),
            '<h2 id="summary">Summary</h2>',
            _table(("quantity", "value", "unit"), _summary_rows(s), "summary", num_cols=(1,), nowrap_cols=(2,))]
    if plot is not None:
        body.append(_figure(plot, "speed, torques and stator current",
                            "dots: the resonance passages (excitation / mode); grey: before the event"))
    body.append('<h2 id="torsional">Resonance passages</h2>')
    rows = [(f"{p['t']:.3f}", f"{p['rpm']:.0f}", _excitation(p["order"]), p["mode"], f"{p['f_hz']:.1f}")
            for p in s["passages"]]
    body.append(_table(("time [s]", "speed [rpm]", "excitation", "mode", "frequency [Hz]"), rows, "passages",
                       num_cols=(0, 1, 3, 4)) if rows else "<p class=note>No excitation passes a torsional "
                "natural frequency in the event.</p>")
    body.append(_scenario_html(data, source))
    path = Path(out) / REPORT_NAME
    path.write_text(_page(f"cosimshaft transient run: {s['scenario']}", "\n".join(body)), encoding="utf-8")
    return path
