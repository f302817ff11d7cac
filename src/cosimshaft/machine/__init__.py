"""The machine: one train described by a machine file (TOML, :mod:`.schema`), read and
checked in one place (:func:`load_machine`) into a :class:`Machine` of SI values. The
FMU builder takes its sizes from it, the master its wiring, the analyses their names and
counts; nothing below reads the file.

Shipped machines (``cosimshaft machine list``) live in ``cosimshaft/data/machines``.
"""
from __future__ import annotations

from .chain import TorsionalChain, throw_inertia, torsional_chain
from .model import (Bearing, Crankshaft, Cylinder, Gas, LoadStep, Machine, Motor, Pin, Shaft, Station,
                    Throw)
from .files import DEFAULT_MACHINE, MACHINES, resolve_path, shipped_machines
from .read import MachineError, load_machine, parse_machine

__all__ = ["Machine", "Station", "Shaft", "Throw", "Pin", "Crankshaft", "Bearing", "Cylinder", "Gas",
           "LoadStep", "Motor", "MachineError", "load_machine", "parse_machine", "TorsionalChain",
           "torsional_chain", "throw_inertia", "shipped_machines", "resolve_path", "MACHINES",
           "DEFAULT_MACHINE"]
