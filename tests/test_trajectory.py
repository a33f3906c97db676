"""Desired trajectories: auvmslib.trajectory against the corrected eqs. (47)-(48), and the
TaskTrajectory FMU through FMPy against the library."""
import math
from decimal import Decimal

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from auvmslib.parameters import ParameterError
from auvmslib.trajectory import (JOINT_TOLERANCE, Profile, Trajectory,
                                 TrajectorySettings)
from orchestration.build import build_fmu, is_stale
from orchestration.paths import fmu_path

LOOP = Trajectory()
JOINTS = (30.0, 60.0, 90.0, 120.0, 150.0)
# The points the paper's text says the loop passes through (docs/paper.md).
LOOP_POINTS = {0.0: (2.5, 0.5), 30.0: (2.5, 2.5), 60.0: (1.7, 1.7), 90.0: (0.9, 0.9),
               120.0: (-1.5, 3.0), 150.0: (-1.5, -0.5), 180.0: (2.5, 0.5)}
ARC_SPEED = 0.8 * math.radians(3.0)  # radius 0.8 m at 3 deg/s


def cosd(angle):
    return math.cos(math.radians(angle))


def sind(angle):
    return math.sin(math.radians(angle))


def corrected_paper_x(t):
    """Eq. (47) transcribed with degrees and the exact cubic coefficients."""
    if t <= 30:
        return 2.5
    if t <= 60:
        return 2.5 + 0.8 * cosd(90 + 3 * (t - 30))
    if t <= 90:
        return 1.7 + 0.8 * cosd(-3 * (t - 60)) - 0.8
    if t <= 120:
        return 0.9 - (7.2 / 900) * (t - 90) ** 2 + (4.8 / 27000) * (t - 90) ** 3
    if t <= 150:
        return -1.5
    return -1.5 + (12 / 900) * (t - 150) ** 2 - (8 / 27000) * (t - 150) ** 3


def corrected_paper_y(t):
    """Eq. (48) likewise; the last segment with 2/27000 = 7.4074e-5 (printed 7.4074e-4)."""
    if t <= 30:
        return 0.5 + (6 / 900) * t ** 2 - (4 / 27000) * t ** 3
    if t <= 60:
        return 2.5 + 0.8 * sind(90 + 3 * (t - 30)) - 0.8
    if t <= 90:
        return 1.7 + 0.8 * sind(-3 * (t - 60))
    if t <= 120:
        return 0.9 + (6.3 / 900) * (t - 90) ** 2 - (4.2 / 27000) * (t - 90) ** 3
    if t <= 150:
        return 3.0 - (10.5 / 900) * (t - 120) ** 2 + (7 / 27000) * (t - 120) ** 3
    return -0.5 + (3 / 900) * (t - 150) ** 2 - (2 / 27000) * (t - 150) ** 3


def test_exact_coefficients_match_the_printed_ones_to_their_last_digit():
    printed = {"0.0067": 6 / 900, "1.4815e-4": 4 / 27000, "0.0080": 7.2 / 900,
               "1.778e-4": 4.8 / 27000, "0.0070": 6.3 / 900, "1.555e-4": 4.2 / 27000,
               "0.0117": 10.5 / 900, "2.592e-4": 7 / 27000, "0.0133": 12 / 900,
               "2.96e-4": 8 / 27000, "0.0033": 3 / 900, "7.4074e-5": 2 / 27000}
    for shown, exact in printed.items():
        last_digit = 10.0 ** Decimal(shown).as_tuple().exponent
        assert abs(exact - float(shown)) < last_digit, shown
    # The paper prints the last y coefficient as 7.4074e-4: ten times the consistent value.
    assert abs(2 / 27000 - 7.4074e-4) > 6e-4


def test_loop_passes_through_the_stated_points_at_rest_where_blends_meet():
    for t, point in LOOP_POINTS.items():
        np.testing.assert_allclose(LOOP.desired(t).position, point, rtol=0, atol=1e-14)
    for t in (0.0, 120.0, 150.0, 180.0):  # blend meets blend or a hold: at rest
        np.testing.assert_allclose(LOOP.desired(t).velocity, 0.0, atol=1e-15)


def test_loop_equals_the_corrected_paper_equations_at_random_times():
    rng = np.random.default_rng(47)
    for t in rng.uniform(0.0, 180.0, 500):
        np.testing.assert_allclose(LOOP.desired(t).position,
                                   (corrected_paper_x(t), corrected_paper_y(t)),
                                   rtol=0, atol=1e-12)


def test_arcs_have_the_stated_centres_radii_and_angles():
    rng = np.random.default_rng(48)
    arcs = ((30.0, (2.5, 1.7), 90.0, +3.0), (60.0, (0.9, 1.7), 0.0, -3.0))
    for start, centre, start_angle, rate in arcs:
        for t in rng.uniform(start, start + 30.0, 50):
            motion = LOOP.desired(t)
            radius_vector = motion.position - centre
            assert np.linalg.norm(radius_vector) == pytest.approx(0.8, abs=1e-12)
            angle = math.degrees(math.atan2(radius_vector[1], radius_vector[0]))
            assert (angle - start_angle - rate * (t - start) + 180) % 360 - 180 == pytest.approx(
                0.0, abs=1e-9)
            assert np.linalg.norm(motion.velocity) == pytest.approx(ARC_SPEED, rel=1e-12)
            assert np.dot(motion.velocity, radius_vector) == pytest.approx(0.0, abs=1e-15)
            np.testing.assert_allclose(motion.acceleration,
                                       -math.radians(rate) ** 2 * radius_vector, atol=1e-15)


def test_derivatives_agree_with_finite_differences_away_from_joints():
    rng = np.random.default_rng(1)
    settings = (TrajectorySettings(), TrajectorySettings(profile=Profile.CIRCLE))
    h = 1e-4
    for trajectory in map(Trajectory, settings):
        for t in rng.uniform(0.01, 179.99, 300):
            if min(abs(t - joint) for joint in JOINTS) < 10 * h:
                continue
            before, now, after = (trajectory.desired(t + d) for d in (-h, 0.0, h))
            np.testing.assert_allclose((after.position - before.position) / (2 * h),
                                       now.velocity, rtol=0, atol=1e-9)
            np.testing.assert_allclose((after.velocity - before.velocity) / (2 * h),
                                       now.acceleration, rtol=0, atol=1e-9)


def test_position_continuous_at_every_joint_velocity_jumps_at_30_and_90_only():
    eps = 1e-7
    for joint in (0.0, *JOINTS, 180.0):
        left, right = LOOP.desired(joint - eps), LOOP.desired(joint + eps)
        np.testing.assert_allclose(left.position, right.position, rtol=0, atol=1e-8)
        jump = np.linalg.norm(right.velocity - left.velocity)
        assert jump == pytest.approx(ARC_SPEED if joint in (30.0, 90.0) else 0.0, abs=1e-8)


def test_joint_takes_the_later_segment_also_within_rounding():
    arc_start = np.array([-ARC_SPEED, 0.0])
    for t in (30.0, 29.999999999999996, 30.0 + 1e-12, 30.0 - 0.5 * JOINT_TOLERANCE):
        np.testing.assert_allclose(LOOP.desired(t).velocity, arc_start, atol=1e-11)
    np.testing.assert_allclose(LOOP.desired(30.0 - 1e-6).velocity, 0.0, atol=1e-7)
    for t in (90.0, 90.0 - 1e-13):
        np.testing.assert_allclose(LOOP.desired(t).velocity, 0.0, atol=1e-13)
    np.testing.assert_allclose(LOOP.desired(90.0 - 1e-6).velocity, (-ARC_SPEED, 0.0),
                               atol=1e-8)


def test_loop_holds_before_start_and_after_end():
    for t in (-100.0, -1e-3, 180.0, 180.0 - 1e-12, 200.0, 1e6):
        motion = LOOP.desired(t)
        np.testing.assert_array_equal(motion.position, (2.5, 0.5))
        np.testing.assert_array_equal(motion.velocity, 0.0)
        np.testing.assert_array_equal(motion.acceleration, 0.0)


def test_circle_default_starts_at_loop_start_counter_clockwise_with_its_period():
    circle = Trajectory(TrajectorySettings(profile=Profile.CIRCLE))
    omega = 2 * math.pi / 60.0
    start = circle.desired(0.0)
    np.testing.assert_allclose(start.position, (2.5, 0.5), atol=1e-15)
    np.testing.assert_allclose(start.velocity, (0.0, 0.5 * omega), atol=1e-15)  # CCW
    np.testing.assert_allclose(circle.desired(15.0).position, (2.0, 1.0), atol=1e-14)
    for t in np.linspace(-20.0, 170.0, 39):
        motion = circle.desired(t)
        np.testing.assert_allclose(circle.desired(t + 60.0).position, motion.position,
                                   atol=1e-12)
        assert np.linalg.norm(motion.position - (2.0, 0.5)) == pytest.approx(0.5, abs=1e-14)
        np.testing.assert_allclose(motion.acceleration,
                                   -omega**2 * (motion.position - (2.0, 0.5)), atol=1e-15)


def test_circle_and_setpoint_parameters_are_used():
    circle = Trajectory(TrajectorySettings(profile=2, circle_centre_x=-1.0, circle_centre_y=3.0,
                                           circle_radius=2.0, circle_period=8.0))
    np.testing.assert_allclose(circle.desired(2.0).position, (-1.0, 5.0), atol=1e-14)
    np.testing.assert_allclose(circle.desired(2.0).velocity, (-2.0 * math.pi / 4, 0.0),
                               atol=1e-14)
    for settings, point in ((TrajectorySettings(profile=3), (2.6, 0.6)),
                            (TrajectorySettings(profile=3, setpoint_x=-1.0, setpoint_y=0.25),
                             (-1.0, 0.25))):
        for t in (-5.0, 0.0, 33.3, 500.0):
            motion = Trajectory(settings).desired(t)
            np.testing.assert_array_equal(motion.position, point)
            np.testing.assert_array_equal(motion.velocity, 0.0)
            np.testing.assert_array_equal(motion.acceleration, 0.0)


@pytest.mark.parametrize("changes, message", [
    ({"profile": 4}, r"profile = 4 is invalid: it must be one of 1 \(paper loop\), 2 \(circle\)"),
    ({"profile": 0}, r"profile = 0"),
    ({"circle_radius": 0.0}, r"circle_radius = 0.0 is invalid: it must be a finite number > 0"),
    ({"circle_period": -60.0}, r"circle_period = -60.0 is invalid"),
    ({"setpoint_y": math.inf}, r"setpoint_y = inf is invalid: it must be a finite number"),
])
def test_bad_settings_are_refused_with_their_name(changes, message):
    with pytest.raises(ParameterError, match=message):
        TrajectorySettings(**changes)


# -- the FMU --------------------------------------------------------------------------------

OUTPUT_UNITS = {"xd": "m", "yd": "m", "vxd": "m/s", "vyd": "m/s", "axd": "m/s2", "ayd": "m/s2"}


@pytest.fixture(scope="module")
def fmu():
    if is_stale("TaskTrajectory"):
        build_fmu("TaskTrajectory")
    return str(fmu_path("TaskTrajectory"))


def library_outputs(trajectory, t):
    return np.concatenate(trajectory.desired(t))


def fmu_outputs(result):
    return np.column_stack([result[name] for name in OUTPUT_UNITS])


def test_fmu_validates_and_declares_the_interface(fmu):
    assert validate_fmu(fmu) == []
    description = fmpy.read_model_description(fmu)
    by_name = {v.name: v for v in description.modelVariables}
    for name, unit in OUTPUT_UNITS.items():
        assert (by_name[name].causality, by_name[name].type, by_name[name].unit) == (
            "output", "Real", unit)
    profile = by_name["profile"]
    assert (profile.causality, profile.type, profile.start) == ("parameter", "Integer", "1")
    for name, unit in (("circle_centre_x", "m"), ("circle_radius", "m"), ("circle_period", "s"),
                       ("setpoint_x", "m"), ("setpoint_y", "m")):
        assert (by_name[name].causality, by_name[name].unit) == ("parameter", unit)
    experiment = description.defaultExperiment
    assert (float(experiment.startTime), float(experiment.stopTime),
            float(experiment.stepSize)) == (0.0, 180.0, 0.01)


def test_fmu_equals_library_over_the_default_experiment(fmu):
    result = fmpy.simulate_fmu(fmu, output_interval=0.01)
    assert len(result) == 18001 and result["time"][-1] == pytest.approx(180.0)
    expected = np.array([library_outputs(LOOP, t) for t in result["time"]])
    np.testing.assert_allclose(fmu_outputs(result), expected, rtol=0, atol=1e-12)


def test_fmu_circle_from_a_later_start_time(fmu):
    parameters = {"profile": 2, "circle_radius": 0.3, "circle_period": 10.0}
    result = fmpy.simulate_fmu(fmu, start_values=parameters, start_time=5.0, stop_time=7.0,
                               output_interval=0.25)
    circle = Trajectory(TrajectorySettings(**parameters))
    assert result["time"][0] == 5.0
    expected = np.array([library_outputs(circle, t) for t in result["time"]])
    np.testing.assert_allclose(fmu_outputs(result), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("start_values, message", [
    ({"profile": 7}, "profile = 7 refused: it must be in 1..3"),
    ({"circle_radius": 0.0}, "circle_radius = 0.0 refused: it must be a finite number > 0"),
    ({"circle_period": -1.0}, "circle_period = -1.0 refused"),
])
def test_fmu_refuses_bad_parameters_with_a_message(fmu, start_values, message):
    # debug_logging (loggingOn) so that no FMU-side filter can hide the message.
    messages = []

    def logger(environment, instance, status, category, text):
        messages.append((status, text.decode()))

    with pytest.raises(FMICallException) as failure:
        fmpy.simulate_fmu(fmu, start_values=start_values, stop_time=1.0, logger=logger,
                          debug_logging=True)
    assert failure.value.status == 3  # fmi2Error
    assert any(status >= 3 and message in text for status, text in messages), messages
