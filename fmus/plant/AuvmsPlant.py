"""AuvmsPlant FMU: a thin pythonfmu adapter around auvmslib.plant.AuvmsPlantModel."""
from operator import itemgetter

from auvmsfmi.slave import AuvmsSlave
from auvmslib import factories
from auvmslib.plant import AuvmsPlantModel
from auvmslib.signals import THRUST_COMMANDS, TORQUE_COMMANDS, names

THRUST_CMD_VALUES = itemgetter(*names(THRUST_COMMANDS))  # of self.values
TAU_CMD_VALUES = itemgetter(*names(TORQUE_COMMANDS))


class AuvmsPlant(AuvmsSlave):
    """Planar AUV with a 2R arm: vehicle and link hydrodynamics, thrusters, joint motors,
    sensor dynamics and noise, current and disturbances (docs/interfaces.md)."""

    def make_model(self) -> AuvmsPlantModel:
        return self.from_parameters(factories.plant_model)

    def initial_outputs(self):
        return self._outputs()

    def step(self, current_time, step_size):
        v, model = self.values, self.model
        model.set_commands(THRUST_CMD_VALUES(v), TAU_CMD_VALUES(v))
        model.step(step_size)
        return self._outputs()

    def checkpoint(self):
        return self.model.checkpoint()

    def rollback(self, token):
        self.model.rollback(token)

    def internal_state(self):
        return self.model.snapshot()

    def restore_internal_state(self, state):
        model = self.make_model()
        model.restore(state)
        self.model = model

    def _outputs(self) -> tuple:
        # In the order of the plant's outputs (auvmslib.signals.PLANT_OUTPUTS): measured,
        # true state, end effector, actuators, kinetic energy.
        model = self.model
        (ee, ee_v), (thrust, torque) = model.end_effector(), model.actuator_outputs()
        return (*model.measured_values(), *model.true_measured_values(), *ee, *ee_v, *thrust,
                *torque, model.kinetic_energy())
