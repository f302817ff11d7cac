"""A scenario named on the command line (a file or an embedded name) as a :class:`System`.

Its own module because it reads both formats: :mod:`~cosimshaft.cosim.ssp` builds on
:mod:`~cosimshaft.cosim.system`, so the one function that chooses between them sits above
both (no import cycle).
"""
from __future__ import annotations

from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib


from cosimshaft.machine import MachineError, load_machine, resolve_path

from .machine_system import simulation_problem
from .ssp import read_ssp
from .system import DATA, DEFAULT_SCENARIO, ScenarioError, System


def load_system(scenario: str | Path | None, machine: str | Path | None = None) -> System:
    """The system of a scenario named on the command line.

    Parameters
    ----------
    machine : str or Path or None
        A machine file or shipped machine name (``--machine``): without ``scenario``,
        the default scenario's experiment on that machine as the file describes it (its
        own films and pins; :func:`machine_scenario`); with ``scenario``, that scenario
        with its ``[scenario] machine`` replaced.
    scenario : str or Path or None
        A scenario file (``.toml``, or ``.ssp``: an SSP archive, whose FMUs are unpacked
        and become the system's :attr:`System.fmu_dir`), the name of an embedded scenario
        (``default``, ``rigid``, ``mc``, …: ``DATA/<name>.toml``, used when no such file
        exists), or None for :data:`DEFAULT_SCENARIO`.

    Returns
    -------
    System
        The system, validated.

    Raises
    ------
    ScenarioError
        The file cannot be read or is not a valid scenario (for an SSP archive its
        subclass :class:`~cosimshaft.cosim.ssp.SSPError`).
    """
    if machine is not None:
        return machine_scenario(machine, scenario)
    path = Path(scenario) if scenario else DEFAULT_SCENARIO
    if path.suffix == ".ssp":
        return read_ssp(path)
    if not path.exists() and (DATA / f"{path.name}.toml").exists():
        path = DATA / f"{path.name}.toml"   # embedded scenario by name
    return System.from_toml(path)


def machine_scenario(machine: str | Path, scenario: str | Path | None = None) -> System:
    """A scenario on machine ``machine`` (file or shipped name).

    Without ``scenario``: the default scenario's experiment on the machine as it is (its
    own films and pins), the chain pre-twisted by the mean load torque (the cylinders'
    indicated power over the rated speed) so the start transient is short. With
    ``scenario`` (a TOML file or embedded name): that scenario, its ``machine`` replaced.
    """
    ref = str(resolve_path(machine).resolve()) if resolve_path(machine).exists() else str(machine)
    if scenario is None:
        base = System.from_toml(DEFAULT_SCENARIO)
        try:
            m = load_machine(machine)
        except MachineError as exc:
            raise ScenarioError(f"--machine: {exc}") from None
        problem = simulation_problem(m)
        if problem:
            raise ScenarioError(f"--machine {machine}: cannot run in time: {problem}")
        data = {"scenario": {"name": m.name, "description": m.description, "machine": ref},
                "experiment": {k: v for k, v in base.experiment.__dict__.items() if v is not None},
                "components": {"crank": {"parameters": {"T_initial": mean_load_torque(m)}}}}
        return System.from_dict(data, source=f"--machine {machine}")
    path = Path(scenario)
    if not path.exists() and (DATA / f"{path.name}.toml").exists():
        path = DATA / f"{path.name}.toml"
    text = path.read_text(encoding="utf-8")
    data = tomllib.loads(text)
    data.setdefault("scenario", {})["machine"] = ref
    if "extends" in data["scenario"]:
        raise ScenarioError(f"{path}: --machine replaces the machine of a scenario that extends none "
                            "(this one extends another; give --machine alone or a scenario of its own)")
    return System.from_dict(data, source=str(path), text=text)


def mean_load_torque(m) -> float:
    """The machine's mean load torque [N·m]: the cylinders' closed-form indicated power
    at the rated speed over that speed (0 without cylinders)."""
    from cosimshaft.physics import gas_force as gf
    from .machine_system import gas_parameters
    p = gas_parameters(m)
    cyls = [gf.CylinderGas(bore=p[f"bore_{c.throw}"], d_rod=p[f"d_rod_{c.throw}"], stroke=p["stroke"],
                           Ps=p[f"Ps_{c.throw}"], Pd=p[f"Pd_{c.throw}"], clearance_he=p[f"clearance_he_{c.throw}"],
                           clearance_ce=p[f"clearance_ce_{c.throw}"], n_compression=p["n_compression"],
                           n_expansion=p["n_expansion"], loss_suction=p["loss_suction"],
                           loss_discharge=p["loss_discharge"]) for c in m.cylinders if c.acting == "double"]
    return gf.indicated_power(cyls, m.rated_rpm) / m.rated_speed if cyls else 0.0
