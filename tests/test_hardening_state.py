"""FMU state of every FMU through bytes: serialise after n1 steps, deserialise, and the
next n2 steps are bit-identical to the uninterrupted run — in the same instance (rollback
through the serialised bytes) and in a second, freshly initialised instance (checkpoint
restart). Each FMU runs in the mode with the most internal state: the motor's PI speed
loop (vfd), the gas cycle from a pressure table, the crank train with clearance at every
pin (impact-velocity states), the replay with cubic interpolation and periodic end, the
bearing's nonlinear film. Reference: the uninterrupted run itself (exact equality).
Get/set state without bytes on the default train is tested in test_coupling_algorithms.
"""
import math

import numpy as np
import pytest
from fmpy import extract, read_model_description

from fmuhost import logging_slave

W = 1486 * math.pi / 30
H, N1, N2 = 1e-4, 300, 100


def _record(tmp_path):
    p = tmp_path / "record.csv"
    p.write_text("time,T_meas,omega_meas\n" + "".join(
        f"{k * 1e-3:.3f},{1000 + 50 * math.sin(k / 3)},{155.6 + math.cos(k / 3)}\n" for k in range(25)))
    return str(p)


def _table(tmp_path):
    p = tmp_path / "table.csv"
    cols = ",".join(f"p_he_{i},p_ce_{i}" for i in range(1, 5))
    rows = "".join(f"{d}," + ",".join(f"{1.6e6 + 0.9e6 * math.cos(math.radians(d + 30 * i))},"
                                      f"{1.6e6 - 0.8e6 * math.cos(math.radians(d + 30 * i))}" for i in range(4))
                   + "\n" for d in range(0, 360, 10))
    p.write_text(f"theta_deg,{cols}\n{rows}")
    return str(p)


def _gas_inputs(t):
    u = {}
    for i in range(1, 5):
        th = W * t + (i - 1) * math.pi / 2
        u[f"theta_{i}"], u[f"x_{i}"] = th, 0.04445 * (1 - math.cos(th))
    return u


CASES = {
    "MotorDrive": (lambda tmp: {"mode": "vfd", "rpm_set": 1400.0},
                   lambda t: {"T_load": 2000.0 + 500.0 * math.sin(2 * math.pi * 25 * t)}),
    "GasForce": (lambda tmp: {"mode": "table", "table_file": _table(tmp)}, _gas_inputs),
    "CrankTrain": (lambda tmp: {"journal_support": "rigid", **{f"clearance_{i}": 1e-4 for i in range(1, 5)}},
                   lambda t: {"phi_motor": W * t, "omega_motor": W,
                              **{f"F_gas_{i}": 20e3 * math.sin(2 * W * t + i) for i in range(1, 5)}}),
    "TorqueReplay": (lambda tmp: {"file": _record(tmp), "interpolation": "cubic", "end": "repeat"},
                     lambda t: {}),
    "OilFilmBearing": (lambda tmp: {"mode": "nonlinear"},
                       lambda t: {"x": 2e-5 * math.cos(W * t), "y": -5e-5 + 1e-5 * math.sin(W * t),
                                  "vx": -2e-5 * W * math.sin(W * t), "vy": 1e-5 * W * math.cos(W * t),
                                  "omega": W}),
}


class Run:
    def __init__(self, md, unzip, name, params):
        self.vr = {v.name: v for v in md.modelVariables}
        self.out = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        self.s, self.log, self._cb = logging_slave(md, unzip, name)
        self.s.enterInitializationMode()
        for k, v in params.items():
            var = self.vr[k]
            (self.s.setString if var.type == "String" else self.s.setReal)([var.valueReference], [v])
        self.s.exitInitializationMode()

    def steps(self, k0, n, inputs):
        ys = []
        for k in range(k0, k0 + n):
            u = inputs(k * H)
            if u:
                self.s.setReal([self.vr[n].valueReference for n in u], list(u.values()))
            self.s.doStep(k * H, H)
            ys.append(self.s.getReal(self.out))
        return np.array(ys)

    def free(self):
        self.s.terminate()
        self.s.freeInstance()


@pytest.mark.parametrize("model", list(CASES))
def test_serialised_state_restores_bit_exactly(fmu_dir, tmp_path, model):
    path = str(fmu_dir / f"{model}.fmu")
    md = read_model_description(path)
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    unzip = extract(path, unzipdir=tmp_path / "unz")
    params, inputs = CASES[model][0](tmp_path), CASES[model][1]
    a = Run(md, unzip, "a", params)
    a.steps(0, N1, inputs)
    at_save = np.array(a.s.getReal(a.out))
    state = a.s.getFMUstate()
    blob = bytes(a.s.serializeFMUstate(state))
    a.s.freeFMUstate(state)
    ref = a.steps(N1, N2, inputs)
    assert np.abs(ref[-1] - at_save).max() > 0, f"{model}: the {N2} steps changed nothing"
    assert np.isfinite(ref).all()

    # same instance, back through the bytes
    back = a.s.deSerializeFMUstate(blob)
    a.s.setFMUstate(back)
    a.s.freeFMUstate(back)
    assert np.array_equal(a.s.getReal(a.out), at_save), f"{model}: outputs after restore differ"
    again = a.steps(N1, N2, inputs)
    # a fresh instance with the same parameters, restored from the bytes
    b = Run(md, unzip, "b", params)
    st = b.s.deSerializeFMUstate(blob)
    b.s.setFMUstate(st)
    b.s.freeFMUstate(st)
    fresh = b.steps(N1, N2, inputs)
    names = [v.name for v in md.modelVariables if v.causality == "output"]
    for label, got in (("same instance", again), ("fresh instance", fresh)):
        diff = np.abs(got - ref).max(axis=0)
        bad = [f"{n} ({d:.3g})" for n, d in zip(names, diff) if not d == 0]
        assert not bad, f"{model}, {label}: not bit-exact after restore: {bad[:8]}"
    assert not [m for st_, m in a.log + b.log if st_ >= 2], a.log + b.log
    a.free()
    b.free()



@pytest.mark.parametrize("model", list(CASES))
def test_state_restored_into_an_instance_with_other_parameters(fmu_dir, tmp_path, model):
    """FMI 2.0: the FMU state is the complete state, parameters included. An instance
    initialised with the default parameters (the replay needs its file) and set to the
    serialised state of the run above must continue exactly like it."""
    path = str(fmu_dir / f"{model}.fmu")
    md = read_model_description(path)
    unzip = extract(path, unzipdir=tmp_path / "unz")
    params, inputs = CASES[model][0](tmp_path), CASES[model][1]
    a = Run(md, unzip, "a", params)
    a.steps(0, N1, inputs)
    state = a.s.getFMUstate()
    blob = bytes(a.s.serializeFMUstate(state))
    a.s.freeFMUstate(state)
    ref = a.steps(N1, N2, inputs)
    b = Run(md, unzip, "b", {k: v for k, v in params.items() if k == "file"})
    st = b.s.deSerializeFMUstate(blob)
    b.s.setFMUstate(st)
    b.s.freeFMUstate(st)
    np.testing.assert_array_equal(b.steps(N1, N2, inputs), ref)
    a.free()
    b.free()
