"""The MC case on the paper's linearised films against the nonlinear films it now runs.

References: the linear film's own validity (its FMU warns past ε = 0.9) and an energy
balance — in steady running the mean motor-end torque equals the mean of every torque
that loads the spin, so the rubbing run's extra mean drive torque must equal its mean rub
friction moment (the only spin load the two runs do not share: the lumped journals'
translation does not feed back into the throws).
"""
import numpy as np
import pytest

from cosimshaft.analysis import metrics
from cosimshaft.analysis.case import case_metrics
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.scenarios import load_system


@pytest.fixture(scope="module")
def runs(fmu_dir):
    out = {}
    for name in ("mc-linear", "mc"):
        s = load_system(name)
        r = Master(s, fmu_dir, progress=False).run()
        _, _, mask = metrics.steady_window(r.time, r["crank.omegaj_1"], 10)
        out[name] = {"metrics": case_metrics(r, s), "warnings": r.fmu_warnings,
                     "T_motor_mean": float(np.mean(r["crank.T_motor_end"][mask])),
                     "M_rub_mean": float(np.mean(sum(r[f"crank.M_rub_{j}"][mask] for j in range(1, 5))))}
    return out


def test_linear_films_rub_and_warn_nonlinear_films_do_neither(runs):
    """Measured (1 s): the linear film reaches ε 1.4–1.5 and the journals rub 46 µm
    beyond the 0.1 mm clearance; on the finite-difference film force (growing without
    bound as ε → 1) they stay inside."""
    lin, nl = runs["mc-linear"], runs["mc"]
    assert lin["metrics"]["max_rub"] > 10e-6, lin["metrics"]["max_rub"]
    assert nl["metrics"]["max_rub"] == 0.0
    warned = [w for w in lin["warnings"] if "linear film driven past eps = 0.9" in w]
    assert {w.split(":")[0] for w in warned} == {f"bearing{j}" for j in range(1, 5)}
    assert not [w for w in nl["warnings"] if "eps" in w]
    assert load_system("mc").components["bearing3"].parameters["mode"] == "nonlinear"


def test_the_rub_friction_moment_is_what_the_motor_pays_extra(runs):
    """Measured: 2430.7 against 2118.7 N·m mean motor-end torque, a difference of 312.0
    N·m, and a mean rub friction moment of −312.3 N·m (0.1 %)."""
    lin, nl = runs["mc-linear"], runs["mc"]
    extra = lin["T_motor_mean"] - nl["T_motor_mean"]
    assert lin["M_rub_mean"] < -100.0 and nl["M_rub_mean"] == 0.0
    assert extra == pytest.approx(-lin["M_rub_mean"], rel=0.01)
