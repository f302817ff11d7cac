"""A machine as a co-simulation system: its FMU components with their parameters from
the machine file and the connections generated from its throws and journals (no list of
connections by hand).

The time-domain crank train takes a train of the shape motor rotor → motor shaft → hub →
coupling → hub → crankshaft input → throw 1 → … → throw N (one cylinder per throw, one
main bearing per throw); :func:`simulation_problem` says why another train cannot run in
time (it can still be analysed: :mod:`cosimshaft.machine.chain`).
"""
from __future__ import annotations

import math

from cosimshaft.machine import Machine

#: what a scenario may choose for the machine's films: its own, or all of one kind
FILMS = ("machine", "nonlinear", "linear", "rigid")
#: an unloader window that covers every run (s)
ALWAYS = 1e9
BEARING_PORTS = ("Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy")


def fmu_names(m: Machine) -> dict[str, str]:
    """The FMU (model name in the FMU folder) of each component kind for machine ``m``:
    the sized FMUs carry their sizes in the name (``CrankTrain_6t6j``, ``GasForce_6c``),
    so that machines of different sizes run side by side in one process; machines of the
    same sizes share them (the machine's values are their parameters). The paper's
    compressor's sizes keep the plain names of the default set."""
    n, j = m.n_throws, m.n_bearings
    default = n == DEFAULT_THROWS and j == DEFAULT_THROWS
    return {"motor": "MotorDrive", "bearing": "OilFilmBearing",
            "crank": "CrankTrain" if default else f"CrankTrain_{n}t{j}j",
            "gas": "GasForce" if n == DEFAULT_THROWS else f"GasForce_{n}c"}


#: the throws (and lumped journals) of the default FMU set: the paper's compressor
DEFAULT_THROWS = 4


def simulation_problem(m: Machine) -> str | None:
    """Why machine ``m`` cannot run in time on the crank train, or None when it can."""
    if m.crankshaft is None or m.n_throws == 0:
        return "the machine has no crankshaft throws: only its torsional modes can be analysed, not a run in time"
    n = m.n_throws
    names = [s.name for s in m.stations]
    want = 3 + n
    if len(m.stations) != want or any(m.stations[3 + i].throw != i + 1 for i in range(n)):
        return (f"the crank train runs a train of motor rotor, motor-side hub, crank-side hub and the {n} throws "
                f"in throw order ({want} stations); this one has {len(m.stations)}: {', '.join(names)}")
    pairs = [(s.start, s.end) for s in m.shafts]
    chain = [(names[i], names[i + 1]) for i in range(want - 1)]
    if sorted(pairs) != sorted(chain):
        return "the crank train runs a series chain: each [[shaft]] joins a station to the next one in file order"
    coupling = [s for s in m.shafts if s.coupling]
    if coupling and (coupling[0].start, coupling[0].end) != chain[1]:
        return "the crank train's coupling is the connection between the two hubs (stations 2 and 3)"
    if any(s.damping for s in m.stations[:3]):
        return "damping to ground is modelled on the throws only (motor rotor and hubs: give 0)"
    if len(m.cylinders) != n:
        return f"the crank train needs one cylinder per throw ({n}); the machine has {len(m.cylinders)}"
    if m.n_bearings != n:
        return f"the lumped crankshaft has one main journal per throw ({n} bearings); the machine has {m.n_bearings}"
    if len({b.film == "rigid" for b in m.bearings}) > 1:
        return "the journals are all on films or all rigid (the crank train's journal_support is one setting)"
    return None


def _shaft(m: Machine, a: int, b: int):
    na, nb = m.stations[a].name, m.stations[b].name
    return next(s for s in m.shafts if {s.start, s.end} == {na, nb})


def crank_parameters(m: Machine, films: str = "machine") -> dict:
    """The CrankTrain FMU's parameters of machine ``m`` [SI; angles in deg]."""
    c, n = m.crankshaft, m.n_throws
    st = m.stations
    p = {"r": c.crank_radius, "l": c.conrod_length, "J_hub_motor": st[1].inertia, "J_hub_crank": st[2].inertia,
         "omega0": m.rated_speed}
    for key, (a, b) in (("motor_shaft", (0, 1)), ("coupling", (1, 2)), ("crank_input", (2, 3))):
        s = _shaft(m, a, b)
        p[f"k_{key}"], p[f"c_{key}"] = s.stiffness, s.damping
    pin = c.pin
    p.update(R_pin=pin.radius, L_pin=pin.length, E_pin=pin.E_pin, nu_pin=pin.nu_pin, E_bush=pin.E_bush,
             nu_bush=pin.nu_bush, C_max=pin.C_max, h_max=pin.h_max, mu_s=pin.mu_static, mu_d=pin.mu_dynamic,
             v_s=pin.v_stiction, v_d=pin.v_dynamic)
    for i, t in enumerate(c.throws, start=1):
        station = m.throw_station(i)
        bearing = m.bearings[i - 1]
        p.update({f"m_rec_{i}": t.reciprocating_mass, f"m_rot_{i}": t.rotating_mass, f"J_throw_{i}": station.inertia,
                  f"crank_phase_deg_{i}": math.degrees(t.phase), f"cylinder_angle_deg_{i}": math.degrees(t.cylinder_angle),
                  f"c_abs_{i}": station.damping, f"m_journal_{i}": bearing.journal_mass,
                  f"c_bearing_{i}": bearing.clearance, f"clearance_{i}": t.pin_clearance,
                  f"restitution_{i}": t.restitution, f"m_small_end_{i}": t.small_end_mass,
                  f"contact_model_{i}": t.contact_model})
        if i < n:
            s = _shaft(m, 2 + i, 3 + i)
            p[f"k_crank_{i}"], p[f"c_crank_{i}"] = s.stiffness, s.damping
    p["journal_support"] = "rigid" if _film(m, films, 0) == "rigid" else "film"
    return p


def _film(m: Machine, films: str, j: int) -> str:
    return m.bearings[j].film if films == "machine" else films


def gas_parameters(m: Machine, load_step: str | None = None) -> dict:
    """The GasForce FMU's parameters of machine ``m`` at load step ``load_step`` (its
    name; None: every end loaded). A single-acting cylinder's idle end is held at suction
    pressure (its unloader always open)."""
    step = _load_step(m, load_step)
    g = m.gas
    p = {"mode": "table" if g.table_file else "indicator", "stroke": 2.0 * m.crankshaft.crank_radius,
         "n_compression": g.n_compression, "n_expansion": g.n_expansion, "loss_suction": g.loss_suction,
         "loss_discharge": g.loss_discharge}
    if g.table_file:
        p["table_file"] = str(m.relative(g.table_file))
    for c in sorted(m.cylinders, key=lambda c: c.throw):
        i = c.throw
        p.update({f"bore_{i}": c.bore, f"d_rod_{i}": c.rod_diameter,
                  f"Ps_{i}": c.suction_pressure * (step.suction_pressure_factor if step else 1.0),
                  f"Pd_{i}": c.discharge_pressure * (step.discharge_pressure_factor if step else 1.0),
                  f"clearance_he_{i}": c.clearance_head, f"clearance_ce_{i}": c.clearance_crank})
        idle = {"head": ["ce"], "crank": ["he"]}.get(c.acting, [])
        idle += [e[-2:] for e in (step.unloaded if step else ()) if int(e[:-2]) == i]
        for end in idle:
            p[f"unload_from_{end}_{i}"], p[f"unload_until_{end}_{i}"] = -ALWAYS, ALWAYS
    return p


def _load_step(m: Machine, name: str | None):
    if name is None:
        return None
    for s in m.load_steps:
        if s.name == name:
            return s
    known = ", ".join(s.name for s in m.load_steps) or "none defined"
    raise ValueError(f"machine {m.name!r} has no load step {name!r} (load steps: {known})")


def motor_parameters(m: Machine) -> dict:
    """The MotorDrive FMU's parameters of machine ``m`` (the rotor is its first station)."""
    mo = m.motor
    p = {"mode": mo.model, "P_rated": mo.rated_power, "rpm_rated": (mo.rated_speed or m.rated_speed) * 30 / math.pi,
         "poles": mo.poles, "f_grid": mo.line_frequency, "J_rotor": m.stations[0].inertia,
         "breakdown_ratio": mo.breakdown_torque_ratio, "efficiency": mo.efficiency, "rpm_set": m.rated_rpm}
    if mo.line_voltage is not None:
        p["V_line"] = mo.line_voltage
    return p


def bearing_parameters(m: Machine, j: int, films: str = "machine") -> dict:
    """The OilFilmBearing FMU's parameters of main bearing ``j`` (0-based)."""
    b = m.bearings[j]
    return {"mode": _film(m, films, j), "L": b.length, "D": b.diameter, "c": b.clearance, "mu": b.viscosity,
            "W_static": b.static_load, "omega_nominal": b.linearisation_speed or m.rated_speed}


def components(m: Machine, films: str = "machine", load_step: str | None = None) -> dict:
    """The scenario format's ``[components]`` of machine ``m``: motor, gas, crank and a
    bearing per main journal on films (none when the journals are rigid)."""
    problem = simulation_problem(m)
    if problem:
        raise ValueError(f"machine {m.name!r} cannot run in time: {problem}")
    if films not in FILMS:
        raise ValueError(f"films = {films!r}; allowed: {', '.join(FILMS)}")
    fmu = fmu_names(m)
    out = {"motor": {"fmu": fmu["motor"], "parameters": motor_parameters(m)},
           "gas": {"fmu": fmu["gas"], "parameters": gas_parameters(m, load_step)},
           "crank": {"fmu": fmu["crank"], "parameters": crank_parameters(m, films)}}
    if out["crank"]["parameters"]["journal_support"] == "film":
        for j in range(m.n_bearings):
            out[f"bearing{j + 1}"] = {"fmu": fmu["bearing"], "parameters": bearing_parameters(m, j, films)}
    return out


def connections(m: Machine, with_bearings: bool) -> list[dict]:
    """The scenario format's ``[[connections]]`` of machine ``m``: motor ↔ crank, every
    throw ↔ its cylinder, every journal ↔ its bearing, the gas slopes."""
    out = [("motor.phi", "crank.phi_motor"), ("motor.omega", "crank.omega_motor"), ("crank.T_motor_end", "motor.T_load")]
    for i in range(1, m.n_throws + 1):
        out += [(f"crank.theta_{i}", f"gas.theta_{i}"), (f"crank.x_{i}", f"gas.x_{i}"),
                (f"gas.F_gas_{i}", f"crank.F_gas_{i}")]
    if with_bearings:
        for j in range(1, m.n_bearings + 1):
            b = f"bearing{j}"
            out += [(f"crank.{q}j_{j}", f"{b}.{q}") for q in ("x", "y", "vx", "vy", "omega")]
            out += [(f"{b}.{port}", f"crank.{port}_{j}") for port in BEARING_PORTS]
    out += [(f"gas.dFdx_{i}", f"crank.dFdx_{i}") for i in range(1, m.n_throws + 1)]
    return [{"from": a, "to": b} for a, b in out]


def scenario_data(m: Machine, films: str = "machine", load_step: str | None = None) -> dict:
    """Machine ``m`` in the scenario format: ``components`` and ``connections`` (merge a
    scenario's experiment, overrides and extra connections onto it)."""
    comps = components(m, films, load_step)
    return {"components": comps, "connections": connections(m, "bearing1" in comps)}
