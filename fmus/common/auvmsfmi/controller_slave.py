"""Adapter base of the four controller FMUs: the identical interface of interfaces.md.

A concrete controller FMU passes its control law (a class of auvmslib.controllers with a
`Settings` dataclass, whose fields become the FMU's own parameters) to __init__. It must define
that __init__ itself: pythonfmu 0.7.0 crashes the host at the second instantiation of an
adapter module that defines no function at all (tests/test_controllers.py).
"""
from __future__ import annotations

from dataclasses import fields
from operator import itemgetter

from pythonfmu import Fmi2Causality
from pythonfmu.default_experiment import DefaultExperiment

from auvmsfmi.slave import AuvmsSlave
from auvmslib.control import NOMINAL_MODEL_PARAMETERS, TaskControlSettings, \
    TaskSpaceController, nominal_parameters
from auvmslib.controllers import TaskController
from auvmslib.parameters import ParameterError, PlantParameters

DESIRED_INPUTS = (("xd", "m", "desired end-effector x"), ("yd", "m", "desired end-effector y"),
                  ("vxd", "m/s", "desired end-effector x velocity"),
                  ("vyd", "m/s", "desired end-effector y velocity"),
                  ("axd", "m/s2", "desired end-effector x acceleration"),
                  ("ayd", "m/s2", "desired end-effector y acceleration"))
MEASURED_INPUTS = (("x_m", "m", "measured vehicle x"), ("y_m", "m", "measured vehicle y"),
                   ("psi_m", "rad", "measured yaw"), ("u_m", "m/s", "measured surge velocity"),
                   ("v_m", "m/s", "measured sway velocity"), ("r_m", "rad/s", "measured yaw rate"),
                   ("q1_m", "rad", "measured joint 1 angle"), ("q2_m", "rad", "measured joint 2 angle"),
                   ("dq1_m", "rad/s", "measured joint 1 rate"),
                   ("dq2_m", "rad/s", "measured joint 2 rate"))
OUTPUTS = (tuple((f"thrust_cmd_{i}", "N", f"commanded force of thruster T{i}") for i in range(1, 5))
           + (("tau_cmd_1", "N.m", "commanded torque of joint motor 1"),
              ("tau_cmd_2", "N.m", "commanded torque of joint motor 2"),
              ("fx_task", "N", "task-space control force tau_ct, x"),
              ("fy_task", "N", "task-space control force tau_ct, y"),
              ("ee_x_m", "m", "end-effector x computed from the measured state"),
              ("ee_y_m", "m", "end-effector y computed from the measured state"),
              ("dist_est_x", "N", "estimated lumped disturbance, x (RSIFLC; 0 elsewhere)"),
              ("dist_est_y", "N", "estimated lumped disturbance, y (RSIFLC; 0 elsewhere)")))

# The inputs as tuples, read from self.values.
DESIRED_VALUES = itemgetter(*(name for name, _, _ in DESIRED_INPUTS))
MEASURED_VALUES = itemgetter(*(name for name, _, _ in MEASURED_INPUTS))
OUTPUT_NAMES = tuple(name for name, _, _ in OUTPUTS)


class TaskControllerSlave(AuvmsSlave):
    """Task-space controller FMU: trajectory and measured plant state in, commands out."""

    default_experiment = DefaultExperiment(start_time=0.0, stop_time=180.0, step_size=0.01)

    def __init__(self, law, **kwargs):
        super().__init__(**kwargs)
        self.law = law
        inp, out, par = Fmi2Causality.input, Fmi2Causality.output, Fmi2Causality.parameter
        for name, unit, meaning in DESIRED_INPUTS + MEASURED_INPUTS:
            self.declare(name, inp, 0.0, unit, meaning)
        for name, unit, meaning in OUTPUTS:
            self.declare(name, out, 0.0, unit, meaning)
        plant_fields = {f.name: f for f in fields(PlantParameters)}
        for f in (list(fields(self.law.Settings)) + list(fields(TaskControlSettings))
                  + [plant_fields[name] for name in NOMINAL_MODEL_PARAMETERS]):
            description = f.metadata["description"]
            if f.name in plant_fields:
                description = f"nominal model: {description}"
            self.declare(f.name, par, f.default, f.metadata["unit"], description,
                         f.metadata["requirement"])
        self.controller = None

    def _controller_from_parameters(self) -> TaskController:
        def pick(cls):
            return cls(**{f.name: self.values[f.name] for f in fields(cls)})
        try:
            machinery = TaskSpaceController(nominal_parameters(self.values),
                                            pick(TaskControlSettings))
            return TaskController(self.law(pick(self.law.Settings)), machinery)
        except ParameterError as error:
            self.fail(str(error))

    def exit_initialization_mode(self):
        self.controller = self._controller_from_parameters()

    def internal_state(self):
        if self.controller is None:
            return None
        return {name: value.tolist() for name, value in self.controller.get_state().items()}

    def restore_internal_state(self, state):
        controller = None
        if state is not None:
            controller = self._controller_from_parameters()
            controller.set_state(state)
        self.controller = controller

    def step(self, current_time, step_size):
        v = self.values
        out = self.controller.step(DESIRED_VALUES(v), MEASURED_VALUES(v), step_size)
        v.update(zip(OUTPUT_NAMES, (*out.thrust, *out.torque, *out.task_force,
                                    *out.ee_measured, *out.dist_est)))
