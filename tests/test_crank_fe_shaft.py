"""The crank train on the FE crankshaft (``shaft_model = "fe"``; the stepper's own checks
against the full FE model are in tests/test_crank_fe_body.py).

References: (1) the eigenfrequencies of the reduced shaft's torsion
(``craig_bampton.torsional_interface``) assembled here with numpy, independently of the
crank train, with the hubs, the elastic coupling and the motor shaft: the linear
torsional chain of the fe train (the report's API 618 bands) must carry them;
(2) conservation of energy of the undamped, unforced train on the spinning FE body;
(3) the lumped default scenario: the FE shaft changes the shaft's constants, not the
machine, so the co-simulated coupling torques stay near the lumped ones.
"""
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sl

from cosimshaft.analysis.summary import summarize
from cosimshaft.cli import DATA
from cosimshaft.cosim.master import Master, MasterError
from cosimshaft.cosim.system import System
from cosimshaft.physics import craig_bampton as cb
from cosimshaft.physics import crank_train as ct

OUT = ct.OUTPUT_NAMES


def undamped(**kw):
    return replace(ct.CrankTrainParams(), journal_support="rigid", shaft_model="fe", c_motor_shaft=0.0,
                   c_coupling=0.0, c_crank_input=0.0, c_crank=(0.0,) * 3, c_abs=(0.0,) * 4, **kw)


def assembled_train_hz(p):
    """hub_m ─k_coupling─ [coupling.rz of the reduced shaft + J_hub_crank] … throws
    (+ m_rot·r², m_rec = 0) …; hub_m held to the prescribed rotor by k_motor_shaft."""
    ts = cb.torsional_interface(n_modes=ct.N_MODES)
    assert ts.dofs[:5] == ["coupling.rz", "throw_1", "throw_2", "throw_3", "throw_4"]
    n = 1 + ts.M.shape[0]
    M, K = np.zeros((n, n)), np.zeros((n, n))
    M[1:, 1:], K[1:, 1:] = ts.M, ts.K
    M[0, 0] = p.J_hub_motor
    M[1, 1] += p.J_hub_crank
    for i in range(4):
        M[2 + i, 2 + i] += p.m_rot[i] * p.r ** 2
    K[:2, :2] += p.k_coupling * np.array([[1.0, -1.0], [-1.0, 1.0]])
    K[0, 0] += p.k_motor_shaft
    return np.sqrt(sl.eigh(K, M, eigvals_only=True)) / (2 * np.pi)


def test_torsional_matrices_of_the_fe_train_are_the_assembled_ones():
    p = undamped(m_rec=(0.0,) * 4)
    M, K = ct.torsional_matrices(p)
    np.testing.assert_allclose(np.sqrt(sl.eigh(K, M, eigvals_only=True)) / (2 * np.pi),
                               assembled_train_hz(p), rtol=1e-9)


@pytest.mark.parametrize("clearance", [0.0, 1e-4])
def test_undamped_unforced_fe_train_conserves_energy(ct_lib, clearance):
    """As tests/test_crank_clearance.py for the lumped chain: the total energy (with the
    spinning body's kinetic energy ½żᵀA(q)ż and ½qᵀKq) drifts < 1e-6 relative over 10
    revolutions, started pre-twisted so the shaft's modes swing."""
    p = undamped(k_motor_shaft=1e-9, mu_s=0.0, mu_d=0.0, g=0.0, clearance=(clearance,) * 4,
                 restitution=(1.0,) * 4, T_initial=3000.0, max_substep=1e-5 if clearance else 2.5e-5)
    m = ct.CrankTrain(p, library=ct_lib)
    u = np.zeros(ct.NU)
    E, eta = [], []
    for k in range(4000):
        u[0], u[1] = p.omega0 * k * 1e-4, p.omega0
        m.step(1e-4, u)
        E.append(m.outputs()[OUT.index("energy")])
        eta.append(m.x[ct.idx_body(2 * ct.N_THROWS)[0]])      # the body's first mode
    E = np.array(E)
    assert np.max(np.abs(E - E[0])) / E[0] <= 1e-6
    assert np.ptp(eta) > 0                                   # the modal DOFs take part
    pins = [ct.idx_body(k)[1] for k in range(2 * ct.N_THROWS)]
    assert np.ptp(m.x[pins]) > 0.01                          # the pins swing (m/s)


@pytest.fixture(scope="module")
def fe_and_default(fmu_dir):
    """Summaries (last 5 revolutions of 0.5 s) and, under "<name>_journals", per journal
    j: x- and y-orbit peak-to-peak and max rub depth [m] over the same window; the
    default films (nonlinear) and the paper's linear ones ("mc-linear", "fe-linear")."""
    runs = {}
    for name in ("default", "fe", "mc-linear", "fe-linear"):
        s = System.from_toml(DATA / f"{name.replace('-linear', '')}.toml")
        if name.endswith("-linear"):                      # the paper's films, linear K, C
            for j in range(1, 5):
                s.components[f"bearing{j}"].parameters["mode"] = "linear"
        s.experiment.stop_time = 0.5
        res = Master(s, fmu_dir, progress=False).run()
        runs[name] = summarize(res, name, n_rev=5)
        w = res.time >= res.time[-1] - 5 / runs[name]["f0_hz"]
        runs[f"{name}_journals"] = [
            {"ptp_x": float(np.ptp(res[f"crank.xj_{j}"][w])), "ptp_y": float(np.ptp(res[f"crank.yj_{j}"][w])),
             "rub": float(np.max(res[f"crank.rub_{j}"][w])),
             "finite": bool(np.all(np.isfinite(res[f"crank.xj_{j}"])) and np.all(np.isfinite(res[f"crank.yj_{j}"])))}
            for j in range(1, ct.N_JOURNALS + 1)]
    return runs


def test_fe_scenario_runs_with_torques_near_the_lumped_default(fe_and_default):
    """Band: peak coupling torques (last 5 revolutions) within ±25 % of the lumped
    default, mean crank-end torque within 2 % (the load is the same machine's). Measured:
    motor end +4…+12 %, crank end −12…−14 % (the reduced shaft is softer hub → throw 1,
    7.96e5 against 2.0e6 N·m/rad, and lighter per throw)."""
    d, f = fe_and_default["default"], fe_and_default["fe"]
    assert f["scenario"] == "fe"
    for key in ("peak_T_motor_end", "peak_T_crank_end"):
        assert 0.75 < f[key] / d[key] < 1.25, (key, f[key], d[key])
    assert f["mean_T_crank_end"] == pytest.approx(d["mean_T_crank_end"], rel=0.02)
    # the FMU really ran the FE shaft (not the lumped chain under another name)
    assert abs(f["peak_T_crank_end"] / d["peak_T_crank_end"] - 1) > 0.03
    assert f["f0_hz"] == pytest.approx(24.77, abs=0.02)


def test_fe_scenario_journal_orbits_follow_the_shafts_load_sharing(fe_and_default):
    """Lumped, each throw's whole load goes to one journal: four alike orbits (x peak-to-peak
    252–260 µm) rubbing 32–38 µm beyond the 0.1 mm clearance. On the FE shaft a throw's
    load is shared through the shaft, and journals 2 and 4 sit between throws with opposed
    cylinders (1–2, 3–4), whose loads partly cancel there. On the paper's linear films,
    bands around the measured values (0.5 s, last 5 revolutions): fe journals 2, 4 x orbit
    130, 150 µm (≤ 0.75 × lumped's 260) and no rub at them (≤ 0.5 × lumped); deepest fe
    rub 23.6 µm (journal 3) ≤ 0.8 × lumped's 38.6 µm. (On the nonlinear films neither
    rubs; the fe orbits of journals 2, 4 are 95, 116 µm against 175 µm lumped.)"""
    d, f = fe_and_default["mc-linear_journals"], fe_and_default["fe-linear_journals"]
    assert all(j["finite"] for j in d + f)
    for j in (1, 3):                                   # journals 2, 4 (0-based)
        assert f[j]["ptp_x"] <= 0.75 * d[j]["ptp_x"], (j + 1, f[j], d[j])
        assert f[j]["rub"] <= 0.5 * d[j]["rub"], (j + 1, f[j], d[j])
    assert max(x["rub"] for x in f) <= 0.8 * max(x["rub"] for x in d)
    assert max(x["rub"] for x in f) > 0                # still rubbing somewhere: the films are the same
    assert all(20e-6 < x["ptp_x"] < 0.5e-3 for x in f)  # orbits of the clearance's size, not collapsed


def test_fe_scenario_extends_default():
    s = System.from_toml(DATA / "fe.toml")
    d = System.from_toml(DATA / "default.toml")
    assert s.components["crank"].parameters["shaft_model"] == "fe"
    assert {k: v for k, v in s.components["crank"].parameters.items() if k != "shaft_model"} == \
        d.components["crank"].parameters
    assert set(s.components) == set(d.components)


def test_bad_shaft_model_is_named_with_the_allowed_values(fmu_dir):
    assert ct.CrankTrainParams(shaft_model="beam").check() == [("shaft_model", "allowed: lumped, fe")]
    s = System.from_toml(DATA / "rigid.toml")
    s.experiment.stop_time = 0.001
    s.set("crank.shaft_model", "beam")
    with pytest.raises(MasterError) as exc:
        Master(s, fmu_dir, progress=False).run()
    for w in ("shaft_model", "beam", "lumped", "fe"):
        assert w in str(exc.value), str(exc.value)


def test_fe_shaft_refuses_a_crank_geometry_it_does_not_have():
    bad = dict(ct.CrankTrainParams(shaft_model="fe", r=0.05, crank_phase_deg=(0.0, 90.0, 180.0, 270.0)).check())
    assert "reduced shaft's crank radius" in bad["r"]
    assert "crank_phase_deg_2" in bad and "crank_phase_deg_3" in bad and "crank_phase_deg_1" not in bad
    assert ct.CrankTrainParams(shaft_model="fe").check() == []
