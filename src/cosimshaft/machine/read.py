"""Read a machine file into a :class:`~.model.Machine`: TOML → structure (JSON Schema) →
units (pint) → a machine that can exist (:mod:`.checks`). Every error is one line naming
the file, the line and the key."""
from __future__ import annotations

import difflib
import math
import re
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import jsonschema

from . import checks, schema
from .files import resolve_path
from .model import Bearing, Crankshaft, Cylinder, Gas, LoadStep, Machine, Motor, Pin, Shaft, Station, Throw
from .toml_lines import KeyLines
from .units import UnitError, to_si

NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_\-]*$")


class MachineError(ValueError):
    """A machine file cannot be read or describes no machine; the message is one line:
    ``file:line: key: problem``."""


class _Where:
    """Turns a key path into ``file:line: key`` for messages."""

    def __init__(self, source: str, text: str):
        self.source, self.lines = source, KeyLines(text)

    def __call__(self, path: tuple) -> str:
        line = self.lines.line(path) or 1       # a key missing at the top: the file's start
        key = _dotted(path)
        at = f"{self.source}:{line}"
        return f"{at}: {key}" if key else at

    def error(self, path: tuple, message: str) -> MachineError:
        return MachineError(f"{self(path)}: {message}")


def _dotted(path: tuple) -> str:
    out = ""
    for p in path:
        out += f"[{p + 1}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def load_machine(path: str | Path) -> Machine:
    """The machine of a machine file.

    Parameters
    ----------
    path : str or Path
        A machine file (TOML, schema :data:`~.schema.SCHEMA_VERSION`), or the name of a
        shipped machine (:func:`cosimshaft.machine.shipped_machines`).

    Returns
    -------
    Machine

    Raises
    ------
    MachineError
        One line: file, line, key and the problem.
    """
    path = resolve_path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise MachineError(f"{path}: cannot read machine file: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        line = exc.object[:exc.start].count(b"\n") + 1
        raise MachineError(f"{path}:{line}: not UTF-8 text; save the machine file as UTF-8") from None
    return parse_machine(text, str(path))


def parse_machine(text: str, source: str = "<machine>") -> Machine:
    """The machine of a machine file's text (``source`` names it in messages)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise MachineError(f"{source}:{m.group(1) if m else '?'}: not valid TOML: {exc}") from None
    where = _Where(source, text)
    _check_structure(data, where)
    machine = _build(data, where, source)
    checks.check_machine(machine, where)
    return machine


# ---- structure --------------------------------------------------------------------------
def _check_structure(data: dict, where: _Where) -> None:
    validator = jsonschema.Draft202012Validator(schema.json_schema())
    errors = sorted(validator.iter_errors(data), key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))))
    if not errors:
        return
    e = errors[0]
    path = tuple(e.absolute_path)
    if e.validator == "additionalProperties":
        known = set(e.schema.get("properties", {}))
        extra = sorted(k for k in e.instance if k not in known)
        bad = extra[0]
        near = difflib.get_close_matches(bad, known, n=1, cutoff=0.5)
        hint = f"; did you mean {near[0]!r}?" if near else f"; known keys: {', '.join(sorted(known))}"
        raise where.error(path + (bad,), f"unknown key{hint}")
    if e.validator == "required":
        missing = e.message.split("'")[1]
        raise where.error(path, f"missing required key {missing!r}")
    if e.validator == "const" and path == ("schema_version",):
        raise where.error(path, f"schema_version must be {schema.SCHEMA_VERSION} (this version of cosimshaft)")
    if e.validator == "enum":
        near = difflib.get_close_matches(str(e.instance), [str(c) for c in e.validator_value], n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise where.error(path, f"{e.instance!r} is not one of {', '.join(map(str, e.validator_value))}{hint}")
    if e.validator == "type":
        want = e.validator_value if isinstance(e.validator_value, str) else " or ".join(e.validator_value)
        what = "a table" if want == "object" else ("a list of tables [[...]]" if want == "array" and
                                                   isinstance(e.instance, dict) else want)
        raise where.error(path, f"must be {what}, got {type(e.instance).__name__} {e.instance!r}"[:200])
    raise where.error(path, e.message)


# ---- values -----------------------------------------------------------------------------
def _values(table: schema.Table, data: dict, path: tuple, where: _Where) -> dict:
    """The keys of one table in SI, defaults filled in (the structure is already valid)."""
    out = {}
    for name, key in table.keys.items():
        if name not in data:
            out[name] = key.default
            continue
        v = data[name]
        if key.kind == "quantity":
            try:
                v = to_si(v, key.unit)
            except UnitError as exc:
                raise where.error(path + (name,), str(exc)) from None
            if not math.isfinite(v):
                raise where.error(path + (name,), f"must be finite, got {v}")
            if key.positive and not v > 0:
                raise where.error(path + (name,), f"must be > 0, got {data[name]!r}")
            if key.minimum is not None and v < key.minimum:
                raise where.error(path + (name,), f"must be >= {key.minimum:g}, got {data[name]!r}")
        elif key.kind == "str" and name == "name" and path[:1] == ("machine",) and not NAME.match(v):
            raise where.error(path + (name,), f"{v!r}: use letters, digits, - and _, starting with a letter")
        out[name] = v
    return out


def _build(data: dict, where: _Where, source: str) -> Machine:
    m = _values(schema.MACHINE, data["machine"], ("machine",), where)
    motor = Motor(**_values(schema.MOTOR, data.get("motor", {}), ("motor",), where))
    stations = tuple(Station(**_values(schema.STATION, s, ("station", i), where))
                     for i, s in enumerate(data["station"]))
    shafts = tuple(_shaft(s, ("shaft", i), where) for i, s in enumerate(data.get("shaft", [])))
    crank = None
    if "crankshaft" in data:
        c = data["crankshaft"]
        cv = _values(schema.CRANKSHAFT, c, ("crankshaft",), where)
        throws = tuple(Throw(**_values(schema.THROW, t, ("crankshaft", "throw", i), where))
                       for i, t in enumerate(c.get("throw", [])))
        pin = Pin(**_values(schema.PIN, c.get("pin", {}), ("crankshaft", "pin"), where))
        crank = Crankshaft(cv["crank_radius"], cv["conrod_length"], throws, pin)
    bearings = tuple(Bearing(**_values(schema.BEARING, b, ("bearing", i), where))
                     for i, b in enumerate(data.get("bearing", [])))
    cylinders = tuple(Cylinder(**_values(schema.CYLINDER, c, ("cylinder", i), where))
                      for i, c in enumerate(data.get("cylinder", [])))
    gas = Gas(**_values(schema.GAS, data.get("gas", {}), ("gas",), where))
    steps = tuple(_load_step(s, ("load_step", i), where) for i, s in enumerate(data.get("load_step", [])))
    return Machine(name=m["name"], description=m["description"], rated_speed=m["rated_speed"],
                   min_speed=m["min_speed"], max_speed=m["max_speed"], motor=motor, stations=stations,
                   shafts=shafts, crankshaft=crank, bearings=bearings, cylinders=cylinders, gas=gas,
                   load_steps=steps, source=source)


def _shaft(data: dict, path: tuple, where: _Where) -> Shaft:
    v = _values(schema.SHAFT, data, path, where)
    geometry = [k for k in ("length", "outer_diameter") if data.get(k) is not None]
    if v["stiffness"] is None:
        if len(geometry) < 2:
            raise where.error(path, "give stiffness, or length and outer_diameter (with shear_modulus)")
        if not v["inner_diameter"] < v["outer_diameter"]:
            raise where.error(path + ("inner_diameter",), "must be smaller than outer_diameter")
        polar = math.pi * (v["outer_diameter"] ** 4 - v["inner_diameter"] ** 4) / 32.0
        v["stiffness"] = v["shear_modulus"] * polar / v["length"]
    elif geometry:
        raise where.error(path + (geometry[0],), "give stiffness or the shaft's geometry, not both")
    return Shaft(v["from"], v["to"], v["stiffness"], v["damping"], v["coupling"])


def _load_step(data: dict, path: tuple, where: _Where) -> LoadStep:
    v = _values(schema.LOAD_STEP, data, path, where)
    for k, end in enumerate(v["unloaded"]):
        if not re.fullmatch(r"[1-9][0-9]*(he|ce)", end):
            raise where.error(path + ("unloaded",), f"{end!r}: write a cylinder end as <throw>he or <throw>ce "
                              "(e.g. \"1he\")")
    v["unloaded"] = tuple(v["unloaded"])
    return LoadStep(**v)
