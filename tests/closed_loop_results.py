"""Run results in the SSP master's column layout, from the in-process closed loop
(auvmslib.closed_loop), for tests of the metrics, figures and regression modules without
FMUs.

Layout (as the master's): "time" plus "<component>.<variable>"; row k holds every output at
t_k, and the controller's outputs at row k are those it computed from the inputs at t_{k-1}
(zero at row 0).
"""
from __future__ import annotations

import math

import numpy as np

from auvmslib.closed_loop import simulate
from auvmslib.control import TaskControlSettings, TaskSpaceController
from auvmslib.controllers import LAWS, TaskController
from auvmslib.plant import AuvmsPlantModel, PlantSettings
from auvmslib.trajectory import Trajectory

MEASURED_NAMES = ("x", "y", "psi", "u", "v", "r", "q1", "q2", "dq1", "dq2")
TRAJECTORY_NAMES = ("xd", "yd", "vxd", "vyd", "axd", "ayd")

# The paper's uncertain condition (parameters.md, "The paper's scenario values").
PAPER_CONDITION = dict(current_x=0.2, current_y=0.1, dist_X=10.0, dist_Y=5.0, dist_N=0.5,
                       dist_tau1=0.2, dist_tau2=0.1, noise_enabled=True, noise_seed=1,
                       noise_pos_mean=0.01, noise_pos_std=0.01,
                       noise_ang_std=math.radians(0.2))


class RecordingController:
    """A TaskController that keeps every output (closed_loop records no commands)."""

    def __init__(self, controller: TaskController):
        self.controller = controller
        self.outputs = []

    def step(self, desired, measured, step):
        output = self.controller.step(desired, measured, step)
        self.outputs.append(output)
        return output


def closed_loop_results(law: str, stop_time: float, step: float = 0.01,
                        model_scale: float = 0.8, **plant_settings) -> dict[str, np.ndarray]:
    """Run `law` ("rsiflc", "cflc", "smc", "pid") on the paper's path under the paper's
    uncertain condition (overridable through plant_settings) and return the columns."""
    settings = PlantSettings(**{**PAPER_CONDITION, **plant_settings})
    controller = RecordingController(TaskController(
        LAWS[law](), TaskSpaceController(settings=TaskControlSettings(model_scale=model_scale))))
    rows = simulate(AuvmsPlantModel(settings=settings), Trajectory(), controller, stop_time,
                    step)
    n = len(rows["time"])
    columns = {"time": rows["time"]}
    columns.update({f"trajectory.{name}": rows["desired"][:, i]
                    for i, name in enumerate(TRAJECTORY_NAMES)})
    for i, name in enumerate(MEASURED_NAMES):
        columns[f"plant.{name}"] = rows["true"][:, i]
        columns[f"plant.{name}_m"] = rows["measured"][:, i]
    columns["plant.ee_x"], columns["plant.ee_y"] = rows["ee"].T
    columns["plant.ee_vx"], columns["plant.ee_vy"] = rows["ee_v"].T
    columns["plant.kinetic_energy"] = rows["kinetic_energy"]
    for i in range(4):
        columns[f"plant.thrust_{i + 1}"] = rows["thrust"][:, i]
    for i in range(2):
        columns[f"plant.tau_{i + 1}"] = rows["torque"][:, i]

    def delayed(values: list[np.ndarray], width: int) -> np.ndarray:
        """Controller outputs as the master reports them: row k = output of call k - 1."""
        table = np.zeros((n, width))
        table[1:] = np.array(values)[: n - 1]
        return table

    outputs = controller.outputs
    for prefix, attribute, width in (("thrust_cmd_", "thrust", 4), ("tau_cmd_", "torque", 2)):
        table = delayed([getattr(o, attribute) for o in outputs], width)
        for i in range(width):
            columns[f"controller.{prefix}{i + 1}"] = table[:, i]
    for names, attribute in ((("fx_task", "fy_task"), "task_force"),
                             (("ee_x_m", "ee_y_m"), "ee_measured"),
                             (("dist_est_x", "dist_est_y"), "dist_est")):
        table = delayed([getattr(o, attribute) for o in outputs], 2)
        for i, name in enumerate(names):
            columns[f"controller.{name}"] = table[:, i]
    return columns


def as_structured_array(results: dict[str, np.ndarray]) -> np.ndarray:
    """The SSP master's result type: a structured array with one float field per column."""
    table = np.empty(len(results["time"]), dtype=[(name, "f8") for name in results])
    for name, values in results.items():
        table[name] = values
    return table
