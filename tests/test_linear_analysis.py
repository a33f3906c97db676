"""The PID's stability on this plant: the Routh-Hurwitz condition on the task inertia computed
from the plant's model predicts that the paper's gains are unstable and the tuned gains
stable; the eigenvalues of the linearized closed task loop (ideal and sampled with the lags)
agree; and a closed-loop run does what the linear model predicts."""
from __future__ import annotations

import numpy as np
import pytest

from auvmslib import factories, linear_analysis as la, tuning
from auvmslib.closed_loop import simulate
from auvmslib.dynamics import AuvmsDynamics, end_effector_jacobian
from auvmslib.interface import CONFIGURATIONS, PID_TUNED
from auvmslib.parameters import PlantParameters
from auvmslib.spd5 import PACKED_INDEX

PLANT = PlantParameters()
REST = tuning.rest_configuration()
PAPER_GAINS = {"KP": 2.5, "KI": 3.5, "KD": 1.0}
TUNED_GAINS = dict(CONFIGURATIONS[PID_TUNED].parameters)
STEP = 0.01


def _unpacked(packed) -> np.ndarray:
    m = np.zeros((5, 5))
    for value, (i, j) in zip(packed, PACKED_INDEX):
        m[i, j] = m[j, i] = value
    return m


def test_task_inertia_is_that_of_the_plant_model():
    """(J M^-1 J^T)^-1 from the plant's mass matrix and Jacobian with numpy's dense algebra
    equals the controllers' scalar machinery; at the rest pose its eigenvalues are the light
    direction (the arm across link 2) and the heavy one (dragging the vehicle)."""
    mass, _ = AuvmsDynamics(PLANT).terms(REST, (0.0,) * 5)
    jacobian = end_effector_jacobian(PLANT, REST)
    dense = np.linalg.inv(jacobian @ np.linalg.solve(_unpacked(mass), jacobian.T))
    np.testing.assert_allclose(la.task_inertia_matrix(PLANT, REST), dense, rtol=1e-12)
    light, heavy = la.task_inertia_eigenvalues(PLANT, REST)
    assert light == pytest.approx(1.3437, abs=1e-3) and heavy == pytest.approx(6.0958, abs=1e-3)
    # the uniform 80 % model is exactly 0.8 of it: a pure gain error
    np.testing.assert_allclose(la.task_inertia_matrix(PLANT.scaled(0.8), REST), 0.8 * dense,
                               rtol=1e-12)


def test_routh_hurwitz_agrees_with_the_roots():
    rng = np.random.default_rng(3)
    for a3, a2, a1, a0 in rng.uniform(0.01, 10.0, (500, 4)):
        stable = bool(np.all(np.roots([a3, a2, a1, a0]).real < 0))
        assert la.cubic_is_hurwitz(a3, a2, a1, a0) == stable
    assert not la.cubic_is_hurwitz(1.0, -1.0, 1.0, 1.0)
    assert la.pid_inertia_limit(2.5, 3.5, 1.0) == pytest.approx(2.5 / 3.5)
    assert la.pid_inertia_limit(1.0, 0.0, 1.0) == float("inf")


@pytest.mark.parametrize("gains, stable", [(PAPER_GAINS, False), (TUNED_GAINS, True)])
def test_routh_limit_on_the_plants_inertia_predicts_the_eigenvalues(gains, stable):
    """Per direction: stable iff Lambda_i < KP KD / KI; the ideal 6x6 loop with the full 2x2
    inertia has exactly the per-direction poles (scalar gains split along its eigenvectors)."""
    KP, KI, KD = gains["KP"], gains["KI"], gains["KD"]
    inertia = la.task_inertia_matrix(PLANT, REST)
    limit = la.pid_inertia_limit(KP, KI, KD)
    eigen = np.linalg.eigvalsh(inertia)
    assert all((m < limit) == stable for m in eigen)
    axis = np.concatenate([la.pid_axis_poles(m, KP, KI, KD) for m in eigen])
    ideal = la.eigenvalues_by_real_part(la.pid_task_loop_matrix(inertia, KP, KI, KD))
    assert (axis.real.max() < 0) == stable and (ideal.real.max() < 0) == stable
    np.testing.assert_allclose(np.sort_complex(axis), np.sort_complex(ideal), atol=1e-9)
    if not stable:
        assert ideal[0].real == pytest.approx(0.2753, abs=1e-3)   # the heavy direction
        assert eigen.min() / limit > 1.8                          # both directions unstable


def test_pole_placement_puts_a_triple_pole_and_the_tuned_gains_follow_from_the_model():
    gains = tuning.pole_placement_pid(2.0, 3.0)
    np.testing.assert_allclose(la.pid_axis_poles(2.0, gains["KP"], gains["KI"], gains["KD"]),
                               [-3.0] * 3, atol=2e-4)
    m = np.sqrt(np.prod(la.task_inertia_eigenvalues(PLANT, REST)))
    assert tuning.geometric_mean_inertia(tuning.task_inertia(PLANT, REST)) == pytest.approx(m)
    assert TUNED_GAINS == pytest.approx(tuning.pole_placement_pid(m, tuning.TUNED_PID_POLE))
    assert TUNED_GAINS == pytest.approx({"KP": 34.34, "KI": 22.90, "KD": 17.17}, abs=0.01)
    assert la.pid_inertia_limit(**{k: TUNED_GAINS[k] for k in ("KP", "KI", "KD")}) == \
        pytest.approx(9 * m)
    with pytest.raises(ValueError, match="inertia > 0"):
        tuning.pole_placement_pid(0.0, 2.0)


def _sampled(gains, model_scale=0.8, **plant):
    loop = la.set_point_loop(factories.plant_model(plant),
                             factories.controller("pid", {**gains, "model_scale": model_scale}),
                             STEP)
    return loop, la.sampled_loop_jacobian(loop)


def test_the_set_point_is_an_equilibrium_of_the_sampled_loop():
    loop, _ = _sampled(PAPER_GAINS)
    fresh = la.set_point_loop(factories.plant_model({}),
                              factories.controller("pid", {"model_scale": 0.8}), STEP)
    np.testing.assert_allclose(fresh(fresh.start), fresh.start, rtol=0, atol=1e-12)
    assert len(fresh.start) == 34 and len(loop.names) == 34
    no_lags = la.set_point_loop(factories.plant_model({"T_motor": 0.0}),
                                factories.controller("pid", {}), STEP)
    assert len(no_lags.start) == 32 and "tau_1" not in no_lags.names


@pytest.mark.parametrize("gains, stable", [(PAPER_GAINS, False), (TUNED_GAINS, True)])
def test_the_sampled_loop_with_the_lags_agrees_with_the_routh_prediction(gains, stable):
    for scale in (1.0, 0.8):
        _, jacobian = _sampled(gains, scale)
        poles = la.loop_poles(jacobian, STEP)
        assert (poles[0].real < 0) == stable, poles[:3]
        if not stable:   # sampling and lags add a little growth to the ideal +0.275
            assert 0.28 < poles[0].real < 0.31
        else:
            assert la.oscillatory_damping(poles) >= tuning.TUNED_PID_MIN_DAMPING


def test_the_tuned_pole_is_the_largest_whole_number_that_keeps_the_damping():
    damping = {}
    for pole in (2.0, 3.0):
        _, jacobian = _sampled(tuning.tuned_pid_gains(pole=pole))
        damping[pole] = la.oscillatory_damping(la.loop_poles(jacobian, STEP))
    assert tuning.TUNED_PID_POLE == 2.0
    assert damping[2.0] >= tuning.TUNED_PID_MIN_DAMPING > damping[3.0]


@pytest.mark.parametrize("gains", [PAPER_GAINS, TUNED_GAINS], ids=["paper", "tuned"])
def test_a_closed_loop_run_does_what_the_linearized_loop_predicts(gains):
    """A set-point hold from an end-effector error of 1 um (the vehicle moved): the simulated
    error equals the linear model's prediction J^k dx0, growing for the paper's gains at the
    predicted rate and decaying for the tuned ones."""
    offset = 1e-6
    start = factories.plant_model({})
    (x_ee, y_ee), _ = start.end_effector()
    plant = factories.plant_model({"x0": start.settings.x0 - offset})
    trajectory = factories.trajectory({"profile": 3, "setpoint_x": x_ee, "setpoint_y": y_ee})
    controller = factories.controller("pid", {**gains, "model_scale": 0.8})
    rows = simulate(plant, trajectory, controller, 20.0, STEP)
    error = rows["desired"][:, 0] - rows["ee"][:, 0]

    loop, jacobian = _sampled(gains)
    dx = np.zeros(len(loop.start))
    dx[:26] = factories.plant_model({"x0": start.settings.x0 - offset}).state - start.state
    ee_x = end_effector_jacobian(PLANT, loop.start[:5])[0]   # d ee_x / d q
    predicted = []
    for _ in range(len(error)):
        predicted.append(-ee_x @ dx[:5])
        dx = jacobian @ dx
    predicted = np.array(predicted)
    for t in (5.0, 10.0, 15.0, 20.0):
        k = int(round(t / STEP))
        window = slice(k - 100, k + 1)     # the envelope over the last second
        assert np.abs(error[window]).max() == pytest.approx(np.abs(predicted[window]).max(),
                                                            rel=0.02, abs=1e-11)
    early, late = np.abs(error[500:700]).max(), np.abs(error[1800:2001]).max()
    rate = np.log(late / early) / 13.0
    unstable = [s.real for s in la.loop_poles(jacobian, STEP) if s.real > 0]
    if gains is PAPER_GAINS:   # two unstable pairs, +0.295 (heavy) and +0.26 (light)
        assert len(unstable) == 4 and late > 50 * offset
        assert min(unstable) - 0.02 < rate < max(unstable)
    else:
        assert not unstable and late < 1e-3 * offset
