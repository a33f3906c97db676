"""Model objects from parameter values: the one way the FMU adapters, the in-process closed
loop (orchestration/in_process.py) and the tests build the plant, a controller and the
trajectory, so that all of them compute the same thing from the same values.

Each factory takes a mapping from the names of the FMU's parameters
(auvmslib.interface.fmu_variables) to values: a missing name takes its default, an unknown
name is an UnknownParameterError that names it, a meaningless value a ParameterError.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields, replace

from .control import NOMINAL_MODEL_PARAMETERS, TaskControlSettings, TaskSpaceController
from .controllers import TaskController
from .interface import (CONTROLLERS, PLANT, TRAJECTORY, controller_parameters, parameter_names,
                        plant_parameters, trajectory_parameters)
from .parameters import PlantParameters
from .plant import AuvmsPlantModel, PlantSettings
from .trajectory import Trajectory, TrajectorySettings

_PLANT_PARAMETERS = parameter_names(plant_parameters())
_TRAJECTORY_PARAMETERS = parameter_names(trajectory_parameters())


class UnknownParameterError(ValueError):
    """Parameter names that the model does not have."""


def _check_names(values: Mapping[str, object], known: frozenset[str], what: str) -> None:
    unknown = [name for name in values if name not in known]
    if unknown:
        raise UnknownParameterError(f"{what} has no parameter "
                                    f"{', '.join(repr(name) for name in unknown)}")


def _settings(cls, values: Mapping[str, object]):
    """The dataclass `cls` with its defaults replaced by those of `values` it has."""
    return cls(**{f.name: values[f.name] for f in fields(cls) if f.name in values})


def plant_model(values: Mapping[str, object] = {}) -> AuvmsPlantModel:
    """The plant (AuvmsPlant's parameters)."""
    _check_names(values, _PLANT_PARAMETERS, PLANT.name)
    return AuvmsPlantModel(_settings(PlantParameters, values), _settings(PlantSettings, values))


def trajectory(values: Mapping[str, object] = {}) -> Trajectory:
    """The desired motion (TaskTrajectory's parameters)."""
    _check_names(values, _TRAJECTORY_PARAMETERS, TRAJECTORY.name)
    return Trajectory(_settings(TrajectorySettings, values))


def controller(law: str | type, values: Mapping[str, object] = {}) -> TaskController:
    """A controller: `law` is a key of the registry ("rsiflc", ...) or a control-law class;
    `values` holds the parameters of its FMU (the law's gains, the shared settings, the
    nominal model's plant parameters)."""
    if isinstance(law, str):
        law = CONTROLLERS[law].law
    _check_names(values, parameter_names(controller_parameters(law)),
                 f"a controller with the {law.__name__}")
    nominal = replace(PlantParameters(), **{name: values[name] for name in
                                            NOMINAL_MODEL_PARAMETERS if name in values})
    return TaskController(law(_settings(law.Settings, values)),
                          TaskSpaceController(nominal, _settings(TaskControlSettings, values)))
