"""Child process of tests/test_hardening_properties.py: drives one FMU through fmpy with
random parameter/input values and random FMI call sequences (hypothesis) and checks, call
by call, the three promises of the FMUs towards an importing tool:

* no crash (the parent sees this process exit normally),
* every status other than fmi2OK comes with at least one log message from that call,
* outputs are finite whenever fmi2GetReal answers fmi2OK after a successful
  initialisation.

Runs as ``python hardening_driver.py FMU WORKDIR N_EXAMPLES``; prints ``EXAMPLE <ops>``
before each example (the parent shows the last one if the process dies), ``FAIL <text>``
with hypothesis' shrunk counterexample, or ``OK <statistics as JSON>``. A separate
process because a pythonfmu FMU that crashed the interpreter would take pytest down.
"""
from __future__ import annotations

import json
import math
import os
import sys
from collections import Counter
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from hypothesis import HealthCheck, given, settings, strategies as st

sys.path.insert(0, str(Path(__file__).parent))
from fmuhost import logging_slave  # noqa: E402

FMU, WORK, N = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
WORK.mkdir(parents=True, exist_ok=True)
MD = read_model_description(FMU)
UNZIP = extract(FMU, unzipdir=str(WORK / "unz"))
VARS = [v for v in MD.modelVariables]
PARAMS = [v for v in VARS if v.causality == "parameter"]
INPUTS = [v for v in VARS if v.causality == "input" and v.type == "Real"]
OUTPUTS = [v for v in VARS if v.causality == "output" and v.type == "Real"]
OUT_VR = [v.valueReference for v in OUTPUTS]

# a valid record and gas table so the file-reading paths run too
RECORD = WORK / "record.csv"
RECORD.write_text("time,T_meas,omega_meas\n" + "".join(
    f"{k * 1e-3:.3f},{1000 + 50 * math.sin(k / 5)},{155.6 + math.cos(k / 5)}\n" for k in range(60)))
TABLE = WORK / "table.csv"
TABLE.write_text("theta_deg," + ",".join(f"p_he_{i},p_ce_{i}" for i in range(1, 5)) + "\n" + "".join(
    f"{d}," + ",".join(f"{1.5e6 + 1e6 * math.cos(math.radians(d))},{1.5e6 - 1e6 * math.cos(math.radians(d))}"
                       for _ in range(4)) + "\n" for d in range(0, 360, 10)))

# string parameters: the allowed values the README lists, plus wrong ones
STRINGS = {
    "mode": ["prescribed", "induction", "vfd", "indicator", "table", "linear", "nonlinear"],
    "method": ["fd", "short"],
    "journal_support": ["film", "rigid"],
    "shaft_model": ["lumped", "fe"],
    "interpolation": ["linear", "cubic", "hold"],
    "end": ["hold", "repeat", "error"],
    "file": [str(RECORD), "no_such_record.csv", ""],
    "table_file": [str(TABLE), "no_such_table.csv", ""],
}
for i in range(1, 5):
    STRINGS[f"contact_model_{i}"] = ["ln", "efm", "hybrid"]

BAD = [math.nan, math.inf, -math.inf, 0.0, -1.0, 1e300, -1e300, 1e-300]


def near_start(v):
    start = float(v.start) if v.start not in (None, "") else 0.0
    return st.floats(0.8, 1.25).map(lambda f: start * f if start else f - 1.0)


def real_value(v):
    """Mostly physically sensible values (the start value scaled 0.8…1.25), else the
    values that break models: NaN, ±inf, 0, negative, huge, tiny, any double."""
    return st.one_of(near_start(v), near_start(v), st.sampled_from(BAD),
                     st.floats(allow_nan=True, allow_infinity=True, width=64))


def string_values(v):
    return STRINGS.get(v.name, []) + [str(v.start)]


def param_op(v, good=False):
    if v.type == "Real":
        return st.tuples(st.just("set"), st.just(v.name), near_start(v) if good else real_value(v))
    if v.type == "Integer":
        return st.tuples(st.just("set"), st.just(v.name),
                         st.just(int(v.start)) if good else st.integers(-3, 10))
    if v.type == "Boolean":
        return st.tuples(st.just("set"), st.just(v.name), st.booleans())
    values = string_values(v) if good else string_values(v) + ["bogus", ""]
    return st.tuples(st.just("set"), st.just(v.name), st.sampled_from(values))


def input_op(v):
    start = float(v.start) if v.start not in (None, "") else 0.0
    lo = float(v.min) if v.min is not None else -1e4
    hi = float(v.max) if v.max is not None else 1e4
    small = st.floats(max(lo, -1e4) / 100, min(hi, 1e4) / 100)
    return st.tuples(st.just("set"), st.just(v.name),
                     st.one_of(st.just(start), small, small, st.sampled_from(BAD)))


STEP = st.sampled_from([1e-4, 1e-4, 1e-4, 5e-4, 1e-5, 2e-3, 0.0, -1e-4, math.nan])
LIFE = st.sampled_from(["enter_init", "exit_init", "terminate", "get_state", "set_state",
                        "serialize", "get_outputs"])
STEPPING = st.one_of(st.tuples(st.just("step"), STEP), st.just(("get_outputs",)))
# .map(tuple) keeps each group one branch: st.one_of flattens nested one_of, which
# would let the 100+ variables of the crank train crowd out the stepping calls
ops = [LIFE.map(lambda o: (o,)), STEPPING.map(tuple), STEPPING.map(tuple)]
if PARAMS:
    ops.append(st.one_of(*[param_op(v) for v in PARAMS]).map(tuple))
if INPUTS:
    ops += [st.one_of(*[input_op(v) for v in INPUTS]).map(tuple)] * 2
OP = st.one_of(*ops)
GOOD_PARAM = st.one_of(*[param_op(v, good=True) for v in PARAMS]) if PARAMS else st.nothing()
ANY_PARAM = st.one_of(*[param_op(v) for v in PARAMS]) if PARAMS else st.nothing()


def regular(param):
    """enterInit, a few parameters, exitInit: most sequences start this way so the
    random part also reaches step mode (with good values mostly, bad ones sometimes)."""
    return st.lists(param, max_size=4).map(lambda ps: [("enter_init",), *ps, ("exit_init",)])


SEQUENCE = st.tuples(st.one_of(regular(GOOD_PARAM), regular(GOOD_PARAM), regular(ANY_PARAM), st.just([])),
                     st.lists(OP, min_size=3, max_size=30)).map(lambda t: t[0] + t[1])

BY_NAME = {v.name: v for v in VARS}
stats = Counter()


def call(fmu, log, what, fn, *args):
    """Run one FMI call; return its status and check that a non-OK one logged."""
    n0 = len(log)
    try:
        res = fn(*args)
        status = res if isinstance(res, int) else 0
    except FMICallException as exc:
        status = exc.status
    stats[f"{what}:{status}"] += 1
    assert status in (0, 1, 2, 3), f"{what} returned status {status} (fatal or illegal)"
    if status != 0:
        assert len(log) > n0, f"{what} returned status {status} without a log message"
    return status


@settings(max_examples=N, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))
@given(SEQUENCE)
def drive(seq):
    print("EXAMPLE", json.dumps(seq, default=repr), flush=True)
    s, log, cb = logging_slave(MD, UNZIP, "prop")
    c = s.component
    initialised, t, state = False, 0.0, None
    try:
        for op in seq:
            kind = op[0]
            if kind == "enter_init":
                call(s, log, kind, s.fmi2EnterInitializationMode, c)
            elif kind == "exit_init":
                initialised = call(s, log, kind, s.fmi2ExitInitializationMode, c) == 0 or initialised
            elif kind == "terminate":
                call(s, log, kind, s.fmi2Terminate, c)
            elif kind == "set":
                v = BY_NAME[op[1]]
                vr = [v.valueReference]
                if v.type == "Real":
                    call(s, log, "setReal", s.setReal, vr, [float(op[2])])
                elif v.type in ("Integer", "Enumeration"):
                    call(s, log, "setInteger", s.setInteger, vr, [int(op[2])])
                elif v.type == "Boolean":
                    call(s, log, "setBoolean", s.setBoolean, vr, [bool(op[2])])
                else:
                    call(s, log, "setString", s.setString, vr, [str(op[2])])
            elif kind == "step":
                h = op[1]
                if call(s, log, "doStep", s.fmi2DoStep, c, t, h, 1) == 0 and h > 0:
                    t += h
            elif kind == "get_outputs":
                n0 = len(log)
                try:
                    y = s.getReal(OUT_VR)
                    st_ = 0
                except FMICallException as exc:
                    st_ = exc.status
                    assert len(log) > n0, f"getReal returned status {st_} without a log message"
                stats[f"getReal:{st_}"] += 1
                if st_ == 0 and initialised:
                    bad = [OUTPUTS[i].name for i, x in enumerate(y) if not math.isfinite(x)]
                    assert not bad, f"getReal OK but outputs not finite: {bad} at t = {t}"
            elif kind == "get_state":
                try:
                    state = s.getFMUstate()
                    stats["getFMUstate:0"] += 1
                except FMICallException as exc:
                    stats[f"getFMUstate:{exc.status}"] += 1
            elif kind == "set_state" and state is not None:
                call(s, log, "setFMUstate", s.fmi2SetFMUstate, c, state)
            elif kind == "serialize" and state is not None:
                try:
                    blob = s.serializeFMUstate(state)
                    s2 = s.deSerializeFMUstate(blob)
                    call(s, log, "setFMUstate", s.fmi2SetFMUstate, c, s2)
                    s.freeFMUstate(s2)
                    stats["serialize:0"] += 1
                except FMICallException as exc:
                    stats[f"serialize:{exc.status}"] += 1
                    assert log, "serialising the state failed without a log message"
        # whatever happened, the outputs read after a good initialisation are finite
        if initialised:
            drive_outputs_finite(s, log, t)
    finally:
        if state is not None:
            try:
                s.freeFMUstate(state)
            except FMICallException:
                pass
        try:
            s.fmi2Terminate(c)
        except FMICallException:
            pass
        s.fmi2FreeInstance(c)
        del cb


def drive_outputs_finite(s, log, t):
    try:
        y = s.getReal(OUT_VR)
    except FMICallException:
        return
    bad = [OUTPUTS[i].name for i, x in enumerate(y) if not math.isfinite(x)]
    assert not bad, f"getReal OK but outputs not finite: {bad} at t = {t}"


def _describe(exc) -> str:
    """The failure and hypothesis' shrunk example (kept in the exception's notes)."""
    subs = exc.exceptions if isinstance(exc, BaseExceptionGroup) else [exc]
    return " | ".join(f"{type(e).__name__}: {e} -- " + " ".join(getattr(e, "__notes__", []))
                      for e in subs)


if __name__ == "__main__":
    try:
        drive()
    except Exception as exc:
        print("FAIL", " ".join(_describe(exc).split())[:4000], flush=True)
        os._exit(1)
    print("OK", json.dumps(dict(stats)), flush=True)
    os._exit(0)     # skip interpreter teardown with pythonfmu loaded (see master._unload_libraries)
