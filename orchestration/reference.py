"""The plant FMU's reference output, in the style of the Modelica Reference-FMUs:
fmus/plant/reference/AuvmsPlant_ref.csv holds every output of a short open-loop run.

Scenario: the paper's environment (current (0.2, 0.1) m/s, disturbance (10 N, 5 N, 0.5 N.m,
0.2 N.m, 0.1 N.m), position noise mean 0.01 m and std 0.01 m, yaw noise std 0.2 deg, seed 1),
the default start pose, fixed commands thrust_cmd = (20, 10, 5, -5) N, tau_cmd = (1, -0.5) N.m,
10 s at the default communication step 0.01 s, written every 0.1 s.

tests/test_plant_fmu.py checks that the current FMU reproduces the file within 1e-9, so any
change of the plant's behaviour shows up as a diff. After an intended change, rebuild the
FMU (if stale) and regenerate the file:

    .venv/bin/python -m orchestration.reference
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu
from fmpy.util import write_csv

from auvmslib.interface import PLANT

from orchestration.build import build_fmu, is_stale
from orchestration.paths import PLANT_REFERENCE_CSV, fmu_path

STOP_TIME = 10.0
COMMUNICATION_STEP = 0.01
ROWS_PER_OUTPUT = 10  # written every 0.1 s
START_VALUES = {
    "current_x": 0.2, "current_y": 0.1,
    "dist_X": 10.0, "dist_Y": 5.0, "dist_N": 0.5, "dist_tau1": 0.2, "dist_tau2": 0.1,
    "noise_enabled": True, "noise_seed": 1, "noise_pos_mean": 0.01, "noise_pos_std": 0.01,
    "noise_ang_std": math.radians(0.2),
    "thrust_cmd_1": 20.0, "thrust_cmd_2": 10.0, "thrust_cmd_3": 5.0, "thrust_cmd_4": -5.0,
    "tau_cmd_1": 1.0, "tau_cmd_2": -0.5,
}


def simulate(fmu: Path) -> np.ndarray:
    """The reference run of `fmu`: structured array of time and every output."""
    # Inputs go as FMPy's input signal (set from fmi2EnterInitializationMode on, as FMI 2.0
    # allows), the rest as start values.
    inputs = {name: value for name, value in START_VALUES.items() if "_cmd_" in name}
    signal = np.array([(0.0, *inputs.values()), (STOP_TIME, *inputs.values())],
                      dtype=[("time", float), *((name, float) for name in inputs)])
    result = simulate_fmu(str(fmu), start_values={k: v for k, v in START_VALUES.items()
                                                  if k not in inputs},
                          input=signal, stop_time=STOP_TIME,
                          output_interval=COMMUNICATION_STEP)
    return result[::ROWS_PER_OUTPUT]


def main() -> int:
    if is_stale(PLANT.name):
        build_fmu(PLANT.name)
    write_csv(PLANT_REFERENCE_CSV, simulate(fmu_path(PLANT.name)))
    print(f"wrote {PLANT_REFERENCE_CSV}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
