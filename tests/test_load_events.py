"""Load events of the GasForce (capacity control): the suction-valve unloader per cylinder
end, the unloaded start until a speed, the step of Ps and Pd. References: the energy
balance of the indicator cycle (closed-form work of the loaded end alone) and the
pressures of the cycle's constant-pressure lines."""
import math

import numpy as np
import pytest

from cosimshaft.physics import gas_force as gf

fmpy = pytest.importorskip("fmpy")
from fmpy import simulate_fmu  # noqa: E402

CYL = gf.CylinderGas()
K = gf.cylinder_constants(CYL)
CONROD = 0.30


def test_an_unloaded_head_end_leaves_the_crank_ends_work():
    """With the head end unloaded, the mean gas torque over a revolution is the crank
    end's closed-form work alone, −W_ce/2π (energy balance), and the head end holds p_lo."""
    th = np.linspace(0.0, 2 * math.pi, 20001)
    x, dx = gf.slider_crank(th, CYL.stroke, CONROD)
    F, ph = np.empty_like(th), np.empty_like(th)
    for i, (a, b) in enumerate(zip(th, x)):
        F[i], ph[i], _, _ = gf.cylinder_force_slope(gf.PY_OPS, a, b, K, unloaded_he=True)
    mean = np.trapezoid(gf.torque_from_gas(F, dx), th) / (2 * math.pi)
    assert mean == pytest.approx(-gf.analytic_cycle_work(CYL).ce / (2 * math.pi), rel=5e-3)
    assert np.all(ph == CYL.p_lo)


@pytest.fixture(scope="module")
def gas_fmu(tmp_path_factory):
    from cosimshaft.commands.build import build_definition
    return build_definition("gas_force", tmp_path_factory.mktemp("gas"))


def _run(fmu, params, theta, x, omega=None, stop=0.3):
    """The GasForce over [0, stop] with cylinder 1 held at (theta, x) and omega(t)."""
    t = np.linspace(0.0, stop, 31)
    cols = [("time", float), ("theta_1", float), ("x_1", float), ("omega", float)]
    sig = np.array([(tk, theta, x, 0.0 if omega is None else omega(tk)) for tk in t], dtype=cols)
    return simulate_fmu(str(fmu), start_time=0.0, stop_time=stop, step_size=1e-3, output_interval=0.01,
                        start_values=params, input=sig, output=["p_he_1", "p_ce_1", "F_gas_1", "dFdx_1"])


def test_unloader_window_holds_the_end_at_suction_pressure(gas_fmu):
    """Head end 1 unloaded over [0.1, 0.2) s, mid-compression: p_he_1 = Ps(1 − loss)
    inside the window, the polytrope's pressure outside (computed by the physics)."""
    theta, x = 4.0, 0.6 * CYL.stroke                  # the head end compressing
    _, ph_cycle, pc_cycle, _ = gf.cylinder_force_slope(gf.PY_OPS, theta, x, K)
    r = _run(gas_fmu, {"unload_from_he_1": 0.1, "unload_until_he_1": 0.2}, theta, x)
    inside = (r["time"] >= 0.1 + 1e-9) & (r["time"] < 0.2 - 1e-9)
    assert ph_cycle > 1.2 * CYL.p_lo
    assert np.allclose(r["p_he_1"][inside], CYL.p_lo, rtol=1e-12)
    assert np.allclose(r["p_he_1"][r["time"] < 0.1 - 1e-9], ph_cycle, rtol=1e-12)
    assert np.allclose(r["p_he_1"][r["time"] > 0.2 + 1e-9], ph_cycle, rtol=1e-12)
    assert np.allclose(r["p_ce_1"], pc_cycle, rtol=1e-12)       # the other end untouched


def test_unloaded_start_latches_at_load_rpm(gas_fmu):
    """load_rpm 1000: every end at p_lo until omega first reaches 1000 rpm (t = 0.1 s),
    loaded from then on although the speed falls back below it (the latch)."""
    theta, x = 4.0, 0.6 * CYL.stroke
    _, ph_cycle, _, _ = gf.cylinder_force_slope(gf.PY_OPS, theta, x, K)
    w_load = 1000 * math.pi / 30
    omega = lambda t: w_load * (t / 0.1 if t < 0.15 else 0.5)     # up past it, then down to half
    r = _run(gas_fmu, {"load_rpm": 1000.0}, theta, x, omega)
    assert np.allclose(r["p_he_1"][r["time"] < 0.095], CYL.p_lo, rtol=1e-12)
    assert np.allclose(r["p_he_1"][r["time"] > 0.105], ph_cycle, rtol=1e-12)


def test_pressure_step_raises_the_discharge_line(gas_fmu):
    """Pd × 1.2 from 0.1 s: the head end near its dead centre, on the discharge line,
    reads Pd(1 + loss) before and 1.2·Pd(1 + loss) after."""
    theta, x = 6.1, 0.995 * CYL.stroke                # the head end discharging
    r = _run(gas_fmu, {"t_pressure_step": 0.1, "Pd_step_factor": 1.2}, theta, x)
    assert np.allclose(r["p_he_1"][r["time"] < 0.095], CYL.p_hi, rtol=1e-12)
    assert np.allclose(r["p_he_1"][r["time"] > 0.105], 1.2 * CYL.p_hi, rtol=1e-12)


def test_a_pressure_step_below_suction_is_refused_by_name(gas_fmu):
    """Pd stepped below Ps: initialisation fails with the parameter named."""
    from fmpy.fmi1 import FMICallException
    msgs = []
    with pytest.raises(FMICallException):
        simulate_fmu(str(gas_fmu), stop_time=0.01, step_size=1e-3, start_values={"Pd_step_factor": 0.3},
                     logger=lambda *a: msgs.append(a[-1].decode() if isinstance(a[-1], bytes) else str(a[-1])),
                     debug_logging=True)
    assert any("Pd_1 after the pressure step" in m for m in msgs), msgs
