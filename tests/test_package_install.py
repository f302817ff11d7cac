"""The package installs like one: a wheel built from the checkout, installed into a
temporary virtual environment (its dependencies taken from the test environment through a
``.pth`` line; the checkout is not on its path), builds all five FMUs from the FMU
definitions it ships (``fmus/``, installed as ``cosimshaft.fmu_definitions``); and a
build that finds no definitions fails instead of reporting success."""
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FMUS = {"CrankTrain.fmu", "GasForce.fmu", "MotorDrive.fmu", "TorqueReplay.fmu", "OilFilmBearing.fmu"}


def _source_copy(dest: Path) -> Path:
    """The checkout without its build products (the wheel build writes into its tree)."""
    ignore = shutil.ignore_patterns(".git", ".venv", "build", "out", "*.egg-info", "__pycache__")
    return Path(shutil.copytree(ROOT, dest, ignore=ignore))


def _venv_with_wheel(tmp_path: Path) -> Path:
    src = _source_copy(tmp_path / "src")
    wheels = tmp_path / "wheels"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), str(src)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    wheel = next(wheels.glob("cosimshaft-*.whl"))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)    # its own pip (ensurepip)
    py = venv / "bin" / "python"
    purelib = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                  capture_output=True, text=True, check=True).stdout.strip())
    # the test environment's packages (numpy, casadi, pythonfmu, …) behind the venv's own;
    # a plain path line, so the editable install's finder there is not run
    (purelib / "test_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    # the venv's own pip: pip of this environment with --prefix would uninstall the
    # editable cosimshaft here first
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    return venv


@pytest.mark.slow
def test_wheel_install_builds_every_fmu(tmp_path):
    venv = _venv_with_wheel(tmp_path)
    py, exe = venv / "bin" / "python", venv / "bin" / "cosimshaft"
    work = tmp_path / "work"
    work.mkdir()
    where = subprocess.run([str(py), "-c", "import cosimshaft; print(cosimshaft.__file__)"], cwd=work,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert Path(where).is_relative_to(venv), where               # the wheel's copy, not the checkout
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "COSIMSHAFT_CACHE": str(tmp_path / "cache")}
    for cache in ("tables", "cranktrain"):   # the bearing tables, the compiled stepper:
        if (ROOT / "build" / cache).exists():  # caches, not what this test is about
            shutil.copytree(ROOT / "build" / cache, tmp_path / "cache" / cache)
    r = subprocess.run([str(exe), "build", "--out", "fmus"], cwd=work, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    assert {p.name for p in (work / "fmus").iterdir()} == FMUS, r.stdout


def test_a_build_that_finds_no_definitions_fails(tmp_path, monkeypatch, capsys):
    from cosimshaft import cli
    from cosimshaft.commands import build

    empty = tmp_path / "no_definitions"
    empty.mkdir()
    monkeypatch.setattr(build, "FMU_SOURCES", empty)
    monkeypatch.setattr(build.build_all, "__defaults__", (empty, False))
    assert cli.main(["build", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"cosimshaft: error: no FMU definitions found in {empty}; nothing built"]
    assert not list((tmp_path / "out").iterdir())
