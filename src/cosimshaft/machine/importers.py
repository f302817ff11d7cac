"""Import a mass-elastic train from another tool's file into a :class:`~.model.Machine`.

Both importers give a *torsional-only* machine: stations and shafts, the default motor,
no crankshaft, bearings or cylinders (the file carries no slider-crank data). Such a
machine serves the modal analyses; write it out (:func:`.write.to_toml`) and add the
crankshaft to run it in time. A machine has one series chain, so branched or geared
trains are refused. Every error is a :class:`~.read.MachineError` of one line,
``file:line: column or element: problem``.

* :func:`from_csv`: a station table, one row a station in train order from the driver.
* :func:`from_tors`: openTorsion's TORS JSON (the OpenTorsion Editor's export).
"""
from __future__ import annotations

import csv
import difflib
import json
import json.decoder
import json.scanner
import math
import re
from pathlib import Path

from . import checks
from .model import Machine, Shaft, Station
from .read import NAME, MachineError, _Where
from .units import UnitError, to_si

# ---- CSV ----------------------------------------------------------------------------------
#: column → SI unit ("" for the station name); the rest optional, empty cells 0
CSV_COLUMNS = {"station": None, "inertia": "kg*m^2", "stiffness_to_next": "N*m/rad",
               "damping_to_next": "N*m*s/rad", "damping": "N*m*s/rad"}
_REQUIRED = ("station", "inertia", "stiffness_to_next")
_HEADER = re.compile(r"^\s*([A-Za-z_]+)\s*(?:\[(.*)\])?\s*$")


def from_csv(path: str | Path, *, rated_speed: float | str, name: str | None = None,
             description: str = "") -> Machine:
    """The torsional-only machine of a mass-elastic station table.

    Parameters
    ----------
    path : str or Path
        CSV with a header row ``station,inertia,stiffness_to_next,damping_to_next,damping``
        (the last two optional). A header may carry the column's unit in brackets
        (``inertia [kg*m^2]``, ``stiffness_to_next [kN*m/rad]``), read by pint; without
        one the column is SI. One row a station, in train order from the driver; the last
        row's ``stiffness_to_next`` (and ``damping_to_next``) empty. Empty dampings are 0;
        blank lines and lines starting with ``#`` are skipped.

        A ``throw`` column is refused: the table holds no crankshaft, so no station can
        be a throw (give throws in a machine file).
    rated_speed : float or str
        Rated speed [rad/s], or a quantity string (``"1486 rpm"``).
    name : str, optional
        The machine's name (default: the file's stem).

    Raises
    ------
    MachineError
        ``file:line: column: problem``.
    """
    path = Path(path)
    text = _read(path)
    rows = [(no, r) for no, r in _csv_rows(text) if r and any(c.strip() for c in r)
            and not r[0].lstrip().startswith("#")]
    if not rows:
        raise MachineError(f"{path}: empty table: give a header row {','.join(CSV_COLUMNS)}")
    header_line, header = rows[0]
    columns = _csv_header(path, header_line, header)
    if len(rows) < 2:
        raise MachineError(f"{path}:{header_line}: no station rows below the header")
    stations, links = [], []
    for i, (no, row) in enumerate(rows[1:]):
        where = f"{path}:{no}"
        if len(row) != len(columns):
            raise MachineError(f"{where}: {len(row)} cells, the header has {len(columns)}")
        cells = {col: (cell.strip(), factor) for (col, factor), cell in zip(columns, row)}
        last = i == len(rows) - 2
        station = cells["station"][0]
        if not station:
            raise MachineError(f"{where}: station: empty station name")
        if station in (s.name for s in stations):
            raise MachineError(f"{where}: station: {station!r} is defined twice")
        value = {col: _csv_number(where, col, *cells[col]) for col in cells if col != "station"}
        if value["inertia"] is None or not value["inertia"] > 0:
            raise MachineError(f"{where}: inertia: must be a number > 0, got {cells['inertia'][0]!r}")
        for col in ("damping", "damping_to_next"):
            if (value.get(col) or 0.0) < 0:
                raise MachineError(f"{where}: {col}: must be >= 0, got {cells[col][0]!r}")
        k, c = value["stiffness_to_next"], value.get("damping_to_next")
        if last and (k is not None or c is not None):
            col = "stiffness_to_next" if k is not None else "damping_to_next"
            raise MachineError(f"{where}: {col}: the last station has no next station: leave it empty")
        if not last and (k is None or not k > 0):
            raise MachineError(f"{where}: stiffness_to_next: must be a number > 0 (the connection to the next "
                               f"station), got {cells['stiffness_to_next'][0]!r}")
        stations.append(Station(station, value["inertia"], value.get("damping") or 0.0))
        if not last:
            links.append((k, c or 0.0))
    shafts = [Shaft(a.name, b.name, k, c) for a, b, (k, c) in zip(stations, stations[1:], links)]
    return _machine(path, stations, shafts, rated_speed, name, description)


def _csv_rows(text: str):
    reader = csv.reader(text.splitlines())
    for row in reader:
        yield reader.line_num, row


def _csv_header(path: Path, line: int, header: list) -> list:
    """(column, factor to SI) of every header cell."""
    columns = []
    for cell in header:
        m = _HEADER.match(cell)
        col = m.group(1).lower() if m else cell.strip()
        if col == "throw":
            raise MachineError(f"{path}:{line}: throw: a station table imports as a torsional-only machine "
                               "(no crankshaft): drop the column and give the throws in a machine file")
        if not m or col not in CSV_COLUMNS:
            near = difflib.get_close_matches(col, list(CSV_COLUMNS), n=1)
            hint = f"; did you mean {near[0]!r}?" if near else f"; columns: {', '.join(CSV_COLUMNS)}"
            raise MachineError(f"{path}:{line}: {cell.strip()!r}: unknown column{hint}")
        if col in (c for c, _ in columns):
            raise MachineError(f"{path}:{line}: {col}: column given twice")
        unit, si = m.group(2), CSV_COLUMNS[col]
        if unit is not None and si is None:
            raise MachineError(f"{path}:{line}: {col}: a name column has no unit")
        try:
            factor = to_si(f"1 {unit}", si) if unit and unit.strip() else 1.0
        except UnitError as exc:
            raise MachineError(f"{path}:{line}: {col}: unit [{unit}]: {exc}") from None
        columns.append((col, factor))
    missing = [c for c in _REQUIRED if c not in (c for c, _ in columns)]
    if missing:
        raise MachineError(f"{path}:{line}: missing column {missing[0]!r} (header: {','.join(CSV_COLUMNS)})")
    return columns


def _csv_number(where: str, col: str, cell: str, factor: float) -> float | None:
    if cell == "":
        return None
    try:
        v = float(cell)
    except ValueError:
        raise MachineError(f"{where}: {col}: {cell!r} is not a number") from None
    if not math.isfinite(v):
        raise MachineError(f"{where}: {col}: must be finite, got {cell!r}")
    return v * factor


# ---- TORS ---------------------------------------------------------------------------------
#: openTorsion's defaults where a TORS ShaftContinuous gives none [Pa], [kg/m³]
TORS_SHEAR_MODULUS = 80e9
TORS_DENSITY = 8000.0


class _Dict(dict):
    line = 0


class _List(list):
    line = 0


def _json_with_lines(text: str):
    """JSON whose objects and arrays know the line they open on (``.line``)."""
    def at(parse, kind):
        def parse_at(s_and_end, *args):
            value, end = parse(s_and_end, *args)
            out = kind(value)
            out.line = s_and_end[0].count("\n", 0, s_and_end[1]) + 1
            return out, end
        return parse_at

    decoder = json.JSONDecoder()
    decoder.parse_object = at(json.decoder.JSONObject, _Dict)
    decoder.parse_array = at(json.decoder.JSONArray, _List)
    decoder.scan_once = json.scanner.py_make_scanner(decoder)
    return decoder.decode(text)


def from_tors(path: str | Path, *, rated_speed: float | str, name: str | None = None,
              description: str = "") -> Machine:
    """The torsional-only machine of an openTorsion TORS file.

    A TORS file (JSON) holds ``components``, each a list of ``elements`` along the shaft
    line, and ``structure``: connections ``["A.last element", "B.first element"]``
    joining them into one line. Along it, a ``Disk`` (``inertia`` [kg·m²], ``damping``
    to ground [N·m·s/rad]) sits at the current node (disks on one node add up), a
    ``ShaftDiscrete`` (``stiffness`` [N·m/rad], ``damping``) leads to the next node, and
    a ``ShaftContinuous`` (``length``, ``outerDiameter``, ``innerDiameter`` [mm],
    ``density`` [kg/m³], default 8000; ``damping``) is lumped: its stiffness G·J/L
    (G = 80 GPa, openTorsion's) and its inertia ρ·J·L split half to each end node
    (openTorsion itself keeps the consistent 2x2 mass matrix, whose frequencies lie
    slightly below; its parser also drops a continuous shaft's damping, kept here).

    A node is a station, named by its first disk (``"component.element"``) or, without
    one, by the continuous shaft that starts or ends there (``"component.element end"``).
    ``excitation`` entries are ignored.

    Parameters
    ----------
    path : str or Path
    rated_speed : float or str
        Rated speed [rad/s], or a quantity string (``"1486 rpm"``).
    name : str, optional
        The machine's name (default: the file's ``name``, else its stem).

    Raises
    ------
    MachineError
        ``file:line: component.element.key: problem``; gears and branched lines are
        refused (a machine is one series chain).
    """
    path = Path(path)
    try:
        data = _json_with_lines(_read(path))
    except json.JSONDecodeError as exc:
        raise MachineError(f"{path}:{exc.lineno}: not valid JSON: {exc.msg}") from None
    if not isinstance(data, dict) or not isinstance(data.get("components"), list) or not data["components"]:
        raise MachineError(f"{path}:{getattr(data, 'line', 1)}: components: a TORS file is an object with a "
                           "non-empty list 'components'")
    components = _tors_components(path, data["components"])
    order = _tors_order(path, data, components)
    nodes, links = [[]], []     # a node: [(name, inertia, damping, is a disk)]; a link: (k, c, name, line)
    for comp in order:
        for el in comp["elements"]:
            _tors_element(path, f"{comp['name']}.{el['name']}", el, nodes, links)
    stations = []
    for i, parts in enumerate(nodes):
        label = next((p[0] for p in parts if p[3]), parts[0][0] if parts else f"node {i}")
        inertia = math.fsum(p[1] for p in parts)
        if not inertia > 0:
            around = [links[j] for j in (i - 1, i) if 0 <= j < len(links)]
            between = f" between {' and '.join(a[2] for a in around)}" if around else ""
            raise MachineError(f"{path}:{around[-1][3] if around else data.line}: node {i}{between}: no inertia:"
                               f" put a Disk or a ShaftContinuous there (or join the shafts in series)")
        stations.append(Station(label, inertia, math.fsum(p[2] for p in parts)))
    shafts = [Shaft(a.name, b.name, k, c) for a, b, (k, c, *_) in zip(stations, stations[1:], links)]
    name = name or (data.get("name") if NAME.match(str(data.get("name", ""))) else None)
    return _machine(path, stations, shafts, rated_speed, name, description)


def _tors_components(path: Path, components: list) -> dict:
    out = {}
    for comp in components:
        line = getattr(comp, "line", 1)
        if not isinstance(comp, dict) or not isinstance(comp.get("name"), str):
            raise MachineError(f"{path}:{line}: components: each component is an object with a 'name'")
        n = comp["name"]
        if n in out:
            raise MachineError(f"{path}:{line}: {n}: component defined twice")
        els = comp.get("elements")
        if not isinstance(els, list) or not els:
            raise MachineError(f"{path}:{line}: {n}.elements: must be a non-empty list of elements")
        seen = set()
        for el in els:
            if not isinstance(el, dict) or not isinstance(el.get("name"), str) or "type" not in el:
                raise MachineError(f"{path}:{getattr(el, 'line', line)}: {n}.elements: each element is an "
                                   "object with a 'name' and a 'type'")
            if el["type"] == "GearElement":
                raise MachineError(f"{path}:{el.line}: {n}.{el['name']}: a gear: a geared train has several "
                                   "shaft lines and speeds; a machine is one series chain (refer the train to "
                                   "one speed first)")
            if el["name"] in seen:
                raise MachineError(f"{path}:{el.line}: {n}.{el['name']}: element defined twice")
            seen.add(el["name"])
        out[n] = comp
    return out


def _tors_order(path: Path, data: dict, components: dict) -> list:
    """The components in shaft-line order (one series line, else MachineError)."""
    structure = data.get("structure", [])
    s_line = getattr(structure, "line", data.line)
    if not isinstance(structure, list):
        raise MachineError(f"{path}:{s_line}: structure: must be a list of connections")
    after = {}                              # component → the next one
    for conn in structure:
        line = getattr(conn, "line", s_line)
        if not (isinstance(conn, list) and len(conn) == 2 and all(isinstance(e, str) for e in conn)):
            raise MachineError(f"{path}:{line}: structure: a connection is [\"component.element\", "
                               f"\"component.element\"], got {conn!r}")
        (a, a_el), (b, b_el) = (_split(path, line, e, components) for e in conn)
        if a_el != components[a]["elements"][-1]["name"] or b_el != components[b]["elements"][0]["name"]:
            raise MachineError(f"{path}:{line}: structure: {conn[0]} -> {conn[1]}: a branch (a machine is one "
                               "series chain: join a component's last element to the next one's first)")
        if a in after or b in after.values():
            raise MachineError(f"{path}:{line}: structure: {conn[0]} -> {conn[1]}: {a if a in after else b} "
                               "already has a connection on that side: a branch (a machine is one series chain)")
        after[a] = b
    starts = [n for n in components if n not in after.values()]
    order = [starts[0]] if starts else []
    while order and order[-1] in after and len(order) <= len(components):
        order.append(after[order[-1]])
    if len(order) != len(components):
        loose = next((n for n in components if n not in order), None) if starts else next(iter(components))
        raise MachineError(f"{path}:{components[loose].line}: {loose}: not on one shaft line with "
                           f"{starts[0] if starts else 'the others'} (the structure holds a loop or a second group)")
    return [components[n] for n in order]


def _split(path: Path, line: int, end: str, components: dict) -> tuple:
    comp, _, el = end.rpartition(".")
    if comp not in components or el not in (e["name"] for e in components[comp]["elements"]):
        raise MachineError(f"{path}:{line}: structure: {end!r}: no such component.element")
    return comp, el


def _tors_element(path: Path, label: str, el: dict, nodes: list, links: list) -> None:
    """Add element ``el`` to the nodes and links of the line built so far."""
    def number(key, default=None, positive=False):
        v = el.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 \
                or (positive and v == 0):
            raise MachineError(f"{path}:{el.line}: {label}.{key}: must be a number {'>' if positive else '>='} 0, "
                               f"got {el.get(key)!r}")
        return float(v)

    kind = el["type"]
    if kind == "Disk":
        nodes[-1].append((label, number("inertia"), number("damping", 0.0), True))
    elif kind == "ShaftDiscrete":
        links.append((number("stiffness", positive=True), number("damping", 0.0), label, el.line))
        nodes.append([])
    elif kind == "ShaftContinuous":
        L, D, d = (number(k, positive=k != "innerDiameter") * 1e-3 for k in ("length", "outerDiameter",
                                                                             "innerDiameter"))
        if not d < D:
            raise MachineError(f"{path}:{el.line}: {label}.innerDiameter: must be smaller than outerDiameter")
        J = math.pi * (D ** 4 - d ** 4) / 32.0
        half = number("density", TORS_DENSITY, positive=True) * J * L / 2.0
        nodes[-1].append((f"{label} start", half, 0.0, False))
        links.append((TORS_SHEAR_MODULUS * J / L, number("damping", 0.0), label, el.line))
        nodes.append([(f"{label} end", half, 0.0, False)])
    else:
        raise MachineError(f"{path}:{el.line}: {label}.type: {kind!r} is not one of Disk, ShaftDiscrete, "
                           "ShaftContinuous")


# ---- both ---------------------------------------------------------------------------------
def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise MachineError(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise MachineError(f"{path}: not UTF-8 text") from None


def _machine(path: Path, stations: list, shafts: list, rated_speed, name, description) -> Machine:
    name = name or path.stem
    if not NAME.match(name):
        raise MachineError(f"{path}: name: {name!r}: use letters, digits, - and _, starting with a letter "
                           "(give name=)")
    try:
        speed = to_si(rated_speed, "rad/s")
    except UnitError as exc:
        raise MachineError(f"{path}: rated_speed: {exc}") from None
    if not (math.isfinite(speed) and speed > 0):
        raise MachineError(f"{path}: rated_speed: must be > 0, got {rated_speed!r}")
    machine = Machine(name=name, description=description, rated_speed=speed, stations=tuple(stations),
                      shafts=tuple(shafts), source=str(path))
    checks.check_machine(machine, _Where(str(path), ""))
    return machine
