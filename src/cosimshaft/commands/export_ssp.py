"""``cosimshaft export-ssp [SCENARIO] OUTPUT [--fmus DIR]``: write the system as an SSP 1.0
archive with its FMUs."""
from __future__ import annotations

from pathlib import Path

from cosimshaft.commands import DEFAULT_FMU_DIR, MACHINE_HELP


def register(subparsers) -> None:
    e = subparsers.add_parser("export-ssp", help="write the system as SSP 1.0 (.ssp with the FMUs)")
    e.add_argument("scenario", nargs="?", help="scenario (default: the embedded default)")
    e.add_argument("--machine", help=MACHINE_HELP)
    e.add_argument("output", help="the .ssp file to write")
    e.add_argument("--fmus", default=str(DEFAULT_FMU_DIR), help="folder of built FMUs")
    e.set_defaults(fn=cmd_export_ssp)


def cmd_export_ssp(a) -> int:
    from cosimshaft.cosim.ssp import write_ssp
    from cosimshaft.cosim.scenarios import load_system

    system = load_system(a.scenario, a.machine)
    path = write_ssp(system, Path(a.output), Path(a.fmus))
    print(f"wrote {path}")
    return 0
