"""Shared fixtures: every FMU built once per test session."""
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    from cosimshaft.cli import build_all

    out = tmp_path_factory.mktemp("fmus")
    build_all(out, quiet=True)
    return out
