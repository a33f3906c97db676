"""The RSIFLC's initial disturbance estimate Upsilon(0) (upsilon0_x, upsilon0_y): the
estimate it starts from, the same in the C law bit for bit, and the transient it makes."""
from __future__ import annotations

import random

import numpy as np
import pytest

from auvmslib import factories
from auvmslib.closed_loop import simulate
from auvmslib.control import TaskControlSettings, TaskSpaceController
from auvmslib.controllers import RsiflcLaw, RsiflcSettings, TaskController
from auvmslib.parameters import PlantParameters

from native_model import same_float
from orchestration.conditions import random_initial_estimates
from test_native_model import native  # noqa: F401  (the fixture: the C model library)


def test_the_estimate_starts_at_upsilon0():
    law = RsiflcLaw(RsiflcSettings(upsilon0_x=0.7, upsilon0_y=-0.3))
    assert law.state["upsilon"] == (0.7, -0.3) and law.state["integral_e"] == (0.0, 0.0)
    assert RsiflcLaw().state["upsilon"] == (0.0, 0.0)
    controller = factories.controller("rsiflc", {"upsilon0_x": 0.7, "upsilon0_y": -0.3})
    plant = factories.plant_model({})
    output = controller.step(factories.trajectory({}).desired_values(0.0),
                             plant.measured_values(), 0.01)
    assert output.dist_est == (0.7, -0.3)   # at rest: taudis_hat(0) = Upsilon(0)


def test_the_c_law_starts_from_the_same_estimate_bit_for_bit(native):
    settings = RsiflcSettings(upsilon0_x=0.8125, upsilon0_y=-0.4375)
    task = TaskControlSettings(model_scale=0.8)
    py = TaskController(RsiflcLaw(settings), TaskSpaceController(PlantParameters(), task))
    c = native.controller("rsiflc", settings, task, PlantParameters())
    rng = random.Random(14)
    desired = [2.5, 0.5, 0.0, 0.0, 0.0, 0.0]
    measured = list(factories.plant_model({}).measured_values())
    for _ in range(200):
        measured = [v + rng.gauss(0, 0.002) for v in measured]
        out = py.step(desired, measured, 0.01)
        expected = [*out.thrust, *out.torque, *out.task_force, *out.ee_measured, *out.dist_est]
        got = native.controller_step(c, desired, measured, 0.01)
        assert all(same_float(a, b) for a, b in zip(got, expected)), (got, expected)


def test_a_random_initial_estimate_is_a_transient_of_a_few_seconds():
    """From +-1 N the estimate converges (M_mu / Gamma: 0.5 to 2.4 s) to the one from zero:
    after 15 s the two runs agree to within 1 % of the initial difference."""
    drawn = {k.split(".", 1)[1]: v for k, v in random_initial_estimates(3).items()}
    runs = {}
    for name, values in (("zero", {}), ("random", drawn)):
        rows = simulate(factories.plant_model({}), factories.trajectory({}),
                        factories.controller("rsiflc", {"model_scale": 0.8, **values}), 15.0, 0.01)
        runs[name] = rows["dist_est"]
    difference = np.abs(runs["random"] - runs["zero"]).max(axis=1)
    initial = max(abs(v) for v in drawn.values())
    assert difference[1] == pytest.approx(initial, rel=1e-9)
    assert difference[-1] < 0.01 * initial
