"""The machine file's schema, version 1: every table and key with its unit, default and
meaning. :func:`json_schema` states it as a JSON Schema (checked by ``jsonschema``);
the units and the physics checks come after (:mod:`.read`).

Quantities are numbers in the SI unit given here, or strings with a unit that pint
reads (``"350 mm"``, ``"1486 rpm"``, ``"45 kg*m^2"``, ``"25 bar"``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

SCHEMA_VERSION = 1
MAX_THROWS = 10
CONTACT_MODELS = ("ln", "efm", "hybrid")
FILM_MODELS = ("nonlinear", "linear", "rigid")
MOTOR_MODELS = ("prescribed", "induction", "vfd", "induction-dq")
ACTING = ("double", "head", "crank")


@dataclass(frozen=True)
class Key:
    """One key: ``unit`` (pint spelling; "" a pure number) for a quantity, else ``kind``
    (``str``, ``int``, ``bool``, ``enum`` with ``choices``, ``list``)."""
    description: str
    unit: str | None = None
    default: object = None
    kind: str = "quantity"
    choices: tuple = ()
    minimum: float | None = None          # value >= minimum
    positive: bool = False                # value > 0
    required: bool = False


def Q(description, unit, default=None, **kw) -> Key:
    return Key(description, unit, default, **kw)


def S(description, default=None, **kw) -> Key:
    return Key(description, None, default, kind="str", **kw)


def E(description, choices, default=None, **kw) -> Key:
    return Key(description, None, default, kind="enum", choices=tuple(choices), **kw)


@dataclass(frozen=True)
class Table:
    """A table (``array``: an array of tables ``[[name]]``) and its keys."""
    description: str
    keys: dict
    array: bool = False
    required: bool = False
    tables: dict = field(default_factory=dict)


MACHINE = Table("What the machine is", {
    "name": S("Short name: letters, digits, - and _ (the FMUs' modelIdentifier carries it)", required=True),
    "description": S("One line on the machine", ""),
    "rated_speed": Q("Rated (normal operating) crankshaft speed", "rad/s", required=True, positive=True),
    "min_speed": Q("Minimum continuous speed (speed range of the interference check; default rated)", "rad/s",
                   positive=True),
    "max_speed": Q("Maximum continuous speed (default rated)", "rad/s", positive=True),
}, required=True)

MOTOR = Table("The driver (the first station of the train is its rotor)", {
    "model": E("Drive model: prescribed speed, Kloss induction, VFD speed loop, dq induction", MOTOR_MODELS,
               "prescribed"),
    "rated_power": Q("Rated shaft power (data sheet)", "W", 250e3, positive=True),
    "rated_speed": Q("Rated speed at rated load (data sheet; sets the rated slip)", "rad/s", None, positive=True),
    "poles": Key("Number of poles (even)", None, 4, kind="int", minimum=2),
    "line_frequency": Q("Supply frequency", "Hz", 50.0, positive=True),
    "breakdown_torque_ratio": Q("Pull-out torque / rated torque (Kloss)", "", 2.2, positive=True),
    "efficiency": Q("Efficiency at rated load", "", 0.95, positive=True),
    "line_voltage": Q("Supply voltage, rms line to line (induction-dq)", "V", None, positive=True),
})

STATION = Table("A station of the mass-elastic train, in order from the driver", {
    "name": S("Station name (unique)", required=True),
    "inertia": Q("Polar moment of inertia about the shaft axis (a throw: webs, pin and counterweights; the "
                 "conrod's rotating and the reciprocating shares are added from [[crankshaft.throw]])",
                 "kg*m^2", required=True, positive=True),
    "damping": Q("Absolute damping to ground (a throw: bearing drag)", "N*m*s/rad", 0.0, minimum=0.0),
    "throw": Key("The crank throw (1-based index into [[crankshaft.throw]]) this station is", None, None,
                 kind="int", minimum=1),
}, array=True, required=True)

SHAFT = Table("A connection between two stations: stiffness given, or the shaft's geometry", {
    "from": S("Station on the driver side", required=True),
    "to": S("Station on the driven side", required=True),
    "stiffness": Q("Torsional stiffness (or give length, outer_diameter and shear_modulus)", "N*m/rad",
                   positive=True),
    "damping": Q("Torsional damping", "N*m*s/rad", 0.0, minimum=0.0),
    "length": Q("Shaft length (stiffness from geometry: G*pi*(D^4 - d^4)/(32*L))", "m", positive=True),
    "outer_diameter": Q("Shaft outer diameter", "m", positive=True),
    "inner_diameter": Q("Shaft bore (hollow shaft)", "m", 0.0, minimum=0.0),
    "shear_modulus": Q("Shear modulus of the shaft material", "Pa", 79.3e9, positive=True),
    "coupling": Key("This connection is the coupling: the torques at its two ends are the train's measured "
                    "sections (T_motor_end, T_crank_end)", None, False, kind="bool"),
}, array=True)

THROW = Table("A crank throw with its slider-crank and crosshead pin", {
    "phase": Q("Crank angle of the throw from throw 1 (the firing order), + in the direction of rotation",
               "rad", 0.0),
    "cylinder_angle": Q("Cylinder axis angle in the bearing frame (0: +x; in-line all 0, opposed 0/180 deg, "
                        "V e.g. +-45 deg)", "rad", 0.0),
    "reciprocating_mass": Q("Piston + rod + crosshead + 1/3 conrod", "kg", 30.0, minimum=0.0),
    "rotating_mass": Q("Conrod share at the crank pin (2/3 conrod)", "kg", 10.0, minimum=0.0),
    "pin_clearance": Q("Radial crosshead-pin clearance (0: ideal joint)", "m", 0.0, minimum=0.0),
    "contact_model": E("Pin contact law: Lankarani-Nikravesh, improved elastic foundation, hybrid",
                       CONTACT_MODELS, "ln"),
    "restitution": Q("Coefficient of restitution of the pin contact, in (0, 1]", "", 0.9, positive=True),
    "small_end_mass": Q("Conrod small-end share of the reciprocating mass (moves with the bushing)", "kg", 5.0,
                        positive=True),
}, array=True)

PIN = Table("The crosshead pins and their contact (all throws)", {
    "radius": Q("Crosshead pin radius", "m", 0.035, positive=True),
    "length": Q("Small-end bushing contact length", "m", 0.080, positive=True),
    "E_pin": Q("Young's modulus of the pin", "Pa", 2.07e11, positive=True),
    "nu_pin": Q("Poisson ratio of the pin", "", 0.29, minimum=0.0),
    "E_bush": Q("Young's modulus of the bushing", "Pa", 1.10e11, positive=True),
    "nu_bush": Q("Poisson ratio of the bushing", "", 0.34, minimum=0.0),
    "mu_static": Q("Static friction coefficient", "", 0.10, minimum=0.0),
    "mu_dynamic": Q("Dynamic friction coefficient", "", 0.08, minimum=0.0),
    "v_stiction": Q("Stiction velocity limit", "m/s", 1.0e-3, positive=True),
    "v_dynamic": Q("Full dynamic friction from this sliding speed", "m/s", 1.0e-2, positive=True),
    "C_max": Q("Hybrid contact: full step damping", "N*s/m", 1.0e5, minimum=0.0),
    "h_max": Q("Hybrid contact: penetration of full damping", "m", 1.0e-5, positive=True),
})

CRANKSHAFT = Table("The crankshaft: its throws, crank radius and conrods", {
    "crank_radius": Q("Crank radius (stroke / 2)", "m", required=True, positive=True),
    "conrod_length": Q("Conrod length, centre to centre", "m", required=True, positive=True),
}, tables={"throw": THROW, "pin": PIN})

BEARING = Table("A main bearing and its journal", {
    "name": S("Bearing name", ""),
    "diameter": Q("Bearing bore diameter", "m", required=True, positive=True),
    "length": Q("Land length", "m", required=True, positive=True),
    "clearance": Q("Radial clearance (the journal rubs beyond it)", "m", required=True, positive=True),
    "viscosity": Q("Dynamic viscosity of the oil at the film temperature", "Pa*s", required=True, positive=True),
    "film": E("Film model: nonlinear (finite-difference force tables), linear (K, C about the static "
              "equilibrium), rigid (journal held centred)", FILM_MODELS, "nonlinear"),
    "static_load": Q("Static load the film carries (linear film's equilibrium)", "N", 1344.0, minimum=0.0),
    "journal_mass": Q("Crankshaft mass carried by the journal", "kg", 40.0, positive=True),
    "linearisation_speed": Q("Journal speed of the linear film's coefficients (default: the rated speed)",
                             "rad/s", positive=True),
}, array=True)

CYLINDER = Table("A cylinder on a throw (one per throw)", {
    "throw": Key("The throw it is driven by (1-based)", None, None, kind="int", minimum=1, required=True),
    "acting": E("double, or single acting on the head or the crank end", ACTING, "double"),
    "bore": Q("Cylinder bore", "m", required=True, positive=True),
    "rod_diameter": Q("Piston-rod diameter (crank end)", "m", 0.045, minimum=0.0),
    "suction_pressure": Q("Suction pressure, absolute, at the flange", "Pa", 1.0e6, positive=True),
    "discharge_pressure": Q("Discharge pressure, absolute, at the flange", "Pa", 2.5e6, positive=True),
    "clearance_head": Q("Head-end clearance volume / head-end swept volume", "", 0.15, minimum=0.0),
    "clearance_crank": Q("Crank-end clearance volume / crank-end swept volume", "", 0.18, minimum=0.0),
}, array=True)

GAS = Table("The gas (all cylinders)", {
    "n_compression": Q("Polytropic exponent of compression", "", 1.30, minimum=1.0),
    "n_expansion": Q("Polytropic exponent of re-expansion", "", 1.25, minimum=1.0),
    "loss_suction": Q("Suction valve loss fraction (cylinder at Ps (1 - loss))", "", 0.03, minimum=0.0),
    "loss_discharge": Q("Discharge valve loss fraction (cylinder at Pd (1 + loss))", "", 0.04, minimum=0.0),
    "table_file": S("Measured p(theta) table (CSV theta_deg, p_he_i, p_ce_i), relative to this file; "
                    "empty: the indicator cycle", ""),
})

LOAD_STEP = Table("An operating point the train runs at", {
    "name": S("Load step name (unique)", required=True),
    "unloaded": Key("Cylinder ends deactivated (suction valve held open), as \"<throw>he\" or \"<throw>ce\" "
                    "(e.g. [\"1he\", \"3ce\"])", None, [], kind="list"),
    "suction_pressure_factor": Q("Suction pressures times this factor", "", 1.0, positive=True),
    "discharge_pressure_factor": Q("Discharge pressures times this factor", "", 1.0, positive=True),
}, array=True)

TOP = {"machine": MACHINE, "motor": MOTOR, "station": STATION, "shaft": SHAFT, "crankshaft": CRANKSHAFT,
       "bearing": BEARING, "cylinder": CYLINDER, "gas": GAS, "load_step": LOAD_STEP}


def _key_schema(k: Key) -> dict:
    s: dict = {"description": k.description}
    if k.kind == "quantity":
        s["type"] = ["number", "string"]
        s["x-unit"] = k.unit
    elif k.kind == "enum":
        s["enum"] = list(k.choices)
    else:
        s["type"] = {"str": "string", "int": "integer", "bool": "boolean", "list": "array"}[k.kind]
        if k.kind == "int" and k.minimum is not None:
            s["minimum"] = k.minimum
        if k.kind == "list":
            s["items"] = {"type": "string"}
    if k.default is not None:
        s["default"] = k.default
    return s


def _table_schema(t: Table) -> dict:
    props = {n: _key_schema(k) for n, k in t.keys.items()}
    props.update({n: _table_schema(sub) for n, sub in t.tables.items()})
    obj = {"type": "object", "description": t.description, "properties": props, "additionalProperties": False,
           "required": [n for n, k in t.keys.items() if k.required]}
    return {"type": "array", "items": obj, "description": t.description} if t.array else obj


def json_schema() -> dict:
    """The machine file's schema as a JSON Schema (draft 2020-12)."""
    props = {"schema_version": {"const": SCHEMA_VERSION, "description": "Version of this schema"}}
    props.update({n: _table_schema(t) for n, t in TOP.items()})
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": "cosimshaft machine file",
            "type": "object", "properties": props, "additionalProperties": False,
            "required": ["schema_version"] + [n for n, t in TOP.items() if t.required]}


def table_at(path: tuple) -> Table | None:
    """The table a key path (without array indices) lies in, or None."""
    names = [p for p in path if isinstance(p, str)]
    t: Table | None = None
    tables = TOP
    for n in names:
        if n not in tables:
            return t
        t = tables[n]
        tables = t.tables
    return t
