"""The TorqueReplay FMU carries only the cosimshaft modules its slave imports, as a
package of its own name, so it runs beside an installed (or a broken) cosimshaft.

Reference: the archive's listing; the record's samples interpolated linearly by
``numpy.interp`` (independent of the replay code); the import statements as written.
"""
import ast
import json
import os
import re
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosimshaft.fmubuild.pyfmu import PACKAGE_DIR, bundle_modules, rewrite_imports

SCRIPT = Path(__file__).resolve().parents[1] / "fmus" / "torque_replay" / "torque_replay_fmu.py"
BUNDLE = re.compile(r"cosimshaft_fmu_torque_replay_[0-9a-f]{8}$")
# what the slave needs: the CosimSlave base (with its unit table), the record, their packages
EXPECTED_MODULES = ["__init__.py", "fmubuild/__init__.py", "fmubuild/slave.py", "fmubuild/units.py",
                    "physics/__init__.py", "physics/torque_record.py"]


def _resources(fmu: Path) -> list[str]:
    with zipfile.ZipFile(fmu) as z:
        return [n[len("resources/"):] for n in z.namelist() if n.startswith("resources/") and not n.endswith("/")]


def _bundle(fmu: Path) -> tuple[str, dict[str, str]]:
    """(package name, {path inside the package: source}) of the FMU's bundle."""
    tops = {n.split("/")[0] for n in _resources(fmu) if "/" in n} - {"pythonfmu"}
    assert len(tops) == 1, tops
    name = tops.pop()
    with zipfile.ZipFile(fmu) as z:
        files = {n.split("/", 2)[2]: z.read(n).decode() for n in z.namelist()
                 if n.startswith(f"resources/{name}/") and not n.endswith("/")}
    return name, files


def _imported_tops(source: str) -> set[str]:
    """Top-level names of the absolute imports of ``source``."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level:
            found.add(node.module.split(".")[0])
    return found


# ---- (a) what the archive holds ---------------------------------------------------------
def test_resources_hold_the_slave_pythonfmu_and_the_bundle_only(fmu_dir):
    fmu = fmu_dir / "TorqueReplay.fmu"
    name, files = _bundle(fmu)
    assert BUNDLE.match(name), name
    top = sorted(n for n in _resources(fmu) if "/" not in n)
    assert top == ["slavemodule.txt", "torque_replay_fmu.py"]        # the one top-level .py
    folders = {n.split("/")[0] for n in _resources(fmu) if "/" in n}
    assert folders == {"pythonfmu", name}                  # no cosimshaft/, nothing else
    assert sorted(files) == EXPECTED_MODULES
    assert sorted(str(p.relative_to(PACKAGE_DIR))
                  for p in bundle_modules(SCRIPT).values()) == EXPECTED_MODULES


def test_bundle_and_slave_import_the_bundle_never_cosimshaft(fmu_dir):
    fmu = fmu_dir / "TorqueReplay.fmu"
    name, files = _bundle(fmu)
    with zipfile.ZipFile(fmu) as z:
        script = z.read("resources/torque_replay_fmu.py").decode()
    assert _imported_tops(script) & {"cosimshaft", name} == {name}
    for path, source in files.items():
        tops = _imported_tops(source)
        assert "cosimshaft" not in tops and "casadi" not in tops, (path, tops)


# ---- (b) beside a cosimshaft that must not be used --------------------------------------
CHILD = textwrap.dedent('''
    import json, os, sys
    sys.path.insert(0, sys.argv[1])        # the fake cosimshaft, first on sys.path
    from fmpy import simulate_fmu
    r = simulate_fmu(sys.argv[2], stop_time=3e-3, step_size=1e-4, start_values={"file": sys.argv[3]})
    loaded = sorted(n for n in sys.modules if n.split(".")[0] == "cosimshaft")
    print(json.dumps({"time": r["time"].tolist(), "T_meas": r["T_meas"].tolist(),
                      "omega_meas": r["omega_meas"].tolist(), "cosimshaft_loaded": loaded}), flush=True)
    os._exit(0)     # pythonfmu 0.7.0's exit teardown may corrupt the heap (README)
''')
FAKES = {"raising": 'raise ImportError("fake cosimshaft: an FMU imported the host\'s cosimshaft")\n',
         "empty": ""}
RECORD = {"time": [0.0, 1e-3, 2e-3, 3e-3], "T_meas": [1000.0, 1500.0, 1200.0, 1300.0],
          "omega_meas": [100.0, 110.0, 105.0, 108.0]}


@pytest.mark.parametrize("fake", sorted(FAKES))
def test_replay_runs_beside_a_fake_cosimshaft(fmu_dir, tmp_path, fake):
    (tmp_path / "fake" / "cosimshaft").mkdir(parents=True)
    (tmp_path / "fake" / "cosimshaft" / "__init__.py").write_text(FAKES[fake])
    record = tmp_path / "rec.csv"
    rows = zip(*RECORD.values())
    record.write_text("time [s], T_meas [N.m], omega_meas [rad/s]\n"
                      + "".join(",".join(map(repr, row)) + "\n" for row in rows))
    (tmp_path / "child.py").write_text(CHILD)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    p = subprocess.run([sys.executable, str(tmp_path / "child.py"), str(tmp_path / "fake"),
                        str(fmu_dir / "TorqueReplay.fmu"), str(record)],
                       capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120)
    assert p.returncode == 0 and p.stdout.strip(), p.stderr[-2000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert got["cosimshaft_loaded"] == []
    t = np.array(got["time"])
    assert len(t) == 31 and t[-1] == pytest.approx(3e-3)
    for column in ("T_meas", "omega_meas"):
        np.testing.assert_allclose(got[column], np.interp(t, RECORD["time"], RECORD[column]),
                                   rtol=1e-12, atol=1e-9, err_msg=column)


RELOAD = textwrap.dedent('''
    import json, os, sys
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.fmi2 import FMU2Slave
    fmu, record, unzipdir = sys.argv[1:4]
    simulate_fmu(fmu, stop_time=1e-3, step_size=1e-4, start_values={"file": record})
    md = read_model_description(fmu)
    unzipped = extract(fmu, unzipdir=unzipdir)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="again")
    s.instantiate()
    top = [m for n, m in sys.modules.items() if n.startswith("cosimshaft_fmu_torque_replay_") and "." not in n]
    print(json.dumps({"unzipped": str(unzipped), "bundle": [m.__file__ for m in top]}), flush=True)
    os._exit(0)     # pythonfmu 0.7.0's exit teardown may corrupt the heap (README)
''')


def test_a_reloaded_fmu_imports_its_bundle_from_its_own_folder(fmu_dir, tmp_path):
    """simulate_fmu frees the FMU and deletes its folder; the bundle imported from there
    stays in sys.modules. The next load of the same FMU forgets it (the slave script's
    preamble) and imports the copy in its own resources/."""
    record = tmp_path / "rec.csv"
    record.write_text("time,T_meas\n0,1000\n0.01,1100\n")
    (tmp_path / "reload.py").write_text(RELOAD)
    p = subprocess.run([sys.executable, str(tmp_path / "reload.py"), str(fmu_dir / "TorqueReplay.fmu"),
                        str(record), str(tmp_path / "unzipped")],
                       capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert p.returncode == 0 and p.stdout.strip(), p.stderr[-2000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert len(got["bundle"]) == 1
    assert Path(got["bundle"][0]).is_relative_to(Path(got["unzipped"]) / "resources"), got


# ---- finding and rewriting the imports ----------------------------------------------------
def test_rewrite_touches_import_statements_only():
    source = textwrap.dedent('''\
        """Docstring naming cosimshaft.physics."""
        import os, cosimshaft.physics.motor
        import cosimshaft.fmubuild.slave as sl  # cosimshaft in a comment
        from cosimshaft import physics
        from cosimshaft.physics.torque_record import (TorqueRecord,
                                                      RecordRangeError)
        from . import cosimshaft
        from .units import UNITS
        import numpy as cosimshaft_np


        def lazy():
            import cosimshaft.physics.gas_force
            return cosimshaft.physics.gas_force, "cosimshaft.x"
    ''')
    expected = textwrap.dedent('''\
        """Docstring naming cosimshaft.physics."""
        import os, B.physics.motor; import B as cosimshaft
        import B.fmubuild.slave as sl  # cosimshaft in a comment
        from B import physics
        from B.physics.torque_record import (TorqueRecord,
                                                      RecordRangeError)
        from . import cosimshaft
        from .units import UNITS
        import numpy as cosimshaft_np


        def lazy():
            import B.physics.gas_force; import B as cosimshaft
            return cosimshaft.physics.gas_force, "cosimshaft.x"
    ''')
    assert rewrite_imports(source, "B") == expected


def test_bundle_follows_absolute_relative_and_lazy_imports(tmp_path):
    script = tmp_path / "probe_fmu.py"
    script.write_text("import cosimshaft.fmubuild.slave as s\n"
                      "def f():\n    from cosimshaft.physics import torque_record\n")
    names = sorted(bundle_modules(script))
    # slave.py's relative "from .units import UNITS" brings units; the packages come along
    assert names == ["cosimshaft", "cosimshaft.fmubuild", "cosimshaft.fmubuild.slave",
                     "cosimshaft.fmubuild.units", "cosimshaft.physics", "cosimshaft.physics.torque_record"]
    script.write_text("from cosimshaft.physics.no_such_module import X\n")
    with pytest.raises(ModuleNotFoundError, match="no_such_module"):
        bundle_modules(script)
