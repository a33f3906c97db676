"""The closed loop trajectory -> controller -> plant in-process, without FMI.

Mirrors the FMU systems' co-simulation exactly (Jacobi exchange at a fixed communication
step): at each communication point t the plant's measured outputs and the desired motion at t
go to the controller, while the plant integrates over [t, t + h] with the commands the
controller produced at the previous point (zero during the first step). Used by tests and as
the benchmark's floor for the FMI overhead.
"""
from __future__ import annotations

import math

import numpy as np

from .controllers import TaskController
from .plant import AuvmsPlantModel
from .trajectory import Trajectory


def simulate(plant: AuvmsPlantModel, trajectory: Trajectory, controller: TaskController,
             stop_time: float, step: float) -> dict[str, np.ndarray]:
    """Run the loop; returns arrays per signal at every communication point 0, h, ..., stop:
    every output of the FMUs (so the loop does the model work the FMUs do)."""
    n_steps = int(round(stop_time / step))
    if not math.isclose(n_steps * step, stop_time, rel_tol=0, abs_tol=1e-9 * max(1, stop_time)):
        raise ValueError(f"stop time {stop_time} is not a whole number of steps of {step}")
    rows = {name: np.zeros((n_steps + 1, width)) for name, width in
            (("desired", 6), ("measured", 10), ("true", 10), ("ee", 2), ("ee_v", 2),
             ("ee_m", 2), ("thrust", 4), ("torque", 2), ("task_force", 2), ("dist_est", 2))}
    rows["kinetic_energy"] = np.zeros(n_steps + 1)
    thrust_cmd, torque_cmd = np.zeros(4), np.zeros(2)
    output = None
    for k in range(n_steps + 1):
        # The time as a trajectory FMU computes it: the last communication point plus the step.
        t = 0.0 if k == 0 else (k - 1) * step + step
        # Python floats, as the FMUs exchange them (numpy scalars would slow the controller).
        desired, measured = trajectory.desired_values(t), plant.measured_values()
        rows["desired"][k], rows["measured"][k] = desired, measured
        rows["true"][k] = plant.true_measured_values()
        rows["ee"][k], rows["ee_v"][k] = plant.end_effector()
        rows["kinetic_energy"][k] = plant.kinetic_energy()
        rows["thrust"][k], rows["torque"][k] = plant.actuator_outputs()
        if output is not None:
            rows["task_force"][k], rows["ee_m"][k] = output.task_force, output.ee_measured
            rows["dist_est"][k] = output.dist_est
        if k == n_steps:
            break
        plant.set_commands(thrust_cmd, torque_cmd)
        output = controller.step(desired, measured, step)
        plant.step(step)
        thrust_cmd, torque_cmd = output.thrust, output.torque
    rows["time"] = np.arange(n_steps + 1) * step
    return rows
