"""The native FMUs (OilFilmBearing, MotorDrive, GasForce, CrankTrain) travel: a win64 DLL cross-compiled with
mingw-w64 beside the linux64 binary, exporting the same FMI functions, and C sources
listed in <SourceFiles> from which ``fmpy compile`` (CMake) rebuilds the platform binary.
References: the linux64 binary's own export list, and the shipped binary's outputs."""
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu

NATIVE = {"OilFilmBearing": {"mode": "nonlinear", "method": "short"}, "MotorDrive": {"mode": "vfd"},
          "GasForce": {"Pd_2": 2.8e6}, "CrankTrain": {"clearance_1": 1e-4, "journal_support": "rigid"}}
# the crank train's generated C takes ~40 s to compile: its rebuild from sources runs with -m slow
REBUILT = [pytest.param(m, marks=pytest.mark.slow) if m == "CrankTrain" else m for m in NATIVE]


def _exports(cmd) -> set[str]:
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return {w for w in out.split() if w.startswith("fmi2")}


@pytest.mark.parametrize("model", NATIVE)
def test_win64_dll_exports_what_the_linux_binary_exports(fmu_dir, tmp_path, model):
    if shutil.which("x86_64-w64-mingw32-objdump") is None:
        pytest.skip("mingw-w64 not installed (make test installs gcc-mingw-w64-x86-64)")
    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as z:
        z.extractall(tmp_path)
        names = z.namelist()
    assert f"binaries/win64/{model}.dll" in names, names
    dll, so = tmp_path / "binaries" / "win64" / f"{model}.dll", tmp_path / "binaries" / "linux64" / f"{model}.so"
    head = dll.read_bytes()[:2]
    assert head == b"MZ"                                        # a PE image
    pe = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True, text=True).stdout
    info = subprocess.run(["x86_64-w64-mingw32-objdump", "-f", str(dll)], capture_output=True, text=True).stdout
    assert "file format pei-x86-64" in info and "architecture: i386:x86-64" in info, info
    linux = _exports(["nm", "-D", "--defined-only", str(so)])
    win = {w for w in pe.split() if w.startswith("fmi2")}
    assert len(linux) >= 33 and win == linux, sorted(linux ^ win)       # FMI 2.0 CS: 24 + 9 functions
    dlls = {ln.split(":")[1].strip() for ln in pe.splitlines() if "DLL Name:" in ln}
    assert dlls <= {"KERNEL32.dll", "msvcrt.dll"}, dlls           # no mingw runtime DLL needed


@pytest.mark.parametrize("model", REBUILT)
def test_fmpy_compile_from_the_shipped_sources_gives_the_same_outputs(fmu_dir, tmp_path, model):
    if shutil.which("cmake") is None:
        pytest.skip("fmpy compile needs cmake")
    fmu = tmp_path / f"{model}.fmu"
    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as src, zipfile.ZipFile(fmu, "w") as dst:
        for info in src.infolist():
            if not info.filename.startswith("binaries/"):
                dst.writestr(info, src.read(info))
    p = subprocess.run([sys.executable, "-m", "fmpy.cli", "compile", str(fmu)], capture_output=True, text=True,
                       cwd=tmp_path)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    with zipfile.ZipFile(fmu) as z:
        assert f"binaries/linux64/{model}.so" in z.namelist()
    kw = dict(stop_time=0.05, step_size=1e-3, start_values=NATIVE[model])
    shipped, rebuilt = simulate_fmu(str(fmu_dir / f"{model}.fmu"), **kw), simulate_fmu(str(fmu), **kw)
    for name in shipped.dtype.names:
        np.testing.assert_allclose(rebuilt[name], shipped[name], rtol=1e-12, atol=1e-12 * np.abs(shipped[name]).max())
    assert any(np.abs(shipped[n]).max() > 0 for n in shipped.dtype.names if n != "time")
