"""The small frictions of issue 17: ``--version``, plain help texts, lengths with units
for ``bearing``, a Campbell table and verdict that say what they check, the ecos host's
output file announced, the SPDX license and one Python version statement."""
import json
import re
import sys
from pathlib import Path

import pytest

import cosimshaft
from cosimshaft.cli import main
from cosimshaft.commands import length, plain_help

ROOT = Path(__file__).resolve().parents[1]
if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

MARKUP = re.compile(r"``|:[a-z]+:`|(?<![\w*])\*[A-Za-z][^*]*\*(?![\w*])")


def _help(capsys, *argv) -> str:
    with pytest.raises(SystemExit) as e:
        main([*argv, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


# ---- --version ---------------------------------------------------------------------------
def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"cosimshaft {cosimshaft.__version__}"


# ---- help without Sphinx markup ------------------------------------------------------------
@pytest.mark.parametrize("command, says", [("campbell", "cosimshaft.physics.modal"),
                                           ("validate", "crank.T_motor_end")])
def test_help_texts_are_plain(capsys, command, says):
    text = _help(capsys, command)
    assert not MARKUP.search(text), MARKUP.search(text).group(0)
    assert says in " ".join(text.split())


def test_plain_help_drops_the_markup():
    assert plain_help("see :func:`~cosimshaft.cosim.scenarios.load_system` and :mod:`cosimshaft.physics.modal`; "
                      "``--case`` picks the *synthetic* **record**, :class:`Result <x.Result>`; 2*3*4") == (
        "see load_system and cosimshaft.physics.modal; --case picks the synthetic record, Result; 2*3*4")


# ---- lengths with units --------------------------------------------------------------------
@pytest.mark.parametrize("text, metres", [("0.1mm", 1e-4), ("100um", 1e-4), ("100µm", 1e-4), ("48.2mm", 0.0482),
                                          ("48.2 mm", 0.0482), ("0.0482", 0.0482), ("0.0482m", 0.0482),
                                          ("1e-4", 1e-4), ("8.9cm", 0.089)])
def test_a_length_takes_an_optional_unit(text, metres):
    assert length(text) == metres                  # exactly: the double nearest the decimal value


@pytest.mark.parametrize("text", ["0.1 ft", "mm", "", "1,5mm"])
def test_a_length_with_an_unknown_unit_is_refused(text):
    import argparse
    with pytest.raises(argparse.ArgumentTypeError, match="mm"):
        length(text)


def test_bearing_lengths_in_mm_and_um_give_the_same_point(capsys):
    base = ["bearing", "coefficients", "--mu", "0.018", "--rpm", "1486", "--eps", "0.6", "--json"]
    assert main(base + ["--L", "0.0482", "--D", "0.089", "--c", "1e-4"]) == 0
    in_m = json.loads(capsys.readouterr().out)
    assert main(base + ["--L", "48.2mm", "--D", "89mm", "--c", "100um"]) == 0
    assert json.loads(capsys.readouterr().out) == in_m
    text = " ".join(_help(capsys, "bearing", "coefficients").split())
    assert "radial clearance [m; or with a unit: 0.1mm, 100um]" in text
    with pytest.raises(SystemExit) as e:
        main(base + ["--L", "48.2in", "--D", "89mm", "--c", "0.1mm"])
    assert e.value.code == 2
    assert "'48.2in': expected a length" in capsys.readouterr().err


# ---- the Campbell table and the API 618 verdict --------------------------------------------
def test_campbell_text_says_what_the_band_and_the_verdict_are():
    from cosimshaft.analysis import campbell as cp
    # 161.54 Hz torsion at 1486 rpm: 7× crossing at 1384.6 rpm is in the ±10 % band, yet the
    # mode is 6.8 % from 7× (> 5 %): in band and PASS at once
    rep = cp.report([(161.54, "torsion"), (236.02, "bending")], 1486.0, 0.10, 10)
    text = cp.format_text(rep)
    assert "N within ±10 % of 1486 rpm" in text and " in band\n" not in text
    row = next(ln for ln in text.splitlines() if re.match(r"\s+1\s+161\.54\s+torsion\s+7\s", ln))
    assert row.rstrip().endswith("YES")
    verdict = next(ln for ln in text.splitlines() if "verdict:" in ln)
    assert verdict.strip().startswith("verdict: PASS: no order 1×…10× of 1486 rpm lies within its "
                                      "separation margin of a torsional mode (10 % for 1×, 5 % for the others)")
    assert "a crossing in the band can still pass" in text
    fail = cp.format_text(cp.report([(144.36, "torsion")], 1486.0, 0.10, 10))
    assert "verdict: FAIL: 1 torsional mode(s) within the separation margin of an order" in fail


# ---- the ecos host announces its output file -----------------------------------------------
def test_the_ecos_cli_host_names_the_csv_it_wrote(fmu_dir, tmp_path):
    try:
        import ecospy
        from cosimshaft.cosim.hosts import run_ecos_cli
    except (ImportError, OSError) as exc:
        pytest.skip(f"ecospy unavailable: {exc}")
    if not (Path(ecospy.__file__).parent / "binaries" / "ecos").exists():
        pytest.skip("this ecospy wheel ships no ecos executable")
    from cosimshaft.cosim.ssp import write_ssp
    from cosimshaft.cosim.system import System

    s = System(name="motor_alone")
    s.experiment.stop_time, s.experiment.step_size = 0.002, 1e-4
    s.add("u", "MotorDrive", mode="induction")
    ssp = write_ssp(s, tmp_path / "motor_alone.ssp", fmu_dir)
    got = run_ecos_cli(ssp, 1e-4, 0.002, ["u.omega"], tmp_path / "ecos", env={})
    assert got.stats["csv"] == str(tmp_path / "ecos" / "motor_alone.csv")
    assert Path(got.stats["csv"]).is_file() and got.stats["workdir"] == str(tmp_path / "ecos")


# ---- packaging: SPDX license, one Python version -------------------------------------------
def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_the_license_is_an_spdx_string_with_its_file():
    proj = _pyproject()
    assert proj["project"]["license"] == "MIT"
    assert proj["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License") and "Copyright (c) 2026 cosimshaft contributors" in text
    # SPDX license strings need setuptools >= 77 (PEP 639)
    req = next(r for r in proj["build-system"]["requires"] if r.startswith("setuptools"))
    m = re.fullmatch(r"setuptools>=(\d+)(?:\.\d+)*", req.replace(" ", ""))
    assert m and int(m.group(1)) >= 77, req


def test_pyproject_and_readme_state_the_same_python_version():
    proj = _pyproject()["project"]
    m = re.fullmatch(r">=\s*3\.(\d+)", proj["requires-python"])
    assert m, proj["requires-python"]
    minor = int(m.group(1))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    stated = re.findall(r"Python\s*(?:≥|>=)?\s*3\.(\d+)", readme)
    assert stated and all(int(v) == minor for v in stated), (proj["requires-python"], stated)
    # the tomllib fallback (system.py) is there exactly when the minimum lacks tomllib
    tomli = [d for d in proj["dependencies"] if d.startswith("tomli")]
    assert bool(tomli) == (minor < 11)
