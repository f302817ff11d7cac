"""Scenario files: parsing, and one clear line naming file, line and key on bad input."""
import textwrap

import pytest

from cosimshaft.cli import DATA
from cosimshaft.cosim.system import ScenarioError, System

GOOD = textwrap.dedent("""\
    [scenario]
    name = "t"

    [experiment]
    stop_time = 0.01
    step_size = 1e-4
    algorithm = "gauss-seidel"

    [components.motor]
    fmu = "MotorDrive"
    [components.motor.parameters]
    mode = "prescribed"

    [components.crank]
    fmu = "CrankTrain"

    [[connections]]
    from = "motor.phi"
    to = "crank.phi_motor"
    """)


def write(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def test_embedded_scenarios_load():
    for name in ("default", "rigid"):
        s = System.from_toml(DATA / f"{name}.toml")
        assert s.name == name
        assert s.experiment.step_size == 1e-4
        assert {"motor", "gas", "crank"} <= set(s.components)
    d = System.from_toml(DATA / "default.toml")
    assert sum(c.fmu == "OilFilmBearing" for c in d.components.values()) == 4
    assert len(d.connections) == 3 + 12 + 4 + 60      # motor, gas (+ slopes), bearings


def test_good_file_round_trips_to_dict(tmp_path):
    s = System.from_toml(write(tmp_path, GOOD))
    assert s.experiment.algorithm == "gauss-seidel"
    assert s.components["motor"].parameters == {"mode": "prescribed"}
    again = System.from_dict(s.to_dict())
    assert again.to_dict() == s.to_dict()


@pytest.mark.parametrize("old,new,line,words", [
    ('stop_time = 0.01', 'stoptime = 0.01', 5, ["stoptime", "allowed", "stop_time"]),
    ('algorithm = "gauss-seidel"', 'algorithm = "euler"', 7, ["algorithm", "jacobi", "gauss-seidel"]),
    ('step_size = 1e-4', 'step_size = -1e-4', 6, ["step_size", "> 0"]),
    ('step_size = 1e-4', 'step_size = "fast"', 6, ["step_size", "float"]),
    ('fmu = "CrankTrain"', 'fmx = "CrankTrain"', 15, ["fmx", "allowed", "fmu"]),
    ('to = "crank.phi_motor"', 'to = "crankk.phi_motor"', 19, ["crankk", "unknown component"]),
])
def test_bad_key_or_value_names_file_line_and_allowed(tmp_path, old, new, line, words):
    p = write(tmp_path, GOOD.replace(old, new))
    with pytest.raises(ScenarioError) as exc:
        System.from_toml(p)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(f"{p}:{line}:"), msg
    for w in words:
        assert w in msg, msg


def test_toml_syntax_error_names_file(tmp_path):
    p = write(tmp_path, GOOD + "\n[[connections]\n")
    with pytest.raises(ScenarioError, match=str(p)):
        System.from_toml(p)


def test_python_api_builds_the_same_system():
    s = System(name="api")
    s.add("motor", "MotorDrive", mode="prescribed")
    s.add("crank", "CrankTrain")
    s.connect("motor.phi", "crank.phi_motor")
    with pytest.raises(ScenarioError, match="connected twice"):
        s.connect("motor.omega", "crank.phi_motor")
    with pytest.raises(ScenarioError, match="unknown component 'nope'"):
        s.connect("nope.x", "crank.omega_motor")
