"""Scenarios by name from any folder: ``System.from_toml("default")``, ``extends =
"default"`` in a user's file (the embedded scenario when no sibling file has that name),
and a master without an FMU folder that says where it looked and how to build."""
from pathlib import Path

import pytest

from cosimshaft.cosim.fmu_loading import DEFAULT_FMU_DIR
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.scenarios import load_system
from cosimshaft.cosim.system import DATA, ScenarioError, System, embedded_scenarios


def test_from_toml_takes_an_embedded_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = System.from_toml("default")
    assert s == load_system("default") == System.from_toml(DATA / "default.toml")
    assert Path(s.source) == DATA / "default.toml"
    assert System.from_toml("rigid.toml").name == "rigid"
    assert "default" in embedded_scenarios() and "rigid" in embedded_scenarios()


def test_a_file_of_that_name_wins_over_the_embedded_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "default.toml").write_text('[scenario]\nname = "mine"\n[components.m]\nfmu = "MotorDrive"\n')
    assert System.from_toml("default.toml").name == "mine"      # the file in the working folder
    assert System.from_toml("default").name == "default"        # no file "default": the embedded one


def test_an_unknown_name_lists_the_embedded_scenarios(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ScenarioError, match=r"nosuch: cannot read scenario file: .*embedded scenario: .*default"):
        System.from_toml("nosuch")


def test_a_user_file_extends_an_embedded_scenario_by_name(tmp_path):
    user = tmp_path / "elsewhere" / "mine.toml"
    user.parent.mkdir()
    user.write_text('[scenario]\nextends = "default"\nname = "mine"\n'
                    '[experiment]\nstop_time = 0.2\n'
                    '[components.gas.parameters]\nPd_1 = 2.8e6\n')
    s = System.from_toml(user)
    base = System.from_toml("default")
    assert s.name == "mine" and s.experiment.stop_time == 0.2
    assert list(s.components) == list(base.components)
    assert [(c.src, c.dst) for c in s.connections] == [(c.src, c.dst) for c in base.connections]
    assert s.components["gas"].parameters["Pd_1"] == 2.8e6
    assert s.components["crank"].parameters == base.components["crank"].parameters


def test_a_file_named_like_the_embedded_scenario_extends_it(tmp_path):
    # ./mc.toml with extends = "mc": the only sibling of that name is the file itself
    (tmp_path / "mc.toml").write_text('[scenario]\nextends = "mc"\n[experiment]\nstop_time = 0.3\n')
    s = System.from_toml(tmp_path / "mc.toml")
    mc = System.from_toml("mc")
    assert s.experiment.stop_time == 0.3
    assert {n: c.parameters for n, c in s.components.items()} == {n: c.parameters for n, c in mc.components.items()}


def test_a_sibling_file_wins_over_the_embedded_scenario(tmp_path):
    (tmp_path / "default.toml").write_text('[scenario]\nname = "sibling"\n[components.m]\nfmu = "MotorDrive"\n')
    (tmp_path / "mine.toml").write_text('[scenario]\nextends = "default"\n')
    assert list(System.from_toml(tmp_path / "mine.toml").components) == ["m"]


def test_extends_of_an_unknown_name_lists_the_embedded_ones(tmp_path):
    (tmp_path / "mine.toml").write_text('[scenario]\nextends = "nosuch"\n')
    with pytest.raises(ScenarioError, match=r"mine\.toml:2: extends = 'nosuch': no file .* and no embedded "
                                            r"scenario of that name \(embedded: .*default"):
        System.from_toml(tmp_path / "mine.toml")


def _rigid():
    s = System.from_toml("rigid")
    s.experiment.stop_time = 0.002
    s.experiment.record_interval = None
    return s


def test_a_master_without_fmu_folder_says_where_it_looked_and_how_to_build(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ScenarioError) as e:
        Master(_rigid(), progress=False).run()
    msg = str(e.value)
    assert "None" not in msg
    assert str(DEFAULT_FMU_DIR) in msg and str(tmp_path / "build" / "fmus") in msg
    assert "cosimshaft build" in msg and "make build" in msg
    assert "no FMU folder of its own" in msg
    # a system with its own folder (an SSP's) names it too
    s = _rigid()
    s.fmu_dir = tmp_path / "unpacked"
    with pytest.raises(ScenarioError, match="system's own FMU folder " + str(tmp_path / "unpacked")):
        Master(s, progress=False).run()
    # a folder given and empty: that folder
    with pytest.raises(ScenarioError, match=f"not found in {tmp_path / 'given'}"):
        Master(_rigid(), tmp_path / "given", progress=False).run()


def test_a_master_without_fmu_folder_finds_build_fmus_of_the_working_folder(fmu_dir, tmp_path, monkeypatch):
    (tmp_path / "build").mkdir()
    (tmp_path / "build" / "fmus").symlink_to(fmu_dir, target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    r = Master(_rigid(), progress=False).run()
    assert r.n > 1 and "crank.T_motor_end" in r
