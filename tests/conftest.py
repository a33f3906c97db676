"""Shared test fixtures: the built plant FMU (rebuilt first if its sources changed), the
tests' C host (tests/native/fmi2_host.c, compiled once per session) and the `slow` marker."""
from pathlib import Path

import pytest

from cosim_helpers import compile_host
from orchestration.build import build_fmu, fmu_path, is_stale


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: long but still part of the default run; deselect with -m 'not slow'")


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    """build/fmus/AuvmsPlant.fmu, built from the current sources. Running pytest directly
    (not through tests/run.py) must not test a stale FMU."""
    if is_stale("AuvmsPlant"):
        build_fmu("AuvmsPlant")
    return fmu_path("AuvmsPlant")


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    return compile_host(tmp_path_factory.mktemp("c-host"))
