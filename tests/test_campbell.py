"""Campbell crossings and API 618 verdicts on hand-computed cases; the campbell command."""
import json

import pytest

from cosimshaft.analysis import campbell as cp
from cosimshaft.cli import main

# the paper's Table 4 (Hz, label as printed)
PAPER = {
    "CPC": "144.36:torsion,161.54:torsion,167.7:torsion,217.16:torsion,236.02:bending,236.12:bending,"
           "243.41:torsion,249.89:expansion,258.24:torsion,369.79:tension-compression",
    "SBC": "74.27:bending,105.31:bending-torsion,147.23:torsion,148.24:bending,188.62:bending,192.34:torsion,"
           "220.96:bending,221.05:bending,239.11:expansion,241.15:tension-compression",
    "MC": "73.25:bending,80.32:bending-torsion,142.34:torsion,149.08:bending,182.38:torsion,193.43:bending,"
          "220.96:bending,221.05:bending,239.11:expansion,241.02:tension-compression",
}


def test_crossing_arithmetic_hand_cases():
    rows = cp.resonance_table([(100.0, "torsion")], rpm=1500.0, band=0.10, orders=5)
    assert [(r["order"], r["rpm"], r["in_band"]) for r in rows] == [
        (1, 6000.0, False), (2, 3000.0, False), (3, 2000.0, False), (4, 1500.0, True), (5, 1200.0, False)]
    # band edges are inside: 60·f/n = 1.1·N0 and 0.9·N0 exactly
    edge = cp.resonance_table([(27.5, "torsion"), (22.5, "torsion")], rpm=1500.0, band=0.10, orders=1)
    assert [r["in_band"] for r in edge] == [True, True]
    out = cp.resonance_table([(27.6, "torsion")], rpm=1500.0, band=0.10, orders=1)
    assert out[0]["in_band"] is False


def test_paper_table4_resonance_points():
    """MC: the paper lists the 4 in-band speeds 1367.8, 1423.4, 1563.3, 1606.4 rpm; SBC: 3
    points. (CPC: the paper says 8; the same arithmetic on its Table 4 gives 9.)"""
    def points(case):
        modes = cp.parse_frequencies(PAPER[case])
        return sorted(round(r["rpm"], 1) for r in cp.resonance_table(modes, 1486.0, 0.10, 10)
                      if r["in_band"] and cp.is_torsional(r["label"]))
    assert points("MC") == [1367.8, 1423.4, 1563.3, 1606.4]
    assert len(points("SBC")) == 3
    assert len(points("CPC")) == 9


def test_api618_hand_cases():
    f0 = 1500.0 / 60.0
    cases = [(1.09 * f0, False, 1), (1.12 * f0, True, 1), (2.08 * f0, False, 2), (2.12 * f0, True, 2),
             (6 * 0.951 * f0, False, 6), (6 * 0.949 * f0, True, 6), (12.0 * f0, True, 10)]
    res = cp.api618([(f, "torsion") for f, _, _ in cases], rpm=1500.0, orders=10)
    for (f, ok, n), r in zip(cases, res):
        assert r["passed"] is ok, (f / f0, r)
        assert r["order"] == n, (f / f0, r)
    # bending modes are not judged; bending-torsion modes are
    assert cp.api618([(50.0, "bending"), (50.0, "bending-torsion")], 1500.0)[0]["mode"] == 2


def test_parse_frequencies_errors():
    assert cp.parse_frequencies("10:bending, 20") == [(10.0, "bending"), (20.0, "torsion")]
    for bad, word in (("abc:x", "not a number"), ("-5:torsion", "> 0"), ("", "no frequency")):
        with pytest.raises(cp.CampbellInputError, match=word):
            cp.parse_frequencies(bad)


def test_cli_frequencies_json(tmp_path, capsys):
    rc = main(["campbell", "--frequencies", PAPER["MC"], "--rpm", "1486", "--json", "--out", str(tmp_path)])
    assert rc == 0
    rep = json.loads(capsys.readouterr().out)
    assert set(rep) >= {"modes", "resonances"}
    assert rep["modes"][1] == {"f_hz": 80.32, "label": "bending-torsion"}
    assert set(rep["resonances"][0]) == {"mode", "f_hz", "label", "order", "rpm", "in_band"}
    assert len(rep["resonances"]) == 100
    assert (tmp_path / "campbell.png").stat().st_size > 10_000


def test_cli_default_scenario_text(tmp_path, capsys):
    rc = main(["campbell", "--rpm", "1486", "--band", "0.10", "--orders", "10", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0
    # the default scenario is the paper's mixed-clearance case (film + pin clearance)
    assert "case MC" in out and "API 618" in out and "resonance points" in out
    assert "torsion" in out and (tmp_path / "campbell.png").exists()


def test_cli_bad_input(tmp_path, capsys):
    assert main(["campbell", "default", "--frequencies", "10:x", "--out", str(tmp_path)]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["campbell", "--frequencies", "10:x", "--band", "1.5", "--out", str(tmp_path)]) == 2
    assert "band" in capsys.readouterr().err
    assert main(["campbell", "--frequencies", "x:y", "--out", str(tmp_path)]) == 2
    assert "not a number" in capsys.readouterr().err
