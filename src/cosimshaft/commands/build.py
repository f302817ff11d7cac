"""``cosimshaft build [--out DIR] [--machine FILE]``: build every FMU of the FMU
definitions; with ``--machine``, also the CrankTrain and GasForce sized by that machine's
throws and journals (``CrankTrain_<n>t<j>j``, ``GasForce_<n>c``; up to date ones are kept)."""
from __future__ import annotations

import importlib.util
import tempfile
from pathlib import Path

from cosimshaft import fmu_definitions
from cosimshaft.commands import DEFAULT_FMU_DIR, error
from cosimshaft.fmubuild.native import load_definition

#: the FMU definitions: a folder per model
FMU_SOURCES = fmu_definitions.SOURCES


def register(subparsers) -> None:
    b = subparsers.add_parser("build", help="build every FMU")
    b.add_argument("--out", default=str(DEFAULT_FMU_DIR), help="output folder (default build/fmus)")
    b.add_argument("--machine", help="also build the FMUs sized by this machine file (or shipped machine)")
    b.set_defaults(fn=cmd_build)


def _load_module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def build_definition(name: str, out: Path) -> Path:
    """Build the native FMU of definition ``name`` (``fmus/<name>/model.py``, e.g.
    ``"oilfilm_bearing"``) into the folder ``out``; the FMU's path."""
    return Path(load_definition(FMU_SOURCES / name / "model.py").build_fmu(Path(out)))


def build_all(out: Path, sources: Path = FMU_SOURCES, quiet: bool = False) -> list[Path]:
    """Build every FMU of ``sources``: the native models ``*/model.py`` (each with a
    ``build_fmu(out_dir)``) and the pythonfmu scripts ``*/*_fmu.py``."""
    from cosimshaft.fmubuild.pyfmu import build_python_fmu

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    built = []
    for definition in sorted(Path(sources).glob("*/model.py")):
        built.append(Path(load_definition(definition).build_fmu(out)))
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


def sized_fmus(machine, out: Path, only_missing: bool = False, quiet: bool = False) -> list[Path]:
    """Build machine ``machine``'s sized CrankTrain and GasForce into ``out`` (the names
    of :func:`cosimshaft.cosim.machine_system.fmu_names`); the default sizes build nothing
    here (``build_all`` makes them). ``only_missing``: skip an FMU already in ``out``."""
    from cosimshaft.cosim.machine_system import fmu_names
    from cosimshaft.physics.crank_train import Layout
    names = fmu_names(machine)
    n, j = machine.n_throws, machine.n_bearings
    jobs = {names["crank"]: lambda: load_definition(FMU_SOURCES / "crank_train" / "model.py").build_fmu(
                out, layout=Layout(n, j, max(j, n + 1)), identifier=names["crank"]),
            names["gas"]: lambda: load_definition(FMU_SOURCES / "gas_force" / "model.py").build_fmu(
                out, n_cyl=n, identifier=names["gas"])}
    built = []
    for name, build in jobs.items():
        if name in ("CrankTrain", "GasForce") or (only_missing and (out / f"{name}.fmu").exists()):
            continue
        if not quiet:
            print(f"building {name} for machine {machine.name} (cached in {out} once built)", flush=True)
        out.mkdir(parents=True, exist_ok=True)
        built.append(Path(build()))
    return built


def cmd_build(a) -> int:
    machine = None
    if a.machine:
        from cosimshaft.machine import MachineError, load_machine
        try:
            machine = load_machine(a.machine)
        except MachineError as exc:
            return error(exc, "build")
    built = build_all(Path(a.out))
    if machine is not None:
        for p in sized_fmus(machine, Path(a.out)):
            print(f"built {p}")
    if not built:     # e.g. an install without the FMU definitions
        return error(f"no FMU definitions found in {FMU_SOURCES}; nothing built")
    return 0
