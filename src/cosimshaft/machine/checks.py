"""A machine that cannot exist is refused with the reason: the train must hold together,
the slider-cranks must turn, the cylinders must fit their throws."""
from __future__ import annotations

from .schema import MAX_THROWS


def check_machine(m, where) -> None:
    """Raise ``where.error(path, reason)`` for the first impossibility of machine ``m``
    (``where``: :class:`~.read._Where` of its file)."""
    _check_speeds(m, where)
    _check_train(m, where)
    if m.crankshaft is not None:
        _check_crankshaft(m, where)
    _check_cylinders(m, where)
    _check_load_steps(m, where)


def _check_speeds(m, where) -> None:
    lo, hi = m.speed_range
    if lo > m.rated_speed:
        raise where.error(("machine", "min_speed"), "must not exceed rated_speed")
    if hi < m.rated_speed:
        raise where.error(("machine", "max_speed"), "must not be below rated_speed")


def _check_train(m, where) -> None:
    names = [s.name for s in m.stations]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise where.error(("station", i, "name"), f"station {n!r} is defined twice")
    if len(m.stations) > 1 and not m.shafts:
        raise where.error(("station",), "the train falls apart: no [[shaft]] connects its stations")
    for i, s in enumerate(m.shafts):
        for key, n in (("from", s.start), ("to", s.end)):
            if n not in names:
                raise where.error(("shaft", i, key), f"no station {n!r} (stations: {', '.join(names)})")
        if s.start == s.end:
            raise where.error(("shaft", i, "to"), "connects a station to itself")
    _check_connected(m, names, where)
    couplings = [i for i, s in enumerate(m.shafts) if s.coupling]
    if len(couplings) > 1:
        raise where.error(("shaft", couplings[1], "coupling"), "only one connection can be the coupling")


def _check_connected(m, names, where) -> None:
    """Every station reachable from the first (the motor rotor)."""
    seen, todo = {names[0]}, [names[0]]
    while todo:
        n = todo.pop()
        for s in m.shafts:
            for a, b in ((s.start, s.end), (s.end, s.start)):
                if a == n and b not in seen:
                    seen.add(b)
                    todo.append(b)
    loose = [i for i, n in enumerate(names) if n not in seen]
    if loose:
        raise where.error(("station", loose[0]), f"the train falls apart: station {names[loose[0]]!r} is not "
                          f"connected to {names[0]!r} by any [[shaft]]")


def _check_crankshaft(m, where) -> None:
    c = m.crankshaft
    if not c.conrod_length > c.crank_radius:
        raise where.error(("crankshaft", "conrod_length"), f"conrod ({c.conrod_length:g} m) must be longer than "
                          f"the crank radius ({c.crank_radius:g} m): the slider-crank cannot turn")
    n = len(c.throws)
    if n > MAX_THROWS:
        raise where.error(("crankshaft", "throw", MAX_THROWS), f"{n} throws: at most {MAX_THROWS}")
    for i, t in enumerate(c.throws):
        if not 0 < t.restitution <= 1:
            raise where.error(("crankshaft", "throw", i, "restitution"), "must be in (0, 1]")
        if t.pin_clearance > 0 and not t.small_end_mass < t.reciprocating_mass:
            raise where.error(("crankshaft", "throw", i, "small_end_mass"),
                              "must be less than reciprocating_mass for a clearance joint")
    p = c.pin
    for k in ("nu_pin", "nu_bush"):
        if not getattr(p, k) < 0.5:
            raise where.error(("crankshaft", "pin", k), "Poisson ratio must be below 0.5")
    if p.mu_dynamic > p.mu_static:
        raise where.error(("crankshaft", "pin", "mu_dynamic"), "must not exceed mu_static")
    if not p.v_dynamic > p.v_stiction:
        raise where.error(("crankshaft", "pin", "v_dynamic"), "must exceed v_stiction")
    thrown = {}
    for i, s in enumerate(m.stations):
        if s.throw is None:
            continue
        if s.throw > n:
            raise where.error(("station", i, "throw"), f"throw {s.throw}: the crankshaft has {n} throws")
        if s.throw in thrown:
            raise where.error(("station", i, "throw"), f"throw {s.throw} is already station {thrown[s.throw]!r}")
        thrown[s.throw] = s.name
    missing = [k for k in range(1, n + 1) if k not in thrown]
    if missing:
        raise where.error(("crankshaft", "throw", missing[0] - 1), f"throw {missing[0]} is no station of the "
                          "train (give a [[station]] with throw = " f"{missing[0]})")


def _check_cylinders(m, where) -> None:
    seen = set()
    for i, c in enumerate(m.cylinders):
        if c.throw > m.n_throws:
            raise where.error(("cylinder", i, "throw"), f"throw {c.throw}: the machine has {m.n_throws} throws")
        if c.throw in seen:
            raise where.error(("cylinder", i, "throw"), f"throw {c.throw} already has a cylinder")
        seen.add(c.throw)
        if not c.rod_diameter < c.bore:
            raise where.error(("cylinder", i, "rod_diameter"), f"the rod ({c.rod_diameter:g} m) must be thinner "
                              f"than the bore ({c.bore:g} m)")
        if not c.discharge_pressure > c.suction_pressure:
            raise where.error(("cylinder", i, "discharge_pressure"), "must exceed suction_pressure")
    for k in ("loss_suction", "loss_discharge"):
        if not getattr(m.gas, k) < 1:
            raise where.error(("gas", k), "must be below 1")


def _check_load_steps(m, where) -> None:
    names = set()
    for i, s in enumerate(m.load_steps):
        if s.name in names:
            raise where.error(("load_step", i, "name"), f"load step {s.name!r} is defined twice")
        names.add(s.name)
        for end in s.unloaded:
            throw = int(end[:-2])
            cyl = m.cylinder_of(throw)
            if cyl is None:
                raise where.error(("load_step", i, "unloaded"), f"{end!r}: throw {throw} has no cylinder")
            if cyl.acting != "double" and end[-2:] != cyl.acting[0] + "e":
                raise where.error(("load_step", i, "unloaded"), f"{end!r}: cylinder {throw} is single acting "
                                  f"({cyl.acting} end)")
