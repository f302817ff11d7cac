"""One FMU instance of an execution: its wiring buffers, its step call and its saved state.

Value references are resolved once; each FMU gets one fmi2SetReal and one fmi2GetReal
per step through preallocated ctypes arrays that are views of numpy buffers (no Python
lists in the loop).
"""
from __future__ import annotations

import ctypes
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2FMUstate


@dataclass
class Instance:
    """An instantiated FMU and its place in the execution's global output vector ``Y``.

    Attributes
    ----------
    name, path, md, fmu, log
        Component name, FMU file, model description, the fmpy slave and the messages
        it logged (status, text).
    in_vr, in_src, in_extrap, in_fresh : ndarray
        Per input: value reference, index of its source in ``Y``, linear extrapolation
        (bool), source stepped before this FMU in a Gauss–Seidel sweep (bool).
    out_slice : slice
        This FMU's outputs in ``Y``.
    in_buf, in_c, in_vr_c, out_vr_c, out_c
        The input values and the ctypes views the step passes to the library.
    seconds : float
        Time spent inside this FMU's set/doStep/get calls.
    raw_set, raw_step, raw_get
        The library's fmi2SetReal / fmi2DoStep / fmi2GetReal (fmpy's call wrapper costs
        ≈ 1 µs a call).
    """

    name: str
    path: Path
    md: object
    fmu: FMU2Slave
    log: list = field(default_factory=list)
    in_vr: np.ndarray = None
    in_src: np.ndarray = None        # indices into the global output vector
    in_extrap: np.ndarray = None     # bool per input: linear extrapolation
    in_fresh: np.ndarray = None      # bool per input: source stepped before this FMU (Gauss–Seidel)
    out_slice: slice = None
    in_buf: np.ndarray = None
    in_c: object = None
    in_vr_c: object = None
    out_vr_c: object = None
    out_c: object = None
    n_in: int = 0
    n_out: int = 0
    seconds: float = 0.0
    variables: dict = field(default_factory=dict)
    any_extrap: bool = False
    raw_set: object = None           # the library's fmi2SetReal / fmi2DoStep / fmi2GetReal
    raw_step: object = None
    raw_get: object = None
    callbacks: object = None         # this instance's fmi2CallbackFunctions (kept alive)

    def message(self) -> str:
        """The root cause: the first warning-or-worse message the FMU logged
        (pythonfmu adds a generic 'Fatal py exception' line after our own message)."""
        msgs = [m for s, m in self.log if s >= 2 and "Fatal py exception" not in m]
        msgs = msgs or [m for s, m in self.log if s >= 1] or [m for _, m in self.log]
        return " ".join(msgs[0].split()) if msgs else "no log message"

    def step(self, t: float, h: float) -> None:
        """Set the inputs (``in_buf``), do the step from t over h, get the outputs into
        ``Y``; a status above warning raises what fmpy would (``FMICallException``)."""
        t0 = time.perf_counter()
        c = self.fmu.component
        if self.n_in and (st := self.raw_set(c, self.in_vr_c, self.n_in, self.in_c)) > 1:
            raise FMICallException(function="fmi2SetReal", status=st)
        if (st := self.raw_step(c, t, h, 1)) > 1:
            raise FMICallException(function="fmi2DoStep", status=st)
        if self.n_out and (st := self.raw_get(c, self.out_vr_c, self.n_out, self.out_c)) > 1:
            raise FMICallException(function="fmi2GetReal", status=st)
        self.seconds += time.perf_counter() - t0


class States:
    """One saved FMU state per instance (freed and re-taken per save).

    Parameters
    ----------
    insts : list of Instance
        The FMUs to save and restore (each must support fmi2GetFMUstate/SetFMUstate).
    """

    def __init__(self, insts: list[Instance]):
        self.insts = insts
        self.handles = [fmi2FMUstate() for _ in insts]

    def save(self):
        """Take every FMU's state (fmi2GetFMUstate), freeing the one saved before."""
        for inst, st in zip(self.insts, self.handles):
            fmu = inst.fmu
            if st:
                fmu.fmi2FreeFMUstate(fmu.component, ctypes.byref(st))
            fmu.fmi2GetFMUstate(fmu.component, ctypes.byref(st))

    def restore(self):
        """Set every FMU back to its saved state (fmi2SetFMUstate)."""
        for inst, st in zip(self.insts, self.handles):
            inst.fmu.fmi2SetFMUstate(inst.fmu.component, st)

    def free(self):
        """Free the saved states (errors ignored: called while tearing down)."""
        for inst, st in zip(self.insts, self.handles):
            if st:
                try:
                    inst.fmu.fmi2FreeFMUstate(inst.fmu.component, ctypes.byref(st))
                except Exception:
                    pass
