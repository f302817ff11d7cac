"""``cosimshaft run [SCENARIO] [--out DIR] [--fmus DIR] [--stop-time T] [--no-plots]
[--monolithic]``: run a scenario, write ``results.csv``, ``summary.json`` and the plots."""
from __future__ import annotations

import json
from pathlib import Path

from cosimshaft.commands import DEFAULT_FMU_DIR, MACHINE_HELP


def register(subparsers) -> None:
    r = subparsers.add_parser("run", help="run a scenario (TOML or SSP; default: the embedded default)")
    r.add_argument("scenario", nargs="?", help="scenario .toml/.ssp or embedded name (default, rigid)")
    r.add_argument("--machine", help=MACHINE_HELP)
    r.add_argument("--out", default="out", help="results folder (default out)")
    r.add_argument("--fmus", default=str(DEFAULT_FMU_DIR), help="folder of built FMUs")
    r.add_argument("--stop-time", type=float, default=None, help="override the stop time [s]")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r.add_argument("--monolithic", action="store_true",
                   help="integrate the system as one ODE (reference; no FMUs needed)")
    from cosimshaft.commands import add_analysis_start, checked_analysis_start
    add_analysis_start(r)
    r.set_defaults(fn=checked_analysis_start(cmd_run, "run"))


def results_folder(path: str) -> Path:
    """``--out``, created and checked writable before anything runs."""
    import os

    from cosimshaft.cosim.system import ScenarioError
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ScenarioError(f"--out {out}: exists and is not a folder") from None
    except OSError as exc:
        raise ScenarioError(f"--out {out}: cannot create the results folder: {exc.strerror}") from None
    probe = out / f".cosimshaft-write-test-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ScenarioError(f"--out {out}: cannot write there: {exc.strerror}") from None
    return out


def cmd_run(a) -> int:
    from cosimshaft.analysis.run_report import write_run_report
    from cosimshaft.commands.report import write_scenario
    from cosimshaft.analysis.summary import has_train, human, run_facts, summarize, warning_lines
    from cosimshaft.cosim.master import Master, MasterError
    from cosimshaft.cosim.scenarios import load_system

    system = load_system(a.scenario, a.machine)
    if a.stop_time is not None:
        system.experiment.stop_time = a.stop_time
    out = results_folder(a.out)
    if getattr(a, "monolithic", False):
        from cosimshaft.reference import run_monolithic
        try:
            result = run_monolithic(system, out_csv=out / "results.csv")
        except FloatingPointError as exc:
            raise MasterError(str(exc)) from None
    else:
        fmu_dir = system.fmu_dir or Path(a.fmus)     # an SSP's own FMUs first
        if system.machine is not None:                # a machine of its own sizes: its FMUs once
            from cosimshaft.commands.build import sized_fmus
            sized_fmus(system.machine, Path(fmu_dir), only_missing=True)
        result = Master(system, fmu_dir).run(out / "results.csv")
    if not has_train(result):            # e.g. a motor and a bearing alone: no train to summarise
        summary = run_facts(result, system.name)
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        print(f"scenario {system.name}: {summary['sim_time_s']:.3g} s simulated in {summary['wall_time_s']:.2f} s "
              f"({summary['macro_steps']} steps); no crank train, so no torsional summary or plots")
        for line in warning_lines(summary):
            print(line)
        print(f"results in {out}/: results.csv, summary.json")
        return 0
    if system.analysis == "transient":
        return _transient(result, system, out, a.no_plots, getattr(a, "analysis_start", None))
    summary = summarize(result, system.name, analysis_start=getattr(a, "analysis_start", None), system=system)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_scenario(system, out)          # what ran: `cosimshaft report DIR` rebuilds the report from it
    report = None if a.no_plots else write_run_report(result, summary, system, out)
    print(human(summary))
    print(f"results in {out}/: results.csv, summary.json, scenario.json"
          + ("" if report is None else f", *.png; report {report}"))
    return 0


def _transient(result, system, out: Path, no_plots: bool, analysis_start) -> int:
    """summary.json, the scenario, ``transient.png`` and ``report.html`` of a transient run
    (over its event: peaks, resonance passages, the event's fatigue damage)."""
    from cosimshaft.analysis.transient import human, transient_summary
    from cosimshaft.commands.report import write_scenario

    summary = transient_summary(result, system, analysis_start)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_scenario(system, out)
    report = None
    if not no_plots:
        from cosimshaft.analysis.transient_plots import plot_transient
        from cosimshaft.analysis.transient_report import write_transient_report
        report = write_transient_report(result, summary, system, out, plot_transient(result, summary,
                                                                                     out / "transient.png"))
    print(human(summary))
    print(f"results in {out}/: results.csv, summary.json, scenario.json"
          + ("" if report is None else f", transient.png; report {report}"))
    return 0
