"""CrankTrain FMU build time by machine size, against the default build in the same run.

Builds the default CrankTrain FMU (4 throws: the lumped variant and the spinning FE body's
three functions — RK4 on films, RK4 on rigid journals, the implicit–explicit substep — plus
its substep bound) and the lumped-only FMUs of other throw counts (a layout other than the
default geometry's has no FE body), each in a fresh interpreter (no CasADi function cached
from another build) into a temporary folder (no up-to-date FMU to skip). Prints per build
the seconds to form the model (CasADi expressions, Python) and in all (C generation, gcc
and, where installed, mingw-w64 for win64, the zip), and the ratio to the default build.

Usage: python bench/bench_build_sizes.py [--throws 2 6]
"""
import argparse
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: one build in a child interpreter: prints "<seconds to form the model> <seconds in all>"
CHILD = """
import sys, tempfile, time
from pathlib import Path
from cosimshaft.fmubuild.native import build_native_fmu, load_definition
from cosimshaft.physics import crank_train as ct
n = int(sys.argv[1])
d = load_definition(Path(sys.argv[2]))
layout = ct.DEFAULT_LAYOUT if n == 0 else ct.Layout.for_throws(n)
t0 = time.perf_counter()
m = d.make_model(layout, "CrankTrain" if n == 0 else f"CrankTrain{n}")
t1 = time.perf_counter()
with tempfile.TemporaryDirectory() as out:
    build_native_fmu(m, Path(out))
t2 = time.perf_counter()
print(t1 - t0, t2 - t0)
"""


def build_seconds(n: int) -> tuple[float, float]:
    """(form the model, whole build) [s] of the n-throw FMU (0: the default)."""
    out = subprocess.run([sys.executable, "-c", CHILD, str(n), str(ROOT / "fmus" / "crank_train" / "model.py")],
                         check=True, capture_output=True, text=True).stdout.split()
    return float(out[-2]), float(out[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--throws", type=int, nargs="+", default=[2, 6])
    args = ap.parse_args()
    form0, total0 = build_seconds(0)
    print(f"{'build':>26} {'model [s]':>10} {'total [s]':>10} {'/ default':>10}")
    print(f"{'default (4 throws, fe)':>26} {form0:10.1f} {total0:10.1f} {1.0:10.3f}")
    for n in args.throws:
        form, total = build_seconds(n)
        print(f"{f'{n} throws, lumped only':>26} {form:10.1f} {total:10.1f} {total / total0:10.3f}")


if __name__ == "__main__":
    main()
