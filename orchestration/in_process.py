"""The closed loop of an SSP system rebuilt in-process from the model library (no FMI).

Given a parameter set's values ("plant.m_v", "controller.Kc", "trajectory.profile", ...), it
builds the objects the FMUs build from the same values, through the same factories
(auvmslib.factories), so that auvmslib.closed_loop.simulate runs the very computation of the
co-simulation without the FMI layer: the floor the benchmark measures FMI overhead from.
"""
from __future__ import annotations

from auvmslib import factories
from auvmslib.controllers import TaskController
from auvmslib.interface import CONTROLLER_COMPONENT, PLANT_COMPONENT, TRAJECTORY_COMPONENT
from auvmslib.plant import AuvmsPlantModel
from auvmslib.trajectory import Trajectory


def _component_values(values: dict[str, object], component: str) -> dict[str, object]:
    prefix = component + "."
    return {key[len(prefix):]: value for key, value in values.items() if key.startswith(prefix)}


def closed_loop_objects(controller: str, values: dict[str, object]
                        ) -> tuple[AuvmsPlantModel, Trajectory, TaskController]:
    """(plant, trajectory, controller) for the registry's `controller` ("rsiflc", ...) and
    the component-qualified parameter values of an SSP parameter set."""
    return (factories.plant_model(_component_values(values, PLANT_COMPONENT)),
            factories.trajectory(_component_values(values, TRAJECTORY_COMPONENT)),
            factories.controller(controller, _component_values(values, CONTROLLER_COMPONENT)))
