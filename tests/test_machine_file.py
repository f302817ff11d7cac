"""The machine file: bad files refused in one line naming file:line and key, units read by
pint, the paper's machine equal to the crank train's reconstructed defaults, the lumped
chain equal to the simulated chain's matrices, scenarios generated from a machine."""
from __future__ import annotations

import math
import re
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg

from cosimshaft.cosim import machine_system as ms
from cosimshaft.cosim.scenarios import load_system, mean_load_torque
from cosimshaft.cosim.system import ScenarioError, System
from cosimshaft.machine import (MACHINES, MachineError, load_machine, parse_machine, shipped_machines,
                                torsional_chain)
from cosimshaft.physics import gas_force as gf
from cosimshaft.physics.crank_train import CrankTrainParams, torsional_matrices

PAPER = (MACHINES / "paper-4throw.toml").read_text()
TWO = (MACHINES / "two-throw-bo.toml").read_text()


def _edit(text: str, old: str, new: str, count: int = 1) -> str:
    assert old in text, old
    return text.replace(old, new, count)


# (description, edit of the paper machine, line the error must name, words it must hold)
BAD = [
    ("unknown top-level key", lambda t: t + "\nfoo = 1\n", None, "unknown key; known keys"),
    ("typo in a station key", lambda t: _edit(t, 'inertia = "0.4 kg*m^2"', 'inertai = "0.4 kg*m^2"'), "inertai",
     "did you mean 'inertia'"),
    ("typo in a table name", lambda t: _edit(t, "[crankshaft.pin]", "[crankshaft.pins]"), "[crankshaft.pins]",
     "did you mean 'pin'"),
    ("typo in a bearing key", lambda t: _edit(t, 'viscosity = "0.018 Pa*s"     # [P]', 'viscosty = "0.018 Pa*s" #'),
     "viscosty", "did you mean 'viscosity'"),
    ("wrong schema version", lambda t: _edit(t, "schema_version = 1", "schema_version = 2"), "schema_version = 2",
     "schema_version must be 1"),
    ("no schema version", lambda t: _edit(t, "schema_version = 1", ""), None, "missing required key 'schema_version'"),
    ("no [machine]", lambda t: _edit(t, "[machine]", "[machinery]"), "[machinery]", "did you mean 'machine'"),
    ("no rated speed", lambda t: _edit(t, 'rated_speed = "1486 rpm"     # [P] f0', 'description2 = "x" # '),
     "description2", "unknown key"),
    ("speed in kg", lambda t: _edit(t, 'rated_speed = "1486 rpm"     # [P] f0', 'rated_speed = "1486 kg" #'),
     'rated_speed = "1486 kg"', "not a rotational speed"),
    ("not a quantity", lambda t: _edit(t, 'inertia = "0.4 kg*m^2"', 'inertia = "a lot"'), 'inertia = "a lot"',
     "is not a quantity"),
    ("inertia zero", lambda t: _edit(t, 'inertia = "0.4 kg*m^2"', 'inertia = 0'), "inertia = 0", "must be > 0"),
    ("inertia negative", lambda t: _edit(t, 'inertia = "4.0 kg*m^2"', 'inertia = "-4 kg*m^2"'),
     'inertia = "-4 kg*m^2"', "must be > 0"),
    ("inertia a boolean", lambda t: _edit(t, 'inertia = "4.0 kg*m^2"', 'inertia = true'), "inertia = true",
     "must be number or string"),
    ("stiffness infinite", lambda t: _edit(t, 'stiffness = "3.0e6 N*m/rad"', 'stiffness = inf'), "stiffness = inf",
     "must be finite"),
    ("negative damping", lambda t: _edit(t, 'damping = "60 N*m*s/rad"', 'damping = -60'), "damping = -60",
     "must be >= 0"),
    ("conrod shorter than the crank", lambda t: _edit(t, 'conrod_length = "210 mm"', 'conrod_length = "40 mm"'),
     'conrod_length = "40 mm"', "cannot turn"),
    ("rod thicker than the bore", lambda t: _edit(t, 'rod_diameter = "45 mm"', 'rod_diameter = "200 mm"'),
     'rod_diameter = "200 mm"', "thinner than the bore"),
    ("discharge below suction", lambda t: _edit(t, 'discharge_pressure = "25 bar"', 'discharge_pressure = "5 bar"'),
     'discharge_pressure = "5 bar"', "must exceed suction_pressure"),
    ("a station twice", lambda t: _edit(t, 'name = "hub_crank"', 'name = "hub_motor"'), 'name = "hub_motor"\ninertia = "4.0',
     "defined twice"),
    ("a shaft to an unknown station", lambda t: _edit(t, 'to = "hub_motor"', 'to = "hub_motr"'), 'to = "hub_motr"',
     "no station 'hub_motr'"),
    ("a shaft to itself", lambda t: _edit(t, 'from = "throw_3"\nto = "throw_4"', 'from = "throw_4"\nto = "throw_4"'),
     'to = "throw_4"', "to itself"),
    ("the train falls apart", lambda t: _edit(t, 'from = "throw_3"\nto = "throw_4"', 'from = "throw_3"\nto = "throw_2"'),
     '>>[[station]]\nname = "throw_4"', "falls apart"),
    ("two couplings", lambda t: _edit(t, 'to = "throw_1"\n', 'to = "throw_1"\ncoupling = true\n'),
     'to = "throw_1"\n>>coupling = true', "only one connection"),
    ("stiffness and geometry both", lambda t: _edit(t, 'stiffness = "2.0e6 N*m/rad"', 'stiffness = 2e6\nlength = 1'),
     "length = 1", "not both"),
    ("neither stiffness nor geometry", lambda t: _edit(t, 'stiffness = "2.0e6 N*m/rad"  # [A] crankshaft input end',
                                                       'length = 0.5'), '>>[[shaft]]\nfrom = "hub_crank"',
     "give stiffness"),
    ("a throw no station", lambda t: _edit(t, "throw = 4\n", ""), None, "throw 4 is no station"),
    ("a station of a throw that does not exist", lambda t: _edit(t, "throw = 4\n", "throw = 5\n"), "throw = 5",
     "the crankshaft has 4 throws"),
    ("a throw as two stations", lambda t: _edit(t, "throw = 4\n", "throw = 3\n"), 'name = "throw_4"\n>>throw = 3', "already"),
    ("a cylinder on a missing throw", lambda t: _edit(t, "[[cylinder]]\nthrow = 4", "[[cylinder]]\nthrow = 7"),
     "throw = 7", "the machine has 4 throws"),
    ("two cylinders on a throw", lambda t: _edit(t, "[[cylinder]]\nthrow = 4", "[[cylinder]]\nthrow = 3  # twice"),
     "throw = 3  # twice", "already has a cylinder"),
    ("unknown contact law", lambda t: _edit(t, 'rotating_mass = "10 kg"      # [A] 2/3',
                                            'contact_model = "lm"\nrotating_mass = "10 kg" #'),
     'contact_model = "lm"', "is not one of ln, efm, hybrid"),
    ("unknown film model", lambda t: _edit(t, 'film = "nonlinear"', 'film = "nonlinar"'), 'film = "nonlinar"',
     "did you mean 'nonlinear'"),
    ("restitution above 1", lambda t: _edit(t, 'rotating_mass = "10 kg"      # [A] 2/3',
                                            'restitution = 1.5\nrotating_mass = "10 kg" #'), "restitution = 1.5",
     "(0, 1]"),
    ("poisson ratio 0.5", lambda t: _edit(t, "nu_pin = 0.29", "nu_pin = 0.5"), "nu_pin = 0.5", "below 0.5"),
    ("bad unloaded end", lambda t: _edit(t, 'unloaded = ["1he", "2he"', 'unloaded = ["1hx", "2he"'),
     'unloaded = ["1hx"', "<throw>he"),
    ("unloaded end of a missing cylinder", lambda t: _edit(t, 'unloaded = ["1he", "2he"', 'unloaded = ["9he", "2he"'),
     'unloaded = ["9he"', "throw 9 has no cylinder"),
    ("load step twice", lambda t: _edit(t, 'name = "half"', 'name = "full"'), 'name = "full"                # one end',
     "defined twice"),
    ("machine name with a space", lambda t: _edit(t, 'name = "paper-4throw"', 'name = "paper 4throw"'),
     'name = "paper 4throw"', "letters, digits"),
    ("station list as a table", lambda t: t.replace("[[station]]", "[station]", 1).split("[[station]]")[0]
     + "\n[crankshaft]\ncrank_radius = 0.04\nconrod_length = 0.2\n", "[station]", "must be a list of tables"),
    ("min speed above rated", lambda t: _edit(t, 'rated_speed = "1486 rpm"     # [P] f0',
                                              'rated_speed = "1486 rpm"\nmin_speed = "1600 rpm" #'),
     'min_speed = "1600 rpm"', "must not exceed rated_speed"),
    ("not TOML", lambda t: t + "\n[[station]\n", None, "not valid TOML"),
]


def _line_of(text: str, needle: str) -> int:
    """The line of ``needle`` in ``text``; of its line marked ``>>`` when it has one."""
    before, _, after = needle.partition(">>")
    whole = before + after
    return text[:text.index(whole)].count("\n") + 1 + (before.count("\n") if after else 0)


@pytest.mark.parametrize("what,edit,needle,words", BAD, ids=[b[0] for b in BAD])
def test_bad_machine_file_is_one_line_naming_file_line_and_key(what, edit, needle, words):
    text = edit(PAPER)
    with pytest.raises(MachineError) as exc:
        parse_machine(text, "m.toml")
    msg = str(exc.value)
    assert "\n" not in msg and words in msg, msg
    m = re.match(r"m\.toml:(\d+): ", msg)
    assert m, msg
    if needle is not None:
        assert int(m.group(1)) == _line_of(text, needle), msg


def test_at_least_thirty_bad_cases():
    assert len(BAD) >= 30


def test_units_are_converted_to_si():
    text = _edit(PAPER, 'crank_radius = "44.45 mm"', 'crank_radius = "1.75 inch"')
    m = parse_machine(text)
    assert m.crankshaft.crank_radius == pytest.approx(0.04445, rel=1e-12)
    assert m.rated_speed == pytest.approx(1486 * math.pi / 30, rel=1e-12)
    assert m.cylinders[0].suction_pressure == pytest.approx(1.0e6, rel=1e-12)
    assert m.crankshaft.throws[1].phase == pytest.approx(math.pi, rel=1e-12)


def test_shaft_stiffness_from_geometry():
    """k = G·π(D⁴ − d⁴)/(32 L), the closed form of a hollow circular shaft."""
    text = _edit(PAPER, 'stiffness = "2.0e6 N*m/rad"  # [A] crankshaft input end',
                 'length = "400 mm"\nouter_diameter = "120 mm"\ninner_diameter = "40 mm"\nshear_modulus = "80 GPa"')
    k = parse_machine(text).shafts[2].stiffness
    assert k == pytest.approx(80e9 * math.pi * (0.12 ** 4 - 0.04 ** 4) / 32 / 0.4, rel=1e-12)


def test_paper_machine_equals_the_crank_trains_reconstructed_defaults():
    """Two places state the paper's compressor: the machine file and CrankTrainParams'
    defaults; every CrankTrain parameter the machine sets equals the default."""
    p = ms.crank_parameters(load_machine("paper-4throw"))
    d = CrankTrainParams()
    for name, value in p.items():
        base, _, i = name.rpartition("_")
        if i.isdigit() and hasattr(d, base):
            want = getattr(d, base)[int(i) - 1]
        else:
            want = getattr(d, name)
        assert value == pytest.approx(want, rel=1e-12) if not isinstance(want, str) else value == want, name


@pytest.mark.parametrize("name", shipped_machines())
def test_lumped_chain_equals_the_simulated_chain(name):
    """The machine's chain with the rotor held has the frequencies of the crank train's own
    torsional matrices (physics.crank_train.torsional_matrices) for the same machine."""
    m = load_machine(name)
    c = ms.crank_parameters(m)
    n = m.n_throws
    d = CrankTrainParams.for_throws(n) if hasattr(CrankTrainParams, "for_throws") else None
    if d is None and n != 4:
        pytest.skip("the crank train's parameters are 4-throw only in this build")
    d = d or CrankTrainParams()
    fields = {k: v for k, v in c.items() if not k[-1].isdigit()}
    arrays = {}
    for k, v in c.items():
        base, _, i = k.rpartition("_")
        if i.isdigit() and hasattr(d, base):
            arrays.setdefault(base, [None] * len(getattr(d, base)))[int(i) - 1] = v
    for k, v in {**fields, **{a: tuple(vals) for a, vals in arrays.items()}}.items():
        setattr(d, k, v)
    M, K = torsional_matrices(d)
    f_sim = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)) / (2 * np.pi)
    f_machine = torsional_chain(m).natural_frequencies(rotor_held=True)
    assert f_machine == pytest.approx(f_sim, rel=1e-9)


@pytest.mark.parametrize("name", shipped_machines())
def test_shipped_machine_reads_and_can_run(name):
    m = load_machine(name)
    assert ms.simulation_problem(m) is None
    comps = ms.components(m)
    assert sum(k.startswith("theta_") for k in _outputs(ms.connections(m, "bearing1" in comps))) == m.n_throws


def _outputs(conns):
    return [c["from"].split(".")[1] for c in conns if c["from"].startswith("crank.")]


def test_machine_without_throws_is_modal_only():
    text = "schema_version = 1\n[machine]\nname = 'disks'\nrated_speed = '1500 rpm'\n" \
           "[[station]]\nname = 'a'\ninertia = 2.0\n[[station]]\nname = 'b'\ninertia = 3.0\n" \
           "[[shaft]]\nfrom = 'a'\nto = 'b'\nstiffness = 6e5\n"
    m = parse_machine(text)
    # two disks: f = sqrt(k (J1 + J2)/(J1 J2)) / 2π, the textbook closed form
    f = torsional_chain(m).natural_frequencies()
    assert f == pytest.approx([math.sqrt(6e5 * 5 / 6) / (2 * math.pi)], rel=1e-12)
    assert "no crankshaft throws" in ms.simulation_problem(m)


@pytest.mark.parametrize("name", shipped_machines())
def test_mean_load_torque_is_the_indicated_power_over_the_speed(name):
    """The pre-twist of --machine: P_ind/ω from the closed-form cycle work of each cylinder
    (gas_force.analytic_cycle_work), cross-checked against the numerically integrated
    loop (gas_force.indicated_work) on the same cylinders."""
    m = load_machine(name)
    p = ms.gas_parameters(m)
    num = 0.0
    for c in m.cylinders:
        cyl = gf.CylinderGas(bore=c.bore, d_rod=c.rod_diameter, stroke=p["stroke"], Ps=c.suction_pressure,
                             Pd=c.discharge_pressure, clearance_he=c.clearance_head, clearance_ce=c.clearance_crank,
                             n_compression=m.gas.n_compression, n_expansion=m.gas.n_expansion,
                             loss_suction=m.gas.loss_suction, loss_discharge=m.gas.loss_discharge)
        num += gf.indicated_work(cyl).total
    assert mean_load_torque(m) == pytest.approx(num / (2 * math.pi), rel=5e-3)


def test_scenario_on_a_machine_overrides_its_parameters(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[scenario]\nmachine = 'paper-4throw'\nfilms = 'rigid'\nload_step = 'half'\n"
                 "[components.crank.parameters]\nclearance_2 = 1e-4\n")
    s = System.from_toml(f)
    assert "bearing1" not in s.components and s.components["crank"].parameters["journal_support"] == "rigid"
    assert s.components["crank"].parameters["clearance_2"] == 1e-4
    assert s.components["gas"].parameters["unload_from_he_3"] == -ms.ALWAYS
    assert "unload_from_ce_3" not in s.components["gas"].parameters
    assert s.machine.name == "paper-4throw"


@pytest.mark.parametrize("body,words", [
    ("machine = 'nowhere'", "cannot read machine file"),
    ("machine = 'paper-4throw'\nfilms = 'oily'", "films = 'oily'"),
    ("machine = 'paper-4throw'\nload_step = 'quarter'", "no load step 'quarter'"),
    ("films = 'rigid'", "needs [scenario] machine"),
])
def test_bad_machine_reference_in_a_scenario(tmp_path, body, words):
    f = tmp_path / "s.toml"
    f.write_text("[scenario]\n" + body + "\n")
    with pytest.raises(ScenarioError, match=re.escape(words)) as exc:
        System.from_toml(f)
    assert str(exc.value).startswith(f"{f}:")


def test_machine_option_gives_the_default_experiment_on_that_machine():
    s = load_system(None, "two-throw-bo")
    d = load_system(None)
    assert s.experiment == d.experiment and s.name == "two-throw-bo"
    assert s.components["crank"].parameters["T_initial"] == pytest.approx(mean_load_torque(load_machine("two-throw-bo")))


def test_cli_machine_check_and_bad_file(tmp_path):
    ok = subprocess.run([sys.executable, "-m", "cosimshaft.cli", "machine", "check", "six-throw"],
                        capture_output=True, text=True)
    assert ok.returncode == 0 and "throws 6" in ok.stdout and "runs in time: yes" in ok.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text(_edit(PAPER, 'conrod_length = "210 mm"', 'conrod_length = "10 mm"'))
    r = subprocess.run([sys.executable, "-m", "cosimshaft.cli", "machine", "check", str(bad)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert f"{bad}:{_line_of(bad.read_text(), 'conrod_length')}: crankshaft.conrod_length:" in r.stderr
