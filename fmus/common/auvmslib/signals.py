"""The signals of the components' contract (docs/interfaces.md), as data: every input and
output of the plant, the trajectory and the controllers, each with its unit, frame and
meaning, in the order the FMUs declare them; and the SI definition of every unit the FMUs use.

No other module spells a signal's name or unit: the FMU adapters, the model library, the SSP
builder and the orchestration take them from here (auvmslib.interface adds the FMUs, the
controller registry and the systems). Plain data without imports, so that any module of the
model library can use it.

Frames:
  inertial  the earth-fixed frame {I}: the vehicle's position x, y and yaw psi
  body      the vehicle's body frame {B}: surge u, sway v, yaw rate r; each thruster pushes
            along a body axis
  joint     the arm's joint space: angles q1, q2, their rates and torques
  task      the end effector's task space, (x, y) in {I}: desired motion, end-effector
            position and velocity, task force, disturbance estimate
  none      no frame (a scalar such as the kinetic energy)
"""
from __future__ import annotations

from dataclasses import dataclass

INERTIAL, BODY, JOINT, TASK, NO_FRAME = "inertial", "body", "joint", "task", "none"
FRAMES = (INERTIAL, BODY, JOINT, TASK, NO_FRAME)

# SI base-unit exponents of every unit the FMUs declare (FMI 2.0 BaseUnit); "1" is
# dimensionless.
UNIT_DEFINITIONS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "s/m": {"s": 1, "m": -1},
    "kg": {"kg": 1},
    "kg/s": {"kg": 1, "s": -1},
    "kg/m": {"kg": 1, "m": -1},
    "kg/m3": {"kg": 1, "m": -3},
    "kg.m2": {"kg": 1, "m": 2},
    "kg.m2/s": {"kg": 1, "m": 2, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N/(m.s)": {"kg": 1, "s": -3},
}


@dataclass(frozen=True)
class Signal:
    """One signal of the contract: a Real input or output of an FMU."""

    name: str
    unit: str
    frame: str
    description: str

    def __post_init__(self):
        if self.unit not in UNIT_DEFINITIONS:
            raise ValueError(f"signal {self.name}: unit {self.unit!r} has no definition in "
                             "UNIT_DEFINITIONS")
        if self.frame not in FRAMES:
            raise ValueError(f"signal {self.name}: frame {self.frame!r} is not one of {FRAMES}")


def names(signals) -> tuple[str, ...]:
    return tuple(signal.name for signal in signals)


# -- plant inputs: the actuator commands -----------------------------------------------------
THRUST_COMMANDS = tuple(Signal(f"thrust_cmd_{i}", "N", BODY, f"commanded force of thruster T{i}")
                        for i in range(1, 5))
TORQUE_COMMANDS = tuple(Signal(f"tau_cmd_{i}", "N.m", JOINT,
                               f"commanded torque of joint motor {i}") for i in (1, 2))
PLANT_INPUTS = THRUST_COMMANDS + TORQUE_COMMANDS

# -- plant outputs ---------------------------------------------------------------------------
# The quantities the plant's sensors measure, in the order of the measured outputs (and of
# the plant model's measured_values()): name, unit, frame, meaning.
_SENSED = (("x", "m", INERTIAL, "vehicle x"), ("y", "m", INERTIAL, "vehicle y"),
           ("psi", "rad", INERTIAL, "yaw"), ("u", "m/s", BODY, "surge velocity"),
           ("v", "m/s", BODY, "sway velocity"), ("r", "rad/s", BODY, "yaw rate"),
           ("q1", "rad", JOINT, "joint 1 angle"), ("q2", "rad", JOINT, "joint 2 angle"),
           ("dq1", "rad/s", JOINT, "joint 1 rate"), ("dq2", "rad/s", JOINT, "joint 2 rate"))
MEASURED_QUANTITIES = tuple(name for name, _, _, _ in _SENSED)
PLANT_MEASURED = tuple(Signal(f"{name}_m", unit, frame, f"measured {meaning} (sensor lag and "
                              "noise)") for name, unit, frame, meaning in _SENSED)
PLANT_TRUE_STATE = tuple(Signal(name, unit, frame, f"true {meaning}")
                         for name, unit, frame, meaning in _SENSED)
END_EFFECTOR = (Signal("ee_x", "m", TASK, "true end-effector x position"),
                Signal("ee_y", "m", TASK, "true end-effector y position"),
                Signal("ee_vx", "m/s", TASK, "true end-effector x velocity"),
                Signal("ee_vy", "m/s", TASK, "true end-effector y velocity"))
THRUSTS = tuple(Signal(f"thrust_{i}", "N", BODY, f"actual force of thruster T{i}")
                for i in range(1, 5))
TORQUES = tuple(Signal(f"tau_{i}", "N.m", JOINT, f"actual torque of joint motor {i}")
                for i in (1, 2))
KINETIC_ENERGY = Signal("kinetic_energy", "J", NO_FRAME,
                        "kinetic energy of vehicle, links and added fluid mass")
PLANT_TRUE_OUTPUTS = PLANT_TRUE_STATE + END_EFFECTOR + THRUSTS + TORQUES + (KINETIC_ENERGY,)
PLANT_OUTPUTS = PLANT_MEASURED + PLANT_TRUE_OUTPUTS

# -- trajectory outputs: the desired end-effector motion -------------------------------------
TRAJECTORY_OUTPUTS = (Signal("xd", "m", TASK, "desired end-effector x position"),
                      Signal("yd", "m", TASK, "desired end-effector y position"),
                      Signal("vxd", "m/s", TASK, "desired end-effector x velocity"),
                      Signal("vyd", "m/s", TASK, "desired end-effector y velocity"),
                      Signal("axd", "m/s2", TASK, "desired end-effector x acceleration"),
                      Signal("ayd", "m/s2", TASK, "desired end-effector y acceleration"))

# -- controllers: one interface for all four -------------------------------------------------
CONTROLLER_INPUTS = TRAJECTORY_OUTPUTS + PLANT_MEASURED
TASK_FORCE = (Signal("fx_task", "N", TASK, "task-space control force tau_ct, x"),
              Signal("fy_task", "N", TASK, "task-space control force tau_ct, y"))
MEASURED_END_EFFECTOR = (
    Signal("ee_x_m", "m", TASK, "end-effector x computed from the measured state"),
    Signal("ee_y_m", "m", TASK, "end-effector y computed from the measured state"))
DISTURBANCE_ESTIMATE = (
    Signal("dist_est_x", "N", TASK, "estimated lumped disturbance, x (RSIFLC; 0 elsewhere)"),
    Signal("dist_est_y", "N", TASK, "estimated lumped disturbance, y (RSIFLC; 0 elsewhere)"))
CONTROLLER_OUTPUTS = PLANT_INPUTS + TASK_FORCE + MEASURED_END_EFFECTOR + DISTURBANCE_ESTIMATE
