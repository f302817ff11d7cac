"""``cosimshaft plot RESULTS.csv VAR… [--vs time|angle] [--window] [--out X.png] [--si]
[--fmus DIR]``: chosen variables of a results file in one PNG, without writing code.

Each VAR is a recorded output (``component.variable``, as in the CSV header). Values are
shown in display units: the display unit the FMU declares for the variable (read from the
FMUs in --fmus when they are there: rad/s as rpm, N·m as kN·m, a journal displacement in
µm, a piston displacement in mm …), else the usual one of the CSV header's unit (see
fmubuild/units.py; a length in µm below 1 mm peak, else mm); --si keeps the CSV's units.
One panel per unit. --vs angle plots against the crank angle of throw 1 (crank.theta_1,
degrees modulo 360, one trace per revolution). --window marks the analysis window the
run's summary uses (analysis.window: the last 10 whole revolutions, never before the run
settled; without the coupling torques, the last 10 revolutions of crank.omegaj_1):
shaded on a time plot, the only samples drawn on an angle plot. Without
--out the PNG goes beside the CSV as <results stem>_<vars>.png (with _angle / _window
added for those options); its path is printed.
"""
from __future__ import annotations

import difflib
import re
from functools import partial
from pathlib import Path

import numpy as np

from cosimshaft.commands import DEFAULT_FMU_DIR, error, plain_help

#: the crank angle an angle plot is drawn against
THETA = "crank.theta_1"
#: revolutions of the analysis window (``metrics.steady_window``'s default, as the run summary's)
WINDOW_REVOLUTIONS = 10
#: a length whose peak is below this is shown in µm, else in mm (when no FMU says)
MICRO_BELOW_M = 1e-3

_err = partial(error, command="plot")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plot", help="plot variables of a results CSV in display units (PNG)",
        description=plain_help(__doc__.split("\n\n", 1)[1]))
    p.add_argument("results", help="results CSV of a run (time [s],component.variable [unit],…)")
    p.add_argument("variables", nargs="+", metavar="VAR",
                   help="recorded outputs to plot, component.variable (e.g. crank.T_motor_end)")
    p.add_argument("--vs", choices=("time", "angle"), default="time",
                   help="x axis: time [s] (default) or the crank angle of throw 1 [deg, modulo 360]")
    p.add_argument("--window", action="store_true",
                   help="mark the summary's analysis window (the last 10 whole revolutions, never before the "
                        "run settled): shaded vs time, alone vs angle")
    p.add_argument("--out", help="PNG to write (default: <results stem>_<vars>.png beside the CSV)")
    p.add_argument("--si", action="store_true", help="keep the CSV's SI units (no display units)")
    p.add_argument("--fmus", default=str(DEFAULT_FMU_DIR),
                   help="FMU folder whose variables' display units are used, when it exists (default build/fmus)")
    p.set_defaults(fn=run)


def pretty_unit(unit: str) -> str:
    """A unit name as printed on an axis: ``kN.m`` → ``kN·m``, ``um`` → ``µm``, ``m/s2`` → ``m/s²``."""
    u = re.sub(r"\bum\b", "µm", unit)
    u = re.sub(r"(?<=[A-Za-z])\.(?=[A-Za-z])", "·", u)
    return re.sub(r"(?<=[A-Za-z])2\b", "²", u)


def fmu_display_units(folder) -> dict[tuple[str, str], str]:
    """``(variable, unit) → display unit`` of the outputs the FMUs in ``folder`` declare
    with one (a name declared with two different display units is left out); empty when
    the folder does not exist. The component names of a CSV are not the FMUs' names, so
    outputs are matched by variable name and unit."""
    folder = Path(folder)
    if not folder.is_dir():
        return {}
    from fmpy import read_model_description

    found: dict[tuple[str, str], set[str]] = {}
    for fmu in sorted(folder.glob("*.fmu")):
        try:
            md = read_model_description(str(fmu), validate=False)
        except Exception:         # not an FMU we can read: its display units are not used
            continue
        for v in md.modelVariables:
            if v.causality == "output" and v.unit and v.displayUnit:
                found.setdefault((v.name, v.unit), set()).add(v.displayUnit)
    return {k: next(iter(d)) for k, d in found.items() if len(d) == 1}


def display_unit(name: str, unit: str, values: np.ndarray, declared: dict) -> tuple[str, float]:
    """The display unit of one recorded output and its factor (display = factor × value).

    Parameters
    ----------
    name : str
        ``component.variable``.
    unit : str
        Its unit in the CSV header ("" when none).
    values : ndarray
        Its values (a length's magnitude picks µm or mm when no FMU declares one).
    declared : dict
        :func:`fmu_display_units` of the FMU folder.

    Returns
    -------
    (str, float)
        The display unit's name (``unit`` itself when it has none) and the factor.
    """
    from cosimshaft.fmubuild.units import UNITS

    if unit not in UNITS or not UNITS[unit][1] or unit == "s":
        return unit, 1.0
    options = UNITS[unit][1]
    disp = declared.get((name.split(".", 1)[-1], unit))
    if disp not in options:
        if unit == "m":
            peak = float(np.nanmax(np.abs(values))) if len(values) else 0.0
            disp = "um" if peak < MICRO_BELOW_M else "mm"
        else:
            disp = next(iter(options))
    return disp, options[disp]


def unknown_variable_message(missing: list[str], names: list[str], csv: Path) -> str:
    """One line naming each unknown variable and its closest recorded names (difflib)."""
    parts = []
    for m in missing:
        # the outputs of that variable name in any component first (a bare "T_motor_end"),
        # then the closest spellings
        same = [n for n in names if n.split(".", 1)[-1] == m.split(".", 1)[-1]]
        close = list(dict.fromkeys(same + difflib.get_close_matches(m, names, n=4, cutoff=0.7)))[:5]
        parts.append(f"no variable {m!r} in {csv}; " + (f"close matches: {', '.join(close)}" if close else
                     f"no close match ({len(names)} recorded, e.g. {', '.join(names[:6])})"))
    return "; ".join(parts)


def _analysis_window(result, n_rev: int):
    """(mask, (start, end) [s], revolutions) of the summary's window
    (:func:`cosimshaft.analysis.window.analysis_window`), or of the last ``n_rev``
    revolutions of the speed when the coupling torques are not recorded."""
    from cosimshaft.analysis import metrics, window as aw
    from cosimshaft.analysis.summary import OMEGA
    t = result.time
    if all(f"crank.{n}" in result for n in ("T_motor_end", "T_crank_end")):
        w = aw.analysis_window(result, "crank", n_rev)
        return w.mask, (float(w.start_s), float(w.end_s)), int(w.revolutions)
    _, f0, mask = metrics.steady_window(t, result[OMEGA], n_rev)
    return mask, (float(t[mask][0]), float(t[-1])), int(round((t[-1] - t[mask][0]) * f0))


def default_path(csv: Path, variables: list[str], vs: str, window: bool) -> Path:
    """``<results stem>_<vars>[_angle][_window].png`` beside ``csv`` (a name of at most
    three variables' names; more are counted)."""
    shown = variables if len(variables) <= 3 else variables[:3] + [f"and{len(variables) - 3}more"]
    stem = "_".join([csv.stem, *shown] + (["angle"] if vs == "angle" else []) + (["window"] if window else []))
    return csv.with_name(re.sub(r"[^A-Za-z0-9._+-]", "_", stem) + ".png")


def run(a) -> int:
    from cosimshaft.analysis.summary import OMEGA
    from cosimshaft.analysis.variable_plots import plot_variables
    from cosimshaft.cosim.results import Result

    csv = Path(a.results)
    try:
        result = Result.from_csv(csv)
    except OSError as exc:
        return _err(f"cannot read {csv}: {exc.strerror or exc}")
    except ValueError as exc:
        return _err(exc)
    if result.n < 2:
        return _err(f"{csv}: {result.n} row(s) of results; a plot needs at least 2")
    variables = list(dict.fromkeys(a.variables))
    need = variables + ([THETA] if a.vs == "angle" else []) + ([OMEGA] if a.window else [])
    missing = [v for v in dict.fromkeys(need) if v not in result]
    if missing:
        why = {THETA: " (--vs angle plots against it)", OMEGA: " (--window is computed from it)"}
        msg = unknown_variable_message(missing, result.names, csv)
        return _err(msg + "".join(why[m] for m in missing if m in why and m not in variables))

    t = result.time
    mask = np.ones(result.n, dtype=bool)
    window = None
    if a.window:
        om = result[OMEGA]
        if not np.mean(om[t >= t[0] + 0.5 * (t[-1] - t[0])]) > 0:
            return _err(f"--window: {OMEGA} has no positive mean speed over the run's second half")
        mask, window, n_rev = _analysis_window(result, WINDOW_REVOLUTIONS)
    if a.vs == "angle":
        theta = result[THETA]
        deg = np.degrees(theta) if result.unit(THETA) == "rad" else theta
        x = np.mod(deg, 360.0)[mask]
        keep = mask
    else:
        x, keep = t, np.ones(result.n, dtype=bool)

    declared = {} if a.si else fmu_display_units(a.fmus)
    series = []
    for v in variables:
        values = result[v]
        unit, factor = (result.unit(v), 1.0) if a.si else display_unit(v, result.unit(v), values, declared)
        series.append((v, pretty_unit(unit), values[keep] * factor))
    title = f"{csv.name}"
    if window is not None:
        title += (f", analysis window {window[0]:.4g}–{window[1]:.4g} s ({n_rev} revolutions)"
                  + (": its samples only" if a.vs == "angle" else ""))
    out = Path(a.out) if a.out else default_path(csv, variables, a.vs, a.window)
    try:
        png = plot_variables(out, x, series, a.vs, window if a.vs == "time" else None, title)
    except OSError as exc:
        return _err(f"cannot write {out}: {exc.strerror or exc}")
    print(png)
    return 0
