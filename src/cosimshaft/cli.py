"""Command line: ``cosimshaft <command> …``, the commands of :mod:`cosimshaft.commands`.

This module builds the parser, runs the command and turns its errors into exit codes
(:func:`main`, :func:`entry`). The commands live in :mod:`cosimshaft.commands`, one module
each; :func:`~cosimshaft.cosim.scenarios.load_system` in :mod:`cosimshaft.cosim.scenarios`.
The names below the imports are re-exported for the scripts and tests that import them
from here.
"""
from __future__ import annotations

import argparse
import sys

import cosimshaft
from cosimshaft import commands
from cosimshaft.commands import DEFAULT_FMU_DIR, error
from cosimshaft.commands.build import FMU_SOURCES, build_all, cmd_build
from cosimshaft.commands.export_ssp import cmd_export_ssp
from cosimshaft.commands.run import cmd_run, results_folder
from cosimshaft.cosim.scenarios import load_system
from cosimshaft.cosim.system import DATA, DEFAULT_SCENARIO

__all__ = ["main", "entry", "load_system", "build_all", "results_folder", "cmd_build", "cmd_run",
           "cmd_export_ssp", "DATA", "DEFAULT_SCENARIO", "DEFAULT_FMU_DIR", "FMU_SOURCES"]

def main(argv=None) -> int:
    """Parse ``argv`` (default: ``sys.argv[1:]``), run the command; return its exit status.

    ScenarioError and MasterError: one line, 2; Ctrl-C or SIGTERM: one line, 128 + the
    signal; anything else: one line and 1 (the traceback with ``--debug``)."""
    ap = argparse.ArgumentParser(prog="cosimshaft", description=cosimshaft.__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    commands.register_all(sub)
    ap.add_argument("--debug", action="store_true", help="show the Python traceback of an unexpected error")
    ap.add_argument("--version", action="version", version=f"cosimshaft {cosimshaft.__version__}")
    args = ap.parse_args(argv)
    from cosimshaft.cosim.master import MasterError
    from cosimshaft.cosim.system import ScenarioError
    try:
        return args.fn(args)
    except (ScenarioError, MasterError) as exc:
        return error(exc)
    except KeyboardInterrupt as exc:   # the master's RunInterrupted says when and where
        print(f"cosimshaft: {exc or 'interrupted'}", file=sys.stderr)
        return 128 + getattr(exc, "signum", 2)          # 130 Ctrl-C, 143 SIGTERM
    except Exception as exc:           # one line, the traceback only when asked
        if args.debug:
            raise
        return error(f"{type(exc).__name__}: {exc} (--debug shows the traceback)", status=1)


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
