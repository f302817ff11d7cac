"""Machines of their own sizes run from ``cosimshaft run --machine``: their sized FMUs
(CrankTrain_<n>t<j>j, GasForce_<n>c) are built once into the FMU folder, two machines'
sets load and step in one fmpy process, and the energy balance holds: the mean crank-end
coupling torque times ω equals the cylinders' closed-form indicated power plus the
throws' drag c_abs·ω² (the independent reference: gas_force.analytic_cycle_work)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cosimshaft.cli import main
from cosimshaft.commands.build import sized_fmus
from cosimshaft.cosim.machine_system import fmu_names
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.scenarios import load_system, mean_load_torque
from cosimshaft.machine import load_machine

EXAMPLES = ("single-throw", "two-throw-bo", "six-throw")


@pytest.fixture(scope="module")
def machine_fmus(fmu_dir, tmp_path_factory):
    """The default set (linked) and the examples' sized FMUs, built once."""
    out = tmp_path_factory.mktemp("machine_fmus")
    for f in fmu_dir.glob("*.fmu"):
        (out / f.name).symlink_to(f)
    for name in EXAMPLES:
        sized_fmus(load_machine(name), out, only_missing=True, quiet=True)
    return out


@pytest.mark.parametrize("name", EXAMPLES)
def test_run_machine_from_the_command_line(name, machine_fmus, tmp_path, capsys):
    assert main(["run", "--machine", name, "--fmus", str(machine_fmus), "--stop-time", "0.05", "--out",
                 str(tmp_path), "--no-plots"]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    n = load_machine(name).n_throws
    head = [h.split(" [")[0] for h in (tmp_path / "results.csv").read_text().split("\n", 1)[0].split(",")]
    assert f"crank.theta_{n}" in head and f"crank.theta_{n + 1}" not in head
    assert math.isfinite(s["sim_time_s"]) and s["sim_time_s"] > 0


def test_two_machines_step_in_one_process(machine_fmus):
    """The two-throw and six-throw sets side by side: distinct FMUs, both stepped."""
    systems = [load_system(None, m) for m in ("two-throw-bo", "six-throw")]
    assert fmu_names(systems[0].machine)["crank"] != fmu_names(systems[1].machine)["crank"]
    for s in systems:
        s.experiment.stop_time = 0.01
    masters = [Master(s, machine_fmus, progress=False) for s in systems]
    results = [m.run() for m in masters]
    for r, s in zip(results, systems):
        T = r["crank.T_crank_end"]
        assert np.all(np.isfinite(T)) and len(T) > 10


@pytest.mark.parametrize("name", EXAMPLES)
def test_energy_balance_at_constant_speed(name, machine_fmus, tmp_path):
    """Prescribed speed, ideal pins, rigid journals: mean T_crank_end·ω over whole
    revolutions = P_indicated + Σ c_abs ω² within 0.5 %."""
    m = load_machine(name)
    s = load_system(None, name)
    s.components["motor"].parameters["mode"] = "prescribed"
    rev = 2 * math.pi / m.rated_speed
    dt = s.experiment.step_size
    s.experiment.stop_time = round(math.ceil(24 * rev / dt) * dt, 9)    # 24 revolutions, whole steps
    r = Master(s, machine_fmus, progress=False).run(tmp_path / "r.csv")
    theta, T = r["crank.theta_1"], r["crank.T_crank_end"]
    last = theta >= theta[-1] - 12 * 2 * math.pi    # the last 12 whole revolutions, by crank angle
    mean_torque = np.trapezoid(T[last], theta[last]) / (theta[last][-1] - theta[last][0])
    drag = sum(st.damping for st in m.stations) * m.rated_speed ** 2
    want = mean_load_torque(m) * m.rated_speed + drag
    got = float(mean_torque) * m.rated_speed
    assert got == pytest.approx(want, rel=5e-3)
