"""Child process of tests/test_fmus.py: a plain fmpy script, nothing of cosimshaft
imported, that simulates every FMU of the set with ``fmpy.simulate_fmu`` one after the
other, then each again (simulate_fmu extracts each FMU, frees it and deletes the folder).

    python fmpy_set_driver.py FMU_DIR RECORD_CSV

prints one line per run: ``<model> <pass> ok <sum of |outputs|>`` or ``<model> <pass>
FAILED <message>``.
"""
import os
import sys

import numpy as np
from fmpy import simulate_fmu

MODELS = ["MotorDrive", "GasForce", "TorqueReplay", "CrankTrain", "OilFilmBearing"]


def main(fmu_dir: str, record: str) -> None:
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
    os._exit(0)      # pythonfmu 0.7.0's exit teardown may corrupt the heap (README)


if __name__ == "__main__":
    main(*sys.argv[1:])
