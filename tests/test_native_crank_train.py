"""The native C CrankTrain FMU against the numpy CrankTrain of cosimshaft.physics.crank_train
(the same CasADi-generated RK4 substep through the ctypes stepper, the substep count and
film-drift rule written in Python): step by step, every output and the substep count of
every step (read from the FMU state), over lumped and FE shafts, ideal and clearance pins,
rigid journals and films whose K, C drift, the FE body's RK4 and implicit–explicit substeps.
Then what only the FMU does: fmi2Discard with the state kept, parameter rules in C naming
the parameter."""
import math
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException

from cosimshaft.fmubuild.cranktrain_c import CompiledStepper, cached_library
from cosimshaft.fmubuild.native import load_definition
from cosimshaft.physics import crank_train as ct

sys.path.insert(0, str(Path(__file__).parent))
from fmuhost import logging_slave  # noqa: E402

DEF = load_definition(Path(__file__).resolve().parents[1] / "fmus" / "crank_train" / "model.py")
R_FE, PHASES_FE = ct.fe_shaft_geometry()
FE = {"shaft_model": "fe", "r": R_FE, "crank_phase_deg": tuple(PHASES_FE)}
CASES = {
    "lumped ideal, films": {},
    "lumped clearance, three contact laws": {"clearance": (1e-4, 0.0, 2e-4, 1e-4),
                                             "contact_model": ("ln", "efm", "hybrid", "ln")},
    "rigid journals, pre-twisted": {"journal_support": "rigid", "T_initial": 500.0},
    "fe shaft, drifting films": {**FE, "clearance": (1e-4,) * 4, "fe_stepper": "rk4"},
    # fe_stepper auto, films' C × FILM_C: the ×4 films of _inputs make the implicit–explicit
    # substep the cheaper, the others RK4
    "fe shaft, films, either substep": {**FE, "clearance": (1e-4,) * 4},
    "fe shaft, rigid journals": {**FE, "journal_support": "rigid"},
}
#: the films' C of _inputs scaled per case
FILM_C = {"fe shaft, films, either substep": 3.0}


class Native:
    """The FMU in fmpy, parameters set by CrankTrainParams field names."""

    def __init__(self, path, tmp, params):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.s, self.log, self._cb = logging_slave(self.md, extract(str(path), unzipdir=tmp / "unz"), "ct")
        for k, v in params.items():
            for name, value in (zip([f"{k}_{i + 1}" for i in range(len(v))], v) if isinstance(v, tuple)
                                else [(k, v)]):
                if isinstance(value, str):
                    self.s.setString([self.vr[name]], [value])
                else:
                    self.s.setReal([self.vr[name]], [float(value)])
        self.s.enterInitializationMode()
        self.s.exitInitializationMode()
        self.n_reals = sum(v.type == "Real" for v in self.md.modelVariables)
        self.n_strings = sum(v.type == "String" for v in self.md.modelVariables)

    def substeps(self) -> tuple[int, bool]:
        """The substeps of the last step and whether they were the implicit–explicit ones,
        from the serialised FMU state (its layout: length, phase, time, dirty, reals,
        string indices, model state)."""
        st = self.s.getFMUstate()
        blob = bytes(self.s.serializeFMUstate(st))
        self.s.freeFMUstate(st)
        d = struct.unpack(f"{len(blob) // 8}d", blob)
        at = 4 + self.n_reals + self.n_strings
        return int(d[at + DEF.S_NSUB]), bool(d[at + DEF.S_IMEX])

    def free(self):
        self.s.terminate()
        self.s.fmi2FreeInstance(self.s.component)


def _inputs(k, dt, w, film, c_scale=1.0):
    """u entries of the FMU inputs at step k: the motor at speed w, gas forces, and films
    whose K, C jump every 40 steps (×4, ×0.5: the substep count follows) and drift by
    0.1 % per step in between (below the FE rule's 2 %, then past it); their C × c_scale."""
    t = k * dt
    U = np.zeros(len(DEF.INPUT_NAMES))
    U[0], U[1] = w * t, w
    U[2:6] = [2e4 * math.sin(w * t + i) for i in range(4)]
    if film:
        f = (1.0, 4.0, 0.5)[(k // 40) % 3] * (1.0 + 0.001 * (k % 40))   # small drift inside a block too
        for j in range(4):
            b = 6 + 10 * j
            U[b:b + 10] = [-500.0, 1200.0, 2e9 * f, 1e8, -1e8, 3e9 * f, 2e5 * f * c_scale, 0.0, 0.0, 3e5 * c_scale]
    return U


@pytest.mark.parametrize("case", list(CASES))
def test_native_crank_train_follows_the_numpy_stepper_step_by_step(fmu_dir, tmp_path, case):
    p = ct.CrankTrainParams(**CASES[case])
    fmu = Native(fmu_dir / "CrankTrain.fmu", tmp_path, CASES[case])
    ref = ct.CrankTrain(p, library=CompiledStepper(cached_library()))
    upos = [ct.u_index().index(n) for n in DEF.INPUT_NAMES]
    vro = [fmu.vr[n] for n in DEF.OUTPUTS]
    u = np.zeros(ct.NU)
    ref.set_reference(u)
    ref.u = u
    dt, film = 1e-4, p.journal_support == "film"
    got, want, n_got, n_want = [], [], [], []
    for k in range(400):
        U = _inputs(k, dt, p.omega0, film, FILM_C.get(case, 1.0))
        fmu.s.setReal([fmu.vr[n] for n in DEF.INPUT_NAMES], list(U))
        fmu.s.doStep(k * dt, dt)
        uu = np.zeros(ct.NU)
        uu[upos] = U
        ref.step(dt, uu, ref.outputs())
        got.append(fmu.s.getReal(vro))
        want.append(ref.outputs()[:len(DEF.OUTPUTS)])
        n_got.append(fmu.substeps())
        n_want.append((ref.n_sub, ref.imex))
    fmu.free()
    got, want = np.array(got), np.array(want)
    assert n_got == n_want                                   # the substep rule, step by step
    span = np.maximum(np.ptp(want, axis=0), np.abs(want).max(axis=0) * 1e-300 + 1e-300)
    worst = np.max(np.abs(got - want) / span, axis=0)
    assert worst.max() <= 1e-9, (DEF.OUTPUTS[int(np.argmax(worst))], worst.max())
    assert np.ptp(want[:, 0]) > 1.0                          # the train moved
    if "drifting" in case:                                   # the FE rule redid its bound
        assert len(set(n_want)) > 1, set(n_want)
    if "either" in case:                                     # the cheaper substep, each step
        assert {imex for _, imex in n_want} == {False, True}, set(n_want)


def test_blow_up_is_discarded_with_the_state_kept(fmu_dir, tmp_path):
    # a pin beyond blowup_factor × clearance: fmi2Discard, outputs and state as before
    fmu = Native(fmu_dir / "CrankTrain.fmu", tmp_path, {"clearance": (1e-4,) * 4, "blowup_factor": 1e-9,
                                                         "journal_support": "rigid"})
    vro = [fmu.vr[n] for n in DEF.OUTPUTS]
    before = fmu.s.getReal(vro)
    U = _inputs(0, 1e-3, ct.CrankTrainParams().omega0, False)
    U[2:6] = 3e5                                             # hard gas load: the pins press in
    fmu.s.setReal([fmu.vr[n] for n in DEF.INPUT_NAMES], list(U))
    state = fmu.s.getFMUstate()
    blob = bytes(fmu.s.serializeFMUstate(state))
    fmu.s.freeFMUstate(state)
    with pytest.raises(FMICallException) as exc:
        fmu.s.doStep(0.0, 1e-3)
    assert int(exc.value.status) == 2                        # fmi2Discard
    assert any("blowup_factor" in m and "discarded" in m for _, m in fmu.log), fmu.log
    state = fmu.s.getFMUstate()
    assert bytes(fmu.s.serializeFMUstate(state)) == blob     # state and time as before the step
    fmu.s.freeFMUstate(state)
    assert fmu.s.getReal(vro) == before
    fmu.free()


def _python_params(fmu_params) -> ct.CrankTrainParams:
    """CrankTrainParams of FMU parameter names (``m_small_end_2`` → entry 2 of m_small_end)."""
    d, kw = ct.CrankTrainParams(), {}
    for k, v in fmu_params.items():
        base, _, idx = k.rpartition("_")
        if idx.isdigit() and isinstance(getattr(d, base, None), tuple):
            arr = list(kw.get(base, getattr(d, base)))
            arr[int(idx) - 1] = v
            kw[base] = tuple(arr)
        else:
            kw[k] = v
    return ct.CrankTrainParams(**kw)


@pytest.mark.parametrize("params, message", [
    ({"l": 0.04}, "parameter l: conrod must be longer than the crank radius"),
    ({"clearance_2": 1e-4, "m_small_end_2": 40.0}, "parameter m_small_end_2: must be in (0, m_rec)"),
    ({"shaft_model": "fe", "r": 0.05}, "parameter r: shaft_model = fe: must be the reduced shaft's crank radius"),
    ({"shaft_model": "fe", "crank_phase_deg_3": 100.0}, "parameter crank_phase_deg_3: shaft_model = fe"),
    ({"mu_d": 0.2}, "parameter mu_d: dynamic friction must not exceed static friction mu_s"),
])
def test_parameter_rules_in_c_name_the_parameter(fmu_dir, tmp_path, params, message):
    # Reference: CrankTrainParams.check() refuses the same parameters
    assert _python_params(params).check(), params
    md = read_model_description(str(fmu_dir / "CrankTrain.fmu"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s, log, cb = logging_slave(md, extract(str(fmu_dir / "CrankTrain.fmu"), unzipdir=tmp_path / "unz"), "bad")
    for k, v in params.items():
        (s.setString if isinstance(v, str) else s.setReal)([vr[k]], [v])
    s.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    s.fmi2FreeInstance(s.component)
    assert any(message in m for _, m in log), log
