"""Crank train with crosshead-pin clearance: limits, conservation, and the paper's
with/without-clearance behaviour.

References: the analytic slider-crank (physics.slider_crank, itself checked against a
loop-closure solution); conservation of energy for an undamped, unforced train; the
paper's §3.2 observations (displacement error bounded by the clearance, acceleration
error far larger than velocity error, ζ larger with clearance).
"""
from dataclasses import replace

import numpy as np
import pytest

from cosimshaft.cosim.master import Master, MasterError
from cosimshaft.cosim.system import System
from cosimshaft.cli import DATA
from cosimshaft.physics import crank_train as ct
from cosimshaft.physics import slider_crank as sc

OUT = ct.OUTPUT_NAMES


def run_physics(p, lib, n=1500, dt=1e-4):
    m = ct.CrankTrain(p, library=lib)
    u = np.zeros(ct.NU)
    w = p.omega0
    ys, xs, ds = [], [], []
    for k in range(n):
        u[0], u[1] = w * k * dt, w
        m.step(dt, u)
        ys.append(m.outputs())
        xs.append(m.x.copy())
        ds.append(m.derivative())
    return np.array(ys), np.array(xs), np.array(ds)


def test_zero_clearance_is_the_analytic_slider_crank(ct_lib):
    p = ct.CrankTrainParams(journal_support="rigid")
    y, x, d = run_physics(p, ct_lib, n=400)
    for i in range(ct.N_THROWS):
        th = y[:, OUT.index(f"theta_{i + 1}")]
        w = x[:, ct.idx_speed(2 + i)]
        alpha = d[:, ct.idx_speed(2 + i)]
        for q, ref in (("x", sc.displacement(th, p.r, p.l)), ("v", sc.velocity(th, w, p.r, p.l)),
                       ("a", sc.acceleration(th, w, alpha, p.r, p.l))):
            got = y[:, OUT.index(f"{q}_{i + 1}")]
            assert np.max(np.abs(got - ref)) <= 1e-3 * np.ptp(ref), (q, i)


def test_tiny_clearance_approaches_the_ideal_joint(ct_lib):
    """c = 1 µm: the clearance formulation (free conrod angle and crosshead) follows the
    ideal kinematics: displacement within 0.1 % of the stroke, velocity within 0.2 %."""
    p = ct.CrankTrainParams(journal_support="rigid", clearance=(1e-6,) * 4)
    y, _, _ = run_physics(p, ct_lib)
    y = y[500:]
    for i in range(ct.N_THROWS):
        assert np.max(np.abs(y[:, OUT.index(f"x_err_{i + 1}")])) < 1e-3 * 2 * p.r
        v = y[:, OUT.index(f"v_{i + 1}")]
        assert np.max(np.abs(y[:, OUT.index(f"v_err_{i + 1}")])) < 2e-3 * np.ptp(v)


@pytest.mark.parametrize("clearance", [0.0, 1e-4])
def test_undamped_unforced_train_conserves_energy(ct_lib, clearance):
    """No damping, friction, gas force or gravity; motor shaft decoupled: the total
    energy (kinetic + shaft springs + LN contact potential 0.4·K·h^2.5) drifts less than
    1e-6 relative over 10 revolutions. With contacts the RK4 substep is limited to 10 µs
    (measured: 1.0e-4 at the default 5e-5 s and 3.3e-5 s stability step, 2.4e-7 at 10 µs)."""
    p = ct.CrankTrainParams(journal_support="rigid", k_motor_shaft=1e-9, c_motor_shaft=0.0, c_coupling=0.0,
                            c_crank_input=0.0, c_crank=(0.0,) * 3, c_abs=(0.0,) * 4, mu_s=0.0, mu_d=0.0,
                            g=0.0, clearance=(clearance,) * 4, restitution=(1.0,) * 4,
                            max_substep=1e-5 if clearance else 5e-5)
    y, _, _ = run_physics(p, ct_lib, n=4000)
    E = y[:, OUT.index("energy")]
    assert np.max(np.abs(E - E[0])) / E[0] <= 1e-6
    assert np.ptp(y[:, OUT.index("omegaj_1")]) > 1.0      # the train really swings


def rigid(clearance, stop=0.6):
    s = System.from_toml(DATA / "rigid.toml")
    s.experiment.stop_time = stop
    for i in range(1, 5):
        s.set(f"crank.clearance_{i}", clearance)
    return s


@pytest.fixture(scope="module")
def with_without(fmu_dir):
    return (Master(rigid(0.0), fmu_dir, progress=False).run(),
            Master(rigid(1e-4), fmu_dir, progress=False).run())


def test_clearance_behaves_as_the_paper_reports(with_without):
    ideal, clear = with_without
    m = clear.time > 0.2
    c = 1e-4
    for i in range(1, 5):
        pen = np.max(clear[f"crank.pen_{i}"][m])
        x_err = np.max(np.abs(clear[f"crank.x_err_{i}"][m]))
        # the pin can leave the ideal position by the clearance plus the contact's
        # penetration, seen along the cylinder axis through the conrod obliquity β:
        # |Δx| ≤ (c + h)/cos β_max, cos β_max = sqrt(1 − (r/l)²)
        cos_b = np.sqrt(1 - (0.04445 / 0.210) ** 2)
        assert x_err <= (c + pen) / cos_b + 1e-7, (i, x_err, pen)
        assert x_err > 0.3 * c                          # and does use the clearance
        v, a = clear[f"crank.v_{i}"][m], clear[f"crank.a_{i}"][m]
        rel_v = np.max(np.abs(clear[f"crank.v_err_{i}"][m])) / np.ptp(v)
        rel_a = np.max(np.abs(clear[f"crank.a_err_{i}"][m])) / np.ptp(a)
        assert rel_a > 5 * rel_v, (i, rel_a, rel_v)     # acceleration >> velocity >> displacement
    zeta = lambda r: np.ptp(r["crank.omegaj_1"][m]) / np.mean(r["crank.omegaj_1"][m])
    assert zeta(clear) > zeta(ideal)


@pytest.mark.parametrize("name,value,words", [
    ("clearance_2", -1e-4, ["clearance_2"]),
    ("restitution_1", 1.5, ["restitution_1", "(0, 1]"]),
    ("mu_s", -0.1, ["mu_s"]),
    ("contact_model_3", "hertz", ["contact_model_3", "ln", "efm", "hybrid"]),
])
def test_bad_clearance_parameters_are_named(fmu_dir, name, value, words):
    s = rigid(1e-4, stop=0.001)
    s.set(f"crank.{name}", value)
    with pytest.raises(MasterError) as exc:
        Master(s, fmu_dir, progress=False).run()
    for w in words:
        assert w in str(exc.value), str(exc.value)


def test_blow_up_is_discarded_and_state_kept(fmu_dir, tmp_path):
    """A penetration beyond blowup_factor × clearance → fmi2Discard (status 2), a warning
    naming the limit; the master stops and keeps the rows recorded so far."""
    s = rigid(1e-4, stop=0.05)
    s.set("crank.blowup_factor", 0.05)       # 5 µm: reached at the first firm contact
    out = tmp_path / "r.csv"
    with pytest.raises(MasterError) as exc:
        Master(s, fmu_dir, progress=False).run(out)
    assert "crank discarded the step" in str(exc.value) and "blowup_factor" in str(exc.value)
    assert exc.value.result.macro_steps >= 1 and out.exists()



def _pin_about_to_hit(p, gap, v):
    """Initial state with throw 1's pin a ``gap`` [m] short of the bushing along the
    cylinder axis and closing at ``v`` [m/s]: the crosshead moved by c − gap ahead of the
    ideal position (pin and bushing centres then lie on the axis, normal n = +x) and its
    speed raised by v over the ideal one (the conrod keeps the ideal motion, so ḣ = v)."""
    m = ct.CrankTrain(p)
    x = m.x.copy()
    _, i_s, _, i_ds, i_imp = ct.idx_clear(0)
    x[i_s] += p.clearance[0] - gap
    x[i_ds] += v
    x[i_imp] = 0.0
    return m, x


@pytest.mark.parametrize("h", [5e-6, 2.5e-5])
def test_impact_velocity_does_not_depend_on_the_substep(ct_lib, h):
    """The Lankarani–Nikravesh ḣ⁻ stored when a pin contact begins in the middle of a
    substep h is the approach speed at the instant the gap closes. Reference: the same
    model stepped at h/400 (any capture rule's error there is below 1e-4 relative). The
    speed at the substep's end (the former rule) is 0.6 % (5 µs) and 2.8 % (25 µs, the
    substep the default train runs at, λh ≤ 1) off here, the speed at its start 0.6 % and
    3.1 %; the former moved ζ of the default train by 2 % between 25 µs and 5 µs steps."""
    p = ct.CrankTrainParams(journal_support="rigid", clearance=(1e-4,) * 4)
    v = 0.5
    m, x = _pin_about_to_hit(p, 0.5 * v * h, v)     # the gap closes half-way through the substep
    _, g, rk4 = ct.functions()
    u = np.zeros(ct.NU)
    u[1] = p.omega0
    pen = lambda x: float(np.asarray(g(x, u, m.pvec)).ravel()[OUT.index("pen_1")])   # noqa: E731
    assert pen(x) == 0.0                                        # not yet in contact
    i_imp = ct.idx_clear(0)[4]
    fine = ct_lib.step(x.copy(), u, m.pvec, h / 400, 400)
    assert pen(fine) > 0
    ref = fine[i_imp]
    assert ref == pytest.approx(v, rel=0.05)                   # the approach speed, nearly v
    for name, step in (("casadi", lambda: np.asarray(rk4(x, u, m.pvec, h)).ravel()),
                       ("compiled", lambda: ct_lib.step(x.copy(), u, m.pvec, h, 1))):
        xn = step()
        assert pen(xn) > 0, name                                # the contact began in the substep
        assert xn[i_imp] == pytest.approx(ref, rel=1e-3), name
