"""Child process of tests/test_fmus.py: a plain fmpy script that simulates every FMU of
the set with ``fmpy.simulate_fmu`` one after the other, then each again (simulate_fmu
extracts each FMU, frees it and deletes the folder).

    python fmpy_set_driver.py FMU_DIR RECORD_CSV [--import-cosimshaft]

cosimshaft is importable here (the venv's interpreter) but not imported, unless
``--import-cosimshaft``: then the host imports the installed package's modules the
TorqueReplay FMU is made of before the runs, as a host built on cosimshaft would, and
the FMU must keep to its own copy. Prints one line per run: ``<model> <pass> ok <sum of
|outputs|>`` or ``<model> <pass> FAILED <message>``, after a first line
``importable cosimshaft <file>``; at the end one ``module <name> <file>`` line per loaded
module whose name starts with cosimshaft (the installed package and the FMU's bundle).
"""
import importlib.util
import os
import sys

import numpy as np
from fmpy import simulate_fmu

MODELS = ["MotorDrive", "GasForce", "TorqueReplay", "CrankTrain", "OilFilmBearing"]


def run_set(fmu_dir: str, record: str) -> None:
    for run in (1, 2):
        for model in MODELS:
            start = {"file": record} if model == "TorqueReplay" else {}
            try:
                r = simulate_fmu(os.path.join(fmu_dir, f"{model}.fmu"), stop_time=2e-3, step_size=1e-4,
                                 start_values=start)
                total = sum(float(np.abs(r[n]).sum()) for n in r.dtype.names if n != "time")
                print(f"{model} {run} ok {total!r}", flush=True)
            except Exception as exc:     # the parent reports which one and why
                print(f"{model} {run} FAILED {exc}", flush=True)


def report_importable() -> None:
    """Where ``import cosimshaft`` would find the package, asked before anything is
    loaded (afterwards find_spec answers with the module already in sys.modules)."""
    spec = importlib.util.find_spec("cosimshaft")
    print(f"importable cosimshaft {spec.origin if spec else None}", flush=True)


def report_modules() -> None:
    for name, mod in sorted(sys.modules.items()):
        if name.startswith("cosimshaft"):
            print(f"module {name} {getattr(mod, '__file__', None)}", flush=True)


def main(fmu_dir: str, record: str, *flags: str) -> None:
    report_importable()
    if "--import-cosimshaft" in flags:
        import cosimshaft.fmubuild.slave  # noqa: F401
        import cosimshaft.physics.torque_record  # noqa: F401
    run_set(fmu_dir, record)
    report_modules()
    os._exit(0)      # pythonfmu 0.7.0's exit teardown may corrupt the heap (README)


if __name__ == "__main__":
    main(*sys.argv[1:])
