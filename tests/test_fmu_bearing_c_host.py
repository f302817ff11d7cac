"""The OilFilmBearing FMU from a plain C host: no Python in the process.

tests/c/bearing_host.c dlopens the unzipped binary, instantiates, initialises with a
mode and method, runs a few communication steps and prints the outputs; it runs with an
empty environment. References: the numpy short-bearing force (nonlinear, short) and the
fmpy-driven FMU (linear, fd).
"""
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from cosimshaft.commands.build import build_definition
from cosimshaft.fmubuild.native import fmi_headers_dir
from cosimshaft.physics import bearing_short as bs

HOST_C = Path(__file__).with_name("c") / "bearing_host.c"
GEO = (0.0482, 0.089, 0.10e-3, 0.018)


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("chost")
    fmu = build_definition("oilfilm_bearing", d)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d / "unz")
    exe = d / "bearing_host"
    subprocess.run(["gcc", "-O2", "-std=c99", "-D_POSIX_C_SOURCE=199309L", f"-I{fmi_headers_dir()}",
                    str(HOST_C), "-o", str(exe), "-ldl"], check=True)
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    # the host hard-codes the value references; fail loudly if the layout moves
    assert [vr[k] for k in ("x", "y", "vx", "vy", "omega", "Fx", "rub", "mode", "method")] == \
        [6, 7, 8, 9, 10, 11, 24, 25, 26]
    so = d / "unz" / "binaries" / "linux64" / "OilFilmBearing.so"

    def run(mode, method, u, n=50):
        p = subprocess.run([str(exe), str(so), md.guid, mode, method, *map(repr, u), str(n)],
                           capture_output=True, text=True, env={}, timeout=60)
        out = {}
        for line in p.stdout.splitlines():
            k, _, v = line.partition(" ")
            if k != "log":
                out[k] = float(v)
        return p.returncode, out, p.stdout
    return run


def test_c_host_nonlinear_short_matches_numpy(host):
    u = (2.5e-5, -5.0e-5, 2e-3, -1e-3, 150.0)
    rc, out, text = host("nonlinear", "short", u)
    assert rc == 0, text
    F = bs.film_force(*u[:4], u[4], *GEO)
    np.testing.assert_allclose([out["Fx"], out["Fy"]], F, rtol=1e-10)
    assert out["eps"] == pytest.approx(np.hypot(u[0], u[1]) / GEO[2]) and out["rub"] == 0.0
    assert out["us_per_step"] > 0


def test_c_host_fd_modes_and_rub(host):
    rc, out, text = host("linear", "fd", (0.0, -6e-5, 0.0, 0.0, 155.6))
    assert rc == 0, text
    assert all(np.isfinite(v) for v in out.values()) and out["Kyy"] > 0 and out["Cyy"] > 0
    rc, out, text = host("nonlinear", "fd", (0.0, -1.1e-4, 0.0, -0.01, 155.6))
    assert rc == 0, text                          # beyond the clearance: no failure
    assert out["rub"] == 1.0 and out["h_min"] < 0
    # a non-finite input is refused by fmi2SetReal with a log message, not a crash
    rc, out, text = host("nonlinear", "fd", (float("nan"), 0.0, 0.0, 0.0, 155.6))
    assert rc == 6 and "not finite" in text
