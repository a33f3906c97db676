"""The bounded work of a step (issue 13 item 2), end to end in both forms of the plant: an
absurd disturbance, initial rate, h_max or turn limit ends the step at once with the same
message from the pythonfmu and the native FMU, and `run.py --set plant.dist_tau1=1e6` ends
in seconds with that one line (it used to compute for days). The model-level equality of
the two plants' refusals is in tests/test_native_model.py."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from fmu_helpers import RecordedFmu
from orchestration.native_build import native_fmu_path
from orchestration.paths import PROJECT_ROOT, fmu_path

H = 0.01
CASES = {"dist_tau1": dict(dist_tau1=1e6), "h_max": dict(h_max=1e-9),
         "turn": dict(max_turn_per_substep=1e-12, r0=1.0), "rate": dict(r0=1e100),
         "diverge": dict(dist_tau1=1e307)}


def refusal(fmu_file, parameters: dict) -> tuple[str, float]:
    """The message of the first refused step of the plant FMU with `parameters`, and how
    long the steps took."""
    with RecordedFmu(fmu_file, instance_name=f"plant-{fmu_file.parent.name}") as plant:
        plant.initialize(**parameters)
        started = time.perf_counter()
        for k in range(3):
            try:
                plant.fmu.doStep(k * H, H)
            except Exception:  # FMPy's FMICallException: fmi2Error
                return plant.errors()[-1].text, time.perf_counter() - started
    raise AssertionError(f"no step with {parameters} was refused")


def model_message(text: str) -> str:
    """The model's own words in a refused step's message (the FMUs may name the function
    first, as docs/fmi-behaviour.md has it: 'fmi2DoStep: ...')."""
    return text.removeprefix("fmi2DoStep: ")


@pytest.mark.parametrize("case", CASES)
def test_both_plant_fmus_refuse_the_same_step_with_the_same_message(case):
    python, python_seconds = refusal(fmu_path("AuvmsPlant"), CASES[case])
    native, native_seconds = refusal(native_fmu_path("AuvmsPlant"), CASES[case])
    assert model_message(python) == model_message(native)
    assert native.startswith("fmi2DoStep: ")
    fragment = "non-finite state at t = 0.005 s" if case == "diverge" else \
        "needs more than 10000 RK4 sub-steps (max_substeps_per_step)"
    assert fragment in native
    assert python_seconds < 2.0 and native_seconds < 2.0


def test_run_with_an_absurd_disturbance_ends_in_seconds_with_one_line(tmp_path):
    started = time.perf_counter()
    result = subprocess.run(
        [sys.executable, str(PROJECT_ROOT / "orchestration" / "run.py"), "-c", "rsiflc",
         "--stop-time", "0.9", "--set", "plant.dist_tau1=1e6", "-o", str(tmp_path / "out"),
         "-q"], capture_output=True, text=True, timeout=120,
        env=dict(os.environ, AUVMS_USE_CURRENT_PYTHON="1"))
    assert time.perf_counter() - started < 60  # the process; the step itself takes ms
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "the plant needs more than 10000 RK4 sub-steps (max_substeps_per_step) in the " \
           "step from t = 0 s to t = 0.01 s" in lines[0]
    assert not (tmp_path / "out").exists()
