"""The conditions: the derived parameter sets, the random model's draws (independent per
coefficient, reproducible, log-uniform), the random initial estimates, the initial
end-effector error, and the scenario options on top of a set."""
from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
from scipy import stats

from auvmslib import factories
from auvmslib.control import NOMINAL_MODEL_PARAMETERS
from auvmslib.interface import PARAMETER_SETS
from auvmslib.parameters import PlantParameters
from orchestration import conditions
from orchestration.conditions import (EXACT_MODEL_PARAMETERS, RANDOM_MODEL_CLASSES,
                                      ScenarioOptions, model_factor, random_model,
                                      random_model_overrides, read_parameter_set)
from orchestration.paths import PARAMETER_SET_DIR

COEFFICIENTS = [n for c in RANDOM_MODEL_CLASSES for n in c.parameters]


def _values(component: str, name: str) -> dict[str, str]:
    return {n: v for n, _, v in read_parameter_set(PARAMETER_SET_DIR / f"{component}.{name}.ssv")}


def test_the_derived_parameter_sets_on_disk_are_current():
    """ssp/parameter_sets/ holds exactly what `python -m orchestration.conditions` writes."""
    for name, text in conditions.derived_parameter_sets().items():
        assert (PARAMETER_SET_DIR / name).read_text() == text, \
            f"{name} is stale: run python -m orchestration.conditions"
    on_disk = {p.name for p in PARAMETER_SET_DIR.glob("*.ssv")}
    assert on_disk == {f"{c}.{s}.ssv" for c in ("plant", "controller") for s in PARAMETER_SETS}


def test_each_derived_set_differs_from_the_paper_only_as_stated():
    paper, controller = _values("plant", "paper"), _values("controller", "paper")
    def changed(component, name, base):
        values = _values(component, name)
        assert set(base) <= set(values)
        return {k: v for k, v in values.items() if base.get(k) != v}
    assert changed("plant", "paper_no_noise", paper) == {"noise_enabled": "false"}
    assert changed("plant", "paper_zero_mean_noise", paper) == {"noise_pos_mean": "0.0"}
    assert changed("plant", "random_model", paper) == {"noise_enabled": "false"}
    assert changed("plant", "initial_error", paper) == {
        "noise_enabled": "false", "x0": repr(float(paper["x0"]) - 0.05),
        "y0": repr(float(paper["y0"]) - 0.05)}
    for name in ("paper_no_noise", "paper_zero_mean_noise", "initial_error"):
        assert _values("controller", name) == controller
    drawn = {k: float(v) for k, v in _values("controller", "random_model").items()}
    assert drawn == {k.split(".", 1)[1]: v for k, v in random_model_overrides(1).items()}


def test_a_factor_is_reproducible_and_log_uniform_within_its_spread():
    assert model_factor(7, "m_v", 1.3) == model_factor(7, "m_v", 1.3)
    assert model_factor(7, "m_v", 1.3) != model_factor(8, "m_v", 1.3)
    exponents = np.array([math.log(model_factor(seed, "X_udot", 2.0)) / math.log(2.0)
                          for seed in range(3000)])
    assert exponents.min() >= -1.0 and exponents.max() < 1.0
    assert stats.kstest(exponents, stats.uniform(loc=-1.0, scale=2.0).cdf).pvalue > 1e-3
    # over- and under-estimation by the same ratio are equally likely
    assert abs(np.mean(exponents)) < 0.05 and abs(np.mean(exponents > 0) - 0.5) < 0.05
    assert model_factor(3, "m_v", 1.0) == 1.0
    with pytest.raises(ValueError, match="spread"):
        model_factor(1, "m_v", 0.5)
    with pytest.raises(ValueError, match="seed"):
        model_factor(-1, "m_v", 1.3)


def test_coefficients_are_drawn_independently():
    """Across seeds, the factors of different coefficients are uncorrelated; each comes from
    its own stream, so a draw without some coefficients, or with others added, leaves the
    remaining ones exactly as they were."""
    draws = np.array([[math.log(model_factor(seed, name, 1.3)) for name in COEFFICIENTS]
                      for seed in range(1, 1501)])
    correlation = np.corrcoef(draws.T)
    off_diagonal = correlation[~np.eye(len(COEFFICIENTS), dtype=bool)]
    assert np.abs(off_diagonal).max() < 0.12   # 1500 seeds: |r| of independent ones < 0.1
    full = random_model(5)
    fewer = {}
    for cls in RANDOM_MODEL_CLASSES[1:]:
        for name in cls.parameters:
            fewer[name] = model_factor(5, name, cls.spread) * getattr(PlantParameters(), name)
    assert {k: full[k] for k in fewer} == fewer
    assert len(set(full.values())) == len(full)


def test_the_random_model_covers_the_dynamic_coefficients_and_keeps_kinematics_exact():
    drawn = random_model_overrides(2)
    names = {k.split(".", 1)[1] for k in drawn}
    assert drawn["controller.model_scale"] == 1.0
    assert names - {"model_scale"} == set(COEFFICIENTS)
    assert names <= set(NOMINAL_MODEL_PARAMETERS) | {"model_scale"}
    assert not names & set(EXACT_MODEL_PARAMETERS)
    assert set(COEFFICIENTS) | set(EXACT_MODEL_PARAMETERS) == set(NOMINAL_MODEL_PARAMETERS)
    truth = PlantParameters()
    for name, value in random_model(2).items():
        spread = next(c.spread for c in RANDOM_MODEL_CLASSES if name in c.parameters)
        ratio = value / getattr(truth, name)
        assert 1 / spread <= ratio < spread      # signs kept: X_udot stays negative
    # the hard level widens the dynamic classes only
    hard = random_model(2, conditions.HARD_SPREADS)
    assert hard["r1"] == random_model(2)["r1"] and hard["m_v"] != random_model(2)["m_v"]
    # any controller builds from it (a valid nominal model)
    factories.controller("rsiflc", {k.split(".", 1)[1]: v for k, v in drawn.items()})
    with pytest.raises(ValueError, match="no coefficient class"):
        random_model(1, {"hydrodynamics": 2.0})


def test_random_initial_estimates_are_seeded_and_bounded():
    first = conditions.random_initial_estimates(4)
    assert first == conditions.random_initial_estimates(4)
    assert first != conditions.random_initial_estimates(5)
    assert set(first) == {"controller.upsilon0_x", "controller.upsilon0_y"}
    values = np.array([list(conditions.random_initial_estimates(s, 2.0).values())
                       for s in range(500)])
    assert np.abs(values).max() <= 2.0 and values.std() > 0.9   # uniform on [-2, 2): 1.15
    assert abs(np.corrcoef(values.T)[0, 1]) < 0.15


def test_an_initial_error_starts_the_end_effector_off_the_path_with_the_arm_in_its_pose():
    start = factories.plant_model({})
    (x, y), _ = start.end_effector()
    moved = conditions.initial_error_values(0.05, -0.02, start.settings.x0, start.settings.y0)
    plant = factories.plant_model({k.split(".", 1)[1]: v for k, v in moved.items()})
    (x1, y1), _ = plant.end_effector()
    trajectory = factories.trajectory({})
    xd, yd = trajectory.desired_values(0.0)[:2]
    assert (xd - x1, yd - y1) == pytest.approx((0.05, -0.02), abs=1e-12)
    assert (x - x1, y - y1) == pytest.approx((0.05, -0.02), abs=1e-12)
    assert plant.settings.q1_0 == start.settings.q1_0
    with pytest.raises(ValueError, match="finite"):
        conditions.initial_error_values(math.nan, 0.0, 0.0, 0.0)


def test_scenario_options_give_each_system_what_it_has():
    values = {"plant.x0": 1.5, "plant.y0": -0.15, "plant.m_v": 160.0}
    rsiflc = {"controller.upsilon0_x", "controller.upsilon0_y", "controller.m_v"}
    options = ScenarioOptions(initial_error=(0.01, 0.02), model_seed=3, estimate_seed=9)
    given = options.overrides(values, rsiflc)
    assert given["plant.x0"] == 1.49 and given["plant.y0"] == pytest.approx(-0.17)
    assert given["controller.m_v"] == 160.0 * model_factor(3, "m_v", 1.3)   # the set's truth
    assert given["controller.upsilon0_x"] == conditions.random_initial_estimates(9)[
        "controller.upsilon0_x"]
    without_estimator = options.overrides(values, {"controller.m_v"})
    assert "controller.upsilon0_x" not in without_estimator
    assert ScenarioOptions().overrides(values, rsiflc) == {}
    assert len(options.describe()) == 3 and ScenarioOptions().describe() == []


def test_every_condition_is_described_and_the_default_run_judges_the_claims():
    assert set(conditions.CONDITIONS) == set(PARAMETER_SETS)
    assert conditions.DEFAULT_CONDITIONS[0] == "paper"
    assert set(conditions.DEFAULT_CONDITIONS) <= set(PARAMETER_SETS)
    tags = [conditions.CONDITIONS[c].tag for c in PARAMETER_SETS]
    assert len(set(tags)) == len(tags)
    assert conditions.condition("users_set").title == "users_set"
    assert {f.name for f in fields(conditions.Condition)} >= {"plant", "controller", "purpose"}
