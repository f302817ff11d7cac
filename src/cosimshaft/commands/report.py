"""``cosimshaft report DIR``: rebuild ``DIR/report.html`` (and its PNGs) from a results
folder of ``cosimshaft run``: its ``results.csv``, ``summary.json`` and ``scenario.json``.
"""
from __future__ import annotations

import json
from functools import partial
from pathlib import Path

from cosimshaft.commands import error

#: the files of a results folder the report is built from
NEEDED = ("results.csv", "summary.json", "scenario.json")


def register(subparsers) -> None:
    p = subparsers.add_parser("report", help="rebuild report.html from a results folder of `cosimshaft run`",
                              description="Rebuild DIR/report.html (and its PNGs) from a results folder of "
                                          "`cosimshaft run`: its results.csv, summary.json and scenario.json.")
    p.add_argument("folder", metavar="DIR", help="results folder (results.csv, summary.json, scenario.json)")
    p.set_defaults(fn=cmd_report)


_err = partial(error, command="report")


def scenario_document(system) -> dict:
    """What ``cosimshaft run`` writes as ``scenario.json``: ``System.to_dict()`` with the
    key ``source`` first (the scenario file it was read from, "" when built in Python);
    without that key it is what :meth:`System.from_dict` reads."""
    return {"source": str(system.source or ""), **system.to_dict()}


def write_scenario(system, folder: Path) -> Path:
    """Write ``folder/scenario.json`` (:func:`scenario_document`); returns its path."""
    path = Path(folder) / "scenario.json"
    path.write_text(json.dumps(scenario_document(system), indent=1) + "\n", encoding="utf-8")
    return path


def read_folder(folder: Path):
    """``(Result, summary, scenario data)`` of a results folder.

    Parameters
    ----------
    folder : Path
        A folder written by ``cosimshaft run``.

    Returns
    -------
    tuple
        The :class:`~cosimshaft.cosim.results.Result` of ``results.csv``, the dict of
        ``summary.json`` and the System of ``scenario.json`` (:func:`scenario_document`;
        its ``source`` the scenario file the run read).

    Raises
    ------
    ValueError
        The folder or one of its files is missing or unreadable (the message says which
        and why, on one line).
    """
    from cosimshaft.cosim.results import Result
    from cosimshaft.cosim.system import ScenarioError, System

    if not folder.is_dir():
        raise ValueError(f"{folder}: no such results folder")
    missing = [n for n in NEEDED if not (folder / n).is_file()]
    if missing:
        hint = ("not a results folder of `cosimshaft run`" if "results.csv" in missing else
                "`cosimshaft run` writes it: run the scenario again")
        raise ValueError(f"{folder}: no {', '.join(missing)} ({hint})")
    try:
        result = Result.from_csv(folder / "results.csv")
    except (OSError, ValueError) as exc:
        raise ValueError(f"{folder / 'results.csv'}: {exc}") from None
    docs = {}
    for name in NEEDED[1:]:
        try:
            docs[name] = json.loads((folder / name).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{folder / name}: not readable JSON: {exc}") from None
    data = docs["scenario.json"]
    try:
        source = str(data.pop("source", "") or folder / "scenario.json")
        system = System.from_dict(data, source=source)
    except (ScenarioError, AttributeError, TypeError) as exc:
        raise ValueError(f"{folder / 'scenario.json'}: not a scenario: {exc}") from None
    return result, docs["summary.json"], system


def cmd_report(a) -> int:
    from cosimshaft.analysis.run_report import write_run_report
    from cosimshaft.analysis.summary import OMEGA

    folder = Path(a.folder)
    try:
        result, summary, system = read_folder(folder)
    except ValueError as exc:
        return _err(exc)
    if summary.get("analysis") == "transient":
        from cosimshaft.analysis.transient_plots import plot_transient
        from cosimshaft.analysis.transient_report import write_transient_report
        plot = plot_transient(result, summary, folder / "transient.png")
        print(f"report: {write_transient_report(result, summary, system, folder, plot)}")
        return 0
    if "f0_hz" not in summary or OMEGA not in result:
        return _err(f"{folder}: a run without a crank train (summary.json has no torsional summary): "
                    "nothing to report")
    path = write_run_report(result, summary, system, folder)
    print(f"report: {path}")
    return 0
