"""Command line: ``cosimshaft build | run | export-ssp``."""
from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import tempfile
from pathlib import Path

import cosimshaft
from cosimshaft import fmu_definitions

DATA = Path(cosimshaft.__file__).resolve().parent / "data"
DEFAULT_SCENARIO = DATA / "default.toml"
FMU_SOURCES = fmu_definitions.SOURCES
DEFAULT_FMU_DIR = Path("build") / "fmus"


def _load_module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def build_all(out: Path, sources: Path = FMU_SOURCES, quiet: bool = False) -> list[Path]:
    """Build every FMU of ``sources``: the native models ``*/model.py`` (each with a
    ``build_fmu(out_dir)``) and the pythonfmu scripts ``*/*_fmu.py``."""
    from cosimshaft.fmubuild.pyfmu import build_python_fmu

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    built = []
    for definition in sorted(Path(sources).glob("*/model.py")):
        mod = _load_module(definition, f"cosimshaft_fmudef_{definition.parent.name}")
        built.append(Path(mod.build_fmu(out)))
        if not quiet:
            print(f"built {built[-1]}")
    for script in sorted(Path(sources).glob("*/*_fmu.py")):
        extra = script.parent / "resources.py"   # build-time resources (e.g. compiled C)
        with tempfile.TemporaryDirectory(prefix="cosimshaft_res_") as work:
            files = (_load_module(extra, f"cosimshaft_res_{script.parent.name}").build_resources(Path(work))
                     if extra.exists() else [])
            built.append(build_python_fmu(script, out, project_files=files))
        if not quiet:
            print(f"built {built[-1]}")
    return built


def load_system(scenario: str | None):
    from cosimshaft.cosim.system import System

    path = Path(scenario) if scenario else DEFAULT_SCENARIO
    if path.suffix == ".ssp":
        from cosimshaft.cosim.ssp import read_ssp
        return read_ssp(path)
    if not path.exists() and (DATA / f"{path.name}.toml").exists():
        path = DATA / f"{path.name}.toml"   # embedded scenario by name
    return System.from_toml(path)


def cmd_build(a):
    built = build_all(Path(a.out))
    if not built:     # e.g. an install without the FMU definitions
        print(f"cosimshaft: error: no FMU definitions found in {FMU_SOURCES}; nothing built",
              file=sys.stderr)
        return 2
    return 0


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


def cmd_run(a):
    from cosimshaft.analysis.plots import run_plots
    from cosimshaft.analysis.summary import has_train, human, run_facts, summarize
    from cosimshaft.cosim.master import Master, MasterError

    system = load_system(a.scenario)
    if a.stop_time is not None:
        system.experiment.stop_time = a.stop_time
    out = results_folder(a.out)
    if getattr(a, "monolithic", False):
        from cosimshaft.cosim.monolithic import run_monolithic
        try:
            result = run_monolithic(system, out_csv=out / "results.csv")
        except FloatingPointError as exc:
            raise MasterError(str(exc)) from None
    else:
        fmu_dir = Path(a.fmus)
        if getattr(system, "fmu_dir", None):
            fmu_dir = system.fmu_dir
        result = Master(system, fmu_dir).run(out / "results.csv")
    if not has_train(result):            # e.g. a motor and a bearing alone: no train to summarise
        summary = run_facts(result, system.name)
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        print(f"scenario {system.name}: {summary['sim_time_s']:.3g} s simulated in {summary['wall_time_s']:.2f} s "
              f"({summary['macro_steps']} steps); no crank train, so no torsional summary or plots")
        print(f"results in {out}/: results.csv, summary.json")
        return 0
    summary = summarize(result, system.name)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if not a.no_plots:
        run_plots(result, summary, out)
    print(human(summary))
    print(f"results in {out}/: results.csv, summary.json" + ("" if a.no_plots else ", *.png"))
    return 0


def cmd_export_ssp(a):
    from cosimshaft.cosim.ssp import write_ssp

    system = load_system(a.scenario)
    path = write_ssp(system, Path(a.output), Path(a.fmus))
    print(f"wrote {path}")
    return 0


def _register_commands(sub) -> None:
    """Add the parsers of every module in :mod:`cosimshaft.commands`."""
    import importlib
    import pkgutil

    import cosimshaft.commands as pkg
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        importlib.import_module(f"{pkg.__name__}.{info.name}").register(sub)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="cosimshaft", description=cosimshaft.__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="build every FMU")
    b.add_argument("--out", default=str(DEFAULT_FMU_DIR), help="output folder (default build/fmus)")
    b.set_defaults(fn=cmd_build)
    r = sub.add_parser("run", help="run a scenario (TOML or SSP; default: the embedded default)")
    r.add_argument("scenario", nargs="?", help="scenario .toml/.ssp or embedded name (default, rigid)")
    r.add_argument("--out", default="out", help="results folder (default out)")
    r.add_argument("--fmus", default=str(DEFAULT_FMU_DIR), help="folder of built FMUs")
    r.add_argument("--stop-time", type=float, default=None, help="override the stop time [s]")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r.add_argument("--monolithic", action="store_true",
                   help="integrate the system as one ODE (reference; no FMUs needed)")
    r.set_defaults(fn=cmd_run)
    e = sub.add_parser("export-ssp", help="write the system as SSP 1.0 (.ssp with the FMUs)")
    e.add_argument("scenario", nargs="?", help="scenario (default: the embedded default)")
    e.add_argument("output", help="the .ssp file to write")
    e.add_argument("--fmus", default=str(DEFAULT_FMU_DIR), help="folder of built FMUs")
    e.set_defaults(fn=cmd_export_ssp)
    _register_commands(sub)
    ap.add_argument("--debug", action="store_true", help="show the Python traceback of an unexpected error")
    args = ap.parse_args(argv)
    from cosimshaft.cosim.master import MasterError
    from cosimshaft.cosim.system import ScenarioError
    try:
        return args.fn(args)
    except (ScenarioError, MasterError) as exc:
        print(f"cosimshaft: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:   # the master's RunInterrupted says when and where
        print(f"cosimshaft: {exc or 'interrupted'}", file=sys.stderr)
        return 128 + getattr(exc, "signum", 2)          # 130 Ctrl-C, 143 SIGTERM
    except Exception as exc:           # one line, the traceback only when asked
        if args.debug:
            raise
        print(f"cosimshaft: error: {type(exc).__name__}: {exc} (--debug shows the traceback)", file=sys.stderr)
        return 1


def entry() -> None:
    """Console-script entry point: ``main()``, then leave.

    Once pythonfmu FMU libraries (GasForce, CrankTrain, TorqueReplay) were loaded in this
    process, leave with the exit status without C-level finalisers: pythonfmu 0.7.0's
    teardown at process exit, after many instances, intermittently corrupts the heap (seen
    as "corrupted double-linked list" / SIGABRT after a study had written everything),
    which would turn a finished run's exit status into 134. Every result file is closed by
    then; Dask clusters are closed by the commands that start them. A process that loaded
    only native FMUs (MotorDrive, OilFilmBearing) leaves normally."""
    rc = main()
    master = sys.modules.get("cosimshaft.cosim.master")
    if master is not None and master.PYTHONFMU_LOADED[0]:
        import os
        master.remove_extracted()       # os._exit skips the atexit clean-up
        ssp = sys.modules.get("cosimshaft.cosim.ssp")
        if ssp is not None:
            ssp.remove_temporary_folders()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(int(rc or 0))
    sys.exit(rc)


if __name__ == "__main__":
    entry()
