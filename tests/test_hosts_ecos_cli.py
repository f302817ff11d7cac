"""The `ecos` command-line host shipped with ecospy (a C++ program: pythonfmu FMUs need
libpython preloaded, PYTHONHOME and PYTHONPATH; cosimshaft.cosim.hosts.run_ecos_cli sets
them) against our Master.

* Every FMU alone (a one-component SSP with the parameters it needs): the same outputs as
  our Master to the CSV's resolution. Ecos writes 6 decimals in fixed point, so the
  tolerance is 5.1e-7 absolute (half a unit of the last decimal, plus margin) + 1e-9 of
  each signal's range (round-off; test_ssp measures ≤ 1e-11 through ecospy).
* The default system (crosshead-pin clearance + oil films, every FMU) for 1 s, with
  the hosts' algorithm (Jacobi, inputs held) and initialisation (outputs copied to inputs
  in initialisation mode, ``host_initial_inputs``) given to our Master: the first 10 ms
  agree to the CSV's resolution (measured ≤ 5e-7 N·m), then the trajectory is chaotic
  (pin impacts), so the run is compared in per-revolution statistics over the last 16
  revolutions: motor-end peak, crank-end peak, ζ. Our own Master moves them by up to
  0.006 %, 0.12 % and 2.3 % when the initial torque changes by 1e-9…1e-3 N·m (measured),
  so the tolerances are 0.5 %, 0.5 % and 5 % (about four times the peaks' spread, twice
  ζ's). Measured for the ecos CLI: +0.005 %, +0.07 %, +1.4 %. (With the scenario's own
  Gauss–Seidel the difference is the algorithm's: −1.8 %, −0.5 %, +4.4 %.) The rigid and
  sbc systems agree to round-off in all three other hosts (tests/test_ssp.py, including
  this CLI for rigid).
"""
import copy
import math

import numpy as np
import pytest

from cosimshaft.cli import load_system
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.ssp import write_ssp
from cosimshaft.cosim.system import System
from test_ssp import host_initial_inputs

ABS, REL = 5.1e-7, 1e-9
NATIVE = ("MotorDrive", "OilFilmBearing", "GasForce", "CrankTrain")
EXIT_CRASH = ("ecos CLI: results complete and equal, then SIGSEGV or SIGABRT at process exit "
              "(seen for GasForce and TorqueReplay alone, once for CrankTrain as 'corrupted "
              "double-linked list'; tests/test_ssp.py traces the system's to pythonfmu's Py_Finalize)")


def _ecos_or_skip():
    try:
        import ecospy  # noqa: F401  (loads libecosc.so, which links libtbb.so.12)
        from cosimshaft.cosim.hosts import ecos_cli_executable  # noqa: F401
    except (ImportError, OSError) as exc:
        pytest.skip(f"ecospy unavailable: {exc}")
    from pathlib import Path
    if not (Path(ecospy.__file__).parent / "binaries" / "ecos").exists():
        pytest.skip("this ecospy wheel ships no ecos executable")


def _alone(model, tmp_path):
    s = System(name=f"alone_{model}")
    s.experiment.stop_time, s.experiment.step_size = 0.02, 1e-4
    params = {}
    if model == "TorqueReplay":
        rec = tmp_path / "rec.csv"
        rec.write_text("time,T_meas,omega_meas\n" + "".join(
            f"{k * 1e-3:.3f},{1000 + 80 * math.sin(k / 2)},{155 + math.cos(k / 2)}\n" for k in range(30)))
        params = {"file": str(rec), "interpolation": "cubic"}
    if model == "MotorDrive":
        params = {"mode": "induction"}                      # states that move without inputs
    if model == "OilFilmBearing":
        params = {"mode": "nonlinear", "method": "short"}
    s.add("u", model, **params)
    return s


@pytest.mark.parametrize("model", ["MotorDrive", "GasForce", "CrankTrain", "TorqueReplay", "OilFilmBearing"])
def test_every_fmu_alone_in_the_ecos_cli_matches_our_master(fmu_dir, tmp_path, model):
    _ecos_or_skip()
    from cosimshaft.cosim.hosts import run_ecos_cli

    s = _alone(model, tmp_path)
    ref = Master(s, fmu_dir, progress=False).run()
    signals = [n for n in ref.names]
    ssp = write_ssp(s, tmp_path / f"{model}.ssp", fmu_dir)
    # the native FMUs need nothing of Python: an empty environment (no LD_PRELOAD,
    # PYTHONHOME, PYTHONPATH)
    env = {} if model in NATIVE else None
    got = run_ecos_cli(ssp, s.experiment.step_size, s.experiment.stop_time, signals, tmp_path / "ecos", env=env)
    k = got.n                                # rows from t = 0; the last point or not
    assert k in (ref.n - 1, ref.n)
    np.testing.assert_allclose(got.time, ref.time[:k], rtol=0, atol=5e-7)
    worst = []
    for n in signals:
        a, b = got[n], ref[n][:k]
        tol = ABS + REL * max(np.abs(b).max(), 1e-300)
        d = np.abs(a - b).max()
        worst.append((d, n))
        assert d <= tol, f"{model}: {n} differs by {d:.3g} (tolerance {tol:.3g})"
    assert any(np.abs(ref[n]).max() > 1e-3 for n in signals), f"{model}: every output is ~0"
    print(f"\n{model} alone, ecos CLI vs Master: largest |d| {max(worst)[0]:.2e} ({max(worst)[1]}); "
          f"exit code {got.stats['returncode']}")
    if model in NATIVE:                      # no Python in the process: a normal exit
        assert got.stats["returncode"] == 0 and not got.stats["crashed_at_exit"], got.stats
    if got.stats["crashed_at_exit"]:
        pytest.xfail(EXIT_CRASH)


def _revolution_stats(time, w, T_me, T_ce, n_rev=16):
    T0 = 2 * np.pi / np.mean(w[time > time[-1] / 2])
    out = []
    for k in range(n_rev):
        m = (time > time[-1] - (k + 1) * T0) & (time <= time[-1] - k * T0)
        out.append([T_me[m].max(), T_ce[m].max(), np.ptp(w[m]) / np.mean(w[m])])
    return np.mean(out, axis=0)


@pytest.mark.slow
def test_default_system_in_the_ecos_cli_matches_our_master_per_revolution(fmu_dir, tmp_path):
    _ecos_or_skip()
    from cosimshaft.cosim.hosts import run_ecos_cli

    s = copy.deepcopy(load_system("default"))
    s.experiment.stop_time, s.experiment.record_interval = 1.0, None
    s.experiment.algorithm, s.experiment.extrapolation = "jacobi", 0     # what Ecos does
    for c in s.connections:
        c.extrapolation = None
    signals = ["crank.omegaj_1", "crank.T_motor_end", "crank.T_crank_end"]
    # the hosts' initialisation (outputs copied to inputs in initialisation mode) given to
    # our Master, as in tests/test_ssp.py: otherwise the start transients differ
    aligned = copy.deepcopy(s)
    for dst, value in host_initial_inputs(s, fmu_dir).items():
        aligned.set(dst, value)
    ref = Master(aligned, fmu_dir, progress=False, init_propagation=False).run()
    ssp = write_ssp(s, tmp_path / "default.ssp", fmu_dir)
    got = run_ecos_cli(ssp, s.experiment.step_size, s.experiment.stop_time, signals, tmp_path / "ecos",
                       timeout=900)
    a = _revolution_stats(got.time, *(got[n] for n in signals))
    b = _revolution_stats(ref.time[:got.n], *(ref[n][:got.n] for n in signals))
    rel = a / b - 1.0
    print(f"\ndefault, ecos CLI vs Master per revolution (T_me peak, T_ce peak, zeta): "
          + ", ".join(f"{100 * v:+.3f} %" for v in rel) + f"; exit code {got.stats['returncode']}")
    k = int(round(0.01 / s.experiment.step_size))
    for n in signals:                              # before the chaos: round-off agreement
        d = np.abs(got[n][:k] - ref[n][:k]).max()
        assert d <= ABS + REL * np.abs(ref[n][:k]).max(), (n, d)
    assert np.all(np.abs(rel) < [5e-3, 5e-3, 5e-2]), rel
    assert b[2] > 0.005 and b[1] > 1000.0          # the loaded, clearance-excited train
    if got.stats["crashed_at_exit"]:
        pytest.xfail(EXIT_CRASH)
