"""The crank train's sizes as data (:class:`~cosimshaft.physics.crank_train.Layout`):
CrankTrain FMUs of 2 and 6 throws (lumped shaft, built once for the module) with exactly
their ports, following the numpy CrankTrain step by step and refusing the FE shaft; the
lumped equations of an N-throw train the superposition of single throws; the default
layout's vectors as before the sizes became data."""
import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, instantiate_fmu, read_model_description

from cosimshaft.fmubuild.native import load_definition
from cosimshaft.physics import crank_train as ct
from cosimshaft.physics import slider_crank as sc

ROOT = Path(__file__).resolve().parents[1]
DEF = load_definition(ROOT / "fmus" / "crank_train" / "model.py")
GAS = load_definition(ROOT / "fmus" / "gas_force" / "model.py")
THROWS = (2, 6)
RIGID = {"journal_support": "rigid"}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """{n: CrankTrain FMU of n throws}, identifiers CrankTrain<n> (both load in one process)."""
    out = tmp_path_factory.mktemp("sizes")
    return {n: DEF.build_fmu(out, ct.Layout.for_throws(n), f"CrankTrain{n}") for n in THROWS}


def _names(fmu, prefix):
    return [v.name for v in read_model_description(str(fmu)).modelVariables if v.name.startswith(prefix)]


@pytest.mark.parametrize("n", THROWS)
def test_fmu_has_exactly_the_throws_ports(fmus, n):
    md = read_model_description(str(fmus[n]))
    assert md.coSimulation.modelIdentifier == f"CrankTrain{n}"
    names = {v.name for v in md.modelVariables}
    for stem in ("theta", "x", "F_gas", "dFdx", "m_rec", "clearance", "contact_model"):
        assert {f"{stem}_{i}" for i in range(1, n + 1)} <= names, stem
        assert f"{stem}_{n + 1}" not in names, stem
    assert [f"Fx_{j}" for j in range(1, n + 1)] == _names(fmus[n], "Fx_")
    assert [f"k_crank_{i}" for i in range(1, n)] == [nm for nm in _names(fmus[n], "k_crank_") if nm[8:].isdigit()]
    assert not any(nm.startswith(("sigma_jf", "tau_pf")) for nm in names)     # no FE body, no fillets
    shaft = next(v for v in md.modelVariables if v.name == "shaft_model")
    assert "default geometry only" in shaft.description


class Slave:
    """One CrankTrain FMU instance in fmpy, parameters set by CrankTrainParams field names."""

    def __init__(self, fmu, unzip, params):
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.s = instantiate_fmu(extract(str(fmu), unzipdir=unzip), self.md)
        self.s.setupExperiment(startTime=0.0)
        for k, v in params.items():
            for name, value in (zip([f"{k}_{i + 1}" for i in range(len(v))], v) if isinstance(v, tuple)
                                else [(k, v)]):
                if isinstance(value, str):
                    self.s.setString([self.vr[name]], [value])
                else:
                    self.s.setReal([self.vr[name]], [float(value)])
        self.s.enterInitializationMode()
        self.s.exitInitializationMode()


def test_fmus_follow_the_numpy_crank_train_in_one_process(fmus, tmp_path):
    # both machines' FMUs at once (their own identifiers), each step by step against the
    # numpy CrankTrain of the same sizes (CasADi's virtual machine)
    slaves, refs = {}, {}
    for n in THROWS:
        p = ct.CrankTrainParams.for_throws(n, **RIGID)
        slaves[n] = Slave(fmus[n], tmp_path / f"u{n}", RIGID)
        refs[n] = ct.CrankTrain(p)
    dt = 1e-4
    for n in THROWS:
        fmu, ref, lay = slaves[n], refs[n], refs[n].layout
        inputs = DEF.sizes(lay).INPUT_NAMES
        outputs = DEF.sizes(lay).OUTPUTS
        upos = [lay.u_index().index(nm) for nm in inputs]
        ref.set_reference(ref.u)
        got, want = [], []
        w = ref.p.omega0
        for k in range(60):
            U = np.zeros(len(inputs))
            U[0], U[1] = w * k * dt, w
            U[2:2 + n] = [3e4 * math.sin(w * k * dt + i) for i in range(n)]
            fmu.s.setReal([fmu.vr[nm] for nm in inputs], list(U))
            fmu.s.doStep(k * dt, dt)
            u = np.zeros(lay.NU)
            u[upos] = U
            ref.step(dt, u)
            got.append(fmu.s.getReal([fmu.vr[nm] for nm in outputs]))
            want.append(ref.outputs()[:len(outputs)])
        got, want = np.array(got), np.array(want)
        span = np.maximum(np.ptp(want, axis=0), 1e-300)
        worst = np.max(np.abs(got - want) / span, axis=0)
        assert worst.max() <= 1e-9, (n, outputs[int(np.argmax(worst))], worst.max())
        assert np.ptp(want[:, outputs.index("T_crank_end")]) > 1.0       # the train moved
    for fmu in slaves.values():
        fmu.s.terminate()
        fmu.s.freeInstance()


def test_fe_shaft_is_refused_by_the_parameter_rules(fmus, tmp_path):
    with pytest.raises(Exception):
        Slave(fmus[2], tmp_path / "fe", {**RIGID, "shaft_model": "fe"})
    bad = dict(ct.CrankTrainParams.for_throws(2, shaft_model="fe").check())
    assert "default geometry only" in bad["shaft_model"]
    with pytest.raises(ValueError, match="default geometry"):
        ct.functions(1, ct.Layout.for_throws(2))


# ---- superposition of single throws ---------------------------------------------------------
def _throw_torques(p, theta, omega, F_gas):
    """Each throw's torque on the crankshaft at a rigid rotation (every chain angle theta,
    speed omega, ideal pins, rigid journals), gas forces F_gas: from the lumped model's
    throw accelerations α_i, T_i = α_i·(J_throw_i + m_rot·r² + m_rec·x'(θ_i)²) — in a
    rigid rotation the shaft's sections carry no torque, so each row is its own throw's
    F_gas·x' − m_rec·x'·x''·ω² − c_abs·ω."""
    train = ct.CrankTrain(p)
    lay = train.layout
    x = train.initial_state()
    for k in range(lay.N_CHAIN):
        x[lay.idx_angle(k)] = theta
        x[lay.idx_speed(k)] = omega
    u = np.zeros(lay.NU)
    u[0], u[1] = theta, omega
    u[2:2 + lay.n_throws] = F_gas
    xdot = np.asarray(train.f(x, u, train.pvec)).ravel()
    out = []
    for i in range(lay.n_throws):
        th = theta + math.radians(p.crank_phase_deg[i] - p.cylinder_angle_deg[i])
        m_eff = p.m_rot[i] * p.r ** 2 + p.m_rec[i] * sc.dx_dtheta(th, p.r, p.l) ** 2
        out.append(xdot[lay.idx_speed(2 + i)] * (p.J_throw[i] + m_eff))
    return np.array(out)


@pytest.mark.parametrize("n", (3, 6))
def test_n_throw_torque_is_the_sum_of_single_throws_phase_shifted(n):
    omega = 1486.0 * math.pi / 30.0
    cyl = tuple(180.0 * (i % 2) for i in range(n))
    many = ct.CrankTrainParams.for_throws(n, cylinder_angle_deg=cyl, **RIGID)
    one = ct.CrankTrainParams.for_throws(1, **RIGID)
    F = np.array([4e4 * (1 + 0.3 * i) for i in range(n)])
    thetas = np.linspace(0.0, 2 * math.pi, 13)[:-1] + 0.1
    for theta in thetas:
        T_many = _throw_torques(many, theta, omega, F)
        shifted = [_throw_torques(one, theta + math.radians(many.crank_phase_deg[i] - cyl[i]), omega, F[i:i + 1])[0]
                   for i in range(n)]
        scale = np.abs(shifted).max()
        assert abs(T_many.sum() - sum(shifted)) <= 1e-9 * scale
        np.testing.assert_allclose(T_many, shifted, rtol=0, atol=1e-9 * scale)
        # and the slider-crank's torque itself (gas and inertia both present)
        th = theta + np.radians(np.array(many.crank_phase_deg) - cyl)
        xp, xpp = sc.dx_dtheta(th, many.r, many.l), sc.d2x_dtheta2(th, many.r, many.l)
        exact = F * xp - np.array(many.m_rec) * xp * xpp * omega ** 2 - np.array(many.c_abs) * omega
        np.testing.assert_allclose(T_many, exact, rtol=0, atol=1e-9 * scale)


# ---- the default layout as before ---------------------------------------------------------------
def test_default_layout_unchanged():
    lay = ct.Layout(4, 4, 5)
    assert lay == ct.DEFAULT_LAYOUT == ct.CrankTrainParams().layout == ct.Layout.for_throws(4)
    # the values the module constants had before the sizes became data
    assert (lay.NU, lay.NP, lay.NX, len(lay.OUTPUT_NAMES), lay.P_LATERAL, lay.IDX_TAU) == (72, 292, 105, 94, 187, 104)
    assert lay.u_index() == ct.u_index() and lay.OUTPUT_NAMES == ct.OUTPUT_NAMES
    assert (ct.NU, ct.NP, ct.NX, ct.P_LATERAL, ct.IDX_TAU) == (lay.NU, lay.NP, lay.NX, lay.P_LATERAL, lay.IDX_TAU)
    assert lay.u_index()[:8] == ["phi_motor", "omega_motor", "F_gas_1", "F_gas_2", "F_gas_3", "F_gas_4", "Fx_1",
                                 "Fy_1"]
    assert lay.OUTPUT_NAMES[-6:] == ["tau_pf_1", "tau_pf_2", "tau_pf_3", "tau_pf_4", "energy", "max_pen_ratio"]
    for name, size in lay.PARRAYS:
        assert lay.param_index(name) == ct.param_index(name)
        assert lay.param_index(name, size - 1) == ct.param_index(name, size - 1)
    for j in range(5):
        assert lay.idx_journal(j) == ct.idx_journal(j)
    np.testing.assert_array_equal(lay.REF_X, ct._REF_X)
    np.testing.assert_array_equal(lay.OUT_X, ct._OUT_X)
    assert DEF.sizes(lay).INPUT_NAMES == DEF.INPUT_NAMES and DEF.sizes().N_STATE == DEF.N_STATE


def test_for_throws_and_bad_sizes():
    p = ct.CrankTrainParams.for_throws(5)
    assert p.layout == ct.Layout(5, 5, 6) and p.check() == []
    assert p.crank_phase_deg == (0.0, 72.0, 144.0, 216.0, 288.0) and p.cylinder_angle_deg == (0.0,) * 5
    assert len(p.k_crank) == 4 and p.m_rec == (30.0,) * 5
    bad = ct.CrankTrainParams(m_rec=(30.0,) * 3)
    assert bad.check()[0][0] == "m_rec"
    for args in ((0, 0, 1), (11, 11, 12), (3, 2, 4)):
        with pytest.raises(ValueError):
            ct.Layout(*args)


def test_gas_force_model_sized_by_cylinders():
    names = [v.name for v in GAS.make_model(3, "GasForce3").variables]
    assert [n for n in names if n.startswith("F_gas_")] == ["F_gas_1", "F_gas_2", "F_gas_3"]
    assert "theta_4" not in names and "bore_3" in names
    assert GAS.make_model().c_defines["GT_N_CYL"] == 4
