"""Which systems the reference integrates: the standard topology — MotorDrive
(prescribed | induction | vfd), GasForce (indicator | table), CrankTrain and 0 or 4
OilFilmBearing, wired as in the embedded scenarios — and its components by role."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..cosim.system import ScenarioError, System
from ..physics import crank_train as ct

N_CYL = ct.N_THROWS
KINDS = ("MotorDrive", "GasForce", "CrankTrain", "OilFilmBearing")


@dataclass
class Topology:
    """The component names by role."""

    motor: str
    gas: str
    crank: str
    bearings: list[str]          # component of journal 1..4 (empty: none)


def _kind(fmu: str) -> str:
    return Path(fmu).name.removesuffix(".fmu")


def _by_kind(system: System) -> dict[str, list[str]]:
    by = {k: [] for k in KINDS}
    for c in system.components.values():
        k = _kind(c.fmu)
        if k not in by:
            raise ScenarioError(f"monolithic reference: component {c.name!r} ({c.fmu}) is not one of "
                                f"{', '.join(KINDS)}")
        by[k].append(c.name)
    for k in KINDS[:3]:
        if len(by[k]) != 1:
            raise ScenarioError(f"monolithic reference: needs exactly one {k}, found {len(by[k])}")
    return by


def _bearings(by: dict[str, list[str]], crank: str, conns: set) -> list[str]:
    """The bearing feeding each journal (empty without bearings)."""
    if not by["OilFilmBearing"]:
        return []
    if len(by["OilFilmBearing"]) != ct.N_JOURNALS:
        raise ScenarioError(f"monolithic reference: needs 0 or {ct.N_JOURNALS} OilFilmBearing, "
                            f"found {len(by['OilFilmBearing'])}")
    bearings = []
    for j in range(1, ct.N_JOURNALS + 1):
        b = [s.split(".")[0] for s, d in conns if d == f"{crank}.Fx_{j}"]
        if len(b) != 1 or b[0] not in by["OilFilmBearing"]:
            raise ScenarioError(f"monolithic reference: {crank}.Fx_{j} is not fed by a bearing")
        bearings.append(b[0])
    return bearings


def _standard_connections(t: Topology, conns: set) -> set:
    """The connections of the standard train (the optional gas-force slopes where present)."""
    motor, gas, crank = t.motor, t.gas, t.crank
    expect = {(f"{motor}.phi", f"{crank}.phi_motor"), (f"{motor}.omega", f"{crank}.omega_motor"),
              (f"{crank}.T_motor_end", f"{motor}.T_load")}
    for i in range(1, N_CYL + 1):
        expect |= {(f"{crank}.theta_{i}", f"{gas}.theta_{i}"), (f"{crank}.x_{i}", f"{gas}.x_{i}"),
                   (f"{gas}.F_gas_{i}", f"{crank}.F_gas_{i}")}
    for j, b in enumerate(t.bearings, start=1):
        for q, v in (("xj", "x"), ("yj", "y"), ("vxj", "vx"), ("vyj", "vy"), ("omegaj", "omega")):
            expect.add((f"{crank}.{q}_{j}", f"{b}.{v}"))
        for port in ct.BEARING_PORTS:
            expect.add((f"{b}.{port}", f"{crank}.{port}_{j}"))
    # optional: the gas-force slopes (co-simulation coupling aid; exact force here)
    return expect | ({(f"{gas}.dFdx_{i}", f"{crank}.dFdx_{i}") for i in range(1, N_CYL + 1)} & conns)


def topology(system: System) -> Topology:
    """The components of ``system`` by role.

    Raises ScenarioError when the system is not of the supported topology or is wired
    differently from the standard connections."""
    by = _by_kind(system)
    motor, gas, crank = by["MotorDrive"][0], by["GasForce"][0], by["CrankTrain"][0]
    conns = {(c.src, c.dst) for c in system.connections}
    t = Topology(motor, gas, crank, _bearings(by, crank, conns))
    expect = _standard_connections(t, conns)
    missing, extra = expect - conns, conns - expect
    if missing or extra:
        what = [f"missing {s} -> {d}" for s, d in sorted(missing)][:3] + \
               [f"unsupported {s} -> {d}" for s, d in sorted(extra)][:3]
        raise ScenarioError("monolithic reference: the system is not wired as the standard train: "
                            + "; ".join(what))
    return t
