"""Closed loops through the FMUs, native against pythonfmu: every controller, both
scenarios, the full 180 s run, through the project's SSP master.

The two forms compute bit for bit alike (the native model library is tested against the
Python one value by value), so the end effector must agree within 1e-9 m everywhere;
except where the regression references say a run only reproduces statistically (the
nominal SMC's pure sign(sigma) chatters: a 1e-12 relative change of the initial state moves
it by millimetres), which is then compared as `regress` does, on the every-step error and
control-input RMS within the regression's statistical tolerance.

Cost: the 8 pythonfmu runs of 180 s (3-6 s each on the development machine) and the 8
native ones (a fraction of a second each) run once, in two worker processes, for the whole
module. Shorter runs would not do: the trajectory's segments change every 30 s, and stored
references hold only 20 s at 1 s, which would not show an ulp-level divergence over 180 s.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np
import pytest

from auvmslib.interface import CONTROLLERS, PAPER_PARAMETER_SETS
from native_systems import compared_run, metric
from orchestration.paths import REFERENCE_DIR, ssp_path
from orchestration.regression import STATISTICAL, STATISTICAL_METRICS, STATISTICAL_TOLERANCE, \
    load_reference

STOP_TIME = 180.0
POSITION_TOLERANCE = 1e-9  # m
# The paper's sets, those of the regression references (the others differ in values only).
CASES = [(controller, scenario) for scenario in PAPER_PARAMETER_SETS
         for controller in CONTROLLERS]


@pytest.fixture(scope="module")
def runs() -> dict:
    """(controller, scenario, form) -> compared_run, all computed at once."""
    archives = {(c, "native"): ssp_path(c, "native") for c in CONTROLLERS}
    archives.update({(c, "pythonfmu"): ssp_path(c) for c in CONTROLLERS})
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        futures = {(c, s, form): pool.submit(compared_run, archives[c, form], s, STOP_TIME)
                   for c, s in CASES for form in ("pythonfmu", "native")}
        return {key: future.result() for key, future in futures.items()}


@pytest.mark.slow
@pytest.mark.parametrize("controller, scenario", CASES)
def test_native_and_pythonfmu_closed_loops_agree(runs, controller, scenario):
    native, python = runs[controller, scenario, "native"], runs[controller, scenario, "pythonfmu"]
    assert np.array_equal(native["columns"]["time"], python["columns"]["time"])
    assert native["columns"]["time"][-1] == STOP_TIME
    difference = max(np.max(np.abs(native["columns"][name] - python["columns"][name]))
                     for name in ("plant.ee_x", "plant.ee_y"))
    print(f"{scenario}/{controller}: max |ee native - pythonfmu| = {difference:.3g} m")
    document, _ = load_reference(scenario, controller, REFERENCE_DIR)
    if document["comparison"]["mode"] == STATISTICAL:
        for name in STATISTICAL_METRICS:
            expected, actual = metric(python["metrics"], name), metric(native["metrics"], name)
            assert abs(actual - expected) <= STATISTICAL_TOLERANCE.bound(expected), name
    else:
        assert difference <= POSITION_TOLERANCE
    assert np.all(np.isfinite(native["columns"]["plant.ee_x"]))
