"""The C compiler calls: a shared library for this machine, and the win64 DLL.

Below every other package (physics compiles its Reynolds kernel with it, fmubuild its
FMU binaries), so it imports nothing of the project.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Sequence

CFLAGS = ["-O2", "-fPIC", "-shared", "-std=c99", "-fvisibility=hidden", "-Wall"]
WIN64_CC = "x86_64-w64-mingw32-gcc"
WIN64_CFLAGS = ["-O2", "-shared", "-std=c99", "-Wall", "-s", "-static-libgcc"]


def compile_shared(sources: Sequence[Path], include_dirs: Sequence[Path], out: Path,
                   cc: str = "gcc", libs: Sequence[str] = ("-lm",), flags: Sequence[str] = CFLAGS) -> Path:
    """cc -O2 -fPIC -shared ... -lm; raises RuntimeError with the compiler output."""
    return _wait(_start_compile(sources, include_dirs, out, cc, libs, flags))


def _start_compile(sources, include_dirs, out: Path, cc: str, libs, flags):
    cmd = [cc, *flags, *[f"-I{d}" for d in include_dirs], *map(str, sources), "-o", str(out), *libs]
    return cmd, out, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait(job) -> Path:
    cmd, out, proc = job
    _, err = proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f"compilation failed:\n{' '.join(cmd)}\n{err}")
    return out


def compile_win64(sources: Sequence[Path], include_dirs: Sequence[Path], out: Path) -> list[Path]:
    """The win64 DLL cross-compiled by Debian's mingw-w64 (``x86_64-w64-mingw32-gcc``,
    package gcc-mingw-w64-x86-64; libgcc linked statically, so the DLL needs only
    KERNEL32 and msvcrt): ``[out]``, or ``[]`` without that compiler (the FMU then ships,
    and so declares, linux64 only)."""
    job = _start_win64(sources, include_dirs, out)
    return [_wait(job)] if job else []


def _start_win64(sources, include_dirs, out: Path):
    cc = shutil.which(WIN64_CC)
    if cc is None:
        return None
    out.parent.mkdir(parents=True, exist_ok=True)
    return _start_compile(sources, include_dirs, out, cc, (), WIN64_CFLAGS)
