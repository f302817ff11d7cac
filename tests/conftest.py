"""Shared fixtures: every FMU built once per test session."""
import os
from pathlib import Path

import pytest
# the installed pythonfmu (with its builder and binaries) before any pythonfmu FMU runs in
# this process: an FMU's embedded interpreter imports pythonfmu from the front of sys.path,
# its own resources/ folder, whose copy has neither; a test building an FMU afterwards
# then got one without binaries (measured: 5 errors when the ecos tests ran first)
import pythonfmu.builder  # noqa: F401
from hypothesis import HealthCheck, settings

# property tests judge the property, never the machine's speed: no per-example deadline
# and no "too slow" health check (both are wall-clock verdicts)
settings.register_profile("cosimshaft", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("cosimshaft")


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    """Every FMU, built once per session — or, with $COSIMSHAFT_TEST_FMUS, the folder
    that ``make test`` has just built (the same build; saves ≈ 40 s of test time)."""
    prebuilt = os.environ.get("COSIMSHAFT_TEST_FMUS")
    if prebuilt:
        return Path(prebuilt).resolve()
    from cosimshaft.cli import build_all

    out = tmp_path_factory.mktemp("fmus")
    build_all(out, quiet=True)
    return out


@pytest.fixture(scope="session")
def ct_lib():
    """The crank train's compiled stepper, from the stepper cache (built once per source
    hash; the CrankTrain FMU build takes its copy from the same cache)."""
    from cosimshaft.fmubuild.cranktrain_c import CompiledStepper, cached_library

    return CompiledStepper(cached_library())


# ---- leaving the process ------------------------------------------------------------
# pythonfmu 0.7.0's library teardown at process exit (its static destructors and
# Py_Finalize hooks, after dozens of pythonfmu instances in one process) intermittently
# corrupts the heap: seen as "corrupted double-linked list" / SIGABRT after the last test
# and the summary (about 1 in 15 long bench-like runs, not yet in a pytest run here).
# The verdict is final once pytest has reported it, so the test process leaves with that
# status without running C-level finalisers; a crash inside any test still fails it.
_EXIT_STATUS = None


def pytest_sessionfinish(session, exitstatus):
    global _EXIT_STATUS
    _EXIT_STATUS = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    import os
    import sys
    if _EXIT_STATUS is None or os.environ.get("COSIMSHAFT_TEST_NORMAL_EXIT"):
        return
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(_EXIT_STATUS)
