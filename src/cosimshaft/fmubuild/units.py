"""Unit definitions shared by every FMU's modelDescription.xml.

Each unit is given by its SI base-unit exponents (FMI 2.0 ``BaseUnit``) and the
display units a user would rather read (FMI: display = factor * value + offset).
"""
from __future__ import annotations

import math

# name -> (base-unit exponents, {display unit: factor})
UNITS: dict[str, tuple[dict[str, float], dict[str, float]]] = {
    "s": ({"s": 1}, {"ms": 1e3}),
    "Hz": ({"s": -1}, {}),
    "rad": ({"rad": 1}, {"deg": 180.0 / math.pi}),
    # degrees as a unit of its own, for angle parameters given in degrees
    "deg": ({"rad": 1, "factor": math.pi / 180.0}, {}),
    "rad/s": ({"rad": 1, "s": -1}, {"rpm": 60.0 / (2.0 * math.pi)}),
    "rad/s2": ({"rad": 1, "s": -2}, {}),
    # revolutions per minute as a unit of its own, for speed parameters given in rpm
    "rpm": ({"rad": 1, "s": -1, "factor": 2.0 * math.pi / 60.0}, {}),
    "m": ({"m": 1}, {"mm": 1e3, "um": 1e6}),
    "m/s": ({"m": 1, "s": -1}, {}),
    "m/s2": ({"m": 1, "s": -2}, {}),
    "m2": ({"m": 2}, {"mm2": 1e6}),
    "m3": ({"m": 3}, {}),
    "kg": ({"kg": 1}, {}),
    "kg.m2": ({"kg": 1, "m": 2}, {}),
    "N": ({"kg": 1, "m": 1, "s": -2}, {"kN": 1e-3}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {"kN.m": 1e-3}),
    "N/m": ({"kg": 1, "s": -2}, {"N/um": 1e-6}),
    "N.s/m": ({"kg": 1, "s": -1}, {}),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, {"kN.m/rad": 1e-3}),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, {}),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, {"bar": 1e-5, "MPa": 1e-6}),
    "Pa.s": ({"kg": 1, "m": -1, "s": -1}, {"mPa.s": 1e3}),
    "W": ({"kg": 1, "m": 2, "s": -3}, {"kW": 1e-3}),
    "K": ({"K": 1}, {}),
    "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, {"kV": 1e-3}),
    "A": ({"A": 1}, {"kA": 1e-3}),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, {}),
}


def display_units(unit: str) -> dict[str, float]:
    """Display units (name -> factor) available for ``unit``."""
    return UNITS[unit][1]


def unit_definitions_xml(used: set[str]):
    """``<UnitDefinitions>`` element (lxml) for the units in ``used``."""
    from lxml import etree

    root = etree.Element("UnitDefinitions")
    for name in sorted(used):
        if name not in UNITS:
            raise KeyError(f"unit {name!r} is not defined in cosimshaft.fmubuild.units")
        base, disp = UNITS[name]
        u = etree.SubElement(root, "Unit", name=name)
        etree.SubElement(u, "BaseUnit", **{k: f"{v:.16g}" for k, v in base.items()})
        for dname, factor in disp.items():
            etree.SubElement(u, "DisplayUnit", name=dname, factor=f"{factor:.16g}")
    return root
