"""Shared fixtures: every FMU built once per test session."""
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    from cosimshaft.cli import build_all

    out = tmp_path_factory.mktemp("fmus")
    build_all(out, quiet=True)
    return out


@pytest.fixture(scope="session")
def ct_lib(tmp_path_factory):
    """The crank train's compiled stepper, built once per session."""
    from cosimshaft.fmubuild.cranktrain_c import CompiledStepper, cached_library

    return CompiledStepper(cached_library(tmp_path_factory.mktemp("ct_cache")))
