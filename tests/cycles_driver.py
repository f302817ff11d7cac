"""Child process of tests/test_hardening_cycles.py: the RSS curve of instantiate/free
cycles of one FMU and of its same-process references, measured in a fresh interpreter.

Why a fresh process: in a long pytest process the allocator holds memory freed by earlier
tests and hands it back to the cycles, so the RSS growth of 150 cycles measured there
ranged from 0 to 6 kB per cycle for the same bare slave. Here nothing is freed between
the measurements (the references keep what they allocate), so each curve starts from the
same kind of heap.

    python cycles_driver.py FMU N WORKDIR [--bare BARE_FMU] [--compile-reference]
                            [--reference-cycles M]

prints one JSON line: ``{"fmu": [MB after each cycle], "bare": [...], "compile": [...]}``
(relative to the first point), the references only when asked, over M cycles (default
N). The order is the references first, then the FMU.
"""
from __future__ import annotations

import argparse
import json
import math
import zipfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def rss_curve(cycle, n: int, warmup: int = 30) -> list[float]:
    """RSS after each of ``n`` calls of ``cycle`` (MB, relative to before the first).
    Stored in an array allocated beforehand: a list of floats would itself grow by
    32 B per cycle (measured so on the native bearing, which grows by nothing)."""
    for _ in range(warmup):
        cycle()
    m = np.empty(n + 1)
    m[0] = rss_mb()
    for k in range(n):
        cycle()
        m[k + 1] = rss_mb()
    return (m - m[0]).tolist()


class Cycler:
    """One FMU library, instantiated and freed over and over (it stays loaded, as FMI
    intends: fmi2FreeInstance only, not fmpy's freeInstance, which unloads it)."""

    def __init__(self, path: Path, workdir: Path):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path), unzipdir=workdir / "unz"),
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="cycle")
        self.strings = {}
        if "file" in self.vr:          # the replay needs a record
            rec = workdir / "rec.csv"
            rec.write_text("time,T_meas\n0,1000\n0.01,1100\n")
            self.strings["file"] = str(rec)
        self.outputs = [v.valueReference for v in self.md.modelVariables if v.causality == "output"][:3]
        self.y = None

    def cycle(self):
        s = self.s
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for k, v in self.strings.items():
            s.setString([self.vr[k]], [v])
        s.exitInitializationMode()
        s.doStep(0.0, 1e-4)
        self.y = s.getReal(self.outputs)
        s.terminate()
        s.fmi2FreeInstance(s.component)


def module_compile_cycle(fmu: Path, workdir: Path):
    """pythonfmu's per-instance work on this FMU's slave module, done in Python: compile
    its source and evaluate it in a fresh namespace that is kept alive. Its resources/
    goes to the front of sys.path first, as pythonfmu puts it: the script imports the
    modules bundled there."""
    import sys
    sys.path.insert(0, str(Path(extract(str(fmu), unzipdir=workdir / "compile")) / "resources"))
    with zipfile.ZipFile(fmu) as z:
        name = next(n for n in z.namelist()
                    if n.startswith("resources/") and n.count("/") == 1 and n.endswith(".py"))
        source = z.read(name).decode()
    kept = []

    def cycle():
        namespace = {"__name__": Path(name).stem}
        exec(compile(source, name, "exec"), namespace)
        kept.append(namespace)
    return cycle


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("fmu", type=Path)
    ap.add_argument("n", type=int)
    ap.add_argument("workdir", type=Path)
    ap.add_argument("--bare", type=Path)
    ap.add_argument("--compile-reference", action="store_true")
    ap.add_argument("--reference-cycles", type=int)
    a = ap.parse_args()
    n_ref = a.reference_cycles or a.n
    out, kept = {}, []
    if a.bare:
        bare = Cycler(a.bare, a.workdir / "bare")
        kept.append(bare)
        out["bare"] = rss_curve(bare.cycle, n_ref)
    if a.compile_reference:
        out["compile"] = rss_curve(module_compile_cycle(a.fmu, a.workdir), n_ref)
    fmu = Cycler(a.fmu, a.workdir / "fmu")
    out["fmu"] = rss_curve(fmu.cycle, a.n)
    if not all(math.isfinite(v) for v in fmu.y):
        raise SystemExit(f"non-finite outputs {fmu.y}")
    print(json.dumps(out), flush=True)
    import os
    os._exit(0)         # pythonfmu 0.7.0's exit teardown may corrupt the heap (README)


if __name__ == "__main__":
    main()
