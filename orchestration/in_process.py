"""The closed loop of an SSP system rebuilt in-process from the model libraries (no FMI).

Given a parameter set's values ("plant.m_v", "controller.Kc", "trajectory.profile", ...), it
builds the objects the FMUs would build from the same values, so that
auvmslib.closed_loop.simulate runs the very computation of the co-simulation without the FMI
layer: the floor the benchmark measures FMI overhead from.
"""
from __future__ import annotations

import sys
from dataclasses import fields

from orchestration.bootstrap import PROJECT_ROOT

# The model libraries, as the FMUs bundle them (import them from here, not from an FMU).
LIBRARY_DIR = str(PROJECT_ROOT / "fmus" / "common")
if LIBRARY_DIR not in sys.path:
    sys.path.insert(0, LIBRARY_DIR)

from auvmslib.control import TaskControlSettings, TaskSpaceController, nominal_parameters
from auvmslib.controllers import LAWS, TaskController
from auvmslib.parameters import PlantParameters
from auvmslib.plant import AuvmsPlantModel, PlantSettings
from auvmslib.trajectory import Trajectory, TrajectorySettings


def _component_values(values: dict[str, object], component: str) -> dict[str, object]:
    prefix = component + "."
    return {key[len(prefix):]: value for key, value in values.items() if key.startswith(prefix)}


def _pick(cls, values: dict[str, object]):
    """An instance of the dataclass `cls` from the defaults overridden by `values`."""
    return cls(**{f.name: values[f.name] for f in fields(cls) if f.name in values})


def closed_loop_objects(law: str, values: dict[str, object]):
    """(plant, trajectory, controller) for control law `law` ("rsiflc", ...) and the
    component-qualified parameter values of an SSP parameter set."""
    plant_values = _component_values(values, "plant")
    controller_values = _component_values(values, "controller")
    plant = AuvmsPlantModel(_pick(PlantParameters, plant_values),
                            _pick(PlantSettings, plant_values))
    trajectory = Trajectory(_pick(TrajectorySettings, _component_values(values, "trajectory")))
    model = {f.name: getattr(PlantParameters(), f.name) for f in fields(PlantParameters)}
    model.update({k: v for k, v in controller_values.items() if k in model})
    law_class = LAWS[law]
    controller = TaskController(law_class(_pick(law_class.Settings, controller_values)),
                                TaskSpaceController(nominal_parameters(model),
                                                    _pick(TaskControlSettings, controller_values)))
    return plant, trajectory, controller
