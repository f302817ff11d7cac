"""Machine import and export: a station table (CSV) and an openTorsion TORS file of one
train import to the same machine; a machine written as a machine file reads back equal;
the lumped natural frequencies agree with openTorsion 0.3.2 on the same mass-elastic
table, and with the closed form of a 3-disk chain (openTorsion Editor's windmill example).
"""
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import opentorsion as ot
import pytest

from cosimshaft.machine import (MachineError, Motor, load_machine, parse_machine, shipped_machines,
                                torsional_chain)
from cosimshaft.machine.importers import TORS_DENSITY, TORS_SHEAR_MODULUS, from_csv, from_tors
from cosimshaft.machine.opentorsion_bridge import opentorsion_frequencies, to_opentorsion
from cosimshaft.machine.write import to_toml

DATA = Path(__file__).parent / "data" / "machines"
RATED = 1486 * math.pi / 30


def _tors(path):
    return from_tors(path, rated_speed=RATED)


def _opentorsion_reads(path) -> np.ndarray:
    """openTorsion's own TORS reader: the frequencies [Hz] of its assembly."""
    return opentorsion_frequencies(ot.Assembly.from_tors(json.loads(Path(path).read_text())))


# ---- import -------------------------------------------------------------------------------
def test_csv_and_tors_of_one_train_import_to_the_same_machine():
    a = from_csv(DATA / "compressor-train.csv", rated_speed="1486 rpm")
    b = _tors(DATA / "compressor-train.tors.json")
    assert a.stations == b.stations and a.shafts == b.shafts
    assert a == b                                       # name from the file, speed, defaults
    assert [s.name for s in a.stations][:3] == ["Motor.Rotor", "Motor.Hub", "Compressor.Hub"]
    assert a.crankshaft is None and not a.bearings and not a.cylinders
    assert a.shafts[1].stiffness == 975e3               # [kN*m/rad] in the header, exactly
    assert a.stations[3].damping == 0.12


def test_tors_import_has_openTorsions_frequencies():
    """openTorsion's own parser of the same file: the same modes."""
    path = DATA / "compressor-train.tors.json"
    f = torsional_chain(_tors(path)).natural_frequencies()
    np.testing.assert_allclose(f, _opentorsion_reads(path), rtol=1e-9)


def test_tors_continuous_shaft_is_lumped_half_to_each_end(tmp_path):
    L, D, d, rho = 400.0, 80.0, 40.0, 7850.0                # mm, mm, mm, kg/m^3
    doc = {"components": [{"name": "Line", "elements": [
        {"name": "A", "type": "Disk", "inertia": 2.0, "damping": 0.5},
        {"name": "S", "type": "ShaftContinuous", "length": L, "outerDiameter": D, "innerDiameter": d,
         "density": rho, "damping": 3.0},
        {"name": "B", "type": "Disk", "inertia": 1.0, "damping": 0}]}], "structure": []}
    path = tmp_path / "line.json"
    path.write_text(json.dumps(doc))
    m = _tors(path)
    ref = ot.Shaft(0, 1, L=L, odl=D, idl=d, G=TORS_SHEAR_MODULUS, rho=rho)
    assert m.shafts[0].stiffness == pytest.approx(ref.k, rel=1e-12)
    assert m.shafts[0].damping == 3.0
    half = 3 * ref.mass                                   # openTorsion's mass = rho J L / 6
    assert [s.inertia for s in m.stations] == pytest.approx([2.0 + half, 1.0 + half], rel=1e-12)
    assert [s.name for s in m.stations] == ["Line.A", "Line.B"]
    assert TORS_DENSITY == 8000.0


# ---- write --------------------------------------------------------------------------------
def _every_value_set():
    """The shipped machine with every optional value given and no damping at its default."""
    m = load_machine("paper-4throw")
    return replace(
        m, description='non-default: "quoted", µ, back\\slash', min_speed=0.9 * m.rated_speed,
        max_speed=1.05 * m.rated_speed,
        motor=Motor("induction-dq", 3.1e5, 155.1, 4, 50.0, 2.4, 0.961, 6600.0),
        stations=tuple(replace(s, damping=0.1 + 0.013 * i) for i, s in enumerate(m.stations)),
        shafts=tuple(replace(s, damping=1.0 / 3.0 + i) for i, s in enumerate(m.shafts)),
        crankshaft=replace(m.crankshaft, throws=tuple(replace(t, pin_clearance=1e-4, contact_model="hybrid",
                                                              restitution=0.7) for t in m.crankshaft.throws)),
        gas=replace(m.gas, table_file="p_theta.csv"))


@pytest.mark.parametrize("machine", [*shipped_machines(), "every-value-set", "imported"])
def test_machine_file_round_trip_keeps_every_value(machine):
    m = {"every-value-set": _every_value_set,
         "imported": lambda: _tors(DATA / "compressor-train.tors.json")}.get(machine, lambda: load_machine(machine))()
    back = parse_machine(to_toml(m), "written.toml")
    assert back == m
    assert back.content_hash() == m.content_hash()


def test_written_file_has_stiffness_not_geometry():
    text = to_toml(parse_machine(
        'schema_version = 1\n[machine]\nname = "g"\nrated_speed = 100.0\n'
        '[[station]]\nname = "a"\ninertia = 1.0\n[[station]]\nname = "b"\ninertia = 2.0\n'
        '[[shaft]]\nfrom = "a"\nto = "b"\nlength = "0.5 m"\nouter_diameter = "100 mm"\n'))
    shaft = text[text.index("[[shaft]]"):]
    assert "stiffness = " in shaft and "length" not in shaft and "diameter" not in shaft


# ---- openTorsion --------------------------------------------------------------------------
@pytest.mark.parametrize("name", shipped_machines())
def test_shipped_machine_frequencies_equal_openTorsions(name):
    chain = torsional_chain(load_machine(name))
    ours = chain.natural_frequencies(rotor_held=False)
    theirs = opentorsion_frequencies(to_opentorsion(chain))
    assert len(ours) == len(chain.names) - 1
    np.testing.assert_allclose(ours, theirs, rtol=1e-3)


def test_windmill_three_disks_closed_form():
    """openTorsion Editor's windmill example (3 disks, 2 shafts, free-free): ω² are the roots
    of J1 J2 J3 ω⁴ − [k1 J3 (J1 + J2) + k2 J1 (J2 + J3)] ω² + k1 k2 (J1 + J2 + J3) = 0."""
    path = DATA / "windmill.tors.json"
    m = _tors(path)
    (J1, J2, J3), (k1, k2) = [s.inertia for s in m.stations], [s.stiffness for s in m.shafts]
    w2 = np.roots([J1 * J2 * J3, -(k1 * J3 * (J1 + J2) + k2 * J1 * (J2 + J3)), k1 * k2 * (J1 + J2 + J3)])
    closed = np.sort(np.sqrt(w2.real)) / (2 * np.pi)
    ours = torsional_chain(m).natural_frequencies()
    np.testing.assert_allclose(ours, closed, rtol=1e-9)
    np.testing.assert_allclose(_opentorsion_reads(path), closed, rtol=1e-6)
    assert ours == pytest.approx([9.773, 206.07], rel=1e-4)


# ---- bad input ----------------------------------------------------------------------------
HEAD = "station,inertia,stiffness_to_next,damping_to_next,damping\n"
BAD_CSV = [
    (HEAD + "a,1.0,1e6,,\nb,x,,,\n", 3, "inertia: 'x' is not a number"),
    (HEAD + "a,-1.0,1e6,,\nb,1.0,,,\n", 2, "inertia: must be a number > 0"),
    (HEAD + "a,1.0,,,\nb,1.0,,,\n", 2, "stiffness_to_next: must be a number > 0"),
    (HEAD + "a,1.0,1e6,,\nb,1.0,1e6,,\n", 3, "the last station has no next station"),
    (HEAD + "a,1.0,1e6,,\na,1.0,,,\n", 3, "'a' is defined twice"),
    (HEAD + "a,1.0,1e6,,\nb,1.0,,\n", 3, "4 cells, the header has 5"),
    (HEAD + "a,1.0,1e6,-5,\nb,1.0,,,\n", 2, "damping_to_next: must be >= 0"),
    ("# a comment\nstation,inertia [kg*m],stiffness_to_next\na,1.0,\n", 2, "not a moment of inertia"),
    ("station,inertia,stifness_to_next\na,1.0,\n", 1, "did you mean 'stiffness_to_next'?"),
    ("station,inertia,stiffness_to_next,throw\na,1.0,,1\n", 1, "throw: a station table imports as a "
                                                               "torsional-only machine"),
    ("station,stiffness_to_next\na,\n", 1, "missing column 'inertia'"),
]


@pytest.mark.parametrize("text, line, problem", BAD_CSV)
def test_bad_csv_names_file_line_column(tmp_path, text, line, problem):
    path = tmp_path / "table.csv"
    path.write_text(text)
    with pytest.raises(MachineError) as exc:
        from_csv(path, rated_speed=RATED)
    msg = str(exc.value)
    assert msg.startswith(f"{path}:{line}: ") and problem in msg and "\n" not in msg


def _tors_text(elements='{"name": "E", "type": "Disk", "inertia": 1.0, "damping": 0}',
               structure='["A.E", "B.D"]'):
    return ('{\n"components": [\n'
            '  {"name": "A", "elements": [\n'
            '    {"name": "D", "type": "Disk", "inertia": 1.0, "damping": 0},\n'
            '    {"name": "S", "type": "ShaftDiscrete", "stiffness": 1e6, "damping": 0},\n'
            f'    {elements}\n'
            '  ]},\n'
            '  {"name": "B", "elements": [{"name": "D", "type": "Disk", "inertia": 2.0, "damping": 0}]}\n'
            '],\n'
            f'"structure": [\n  {structure}\n]\n}}\n')


BAD_TORS = [
    (_tors_text('{"name": "G", "type": "GearElement", "inertia": 1.0, "diameter": 100}'), 6,
     "A.G: a gear: a geared train has several shaft lines"),
    (_tors_text(structure='["A.S", "B.D"]'), 11, "a branch (a machine is one series chain"),
    (_tors_text('{"name": "D2", "type": "Disk", "inertia": 1.0, "damping": 0}, '
                '{"name": "S2", "type": "ShaftDiscrete", "stiffness": 1e6, "damping": 0}',
                '["A.S2", "B.D"], ["A.S2", "B.D"]'), 11, "already has a connection on that side"),
    (_tors_text('{"name": "T", "type": "ShaftDiscrete", "stiffness": -3, "damping": 0}', '["A.T", "B.D"]'), 6,
     "A.T.stiffness: must be a number > 0, got -3"),
    (_tors_text('{"name": "T", "type": "ShaftDiscrete", "stiffness": 1e6, "damping": 0}',
                '["A.T", "B.D"]'), 6, "node 1 between A.S and A.T: no inertia"),
    (_tors_text('{"name": "X", "type": "Spring", "inertia": 1.0}', '["A.X", "B.D"]'), 6,
     "'Spring' is not one of Disk"),
    (_tors_text(structure='["A.E", "C.D"]'), 11, "'C.D': no such component.element"),
    (_tors_text(structure='["A.E", "B.D"],'), 12, "not valid JSON"),
    (_tors_text(structure='["A.E", "B.X"]'), 11, "'B.X': no such component.element"),
    (_tors_text('{"name": "D", "type": "Disk", "inertia": 1.0, "damping": 0}', '["A.D", "B.D"]'), 6,
     "A.D: element defined twice"),
]


@pytest.mark.parametrize("text, line, problem", BAD_TORS)
def test_bad_tors_names_file_line_element(tmp_path, text, line, problem):
    path = tmp_path / "train.json"
    path.write_text(text)
    with pytest.raises(MachineError) as exc:
        _tors(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}:{line}: ") and problem in msg and "\n" not in msg


def test_tors_second_group_is_refused(tmp_path):
    path = tmp_path / "two.json"
    path.write_text(_tors_text(structure=""))
    with pytest.raises(MachineError, match=r"two\.json:8: B: not on one shaft line with A"):
        _tors(path)


def test_rated_speed_is_required_and_checked():
    with pytest.raises(TypeError, match="rated_speed"):
        from_csv(DATA / "compressor-train.csv")
    with pytest.raises(MachineError, match=r"compressor-train\.csv: rated_speed: .*not a rotational speed"):
        from_csv(DATA / "compressor-train.csv", rated_speed="3 m")
    with pytest.raises(MachineError, match="rated_speed: must be > 0"):
        from_tors(DATA / "windmill.tors.json", rated_speed=0.0)
