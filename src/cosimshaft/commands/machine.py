"""``cosimshaft machine list | check FILE | show FILE [--json] | import TABLE --out FILE
| schema``: the machine files.

``check`` prints what the machine is (stations, throws, journals, degrees of freedom,
masses), its lumped torsional natural frequencies (motor rotor free and held), whether it
can run in time, and warnings (a motor far from the load it drives). ``show --json``
prints the resolved SI values and the lumped torsional chain (station names, inertias
[kg·m²], stiffnesses [N·m/rad], dampings, in train order). ``import`` turns a
mass-elastic CSV table or an openTorsion TORS JSON file into a machine file.
"""
from __future__ import annotations

import json
import math
import sys
from functools import partial
from pathlib import Path

from cosimshaft.commands import error, plain_help

_err = partial(error, command="machine")


def register(subparsers) -> None:
    p = subparsers.add_parser("machine", help="check, show, import and list machine files",
                              description=plain_help(__doc__.split("\n\n", 1)[1]))
    sub = p.add_subparsers(dest="machine_cmd", required=True)
    sub.add_parser("list", help="the shipped machines").set_defaults(fn=cmd_list)
    c = sub.add_parser("check", help="summary, lumped natural frequencies, warnings")
    c.add_argument("file", help="machine file or shipped machine name")
    c.add_argument("--opentorsion", action="store_true",
                   help="also compute the lumped frequencies with openTorsion (if installed) and print both")
    c.set_defaults(fn=cmd_check)
    s = sub.add_parser("show", help="the resolved SI values and the lumped torsional chain")
    s.add_argument("file", help="machine file or shipped machine name")
    s.add_argument("--json", action="store_true", help="one JSON object (default: a machine file in SI)")
    s.set_defaults(fn=cmd_show)
    i = sub.add_parser("import", help="a mass-elastic CSV table or openTorsion TORS JSON to a machine file")
    i.add_argument("table", help="CSV (station,inertia,stiffness_to_next,damping_to_next,damping) or .json (TORS)")
    i.add_argument("--rpm", type=float, required=True, help="rated speed [rpm]")
    i.add_argument("--name", help="machine name (default: the table's file stem)")
    i.add_argument("--out", required=True, help="machine file to write")
    i.set_defaults(fn=cmd_import)
    sub.add_parser("schema", help="the machine file's JSON Schema").set_defaults(fn=cmd_schema)


def _load(ref):
    from cosimshaft.machine import MachineError, load_machine
    try:
        return load_machine(ref), None
    except MachineError as exc:
        return None, _err(exc)


def cmd_list(a) -> int:
    from cosimshaft.machine import load_machine, shipped_machines
    for name in shipped_machines():
        m = load_machine(name)
        print(f"{name:<20} {m.n_throws:>2} throws  {m.rated_rpm:7.1f} rpm  {m.description}")
    return 0


def summary_lines(m) -> list[str]:
    """The text of ``machine check``."""
    from cosimshaft.cosim.machine_system import simulation_problem
    from cosimshaft.machine import torsional_chain
    chain = torsional_chain(m)
    lo, hi = (w * 30 / math.pi for w in m.speed_range)
    lines = [f"machine {m.name}: {m.description}" if m.description else f"machine {m.name}",
             f"  rated speed {m.rated_rpm:.1f} rpm (range {lo:.1f}-{hi:.1f} rpm); motor {m.motor.model}, "
             f"{m.motor.rated_power / 1e3:.0f} kW",
             f"  stations {len(m.stations)}, connections {len(m.shafts)}, throws {m.n_throws}, main bearings "
             f"{m.n_bearings}, cylinders {len(m.cylinders)}, load steps {len(m.load_steps)}",
             f"  torsional DOFs {len(chain.names)} (motor rotor free), total inertia {chain.inertia.sum():.3f} kg*m^2"]
    if m.crankshaft:
        rec = sum(t.reciprocating_mass for t in m.crankshaft.throws)
        rot = sum(t.rotating_mass for t in m.crankshaft.throws)
        lines.append(f"  crank radius {m.crankshaft.crank_radius * 1e3:.2f} mm, conrod {m.crankshaft.conrod_length * 1e3:.1f}"
                     f" mm; reciprocating {rec:.1f} kg, rotating {rot:.1f} kg; journals carry "
                     f"{sum(b.journal_mass for b in m.bearings):.1f} kg")
    for held in (False, True):
        f = chain.natural_frequencies(rotor_held=held)
        what = "motor rotor held (prescribed speed)" if held else "motor rotor free"
        lines.append(f"  lumped torsional natural frequencies, {what} [Hz]: " + ", ".join(f"{x:.2f}" for x in f))
    problem = simulation_problem(m)
    lines.append("  runs in time: yes" if problem is None else f"  runs in time: no — {problem}")
    lines += [f"  warning: {w}" for w in warnings(m)]
    return lines


def warnings(m) -> list[str]:
    """What is possible but probably not meant: a motor far from its load."""
    from cosimshaft.cosim.machine_system import simulation_problem
    from cosimshaft.cosim.scenarios import mean_load_torque
    out = []
    if m.cylinders and simulation_problem(m) is None:
        load = mean_load_torque(m) * m.rated_speed
        ratio = m.motor.rated_power / load if load > 0 else math.inf
        if ratio > 2.0 or ratio < 1.0:
            out.append(f"motor rated {m.motor.rated_power / 1e3:.0f} kW for an indicated load of {load / 1e3:.0f} kW "
                       f"({ratio:.2f}x; a driver is usually sized at 1.0-1.5x its load)")
    return out


def cmd_check(a) -> int:
    m, status = _load(a.file)
    if m is None:
        return status
    print("\n".join(summary_lines(m)))
    if a.opentorsion:
        from cosimshaft.machine import torsional_chain
        try:
            from cosimshaft.machine.opentorsion_bridge import opentorsion_frequencies, to_opentorsion
            assembly = to_opentorsion(torsional_chain(m))
        except ImportError as exc:
            return _err(f"--opentorsion: {exc}")
        ours = torsional_chain(m).natural_frequencies(rotor_held=False)
        theirs = opentorsion_frequencies(assembly)
        print("  openTorsion, motor rotor free [Hz]: " + ", ".join(f"{x:.2f}" for x in theirs))
        n = min(len(ours), len(theirs))
        dev = max(abs(ours[:n] / theirs[:n] - 1.0)) if n else 0.0
        print(f"  largest relative difference: {dev:.2e}")
    return 0


def show_dict(m) -> dict:
    """``machine show --json``: the SI values and the lumped chain in train order."""
    from cosimshaft.machine import torsional_chain
    c = torsional_chain(m)
    chain = {"stations": [{"name": n, "inertia_kg_m2": float(J), "damping_to_ground_N_m_s_rad": float(d)}
                          for n, J, d in zip(c.names, c.inertia, c.damping_ground)],
             "connections": [{"from": c.names[i], "to": c.names[j], "stiffness_N_m_rad": k, "damping_N_m_s_rad": d}
                             for i, j, k, d in c.connections],
             "natural_frequencies_hz": {"rotor_free": c.natural_frequencies(False).tolist(),
                                        "rotor_held": c.natural_frequencies(True).tolist()}}
    return {"machine": m.as_dict(), "content_hash": m.content_hash(), "torsional_chain": chain}


def cmd_show(a) -> int:
    m, status = _load(a.file)
    if m is None:
        return status
    if a.json:
        json.dump(show_dict(m), sys.stdout, indent=1)
        print()
        return 0
    from cosimshaft.machine.write import to_toml
    sys.stdout.write(to_toml(m))
    return 0


def cmd_import(a) -> int:
    from cosimshaft.machine import MachineError
    from cosimshaft.machine.importers import from_csv, from_tors
    from cosimshaft.machine.write import to_toml
    src = Path(a.table)
    reader = from_tors if src.suffix.lower() == ".json" else from_csv
    try:
        m = reader(src, rated_speed=a.rpm * math.pi / 30.0, name=a.name or src.stem)
    except MachineError as exc:
        return _err(exc)
    out = Path(a.out)
    try:
        out.write_text(to_toml(m), encoding="utf-8")
    except OSError as exc:
        return _err(f"--out {out}: {exc.strerror}")
    print(f"wrote {out}: {len(m.stations)} stations, {len(m.shafts)} connections")
    return 0


def cmd_schema(a) -> int:
    from cosimshaft.machine.schema import json_schema
    json.dump(json_schema(), sys.stdout, indent=1)
    print()
    return 0
