"""A stated tuning method for the task-space PID on this plant (the "PID (tuned)" row).

The PID acts per task axis with scalar gains on a task inertia Lambda(q) = (J M^-1 J^T)^-1
that is a full 2x2 matrix (auvmslib.control). Along each eigenvector of Lambda the linearized
closed task loop is

    Lambda_i e''' + KD e'' + KP e' + KI e = 0,

stable (Routh-Hurwitz) iff Lambda_i < KP KD / KI (auvmslib.linear_analysis). Pole placement
on one inertia m puts a triple pole at -pole:

    m (s + pole)^3 = m s^3 + 3 pole m s^2 + 3 pole^2 m s + pole^3 m
    KD = 3 pole m,   KP = 3 pole^2 m,   KI = pole^3 m,   KP KD / KI = 9 m.

Scalar gains cannot match both eigenvalues, which differ by a factor of about 4.5 at the rest
pose (the light direction is the arm across link 2, the heavy one drags the vehicle). The
method takes m at their geometric mean, sqrt(Lambda_1 Lambda_2) = sqrt(det Lambda), of the
plant's model at the null-space rest pose (where TaskSpaceController holds the arm along the
path), so that the relative mismatch is the same in both directions, and the pole at
TUNED_PID_POLE = 2 1/s: the largest whole number for which the sampled loop with the plant's
actuator and sensor lags keeps every mode's damping ratio at least 0.35 (tests/test_tuning.py
recomputes that choice from the linearized loop; docs/paper.md and fmus/controller/Pid/
README.md give the numbers). The RSIFLC's bandwidth (Lambda = 5 1/s) is out of reach: at
pole 5 the loop is unstable.

Pure Python (no numpy): auvmslib.interface computes the tuned gains when it is imported.
"""
from __future__ import annotations

import math

from .control import TaskControlSettings, TaskSpaceController
from .parameters import PlantParameters

TUNED_PID_POLE = 2.0  # 1/s, the triple pole of the tuned PID
TUNED_PID_MIN_DAMPING = 0.35  # the damping ratio the choice of TUNED_PID_POLE keeps


def rest_configuration(settings: TaskControlSettings = TaskControlSettings()) -> tuple:
    """q = (x, y, psi, q1, q2) of the null-space rest pose (the vehicle at the origin: the task
    inertia does not depend on the vehicle's position)."""
    return (0.0, 0.0, settings.rest_psi, settings.rest_q1, settings.rest_q2)


def task_inertia(params: PlantParameters, q) -> tuple:
    """Lambda(q) = (J M^-1 J^T)^-1 of the model `params` (2x2, as rows), computed by the
    controllers' own task-space machinery at q with zero velocity."""
    machinery = TaskSpaceController(params, TaskControlSettings())
    x, y, psi, q1, q2 = q
    measured = (x, y, psi, 0.0, 0.0, 0.0, q1, q2, 0.0, 0.0)
    state, _ = machinery.task_state((0.0,) * 6, measured)
    return state.M_mu


def geometric_mean_inertia(inertia) -> float:
    """sqrt(Lambda_1 Lambda_2) = sqrt(det Lambda) of a symmetric positive definite 2x2."""
    (a, b), (_, c) = inertia
    return math.sqrt(a * c - b * b)


def pole_placement_pid(inertia: float, pole: float) -> dict[str, float]:
    """KP, KI, KD that give inertia s^3 + KD s^2 + KP s + KI = inertia (s + pole)^3."""
    if not (inertia > 0 and pole > 0):
        raise ValueError(f"pole placement needs an inertia > 0 and a pole > 0, got "
                         f"{inertia!r} kg and {pole!r} 1/s")
    return {"KP": 3.0 * pole**2 * inertia, "KI": pole**3 * inertia, "KD": 3.0 * pole * inertia}


def tuned_pid_gains(params: PlantParameters = PlantParameters(),
                    settings: TaskControlSettings = TaskControlSettings(),
                    pole: float = TUNED_PID_POLE) -> dict[str, float]:
    """The method above: pole placement at `pole` on the geometric-mean task inertia of the
    model `params` at the rest pose of `settings`."""
    inertia = geometric_mean_inertia(task_inertia(params, rest_configuration(settings)))
    return pole_placement_pid(inertia, pole)
