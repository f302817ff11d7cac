"""Build-time resources of the CrankTrain FMU: the compiled stepper (CasADi-generated
C + driver), shipped in the FMU under resources/cranktrain_stepper/."""
from pathlib import Path

from cosimshaft.fmubuild.cranktrain_c import build_library


def build_resources(work_dir: Path) -> list[Path]:
    out = Path(work_dir) / "cranktrain_stepper"
    build_library(out)
    return [out]
