"""Write a :class:`~.model.Machine` as a machine file (schema v1) that reads back to an
equal machine: every value in SI, floats as ``repr`` (exact), keys that are None left out.

The tables and keys are the schema's (:data:`.schema.TOP`), in its order; a key is written
when the object has an attribute of its name, so a shaft's geometry keys (``length``,
``outer_diameter`` …, an input form of its stiffness) are never written: its
``stiffness`` is.
"""
from __future__ import annotations

import json

from . import schema
from .model import Machine

#: file key → attribute, where they differ (a Shaft's ``from``/``to``)
_ATTR = {"from": "start", "to": "end"}
#: table → the Machine's (or its parent's) attribute holding it; "" the machine itself
_HOLDER = {"machine": "", "station": "stations", "shaft": "shafts", "bearing": "bearings",
           "cylinder": "cylinders", "load_step": "load_steps", "throw": "throws"}


def to_toml(machine: Machine) -> str:
    """The machine file of ``machine`` (``parse_machine`` of it gives an equal Machine)."""
    out = [f"# machine {machine.name!r}: every value in SI", f"schema_version = {schema.SCHEMA_VERSION}"]
    for name, table in schema.TOP.items():
        _table(out, name, table, _held(machine, name))
    return "\n".join(out) + "\n"


def _held(obj, name: str):
    attr = _HOLDER.get(name, name)
    return obj if attr == "" else getattr(obj, attr)


def _table(out: list, path: str, table: schema.Table, value) -> None:
    if value is None:
        return
    for item in value if table.array else (value,):
        out += ["", f"[[{path}]]" if table.array else f"[{path}]"]
        for key_name, key in table.keys.items():
            v = getattr(item, _ATTR.get(key_name, key_name), None)
            if v is not None:
                out.append(f"{key_name} = {_value(v, key)}")
        for sub, subtable in table.tables.items():
            _table(out, f"{path}.{sub}", subtable, _held(item, sub))


def _value(v, key: schema.Key) -> str:
    if key.kind == "quantity":
        return repr(float(v))
    if key.kind == "bool":
        return "true" if v else "false"
    if key.kind == "int":
        return str(int(v))
    # a JSON string or list of strings is a TOML basic string or array
    return json.dumps(list(v) if key.kind == "list" else v, ensure_ascii=False)
