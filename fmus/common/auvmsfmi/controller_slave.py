"""Adapter base of the four controller FMUs: the one interface of docs/interfaces.md.

A concrete controller FMU is named as in the controller registry (auvmslib.interface.
CONTROLLERS) and passes its key to __init__; its law's Settings, the shared settings and the
nominal model are the FMU's parameters (auvmslib.interface.controller_parameters). It must
define that __init__ itself: pythonfmu 0.7.0 crashes the host at the second instantiation of
an adapter module that defines no function at all (tests/test_controllers.py).
"""
from __future__ import annotations

from operator import itemgetter

from auvmsfmi.slave import AuvmsSlave
from auvmslib import factories
from auvmslib.controllers import TaskController
from auvmslib.signals import PLANT_MEASURED, TRAJECTORY_OUTPUTS, names

# The inputs as tuples, read from self.values.
DESIRED_VALUES = itemgetter(*names(TRAJECTORY_OUTPUTS))
MEASURED_VALUES = itemgetter(*names(PLANT_MEASURED))


class TaskControllerSlave(AuvmsSlave):
    """Task-space controller FMU: trajectory and measured plant state in, commands out.
    Before the first step the outputs are 0 (docs/interfaces.md: the commands of a step are
    published at its end)."""

    def __init__(self, key: str, **kwargs):
        super().__init__(**kwargs)
        self.key = key

    def make_model(self) -> TaskController:
        return self.from_parameters(factories.controller, self.key)

    def step(self, current_time, step_size):
        v = self.values
        out = self.model.step(DESIRED_VALUES(v), MEASURED_VALUES(v), step_size)
        return (*out.thrust, *out.torque, *out.task_force, *out.ee_measured, *out.dist_est)

    def checkpoint(self):
        return self.model.checkpoint()

    def rollback(self, token):
        self.model.rollback(token)

    def internal_state(self):
        return self.model.get_state()

    def restore_internal_state(self, state):
        controller = self.make_model()
        controller.set_state(state)
        self.model = controller
