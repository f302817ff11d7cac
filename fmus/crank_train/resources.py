"""Build-time resources of the CrankTrain FMU: the compiled stepper (CasADi-generated
C + driver), shipped in the FMU under resources/cranktrain_stepper/. Taken from the
stepper cache (built once per source hash), which the tests share."""
import shutil
from pathlib import Path

from cosimshaft.fmubuild.cranktrain_c import cached_library


def build_resources(work_dir: Path) -> list[Path]:
    out = Path(work_dir) / "cranktrain_stepper"
    shutil.copytree(cached_library().parent, out)
    return [out]
