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

from auvmslib import factories
from auvmslib.closed_loop import simulate
from auvmslib.controllers import TaskController
from auvmslib.signals import (DISTURBANCE_ESTIMATE, END_EFFECTOR, KINETIC_ENERGY,
                              MEASURED_END_EFFECTOR, PLANT_MEASURED, PLANT_TRUE_STATE, TASK_FORCE,
                              THRUST_COMMANDS, THRUSTS, TORQUE_COMMANDS, TORQUES,
                              TRAJECTORY_OUTPUTS)

# The paper's uncertain condition (docs/parameters.md).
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
    controller = RecordingController(factories.controller(law, {"model_scale": model_scale}))
    rows = simulate(factories.plant_model({**PAPER_CONDITION, **plant_settings}),
                    factories.trajectory(), controller, stop_time, step)
    n = len(rows["time"])
    columns = {"time": rows["time"]}
    for component, signals, table in (
            ("trajectory", TRAJECTORY_OUTPUTS, rows["desired"]),
            ("plant", PLANT_TRUE_STATE, rows["true"]), ("plant", PLANT_MEASURED, rows["measured"]),
            ("plant", END_EFFECTOR, np.hstack([rows["ee"], rows["ee_v"]])),
            ("plant", (KINETIC_ENERGY,), rows["kinetic_energy"][:, None]),
            ("plant", THRUSTS, rows["thrust"]), ("plant", TORQUES, rows["torque"])):
        columns.update({f"{component}.{signal.name}": table[:, i]
                        for i, signal in enumerate(signals)})
    # Controller outputs as the master reports them: row k = output of call k - 1.
    for signals, attribute in ((THRUST_COMMANDS, "thrust"), (TORQUE_COMMANDS, "torque"),
                               (TASK_FORCE, "task_force"), (MEASURED_END_EFFECTOR, "ee_measured"),
                               (DISTURBANCE_ESTIMATE, "dist_est")):
        table = np.zeros((n, len(signals)))
        table[1:] = np.array([getattr(o, attribute) for o in controller.outputs])[: n - 1]
        columns.update({f"controller.{signal.name}": table[:, i]
                        for i, signal in enumerate(signals)})
    return columns


def as_structured_array(results: dict[str, np.ndarray]) -> np.ndarray:
    """The SSP master's result type: a structured array with one float field per column."""
    table = np.empty(len(results["time"]), dtype=[(name, "f8") for name in results])
    for name, values in results.items():
        table[name] = values
    return table
