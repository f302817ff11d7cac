"""The sub-commands of the ``cosimshaft`` command line, one module each.

Every module named in :data:`COMMANDS` defines ``register(subparsers)``, which adds its
parser(s) with ``set_defaults(fn=...)``; :func:`register_all` calls them in that order
(the order ``cosimshaft --help`` lists them). A new command is a new module here plus
its name in :data:`COMMANDS`. :func:`error` is the one way a command reports refused
input; :func:`plain_help` turns a docstring into help text, :func:`length` reads a length
with an optional unit.
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys
from decimal import Decimal
from pathlib import Path

#: the command modules, in the order of ``cosimshaft --help``
COMMANDS = ("build", "machine", "run", "export_ssp", "bearing", "campbell", "speed_sweep", "study", "sweep", "validate", "plot",
            "report")

#: the ``--machine`` option of every command that runs or analyses a scenario
MACHINE_HELP = ("machine file or shipped machine (cosimshaft machine list): the default scenario on it, or with a "
                "scenario, that scenario with its machine replaced")

#: where ``build`` writes the FMUs and the other commands look for them (relative to the
#: working folder)
DEFAULT_FMU_DIR = Path("build") / "fmus"


def register_all(subparsers) -> None:
    """Add the parsers of every module of :data:`COMMANDS` to ``subparsers``."""
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(subparsers)


def error(msg, command: str = "", status: int = 2) -> int:
    """Print ``cosimshaft[ COMMAND]: error: MSG`` as one line on stderr.

    Parameters
    ----------
    msg : object
        The message (an exception prints as its text).
    command : str, optional
        The sub-command named in the prefix (``"study"`` → ``cosimshaft study: error:``);
        empty for the plain ``cosimshaft: error:``.
    status : int, optional
        The exit status to return: 2 (the default) for refused input, 1 for an
        unexpected error.

    Returns
    -------
    int
        ``status``, for ``return error(...)`` in a command.
    """
    print(f"cosimshaft{' ' + command if command else ''}: error: {msg}", file=sys.stderr)
    return status


def plain_help(text: str) -> str:
    """A docstring as plain help text: the reStructuredText markup dropped.

    Double-back-quoted literals lose their quotes; a role (``:func:``, ``:mod:`` …) becomes
    its target (a leading ``~`` keeps the last name, ``text <target>`` keeps the text);
    emphasis and strong emphasis lose their asterisks.

    Parameters
    ----------
    text : str
        The docstring (or a part of it).

    Returns
    -------
    str
        The text as ``--help`` prints it.
    """
    def role(m):
        body = m.group(1).strip()
        if body.endswith(">") and "<" in body:            # :func:`text <target>`
            return body[:body.index("<")].strip()
        return body.rsplit(".", 1)[-1] if body.startswith("~") else body

    text = re.sub(r"(?<![\w`]):(?:[A-Za-z]+:)?[A-Za-z]+:`([^`]+)`", role, text)
    text = re.sub(r"``([^`]+)``", r"\1", text)
    return re.sub(r"(?<![\w*])\*{1,2}([^*\s](?:[^*]*[^*\s])?)\*{1,2}(?![\w*])", r"\1", text)


#: metres per unit of a length option (``--c 0.1mm``), as decimal strings
LENGTH_UNITS = {"m": "1", "cm": "1e-2", "mm": "1e-3", "um": "1e-6", "µm": "1e-6", "μm": "1e-6"}


def length(text: str, default_unit: str = "m") -> float:
    """A length option's value in metres: a number with an optional unit suffix.

    Parameters
    ----------
    text : str
        ``"0.1mm"``, ``"100um"`` (or ``µm``), ``"48.2 mm"``, ``"0.0482m"``, or a bare number,
        which is in ``default_unit``.
    default_unit : str
        The unit of a bare number (``"m"``; a command whose lengths were always in mm
        keeps ``"mm"``).

    Returns
    -------
    float
        The length [m].

    Raises
    ------
    argparse.ArgumentTypeError
        Not a number, or an unknown unit (the message lists the known ones).
    """
    if text.strip().lower() in ("nan", "inf", "+inf", "-inf", "infinity"):
        return float(text)          # a number all the same: the command's range check says why not
    m = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-zµμ]*)\s*", text)
    unit = (m.group(2) or default_unit) if m else None
    if m is None or unit not in LENGTH_UNITS:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected a length, a number with an optional unit ({', '.join(LENGTH_UNITS)}), "
            f"e.g. 0.1mm or 100um; a bare number is in {default_unit}")
    # in decimal: "0.1mm" is the double nearest 1e-4, as "1e-4" is (0.1 * 1e-3 is not)
    return float(Decimal(m.group(1)) * Decimal(LENGTH_UNITS[unit]))


# ---- --analysis-start (run, study, sweep) ---------------------------------------------------
#: help of every command's ``--analysis-start``
ANALYSIS_START_HELP = ("start of the analysis window [s]: the metrics over all whole revolutions from SECONDS "
                       "to the end (default: the last 10 whole revolutions, never before the run has settled)")


def add_analysis_start(parser) -> None:
    """Add ``--analysis-start SECONDS`` (``a.analysis_start``, None by default) to ``parser``."""
    parser.add_argument("--analysis-start", type=float, default=None, metavar="SECONDS", help=ANALYSIS_START_HELP)


def running_rpm(system) -> float:
    """Running speed of ``system`` [rpm]: its first MotorDrive's ``rpm_set`` (without one,
    1486, the FMU's default)."""
    return float(next((c.parameters.get("rpm_set", 1486.0) for c in system.components.values()
                       if c.fmu == "MotorDrive"), 1486.0))


def analysis_start_problem(a, system) -> str | None:
    """``a.analysis_start`` against a run of ``system`` (its experiment's start and stop
    time, a revolution at :func:`running_rpm`): the message for :func:`error` when it opens
    no window (negative, at or past the stop time, less than one revolution before it),
    None when it can (or is not given)."""
    start = getattr(a, "analysis_start", None)
    if start is None:
        return None
    from cosimshaft.analysis.window import start_problem
    ex = system.experiment
    why = start_problem(start, ex.start_time, ex.stop_time, running_rpm(system))
    return None if why is None else f"--analysis-start {start:g}: {why}"


def checked_analysis_start(fn, command: str):
    """``fn(a)`` — a command running ``a.scenario`` (stop time ``a.stop_time``) — with its
    ``--analysis-start`` refused before the run when it opens no window
    (:func:`analysis_start_problem`), and a
    :class:`~cosimshaft.analysis.window.WindowError` of the analysis after the run (the
    record shorter than the speed promised) as one line: :func:`error`, status 2."""
    def checked(a):
        from cosimshaft.analysis.window import WindowError
        if getattr(a, "analysis_start", None) is not None:
            from cosimshaft.cosim.scenarios import load_system
            from cosimshaft.cosim.system import ScenarioError
            try:
                system = load_system(a.scenario, getattr(a, "machine", None))
            except ScenarioError:
                system = None               # fn says why
            if system is not None:
                if getattr(a, "stop_time", None) is not None:
                    system.experiment.stop_time = a.stop_time
                problem = analysis_start_problem(a, system)
                if problem:
                    return error(problem, command)
        try:
            return fn(a)
        except WindowError as exc:
            return error(exc, command)
    checked.__name__, checked.__doc__ = getattr(fn, "__name__", "checked"), fn.__doc__
    return checked
