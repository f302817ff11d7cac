"""Master algorithms on a two-mass oscillator split across two FMUs (exact solution known):
coupling error orders, iterative coupling with rollback, exact state restore, bad input.

The two test FMUs (tests/osc_fmus) integrate their own part exactly for inputs held over
a step, so every error measured here is the master's coupling error.
"""
from __future__ import annotations

import copy
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from cosimshaft.cosim.master import Master, MasterError
from cosimshaft.cosim.system import ScenarioError, System

OSC = Path(__file__).parent / "osc_fmus"
P = dict(m1=1.0, k1=40.0, c1=0.2, m2=1.0, k2=40.0, c2=0.2, kc=100.0, cc=0.5, x0=0.1)


@pytest.fixture(scope="module")
def osc_dir(tmp_path_factory) -> Path:
    from cosimshaft.fmubuild.pyfmu import build_python_fmu

    out = tmp_path_factory.mktemp("osc_fmus")
    for script in ("osc7_mass_fmu.py", "osc7_coupler_fmu.py"):
        build_python_fmu(OSC / script, out)
    return out


def exact(t: np.ndarray, F_load: float = 0.0, t_load: float = np.inf) -> np.ndarray:
    """[x1, v1, x2, v2] of the monolithic oscillator at the times t."""
    A = np.array([
        [0, 1, 0, 0],
        [-(P["k1"] + P["kc"]) / P["m1"], -(P["c1"] + P["cc"]) / P["m1"], P["kc"] / P["m1"], P["cc"] / P["m1"]],
        [0, 0, 0, 1],
        [P["kc"] / P["m2"], P["cc"] / P["m2"], -(P["k2"] + P["kc"]) / P["m2"], -(P["c2"] + P["cc"]) / P["m2"]]])
    M = np.zeros((5, 5))
    M[:4, :4] = A
    M[1, 4] = 1.0 / P["m1"]
    z0 = np.array([P["x0"], 0, 0, 0, 0.0])
    zl = expm(M * t_load) @ z0 if np.isfinite(t_load) else None
    out = []
    for ti in t:
        if ti <= t_load:
            out.append((expm(M * ti) @ z0)[:4])
        else:
            z = zl.copy()
            z[4] = F_load
            out.append((expm(M * (ti - t_load)) @ z)[:4])
    return np.array(out)


def oscillator(h: float, algorithm: str = "jacobi", extrapolation: int = 0, stop: float = 2.0,
               F_load: float = 0.0, t_load: float = 1e9, **experiment) -> System:
    """Displacement coupling: each FMU holds the coupling spring and damper and sees the
    other mass's x and v (no direct feedthrough)."""
    s = System(name="osc")
    ex = s.experiment
    ex.stop_time, ex.step_size, ex.algorithm, ex.extrapolation = stop, h, algorithm, extrapolation
    for k, v in experiment.items():
        setattr(ex, k, v)
    s.add("m1", "Osc7Mass", x0=P["x0"], k_c=P["kc"], c_c=P["cc"], F_load=F_load, t_load=t_load)
    s.add("m2", "Osc7Mass", x0=0.0, x_o=P["x0"], k_c=P["kc"], c_c=P["cc"])
    for a, b in (("m1", "m2"), ("m2", "m1")):
        s.connect(f"{a}.x", f"{b}.x_o")
        s.connect(f"{a}.v", f"{b}.v_o")
    return s


def error(r, **load) -> float:
    """max |x1 − exact| over the recorded points / max |x1|."""
    z = exact(r.time, **load)
    return float(np.max(np.abs(r["m1.x"] - z[:, 0])) / np.max(np.abs(z[:, 0])))


def orders(errors):
    return [float(np.log2(a / b)) for a, b in zip(errors, errors[1:])]


STEPS = (4e-3, 2e-3, 1e-3)


# ---- fixed step: orders of the coupling error ------------------------------------------------
@pytest.mark.parametrize("algorithm,extrapolation,order", [
    ("jacobi", 0, 1), ("gauss-seidel", 0, 1), ("jacobi", 1, 2), ("gauss-seidel", 1, 2)])
def test_fixed_step_error_orders_match_theory(osc_dir, algorithm, extrapolation, order):
    errs = [error(Master(oscillator(h, algorithm, extrapolation), osc_dir, progress=False).run())
            for h in STEPS]
    p = orders(errs)
    assert all(abs(q - order) < 0.15 for q in p), (errs, p)


# ---- iterative coupling -------------------------------------------------------------------
def test_iteration_converges_to_the_monolithic_solution(osc_dir):
    """Converged iteration with mid-step inputs: order 2, half the error of the explicit
    Jacobi scheme with extrapolation at the same step, far below the held-input schemes,
    and the fixed point does not depend on the sweep order."""
    errs, its = [], []
    for h in STEPS:
        r = Master(oscillator(h, "iterative", 1, tolerance=1e-9, max_iterations=30), osc_dir,
                   progress=False).run()
        errs.append(error(r))
        its.append(r.stats["iterations"] / r.stats["steps"])
        assert r.stats["unconverged_steps"] == 0 and r.stats["steps"] == round(2.0 / h)
    p = orders(errs)
    assert all(abs(q - 2) < 0.15 for q in p), (errs, p)
    j1 = error(Master(oscillator(2e-3, "jacobi", 1), osc_dir, progress=False).run())
    gs0 = error(Master(oscillator(2e-3, "gauss-seidel", 0), osc_dir, progress=False).run())
    assert errs[1] < 0.6 * j1 and errs[1] < 0.05 * gs0, (errs[1], j1, gs0)
    assert all(1.5 < n < 8 for n in its), its
    # Jacobi and Gauss–Seidel sweeps converge to the same fixed point
    a = Master(oscillator(2e-3, "iterative", 1, tolerance=1e-10, max_iterations=40, sweep="jacobi"),
               osc_dir, progress=False).run()
    b = Master(oscillator(2e-3, "iterative", 1, tolerance=1e-10, max_iterations=40), osc_dir,
               progress=False).run()
    assert np.max(np.abs(a["m1.x"] - b["m1.x"])) < 1e-8 * P["x0"]


def test_iteration_cap_relaxation_and_aitken(osc_dir):
    base = dict(tolerance=1e-9, sweep="jacobi")
    capped = Master(oscillator(4e-3, "iterative", 1, max_iterations=2, **base), osc_dir, progress=False).run()
    assert capped.stats["unconverged_steps"] == capped.stats["steps"]
    assert capped.stats["max_iterations_used"] == 2
    plain = Master(oscillator(4e-3, "iterative", 1, max_iterations=50, **base), osc_dir, progress=False).run()
    slow = Master(oscillator(4e-3, "iterative", 1, max_iterations=50, relaxation=0.5, **base), osc_dir,
                  progress=False).run()
    aitken = Master(oscillator(4e-3, "iterative", 1, max_iterations=50, relaxation=0.5, aitken=True, **base),
                    osc_dir, progress=False).run()
    for r in (plain, slow, aitken):
        assert r.stats["unconverged_steps"] == 0
        assert np.max(np.abs(r["m1.x"] - plain["m1.x"])) < 1e-8
    # under-relaxation slows a contracting iteration down; Aitken recovers it
    assert slow.stats["iterations"] > 1.3 * plain.stats["iterations"]
    assert aitken.stats["iterations"] < 0.8 * slow.stats["iterations"]


# ---- variable step -----------------------------------------------------------------------
@pytest.mark.parametrize("sweep,margin", [("gauss-seidel", 1.0), ("jacobi", 2.0)])
def test_variable_step_keeps_the_error_under_its_tolerance(osc_dir, sweep, margin):
    """The tolerance bounds the local coupling error; the global error measured against
    the exact solution stays below it with Gauss–Seidel sweeps (0.4×) and below 2× with
    Jacobi sweeps (measured 1.1–1.8×: both sides extrapolate)."""
    errs, steps = [], []
    for tol in (1e-3, 1e-4):
        r = Master(oscillator(2e-3, "variable-step", 1, tolerance=tol, sweep=sweep), osc_dir,
                   progress=False).run()
        errs.append(error(r))
        steps.append(r.stats["accepted"])
        assert errs[-1] < margin * tol, (tol, errs[-1])
        assert r.stats["forced"] == 0 and r.time[-1] == pytest.approx(2.0, abs=1e-12)
        assert r.stats["h_max"] > 2 * r.stats["h_min"]          # the step really varies
        assert len(r.time) == r.stats["accepted"] + 1           # every accepted step recorded
    # ten times tighter: ≈ √10 times more steps for a second-order estimate
    assert 2.0 < steps[1] / steps[0] < 5.0, steps


def test_variable_step_rejects_steps_across_a_load_step(osc_dir):
    load = dict(F_load=20.0, t_load=1.0005)
    r = Master(oscillator(2e-3, "variable-step", 1, tolerance=1e-3, sweep="jacobi", **load), osc_dir,
               progress=False).run()
    st = r.stats
    across = [(t, h, e) for t, h, e in st["rejections"] if t <= load["t_load"] <= t + h]
    assert across and all(e > 1 for _, _, e in across), st["rejections"]
    t, h = np.array(st["step_times"]), np.array(st["step_sizes"])
    near = h[(t > load["t_load"]) & (t < load["t_load"] + 5e-3)]
    assert near.min() < 0.3 * np.median(h), (near, np.median(h))
    assert error(r, **load) < 1e-3
    # recorded on a grid when asked: steps are cut to land on every record point
    g = Master(oscillator(2e-3, "variable-step", 1, tolerance=1e-3, record_interval=1e-2, **load), osc_dir,
               progress=False).run()
    np.testing.assert_allclose(g.time, np.arange(201) * 1e-2, atol=1e-12)
    assert error(g, **load) < 1e-3


def force_coupled(h: float, algorithm: str = "jacobi", extrapolation: int = 1, **experiment) -> System:
    """Force coupling: Osc7Coupler (mass 2 and the spring) returns the force on mass 1;
    a power bond F_c × v_1 across the interface."""
    s = System(name="oscf")
    ex = s.experiment
    ex.stop_time, ex.step_size, ex.algorithm, ex.extrapolation = 2.0, h, algorithm, extrapolation
    for k, v in experiment.items():
        setattr(ex, k, v)
    s.add("mass", "Osc7Mass", x0=P["x0"])
    s.add("coupler", "Osc7Coupler", x_1=P["x0"])
    s.connect("mass.x", "coupler.x_1")
    s.connect("mass.v", "coupler.v_1")
    s.connect("coupler.F_c", "mass.F_c")
    s.bond("coupler.F_c", "mass.v", "spring")
    return s


def error_f(r) -> float:
    z = exact(r.time)
    return float(np.max(np.abs(r["mass.x"] - z[:, 0])) / np.max(np.abs(z[:, 0])))


def test_energy_controlled_step_on_a_power_bond(osc_dir):
    """The coupler's force output feeds straight through from its held input, which the
    input-error estimate cannot see; the bond's energy residual does."""
    runs = [Master(force_coupled(2e-3, "variable-step", tolerance=tol, step_control="energy", sweep="jacobi"),
                   osc_dir, progress=False).run() for tol in (1e-2, 3e-3)]
    errs = [error_f(r) for r in runs]
    res = [r.stats["bond_energy_residual"] for r in runs]
    for tol, e, r in zip((1e-2, 3e-3), errs, runs):
        assert e < 3 * tol, (tol, e)
        assert r.stats["forced"] == 0
    assert errs[1] < 0.5 * errs[0] and res[1] < 0.5 * res[0], (errs, res)
    # the input-error estimate on the same system misses the feedthrough: larger error
    blind = Master(force_coupled(2e-3, "variable-step", tolerance=1e-2, sweep="jacobi"), osc_dir,
                   progress=False).run()
    assert error_f(blind) > 3 * errs[0], (error_f(blind), errs[0])


def test_power_bonds_and_step_multiples_go_through_ssp(osc_dir, tmp_path):
    from cosimshaft.cosim.ssp import SSD_NAME, power_bonds_of, read_ssp, validate_ssp, write_ssp

    s = force_coupled(1e-3, "variable-step", tolerance=1e-3, step_control="energy", step_min=1e-6,
                      step_max=1e-2, aitken=True, max_iterations=7)
    path = write_ssp(s, tmp_path / "oscf.ssp", osc_dir)
    validate_ssp(path)
    bonds = power_bonds_of(zipfile.ZipFile(path).read(SSD_NAME))
    assert bonds == [{"name": "spring", "effort": "coupler.F_c", "flow": "mass.v",
                      "effortInput": "mass.F_c", "flowInput": "coupler.v_1"}]
    back = read_ssp(path)
    assert back.experiment == s.experiment
    assert [(b.effort, b.flow, b.name) for b in back.power_bonds] == [("coupler.F_c", "mass.v", "spring")]
    m = oscillator(1e-3, "multirate")
    m.components["m2"].step_multiple = 3
    back = read_ssp(write_ssp(m, tmp_path / "mr.ssp", osc_dir))
    assert {n: c.step_multiple for n, c in back.components.items()} == {"m1": 1, "m2": 3}
    assert back.to_dict()["components"]["m2"]["step_multiple"] == 3


def test_libcosim_ecco_runs_the_exported_bond(osc_dir, tmp_path):
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed")
    from libcosimpy.CosimAlgorithm import EccoParams

    from cosimshaft.cosim.hosts import run_libcosim_ecco
    from cosimshaft.cosim.ssp import write_ssp

    path = write_ssp(force_coupled(1e-3, "variable-step", step_control="energy"), tmp_path / "o.ssp", osc_dir)
    params = EccoParams(step_size=1e-3, min_step_size=1e-6, max_step_size=1e-2, abs_tolerance=1e-3,
                        rel_tolerance=1e-3, min_change_rate=0.2, max_change_rate=1.5)
    r = run_libcosim_ecco(path, 2.0, ["mass.x"], params)
    assert 2.0 <= r.time[-1] < 2.01          # ECCO does not cut its last step at the stop time
    assert r.macro_steps != 2000 and len(set(np.round(np.diff(r.time), 9))) > 10    # it varied the step
    assert error_f(r) < 0.1
    three = oscillator(1e-3)
    three.add("m3", "Osc7Mass")
    three.bond("m1.x", "m2.v")
    with pytest.raises(ValueError, match="3 components, 1 power bonds"):
        run_libcosim_ecco(write_ssp(three, tmp_path / "3.ssp", osc_dir), 1.0, ["m1.x"])


# ---- multi-rate --------------------------------------------------------------------------
def test_multirate_reduces_to_jacobi_and_keeps_the_order(osc_dir):
    for extrapolation in (0, 1):
        a = Master(oscillator(2e-3, "jacobi", extrapolation), osc_dir, progress=False).run()
        b = Master(oscillator(2e-3, "multirate", extrapolation), osc_dir, progress=False).run()
        np.testing.assert_allclose(b.data, a.data, rtol=0, atol=1e-13)
    errs = []
    for h in STEPS:
        s = oscillator(h / 2, "multirate", 1)
        s.components["m2"].step_multiple = 4           # m2 at 2h, m1 at h/2
        r = Master(s, osc_dir, progress=False).run()
        errs.append(error(r))
        assert r.stats["steps"] == {"m1": round(4.0 / h), "m2": round(1.0 / h)}
    assert all(abs(q - 2) < 0.15 for q in orders(errs)), errs
    # the slow side interpolated between its points: better than both at the slow rate
    slow = error(Master(oscillator(2 * STEPS[1], "jacobi", 1), osc_dir, progress=False).run())
    assert errs[1] < 0.5 * slow, (errs[1], slow)
    assert len(r.time) == round(2.0 / (STEPS[-1] / 2)) + 1
    # recorded between the slow points: interpolated, so smooth (no staircase)
    x2 = r["m2.x"]
    assert np.max(np.abs(np.diff(x2, 2))) < 4 * np.max(np.abs(np.diff(exact(r.time)[:, 2], 2))) + 1e-12


# ---- rollback -------------------------------------------------------------------------------
def _restore_check(master: Master, n_before: int, n_after: int, h: float):
    from cosimshaft.cosim.iterative import _States

    master.initialize()
    t = 0.0
    for _ in range(n_before):
        master.do_step(t, h)
        t += h
    insts = list(master.instances.values())
    states = _States(insts)
    states.save()
    Y0, Yp = master.Y.copy(), master.Y_prev.copy()
    ref = []
    for k in range(n_after):
        master.do_step(t + k * h, h)
        ref.append(master.Y.copy())
    states.restore()
    for inst in insts:       # outputs after restore equal the outputs at the save
        if inst.n_out:
            inst.fmu.fmi2GetReal(inst.fmu.component, inst.out_vr_c, inst.n_out, inst.out_c)
    after_restore = master.Y.copy()
    master.Y_prev[:] = Yp
    got = []
    for k in range(n_after):
        master.do_step(t + k * h, h)
        got.append(master.Y.copy())
    states.free()
    master._terminate()
    return Y0, after_restore, np.array(ref), np.array(got)


def test_rollback_restores_the_oscillator_fmus_exactly(osc_dir):
    Y0, back, ref, got = _restore_check(Master(oscillator(1e-3, "jacobi", 1), osc_dir, progress=False),
                                        300, 50, 1e-3)
    assert np.array_equal(back, Y0)
    assert np.array_equal(got, ref)
    assert np.abs(ref - Y0).max() > 1e-3       # the 50 steps moved the system


def test_rollback_restores_every_project_fmu_exactly(fmu_dir):
    """The default train (pythonfmu motor, gas, crank train; native bearings): state
    saved after 200 steps, 30 steps, restore, the same 30 steps: bit-identical."""
    from cosimshaft.cli import load_system

    m = Master(load_system("default"), fmu_dir, progress=False)
    Y0, back, ref, got = _restore_check(m, 200, 30, 1e-4)
    assert np.array_equal(back, Y0)
    diff = np.abs(got - ref).max(axis=0)
    bad = [n for n, d in zip(m.out_names, diff) if d != 0]
    assert not bad, f"not restored exactly: {bad[:10]}"


def _without_state_support(src: Path, dst_dir: Path) -> Path:
    """A copy of an FMU whose modelDescription says canGetAndSetFMUstate = false."""
    dst_dir.mkdir(parents=True, exist_ok=True)
    dst = dst_dir / "Osc7MassNoState.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml":
                data = data.replace(b'canGetAndSetFMUstate="true"', b'canGetAndSetFMUstate="false"')
                data = data.replace(b'canSerializeFMUstate="true"', b'canSerializeFMUstate="false"')
            zout.writestr(info, data)
    return dst


def test_fmu_without_state_support_is_stepped_once(osc_dir, tmp_path):
    nostate = _without_state_support(osc_dir / "Osc7Mass.fmu", tmp_path)
    s = oscillator(2e-3, "iterative", 1, tolerance=1e-9, max_iterations=30)
    s.components["m2"].fmu = str(nostate)
    r = Master(s, osc_dir, progress=False).run()
    assert r.stats["not_rolled_back"] == ["m2"]
    # m2 then sees held inputs: an explicit coupling at that interface, still close
    assert error(r) < 0.05
    s.experiment.algorithm = "variable-step"
    with pytest.raises(ScenarioError, match=r"'m2'.*Osc7MassNoState\.fmu.*canGetAndSetFMUstate.*variable-step"):
        Master(s, osc_dir, progress=False).run()


# ---- bad input -------------------------------------------------------------------------------
SCENARIO = """\
[scenario]
name = "bad"

[experiment]
stop_time = 1.0
step_size = 1e-3
algorithm = "{alg}"
{extra}

[components.m1]
fmu = "Osc7Mass"

[components.m2]
fmu = "Osc7Mass"

[[connections]]
from = "m1.x"
to = "m2.x_o"

[[connections]]
from = "m2.x"
to = "m1.x_o"
"""


@pytest.mark.parametrize("alg,extra,match", [
    ("iterative", "tolerance = 0.0", r":8: tolerance = 0\.0; must be > 0"),
    ("iterative", "abs_tolerance = -1e-9", r":8: abs_tolerance = -1e-09; must be > 0"),
    ("variable-step", "tolerance = -1e-3", r":8: tolerance = -0\.001; must be > 0"),
    ("variable-step", "step_min = 1e-2\nstep_max = 1e-4", r":8: step_min = 0\.01; the step bounds are inverted"),
    ("variable-step", "step_max = 1e-4", r":8: step_max = 0\.0001; the initial step_size"),
    ("iterative", "max_iterations = 0", r":8: max_iterations = 0; must be an integer >= 1"),
    ("iterative", "relaxation = 2.5", r":8: relaxation = 2\.5; must be in \(0, 2\)"),
    ("iterative", "aitken = 1", r":8: aitken = 1; expected true or false"),
    ("iterative", "sweep = \"red-black\"", r":8: sweep = 'red-black'; allowed: jacobi, gauss-seidel"),
    ("variable-step", "step_control = \"energy\"", r":8: step_control = 'energy' needs at least one"),
    ("warp", "", r":7: algorithm = 'warp'; allowed: jacobi, gauss-seidel, iterative, variable-step, multirate"),
])
def test_bad_experiment_keys_name_file_line_and_key(tmp_path, alg, extra, match):
    f = tmp_path / "bad.toml"
    f.write_text(SCENARIO.format(alg=alg, extra=extra))
    with pytest.raises(ScenarioError, match=match):
        System.from_toml(f)


def test_bad_step_multiple_and_power_bond_are_named(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(SCENARIO.format(alg="jacobi", extra="").replace(
        '[components.m2]\nfmu = "Osc7Mass"', '[components.m2]\nfmu = "Osc7Mass"\nstep_multiple = 2'))
    with pytest.raises(ScenarioError, match=r"bad.toml:13: step_multiple = 2 \(m2\) needs algorithm = 'multirate'"):
        System.from_toml(f)
    f.write_text(SCENARIO.format(alg="multirate", extra="").replace(
        '[components.m2]\nfmu = "Osc7Mass"', '[components.m2]\nfmu = "Osc7Mass"\nstep_multiple = 0'))
    with pytest.raises(ScenarioError, match=r"bad.toml:15: step_multiple = 0; must be an integer >= 1"):
        System.from_toml(f)
    base = SCENARIO.format(alg="variable-step", extra="")
    f.write_text(base + '\n[[power_bonds]]\neffort = "m1.x"\nflow = "m1.v"\n')
    with pytest.raises(ScenarioError, match=r"bad.toml:26: flow = 'm1.v': effort and flow must be outputs of two"):
        System.from_toml(f)
    f.write_text(base + '\n[[power_bonds]]\neffort = "m1.v"\nflow = "m2.x"\n')
    with pytest.raises(ScenarioError, match=r"bad.toml:25: effort = 'm1.v' is not connected to an input of 'm2'"):
        System.from_toml(f)
    f.write_text(base + '\n[[power_bonds]]\neffort = "m3.x"\nflow = "m2.x"\n')
    with pytest.raises(ScenarioError, match=r"bad.toml:25: effort = 'm3.x': unknown component 'm3'"):
        System.from_toml(f)
