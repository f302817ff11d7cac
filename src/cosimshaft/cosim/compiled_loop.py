"""The fixed-step master's hot loop, compiled (``c/fixed_step_loop.c``).

Why: at 1e-4 s and seven FMUs the Python loop (gathering inputs with numpy, three ctypes
calls per FMU and step) cost as much as the FMUs' compiled physics. The C loop makes the
same FMI calls with the same arguments and the same input arithmetic as
:meth:`FixedStepAlgorithm.do_step <cosimshaft.cosim.fixed_step.FixedStepAlgorithm.do_step>`
(bit-identical records), in chunks of :data:`CHUNK` steps; between chunks Python takes
Ctrl-C / SIGTERM, updates the progress bar and turns a failure into the algorithm's usual
error. fmpy still loads and instantiates the FMUs (the execution); the library is
compiled once per source into the build cache (``cache_root()/hot_loop``), and the
execution falls back to its Python loop where it cannot be built (no C compiler).
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException

from .errors import not_finite
from .execution import Execution

SOURCE = Path(__file__).with_name("c") / "fixed_step_loop.c"
CHUNK = 500                      # steps per call (the progress bar's update, Ctrl-C latency)
DONE, CALL_FAILED, NOT_FINITE, RECORD_FULL = range(4)
CALLS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")
_P = ctypes.c_void_p


class _Unit(ctypes.Structure):
    _fields_ = [("component", _P), ("set", _P), ("step", _P), ("get", _P), ("n_in", ctypes.c_int64),
                ("any_extrap", ctypes.c_int64), ("in_vr", _P), ("in_src", _P), ("in_extrap", _P),
                ("in_fresh", _P), ("in_buf", _P), ("n_out", ctypes.c_int64), ("out_offset", ctypes.c_int64),
                ("out_vr", _P), ("seconds", ctypes.c_double)]


class _Loop(ctypes.Structure):
    _fields_ = [("n_units", ctypes.c_int64), ("gauss_seidel", ctypes.c_int64), ("have_prev", ctypes.c_int64),
                ("n_y", ctypes.c_int64), ("units", ctypes.POINTER(_Unit)), ("Y", _P), ("Y_prev", _P),
                ("Y_start", _P), ("rec_time", _P), ("rec_data", _P), ("rec_capacity", ctypes.c_int64),
                ("rec_n", ctypes.c_int64), ("fail_unit", ctypes.c_int64), ("fail_call", ctypes.c_int64),
                ("fail_status", ctypes.c_int64), ("fail_index", ctypes.c_int64)]


_LIB: list = []


def library():
    """The compiled loop (built on first use), or None without a C compiler."""
    if not _LIB:
        _LIB.append(_load())
    return _LIB[0]


def _load():
    """The loop compiled once per source into ``cache_root()/hot_loop`` and checked
    against the ctypes structures; None when it cannot be built or does not match."""
    from ..cbuild.cache import compile_cached
    try:
        lib = ctypes.CDLL(str(compile_cached("hot_loop", "fixed_step_loop", [SOURCE])))
    except (OSError, RuntimeError):
        return None
    lib.cs_run.argtypes = [ctypes.POINTER(_Loop), ctypes.c_int64, ctypes.c_int64, ctypes.c_double,
                           ctypes.c_double, ctypes.c_int64, ctypes.POINTER(ctypes.c_int64)]
    lib.cs_run.restype = ctypes.c_int
    lib.cs_sizeof_unit.restype = lib.cs_sizeof_loop.restype = ctypes.c_int64
    if lib.cs_sizeof_unit() != ctypes.sizeof(_Unit) or lib.cs_sizeof_loop() != ctypes.sizeof(_Loop):
        return None
    return lib


def _address(a: np.ndarray) -> int:
    return a.ctypes.data


class CompiledLoop:
    """The C loop over an :class:`~cosimshaft.cosim.execution.Execution` of the fixed-step
    algorithm: its stepping order and buffers, recording into ``result``.

    Parameters
    ----------
    master : Execution
        The initialised execution (its algorithm a ``FixedStepAlgorithm``).
    result : Result
        The record, holding the start point.
    lib : ctypes.CDLL
        The compiled loop (:func:`library`).
    """

    def __init__(self, master, result, lib):
        self.m, self.result, self.lib = master, result, lib
        self.alg = alg = master.algorithm
        insts = alg.stepping
        self._keep = []                  # the arrays the C structures point into
        self.units = (_Unit * len(insts))()
        for u, inst in zip(self.units, insts):
            self._fill(u, inst)
        self.loop = _Loop(n_units=len(insts), gauss_seidel=int(alg.gauss_seidel), have_prev=int(master.have_prev),
                          n_y=len(master.Y), units=self.units, Y=_address(master.Y),
                          Y_prev=_address(master.Y_prev), Y_start=_address(master.Y_start))
        self._point_record()

    def _array(self, values, dtype) -> int:
        a = np.ascontiguousarray(values, dtype=dtype)
        self._keep.append(a)
        return _address(a) if a.size else 0

    def _fill(self, u: _Unit, inst) -> None:
        fn = lambda f: ctypes.cast(f, _P).value   # noqa: E731
        u.component, u.set, u.step, u.get = inst.fmu.component, fn(inst.raw_set), fn(inst.raw_step), fn(inst.raw_get)
        u.n_in, u.any_extrap = inst.n_in, int(inst.any_extrap)
        u.in_vr = self._array(inst.in_vr, np.uint32)
        u.in_src = self._array(inst.in_src, np.int64)
        u.in_extrap = self._array(inst.in_extrap, np.uint8)
        u.in_fresh = self._array(inst.in_fresh, np.uint8)
        u.in_buf = _address(inst.in_buf) if inst.n_in else 0
        u.n_out, u.out_offset = inst.n_out, inst.out_slice.start
        u.out_vr = ctypes.cast(inst.out_vr_c, _P).value if inst.n_out else 0

    def _point_record(self) -> None:
        r = self.result
        self.loop.rec_time, self.loop.rec_data = _address(r._time), _address(r._data)
        self.loop.rec_capacity, self.loop.rec_n = len(r._time), r.n

    def _grow_record(self) -> None:
        r = self.result
        r.n = int(self.loop.rec_n)
        r._data = np.concatenate([r._data, np.empty_like(r._data)])
        r._time = np.concatenate([r._time, np.empty_like(r._time)])
        self._point_record()

    def run(self, n_steps: int, rec_every: int, start: float, h: float, bar=None) -> None:
        """Steps 0 … n_steps − 1; raises what the algorithm's ``do_step`` would."""
        m, done = self.m, ctypes.c_int64(0)
        k = 0
        while k < n_steps:
            if m._sigint:
                m._t_interrupt = start + k * h
                raise KeyboardInterrupt
            end = min(n_steps, k + CHUNK)
            rc = self.lib.cs_run(ctypes.byref(self.loop), k, end, start, h, rec_every, ctypes.byref(done))
            self._sync(int(done.value))
            if bar is not None:
                bar.update(int(done.value) - k)
            k = int(done.value)
            if rc == RECORD_FULL:
                self._grow_record()
            elif rc != DONE:
                self._raise(rc, start + k * h, h)

    def _sync(self, k_done: int) -> None:
        """The execution's and the result's view of what the C loop did."""
        self.m.have_prev = bool(self.loop.have_prev)
        self.result.n = int(self.loop.rec_n)
        self.result.macro_steps = k_done
        for u, inst in zip(self.units, self.alg.stepping):
            inst.seconds += u.seconds
            u.seconds = 0.0

    def _raise(self, rc: int, t: float, h: float):
        if rc == CALL_FAILED:
            inst = self.alg.stepping[int(self.loop.fail_unit)]
            exc = FMICallException(function=CALLS[int(self.loop.fail_call)], status=int(self.loop.fail_status))
            raise self.alg.step_error(inst, t, h, exc) from None
        raise not_finite(self.m.out_names[int(self.loop.fail_index)], t + h)


def for_master(master, result):
    """A compiled loop for this execution of the fixed-step algorithm (which asks), or
    None when its plain Python loop must run (an execution subclass that steps otherwise,
    discard retries, no compiler)."""
    cls = type(master)
    if cls.do_step is not Execution.do_step or cls._step_with_retries is not Execution._step_with_retries:
        return None
    if master.discard_retries:
        return None
    lib = library()
    return CompiledLoop(master, result, lib) if lib is not None else None
