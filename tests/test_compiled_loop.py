"""The fixed-step master's compiled hot loop (cosimshaft.cosim.compiled_loop) against the
master's Python loop on the same system: bit-identical records for Jacobi and
Gauss–Seidel, with and without linear extrapolation, across record-buffer growth; the
same errors (an FMU's failed step, a discarded one) with the same messages and the rows
recorded up to them."""
import copy

import numpy as np
import pytest

from cosimshaft.cli import load_system
from cosimshaft.cosim import compiled_loop, master as master_mod
from cosimshaft.cosim.master import Master, MasterError, StepDiscarded


def _run(system, fmu_dir, compiled: bool, monkeypatch):
    with monkeypatch.context() as mp:
        if not compiled:
            mp.setattr(compiled_loop, "for_master", lambda m, r: None)
        else:
            assert compiled_loop.library() is not None, "the loop did not compile"
        return Master(copy.deepcopy(system), fmu_dir, progress=False).run()


# (Jacobi with extrapolated film forces diverges on the film systems: rigid journals
# there; Gauss–Seidel with extrapolated inputs diverges on the nonlinear films, whose K
# grows without bound as ε → 1: their linear variants there)
@pytest.mark.parametrize("scenario, algorithm, extrapolation", [
    ("sbc", "jacobi", 0), ("sbc", "gauss-seidel", 0), ("sbc-linear", "gauss-seidel", 1),
    ("default", "jacobi", 0), ("default", "gauss-seidel", 0), ("mc-linear", "gauss-seidel", 1),
    ("rigid", "jacobi", 1)])
def test_compiled_loop_records_what_the_python_loop_records(fmu_dir, monkeypatch, scenario, algorithm,
                                                            extrapolation):
    s = copy.deepcopy(load_system(scenario))
    s.experiment.stop_time = 0.05
    s.experiment.algorithm, s.experiment.extrapolation = algorithm, extrapolation
    py, c = _run(s, fmu_dir, False, monkeypatch), _run(s, fmu_dir, True, monkeypatch)
    assert c.n == py.n and c.macro_steps == py.macro_steps
    np.testing.assert_array_equal(c.time, py.time)
    np.testing.assert_array_equal(c.data, py.data)
    assert np.ptp(c["crank.T_motor_end"]) > 1.0
    assert set(c.fmu_seconds) == set(py.fmu_seconds) and all(v > 0 for v in c.fmu_seconds.values())


def test_compiled_loop_grows_the_record_like_the_python_loop(fmu_dir, monkeypatch):
    monkeypatch.setattr(master_mod, "PREALLOCATED_ROWS", 7)     # the record doubles 4 times
    s = copy.deepcopy(load_system("rigid"))
    s.experiment.stop_time = 0.01
    py, c = _run(s, fmu_dir, False, monkeypatch), _run(s, fmu_dir, True, monkeypatch)
    assert c.n == py.n > 4 * 7
    np.testing.assert_array_equal(c.time, py.time)
    np.testing.assert_array_equal(c.data, py.data)


def _failing(params):
    s = copy.deepcopy(load_system("rigid"))
    s.experiment.stop_time = 0.01
    for k, v in params.items():
        s.set(k, v)
    return s


@pytest.mark.parametrize("params, error", [
    ({"crank.max_substep": 1e-12}, MasterError),                            # fmi2Error from the step
    ({"crank.clearance_1": 1e-4, "crank.blowup_factor": 1e-9}, StepDiscarded),  # fmi2Discard
])
def test_compiled_loop_fails_like_the_python_loop(fmu_dir, tmp_path, monkeypatch, params, error):
    s = _failing(params)
    messages, rows = [], []
    for compiled in (False, True):
        with monkeypatch.context() as mp:
            if not compiled:
                mp.setattr(compiled_loop, "for_master", lambda m, r: None)
            with pytest.raises(error) as exc:
                Master(copy.deepcopy(s), fmu_dir, progress=False).run(tmp_path / f"r{compiled}.csv")
        messages.append(str(exc.value).split(" (results up to")[0])
        rows.append(exc.value.result.data.copy())
    assert messages[0] == messages[1], messages
    np.testing.assert_array_equal(rows[0], rows[1])
