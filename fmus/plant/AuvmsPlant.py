"""AuvmsPlant FMU: a thin pythonfmu adapter around auvmslib.plant.AuvmsPlantModel."""
from dataclasses import fields
from operator import itemgetter

from pythonfmu import Fmi2Causality
from pythonfmu.default_experiment import DefaultExperiment

from auvmsfmi.slave import AuvmsSlave
from auvmslib.parameters import ParameterError, PlantParameters
from auvmslib.plant import MEASURED, AuvmsPlantModel, PlantSettings

MEASURED_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s", "rad", "rad", "rad/s", "rad/s")
THRUST_CMD_VALUES = itemgetter(*(f"thrust_cmd_{i}" for i in range(1, 5)))  # of self.values
TAU_CMD_VALUES = itemgetter("tau_cmd_1", "tau_cmd_2")
MEASURED_OUTPUTS = tuple(f"{name}_m" for name in MEASURED)
THRUST_OUTPUTS = tuple(f"thrust_{i}" for i in range(1, 5))
MEASURED_MEANING = ("vehicle x", "vehicle y", "yaw", "surge velocity", "sway velocity",
                    "yaw rate", "joint 1 angle", "joint 2 angle", "joint 1 rate", "joint 2 rate")


class AuvmsPlant(AuvmsSlave):
    """Planar AUV with a 2R arm: vehicle and link hydrodynamics, thrusters, joint motors,
    sensor dynamics and noise, current and disturbances (interfaces.md)."""

    description = ("Planar autonomous underwater vehicle-manipulator system (3-DOF vehicle, "
                   "2-link arm) with actuator, sensor and fluid dynamics")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=180.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        inp, out, par = Fmi2Causality.input, Fmi2Causality.output, Fmi2Causality.parameter
        for i in range(1, 5):
            self.declare(f"thrust_cmd_{i}", inp, 0.0, "N", f"commanded force of thruster T{i}")
        for i in (1, 2):
            self.declare(f"tau_cmd_{i}", inp, 0.0, "N.m", f"commanded torque of joint motor {i}")
        for name, unit, meaning in zip(MEASURED, MEASURED_UNITS, MEASURED_MEANING):
            self.declare(f"{name}_m", out, 0.0, unit, f"measured {meaning} (sensor lag and noise)")
        for name, unit, meaning in zip(MEASURED, MEASURED_UNITS, MEASURED_MEANING):
            self.declare(name, out, 0.0, unit, f"true {meaning}")
        for axis in ("x", "y"):
            self.declare(f"ee_{axis}", out, 0.0, "m", f"true end-effector {axis} position")
        for axis in ("x", "y"):
            self.declare(f"ee_v{axis}", out, 0.0, "m/s", f"true end-effector {axis} velocity")
        for i in range(1, 5):
            self.declare(f"thrust_{i}", out, 0.0, "N", f"actual force of thruster T{i}")
        for i in (1, 2):
            self.declare(f"tau_{i}", out, 0.0, "N.m", f"actual torque of joint motor {i}")
        self.declare("kinetic_energy", out, 0.0, "J",
                     "kinetic energy of vehicle, links and added fluid mass")
        for settings_class in (PlantSettings, PlantParameters):
            for f in fields(settings_class):
                self.declare(f.name, par, f.default, f.metadata["unit"],
                             f.metadata["description"], f.metadata["requirement"])
        self.model = None

    def _model_from_parameters(self) -> AuvmsPlantModel:
        def pick(cls):
            return cls(**{f.name: self.values[f.name] for f in fields(cls)})
        try:
            return AuvmsPlantModel(pick(PlantParameters), pick(PlantSettings))
        except ParameterError as error:
            self.fail(str(error))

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
        model, v = self.model, self.values
        v.update(zip(MEASURED_OUTPUTS, model.measured_values()))
        v.update(zip(MEASURED, model.true_measured_values()))
        (v["ee_x"], v["ee_y"]), (v["ee_vx"], v["ee_vy"]) = model.end_effector()
        thrust, torque = model.actuator_outputs()
        v.update(zip(THRUST_OUTPUTS, thrust))
        v["tau_1"], v["tau_2"] = torque
        v["kinetic_energy"] = model.kinetic_energy()
