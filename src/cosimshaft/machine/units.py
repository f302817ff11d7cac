"""Quantities of a machine file: a number in SI, or a string with its unit (``"350 mm"``,
``"1486 rpm"``, ``"45 kg*m^2"``) converted to SI by pint."""
from __future__ import annotations

import functools

import pint


@functools.lru_cache(maxsize=1)
def registry() -> pint.UnitRegistry:
    """The one unit registry (pint's is slow to build; every conversion shares it)."""
    return pint.UnitRegistry()


class UnitError(ValueError):
    """A value cannot be read as a quantity of the unit it must have."""


def to_si(value, unit: str) -> float:
    """``value`` (a number, already in ``unit``; or a string with a unit) in ``unit``.

    Parameters
    ----------
    value : float or int or str
        The value as written in the file.
    unit : str
        The SI unit the machine keeps it in, in pint's spelling (``"kg*m^2"``,
        ``"N*m/rad"``, ``"rad/s"``, ``"rad"``; ``""`` for a pure number).

    Raises
    ------
    UnitError
        A string that is no quantity, or one of another dimension (the message says
        which dimension was expected).
    """
    if isinstance(value, bool):
        raise UnitError(f"expected a number or a quantity in {unit or 'no unit'}, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if not isinstance(value, str):
        raise UnitError(f"expected a number or a string with a unit ({unit}), got {type(value).__name__}")
    ureg = registry()
    try:
        q = ureg.Quantity(value.strip())
    except Exception:                       # pint raises several kinds on bad text
        raise UnitError(f"{value!r} is not a quantity (write e.g. \"{_example(unit)}\")") from None
    try:
        return float(q.to(unit or "dimensionless").magnitude)
    except pint.DimensionalityError:
        raise UnitError(f"{value!r} is not a {_dimension(unit)} (expected a unit like {unit or 'none'})") from None


def _dimension(unit: str) -> str:
    names = {"m": "length", "kg": "mass", "kg*m^2": "moment of inertia", "N*m/rad": "torsional stiffness",
             "N*m*s/rad": "torsional damping", "rad/s": "rotational speed", "rad": "angle", "Pa": "pressure",
             "Pa*s": "dynamic viscosity", "W": "power", "Hz": "frequency", "V": "voltage", "N": "force",
             "s": "time", "N/m": "stiffness", "N*s/m": "damping", "m/s": "velocity", "m/s^2": "acceleration"}
    return names.get(unit, f"quantity in {unit}")


def _example(unit: str) -> str:
    examples = {"m": "350 mm", "kg*m^2": "45 kg*m^2", "rad/s": "1486 rpm", "rad": "90 deg",
                "N*m/rad": "3.0e6 N*m/rad", "Pa": "25 bar", "W": "350 kW"}
    return examples.get(unit, f"1 {unit}" if unit else "1")
