"""AuvmsPlant FMU: a thin pythonfmu adapter around auvmslib.plant.AuvmsPlantModel."""
from operator import itemgetter

from auvmsfmi.slave import AuvmsSlave
from auvmslib import factories
from auvmslib.plant import AuvmsPlantModel
from auvmslib.signals import PLANT_OUTPUTS, THRUST_COMMANDS, TORQUE_COMMANDS, names

THRUST_CMD_VALUES = itemgetter(*names(THRUST_COMMANDS))  # of self.values
TAU_CMD_VALUES = itemgetter(*names(TORQUE_COMMANDS))
OUTPUT_NAMES = names(PLANT_OUTPUTS)


class AuvmsPlant(AuvmsSlave):
    """Planar AUV with a 2R arm: vehicle and link hydrodynamics, thrusters, joint motors,
    sensor dynamics and noise, current and disturbances (docs/interfaces.md)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.model = None

    def _model_from_parameters(self) -> AuvmsPlantModel:
        return self.from_parameters(factories.plant_model)

    def exit_initialization_mode(self):
        self.model = self._model_from_parameters()
        self._publish()

    def internal_state(self):
        return None if self.model is None else self.model.snapshot()

    def restore_internal_state(self, state):
        model = None
        if state is not None:
            model = self._model_from_parameters()
            model.restore(state)
        self.model = model

    def step(self, current_time, step_size):
        v = self.values
        self.model.set_commands(THRUST_CMD_VALUES(v), TAU_CMD_VALUES(v))
        self.model.step(step_size)
        self._publish()

    def _publish(self):
        # The outputs in their table order: measured, true state, end effector, actuators,
        # kinetic energy.
        model = self.model
        (ee, ee_v), (thrust, torque) = model.end_effector(), model.actuator_outputs()
        self.values.update(zip(OUTPUT_NAMES, (*model.measured_values(),
                                              *model.true_measured_values(), *ee, *ee_v,
                                              *thrust, *torque, model.kinetic_energy())))
