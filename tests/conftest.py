"""Shared test fixtures: the built plant FMU, the tests' C host (tests/native/fmi2_host.c,
compiled once per session) and the `slow` marker.

pytest run directly (not through tests/run.py) first builds every stale FMU and SSP archive,
as tests/run.py does, so that no test runs on a stale build; in a Python without the
project's dependencies it stops with one line saying what to run.
"""
import sys
from pathlib import Path

try:
    import pytest

    from orchestration.bench import compile_c_host
    from orchestration.build import build_all
    from orchestration.paths import fmu_path
except ModuleNotFoundError as missing:
    sys.exit(f"error: {missing.name} is not installed for {sys.executable}: run the tests with "
             "`python3 tests/run.py`, which sets up .venv/ with the pinned dependencies (then "
             "`.venv/bin/python -m pytest` works as well)")


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: long but still part of the default run; deselect with -m 'not slow'")


def pytest_sessionstart(session):
    build_all()


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    """build/fmus/AuvmsPlant.fmu, built from the current sources (pytest_sessionstart)."""
    return fmu_path("AuvmsPlant")


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    return compile_c_host(tmp_path_factory.mktemp("c-host"))
