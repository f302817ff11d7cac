"""The native OilFilmBearing FMU driven through fmpy.

References: the numpy short-bearing module (itself checked against quadrature in
test_bearing_short.py), the finite-bearing solver called directly (reynolds_sor,
reynolds_perturbation), hand-computed linear responses ΔF = -K Δq - C v, and
``fmpy validate`` for the FMI side.
"""
import time

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from cosimshaft.commands.build import build_definition
from cosimshaft.physics import bearing_short as bs
from cosimshaft.physics import reynolds_perturbation as rp
from cosimshaft.physics import reynolds_sor as rs
from fmuhost import logging_slave

DEF = dict(L=0.0482, D=0.089, c=0.10e-3, mu=0.018, W_static=1344.0, omega_nominal=155.6)
OUTS = ["Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy", "eps", "attitude", "h_min", "rub"]


def _geo(p):
    return p["L"], p["D"], p["c"], p["mu"]


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_definition("oilfilm_bearing", tmp_path_factory.mktemp("fmu"))


@pytest.fixture(scope="module")
def unzipped(fmu, tmp_path_factory):
    md = read_model_description(fmu)
    return md, extract(fmu, unzipdir=tmp_path_factory.mktemp("unz"))


class Slave:
    """FMU2Slave with a logger that records (status, message)."""

    def __init__(self, unzipped, name="bearing"):
        md, d = unzipped
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.s, self.log, self._cb = logging_slave(md, d, name)

    def init(self, mode="linear", method="fd", **params):
        self.s.enterInitializationMode()
        if params:
            self.s.setReal([self.vr[k] for k in params], list(params.values()))
        self.s.setString([self.vr["mode"], self.vr["method"]], [mode, method])
        self.s.exitInitializationMode()
        return self

    def set(self, **vals):
        self.s.setReal([self.vr[k] for k in vals], list(vals.values()))

    def get(self, *names):
        return dict(zip(names, self.s.getReal([self.vr[n] for n in names])))

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


def test_fmpy_validate(fmu):
    assert validate_fmu(str(fmu)) == []


def test_model_description(unzipped):
    md, _ = unzipped
    v = {x.name: x for x in md.modelVariables}
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    # outputs are computed when initialisation ends: calculated, no start, initial unknowns
    initial_unknowns = {u.variable.name for u in md.initialUnknowns}
    for name in OUTS:
        assert v[name].causality == "output" and v[name].initial == "calculated" and v[name].start is None
        assert name in initial_unknowns
    for name in list(DEF) + ["mode", "method"]:
        assert v[name].causality == "parameter" and v[name].variability == "fixed"
    assert v["attitude"].unit == "rad" and v["attitude"].displayUnit == "deg"
    assert v["h_min"].unit == "m" and v["h_min"].displayUnit == "um"
    assert {u.name for u in md.unitDefinitions} >= {"m", "N", "N/m", "N.s/m", "rad", "Pa.s"}
    assert md.defaultExperiment.stepSize is not None


@pytest.mark.parametrize("params", [{}, {"W_static": 5000.0, "c": 0.13e-3, "omega_nominal": 150.0}])
def test_equilibrium_and_coefficients(unzipped, params):
    p = {**DEF, **params}
    eq = bs.equilibrium(p["W_static"], *_geo(p), p["omega_nominal"])
    K, C = bs.dynamic_coefficients(p["W_static"], *_geo(p), p["omega_nominal"])
    s = Slave(unzipped).init(method="short", **params)
    s.set(x=eq.x, y=eq.y, vx=0.0, vy=0.0)
    s.s.doStep(0.0, 1e-3)
    y = s.get(*OUTS)
    assert y["Fx"] == pytest.approx(0.0, abs=1e-9 * p["W_static"])
    assert y["Fy"] == pytest.approx(p["W_static"], rel=1e-12)
    np.testing.assert_allclose([y[k] for k in OUTS[2:6]], K.ravel(), rtol=1e-10)
    np.testing.assert_allclose([y[k] for k in OUTS[6:10]], C.ravel(), rtol=1e-10)
    assert y["eps"] == pytest.approx(eq.eps, rel=1e-10)
    assert y["attitude"] == pytest.approx(eq.attitude, rel=1e-10)
    assert y["h_min"] == pytest.approx(p["c"] * (1 - eq.eps), rel=1e-9)
    s.close()


def test_linear_response(unzipped):
    eq = bs.equilibrium(DEF["W_static"], *_geo(DEF), DEF["omega_nominal"])
    K, C = bs.dynamic_coefficients(DEF["W_static"], *_geo(DEF), DEF["omega_nominal"])
    s = Slave(unzipped).init(method="short")
    dq, v = np.array([3e-6, -2e-6]), np.array([1e-3, 4e-3])
    s.set(x=eq.x + dq[0], y=eq.y + dq[1], vx=v[0], vy=v[1])
    s.s.doStep(0.0, 1e-3)
    y = s.get("Fx", "Fy")
    expect = np.array([0.0, DEF["W_static"]]) - K @ dq - C @ v   # hand-composed
    np.testing.assert_allclose([y["Fx"], y["Fy"]], expect, rtol=1e-10)
    # direct feedthrough: new inputs are visible before the next step
    s.set(x=eq.x, y=eq.y, vx=0.0, vy=0.0)
    assert s.get("Fy")["Fy"] == pytest.approx(DEF["W_static"], rel=1e-12)
    # far outside the clearance the linear law stays finite; h_min reports the overlap
    s.set(x=0.0, y=-3e-4)
    y = s.get("Fy", "eps", "h_min")
    assert np.isfinite(y["Fy"]) and y["eps"] == pytest.approx(3.0) and y["h_min"] < 0
    s.close()


def test_simulate_fmu_with_inputs(fmu):
    eq = bs.equilibrium(5000.0, *_geo(DEF), DEF["omega_nominal"])
    t = np.linspace(0, 0.01, 11)
    dy = 1e-6 * t / 0.01
    inp = np.array([(ti, eq.x, eq.y + d, 0.0, 1e-4, 155.6) for ti, d in zip(t, dy)],
                   dtype=[("time", float), ("x", float), ("y", float), ("vx", float), ("vy", float),
                          ("omega", float)])
    res = simulate_fmu(fmu, start_time=0, stop_time=0.01, output_interval=1e-3, input=inp,
                       start_values={"W_static": 5000.0, "method": "short"}, output=["Fy", "Kyy", "Cyy", "eps"])
    K, C = bs.dynamic_coefficients(5000.0, *_geo(DEF), DEF["omega_nominal"])
    expect = 5000.0 - K[1, 1] * dy - C[1, 1] * 1e-4
    # co-simulation: the output at t_k is computed from the inputs set at t_(k-1)
    np.testing.assert_allclose(res["Fy"][1:], expect[:-1], rtol=1e-10)
    np.testing.assert_allclose(res["Kyy"], K[1, 1], rtol=1e-10)
    np.testing.assert_allclose(res["Cyy"], C[1, 1], rtol=1e-10)


def test_nonlinear_mode(unzipped):
    eq = bs.equilibrium(DEF["W_static"], *_geo(DEF), DEF["omega_nominal"])
    s = Slave(unzipped).init(mode="nonlinear", method="short")
    q = (eq.x + 5e-6, eq.y - 4e-6, 0.01, -0.02)
    s.set(x=q[0], y=q[1], vx=q[2], vy=q[3], omega=140.0)
    s.s.doStep(0.0, 1e-3)
    y = s.get("Fx", "Fy")
    np.testing.assert_allclose([y["Fx"], y["Fy"]], bs.film_force(*q, 140.0, *_geo(DEF)), rtol=1e-11)
    # at the equilibrium the local K, C are the closed-form coefficients
    s.set(x=eq.x, y=eq.y, vx=0.0, vy=0.0, omega=DEF["omega_nominal"])
    s.s.doStep(1e-3, 1e-3)
    K, C = bs.dynamic_coefficients(DEF["W_static"], *_geo(DEF), DEF["omega_nominal"])
    y = s.get(*OUTS)
    np.testing.assert_allclose([y[k] for k in OUTS[2:6]], K.ravel(), rtol=1e-7)
    np.testing.assert_allclose([y[k] for k in OUTS[6:10]], C.ravel(), rtol=1e-7)
    # journal at and beyond the wall: no failure, h_min <= 0 and the rub flag
    assert y["rub"] == 0.0
    for yy in (-1.0e-4, -1.2e-4):
        s.set(x=0.0, y=yy)
        s.s.doStep(2e-3 if yy == -1.0e-4 else 3e-3, 1e-3)
        out = s.get(*OUTS)
        assert out["rub"] == 1.0 and out["h_min"] <= 0.0
        assert np.all(np.isfinite(list(out.values())))
    s.close()


@pytest.mark.parametrize("params, needle", [
    ({"c": -1.0}, "parameter c = -1"),
    ({"mu": float("nan")}, "parameter mu = nan is not finite"),
    ({"L": 0.0}, "parameter L = 0"),
    ({"omega_nominal": 0.0}, "parameter omega_nominal"),
    ({"W_static": -5.0}, "parameter W_static"),
    ({"c": 0.009, "D": 0.01}, "parameters c, D"),
    ({"W_static": 1e7}, "static equilibrium eccentricity"),
])
def test_bad_parameter_is_error(unzipped, params, needle):
    s = Slave(unzipped)
    s.s.enterInitializationMode()
    with pytest.raises(FMICallException) as exc:   # rejected when set (NaN) or at exit
        s.set(**params)
        s.s.exitInitializationMode()
    assert exc.value.status == 3
    assert any(st == 3 and needle in m for st, m in s.log), s.log
    s.s.freeInstance()


def test_bad_mode_lists_allowed_values(unzipped):
    s = Slave(unzipped)
    s.s.enterInitializationMode()
    with pytest.raises(FMICallException) as exc:
        s.s.setString([s.vr["mode"]], ["bogus"])
    assert exc.value.status == 3
    assert any(st == 3 and '"bogus"' in m and "linear, nonlinear" in m for st, m in s.log), s.log
    s.s.exitInitializationMode()        # the rejected value was not stored
    assert s.s.getString([s.vr["mode"]]) == [b"linear"]
    s.close()


def test_wrong_state_calls(unzipped):
    s = Slave(unzipped)
    with pytest.raises(FMICallException) as exc:
        s.s.doStep(0.0, 1e-3)                       # before initialisation
    assert exc.value.status == 3 and "fmi2DoStep is not allowed" in s.log[-1][1]
    s.init()
    with pytest.raises(FMICallException) as exc:
        s.set(c=2e-4)                               # fixed parameter after initialisation
    assert exc.value.status == 3 and "fixed parameter c" in s.log[-1][1]
    with pytest.raises(FMICallException):
        s.s.setString([s.vr["mode"]], ["nonlinear"])
    with pytest.raises(FMICallException) as exc:
        s.set(x=float("inf"))
    assert "input x = inf is not finite" in s.log[-1][1]
    with pytest.raises(FMICallException):
        s.set(Fx=1.0)                               # outputs cannot be set
    with pytest.raises(FMICallException):
        s.s.doStep(0.5, 1e-3)                       # not at the FMU's time
    s.s.doStep(0.0, 1e-3)                           # still usable after rejected calls
    s.close()


def test_fmu_state_round_trip(unzipped):
    eq = bs.equilibrium(DEF["W_static"], *_geo(DEF), DEF["omega_nominal"])
    s = Slave(unzipped).init(W_static=3000.0)
    s.set(x=eq.x, y=eq.y)
    s.s.doStep(0.0, 1e-3)
    before = s.get(*OUTS)
    state = s.s.getFMUstate()
    blob = s.s.serializeFMUstate(state)
    s.set(x=eq.x + 1e-5, vy=0.1)
    s.s.doStep(1e-3, 2e-3)                          # variable step size
    assert s.get("Fy")["Fy"] != before["Fy"]
    s.s.setFMUstate(state)
    assert s.get(*OUTS) == before
    s.s.doStep(1e-3, 1e-3)                          # time restored too
    s.set(x=0.0)
    state2 = s.s.deSerializeFMUstate(blob)
    s.s.setFMUstate(state2)
    assert s.get(*OUTS) == before
    s.s.freeFMUstate(state)
    s.s.freeFMUstate(state2)
    # a second instance restored from the bytes continues identically (W_static=3000 kept)
    t = Slave(unzipped, "copy").init()
    t.s.setFMUstate(t.s.deSerializeFMUstate(blob))
    assert t.get(*OUTS) == before
    s.close()
    t.close()


def test_dostep_costs_less_than_the_numpy_formula(unzipped, capsys):
    """The compiled model beats the interpreter on any machine: one doStep through fmpy
    (nonlinear short-bearing film force, its Jacobian coefficients and the outputs, in
    C) costs less than one numpy evaluation of the film force alone (the same closed
    form, ``bearing_short.film_force``), measured interleaved in the same loop.
    Measured: 3.3 µs against ≈ 60 µs (ratio ≈ 0.05); the absolute target lives in
    bench/bench_bearing.py."""
    s = Slave(unzipped).init(mode="nonlinear", method="short")
    state = dict(x=2e-5, y=-5e-5, vx=1e-3, vy=-2e-3, omega=155.6)
    s.set(**state)
    geo = _geo(DEF)
    n, t_fmu, t_numpy = 2000, 0.0, 0.0
    for i in range(n):
        t0 = time.perf_counter()
        s.s.doStep(i * 1e-4, 1e-4)
        t1 = time.perf_counter()
        bs.film_force(*state.values(), *geo)
        t_numpy += time.perf_counter() - t1
        t_fmu += t1 - t0
    with capsys.disabled():
        print(f"\nOilFilmBearing doStep through fmpy: {t_fmu / n * 1e6:.2f} us, "
              f"numpy film force {t_numpy / n * 1e6:.2f} us, ratio {t_fmu / t_numpy:.3f}")
    assert np.isfinite(s.get("Fx")["Fx"])
    assert t_fmu < t_numpy
    s.close()


# ---- method fd: the finite-bearing tables behind the same ports -------------------------
def test_fd_linear_matches_solver(unzipped):
    """Default (method fd, linear): equilibrium and coefficients from the B-spline tables
    agree with a direct 60x40 solve of the perturbation equations at the same ε."""
    s = Slave(unzipped).init()
    y0 = s.get(*OUTS)
    ld = DEF["L"] / DEF["D"]
    c = rp.coefficients(y0["eps"], ld)
    W = c.Wbar * rs.force_scale(*_geo(DEF), DEF["omega_nominal"])
    assert W == pytest.approx(DEF["W_static"], rel=2e-3)              # the table inverts the load
    assert y0["eps"] == pytest.approx(0.6, abs=2e-3)                  # default: Table 2's ε
    K, C = c.dimensional(DEF["W_static"], DEF["c"], DEF["omega_nominal"])
    Kf = np.array([y0[k] for k in OUTS[2:6]]).reshape(2, 2)
    Cf = np.array([y0[k] for k in OUTS[6:10]]).reshape(2, 2)
    assert np.max(np.abs(Kf - K)) < 5e-3 * np.max(np.abs(K))
    assert np.max(np.abs(Cf - C)) < 5e-3 * np.max(np.abs(C))
    # the equilibrium carries the load: the tabulated nonlinear force there is (0, W)
    n = Slave(unzipped, "nl").init(mode="nonlinear")
    n.set(x=s.s.getReal([s.vr["x"]])[0], y=s.s.getReal([s.vr["y"]])[0], vx=0.0, vy=0.0,
          omega=DEF["omega_nominal"])
    n.s.doStep(0.0, 1e-3)
    f = n.get("Fx", "Fy", "Kxx", "Cyy")
    assert abs(f["Fx"]) < 2e-3 * DEF["W_static"] and f["Fy"] == pytest.approx(DEF["W_static"], rel=2e-3)
    assert f["Kxx"] == pytest.approx(K[0, 0], rel=0.03) and f["Cyy"] == pytest.approx(C[1, 1], rel=0.03)
    s.close()
    n.close()


def test_fd_nonlinear_matches_direct_solve(unzipped):
    """A moving journal: the tabulated force equals a direct Reynolds-BC solve with the
    squeeze term (independent assembly of the right-hand side here)."""
    L, D, c, mu = _geo(DEF)
    x, y, vx, vy, om = 2.1e-5, -5.3e-5, 3e-3, -2e-3, 150.0
    s = Slave(unzipped).init(mode="nonlinear")
    s.set(x=x, y=y, vx=vx, vy=vy, omega=om)
    s.s.doStep(0.0, 1e-3)
    f = s.get("Fx", "Fy")
    e = np.hypot(x, y)
    er = np.array([x, y]) / e
    et = np.array([-er[1], er[0]])
    edot = np.dot([vx, vy], er)
    phidot = np.dot([vx, vy], et) / e
    # rhs 3 (s sin θ + k cos θ): s = 2 ε (ω/2 - φ̇)/ω, k = -2 ε̇/(c ω)
    sv, kv = 2 * (e / c) * (0.5 * om - phidot) / om, -2 * edot / (c * om)
    film = rs.solve_film(e / c, L / D, s=sv, k=kv)
    F = rs.force_scale(L, D, c, mu, om) * (film.Fr * er + film.Ft * et)
    np.testing.assert_allclose([f["Fx"], f["Fy"]], F, rtol=5e-3, atol=5e-3 * np.linalg.norm(F))
    s.close()


def test_fd_rub_and_ld_range(unzipped):
    s = Slave(unzipped).init(mode="nonlinear")
    s.set(x=0.0, y=-1.05e-4, vy=-0.01)
    s.s.doStep(0.0, 1e-3)
    out = s.get(*OUTS)
    assert out["rub"] == 1.0 and out["h_min"] < 0 and np.all(np.isfinite(list(out.values())))
    s.close()
    b = Slave(unzipped)
    b.s.enterInitializationMode()
    b.set(L=0.2)                                       # L/D = 2.2: outside the tables
    with pytest.raises(FMICallException) as exc:
        b.s.exitInitializationMode()
    assert exc.value.status == 3
    assert any(st == 3 and "L/D is outside the tables" in m for st, m in b.log), b.log
    b.s.freeInstance()
    # the closed form has no table: the same bearing initialises with method short
    Slave(unzipped, "short").init(method="short", L=0.2).close()


@pytest.mark.parametrize("mode, x_max, warned", [("linear", 1.2, True), ("linear", 0.85, False),
                                                 ("nonlinear", 1.2, False)])
def test_linear_film_past_its_validity_warns_with_the_eps_reached(unzipped, mode, x_max, warned):
    # the journal pushed out along +x in ten steps to x_max·c: eps = |(x, y)|/c exactly
    s = Slave(unzipped).init(mode=mode)
    c = DEF["c"]
    for k in range(1, 11):
        s.set(x=x_max * c * k / 10, y=0.0)
        s.s.doStep(0.1 * (k - 1), 0.1)
    s.close()
    warnings = [m for st, m in s.log if st == 1]
    if not warned:
        assert warnings == []
        return
    first, last = warnings
    k_first = next(k for k in range(1, 11) if x_max * k / 10 > 0.9)     # first step past 0.9
    assert "linear film driven past eps = 0.9" in first and "use mode = nonlinear" in first
    assert f"(eps = {x_max * k_first / 10:.4g})" in first
    assert f"largest eps = {x_max:.4g}, at t = 1 s" in last
