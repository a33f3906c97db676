"""Desired end-effector motion in the inertial frame: the paper's loop, a circle, a set point.

The loop is Londhe et al. 2016, eqs. (47)-(48), read as corrected in docs/paper.md: six 30 s
segments, each either a circular arc that turns 90 deg at 3 deg/s (the paper's angles are in
degrees) or a cubic rest-to-rest blend p0 + (3 D / T^2) s^2 - (2 D / T^3) s^3 with the exact
coefficients (the paper prints them rounded, and the last y segment with 7.4074e-4 instead of
7.4074e-5):

| t [s]     | segment                                                | end point   |
|-----------|--------------------------------------------------------|-------------|
| 0 .. 30   | blend from (2.5, 0.5), D = (0, 2)                      | (2.5, 2.5)  |
| 30 .. 60  | arc, centre (2.5, 1.7), r 0.8, from 90 deg, +3 deg/s   | (1.7, 1.7)  |
| 60 .. 90  | arc, centre (0.9, 1.7), r 0.8, from 0 deg, -3 deg/s    | (0.9, 0.9)  |
| 90 .. 120 | blend from (0.9, 0.9), D = (-2.4, 2.1)                 | (-1.5, 3.0) |
| 120 .. 150| blend from (-1.5, 3.0), D = (0, -3.5)                  | (-1.5, -0.5)|
| 150 .. 180| blend from (-1.5, -0.5), D = (4, 1)                    | (2.5, 0.5)  |

Before t = 0 the loop holds its start point, from 180 s on its end point (= the start),
with zero velocity and acceleration. Position is continuous at every joint; velocity jumps
at 30 s and 90 s (the arcs move at 0.8 * pi/60 = 0.042 m/s where the blends are at rest),
as in the paper. At a joint the later segment applies (segments are half-open intervals
[start, end)), and a time within JOINT_TOLERANCE of a joint counts as the joint, so that a
host whose communication times carry rounding errors (29.999999999999996) sees the same
side of every jump as one with exact times.
"""
from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING, NamedTuple

from .parameters import POSITIVE, ParameterError, param_field, validate_fields

if TYPE_CHECKING:  # DesiredMotion.of imports numpy when called: the FMU needs none
    import numpy as np

SEGMENT_DURATION = 30.0  # s, every segment of the loop
ARC_RATE_DEG = 3.0  # deg/s: each arc of the loop turns 90 deg in one segment
LOOP_END_TIME = 180.0  # s
JOINT_TOLERANCE = 1e-9  # s


class Profile(IntEnum):
    """Values of the `profile` parameter."""

    LOOP = 1  # the paper's loop, eqs. (47)-(48)
    CIRCLE = 2  # uniform counter-clockwise circle
    SETPOINT = 3  # a constant point

    @property
    def meaning(self) -> str:
        return {Profile.LOOP: "paper loop", Profile.CIRCLE: "circle",
                Profile.SETPOINT: "set point"}[self]


PROFILE_CHOICES = ", ".join(f"{p.value} ({p.meaning})" for p in Profile)


class DesiredMotion(NamedTuple):
    """Desired end-effector position [m], velocity [m/s], acceleration [m/s2], each (x, y)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @classmethod
    def of(cls, values: tuple) -> "DesiredMotion":
        """From (xd, yd, vxd, vyd, axd, ayd)."""
        import numpy
        return cls(numpy.array(values[0:2]), numpy.array(values[2:4]),
                   numpy.array(values[4:6]))


@dataclass(frozen=True)
class TrajectorySettings:
    """Which trajectory, and the parameters of the circle and the set point.

    Every field is a parameter of the TaskTrajectory FMU under the same name. The defaults
    start the circle at the loop's start point (2.5, 0.5); the set point is a 0.1 m step in
    x and y from it.
    """

    profile: int = param_field(int(Profile.LOOP), "", f"trajectory: {PROFILE_CHOICES}",
                               limits=(int(min(Profile)), int(max(Profile))))
    circle_centre_x: float = param_field(2.0, "m", "centre of the circle (profile 2), x")
    circle_centre_y: float = param_field(0.5, "m", "centre of the circle (profile 2), y")
    circle_radius: float = param_field(0.5, "m", "radius of the circle (profile 2)", POSITIVE)
    circle_period: float = param_field(60.0, "s", "time of one counter-clockwise turn of the "
                                       "circle (profile 2); at t = 0 it is at angle 0", POSITIVE)
    setpoint_x: float = param_field(2.6, "m", "the constant point of profile 3, x")
    setpoint_y: float = param_field(0.6, "m", "the constant point of profile 3, y")

    def __post_init__(self):
        if self.profile not in list(Profile):
            raise ParameterError("profile", self.profile, f"one of {PROFILE_CHOICES}")
        validate_fields(self)


@dataclass(frozen=True)
class Blend:
    """Cubic rest-to-rest move by `displacement` from `start`, over SEGMENT_DURATION."""

    start: tuple[float, float]
    displacement: tuple[float, float]

    def at(self, s: float) -> tuple:
        """(xd, yd, vxd, vyd, axd, ayd) `s` seconds after the segment's start."""
        T = SEGMENT_DURATION
        shape = 3 * s**2 / T**2 - 2 * s**3 / T**3
        rate = 6 * s / T**2 - 6 * s**2 / T**3
        curvature = 6 / T**2 - 12 * s / T**3
        (x0, y0), (dx, dy) = self.start, self.displacement
        return (x0 + shape * dx, y0 + shape * dy, rate * dx, rate * dy,
                curvature * dx, curvature * dy)


@dataclass(frozen=True)
class Arc:
    """Uniform circular motion: angle start_angle_deg + rate_deg * s (counter-clockwise > 0)."""

    centre: tuple[float, float]
    radius: float
    start_angle_deg: float
    rate_deg: float

    def at(self, s: float) -> tuple:
        """(xd, yd, vxd, vyd, axd, ayd) `s` seconds after the arc's start."""
        angle = math.radians(self.start_angle_deg + self.rate_deg * s)
        omega = math.radians(self.rate_deg)
        c, sn = math.cos(angle), math.sin(angle)
        speed, centripetal = self.radius * omega, -self.radius * omega**2
        return (self.centre[0] + self.radius * c, self.centre[1] + self.radius * sn,
                speed * -sn, speed * c, centripetal * c, centripetal * sn)


# The loop, eqs. (47)-(48): (start time, segment).
LOOP_SEGMENTS: tuple[tuple[float, Blend | Arc], ...] = (
    (0.0, Blend(start=(2.5, 0.5), displacement=(0.0, 2.0))),
    (30.0, Arc(centre=(2.5, 1.7), radius=0.8, start_angle_deg=90.0, rate_deg=ARC_RATE_DEG)),
    (60.0, Arc(centre=(0.9, 1.7), radius=0.8, start_angle_deg=0.0, rate_deg=-ARC_RATE_DEG)),
    (90.0, Blend(start=(0.9, 0.9), displacement=(-2.4, 2.1))),
    (120.0, Blend(start=(-1.5, 3.0), displacement=(0.0, -3.5))),
    (150.0, Blend(start=(-1.5, -0.5), displacement=(4.0, 1.0))),
)
_LOOP_START_TIMES = [start for start, _ in LOOP_SEGMENTS]


def _at_rest(point) -> tuple:
    return float(point[0]), float(point[1]), 0.0, 0.0, 0.0, 0.0


def _loop(t: float) -> tuple:
    """The loop at time t: the segment whose interval [start, end) holds t (see the module
    docstring for the joints), or the start/end point held at rest."""
    if t < -JOINT_TOLERANCE:
        return _at_rest(LOOP_SEGMENTS[0][1].start)
    if t >= LOOP_END_TIME - JOINT_TOLERANCE:
        last = LOOP_SEGMENTS[-1][1]
        return _at_rest((last.start[0] + last.displacement[0],
                         last.start[1] + last.displacement[1]))
    index = bisect_right(_LOOP_START_TIMES, t + JOINT_TOLERANCE) - 1
    start_time, segment = LOOP_SEGMENTS[index]
    return segment.at(t - start_time)


class Trajectory:
    """The desired motion of one profile; `Trajectory(settings).desired(t)`."""

    def __init__(self, settings: TrajectorySettings = TrajectorySettings()):
        self.settings = settings
        if settings.profile == Profile.LOOP:
            self._motion = _loop
        elif settings.profile == Profile.CIRCLE:
            # Periodic, defined for every t; at t = 0 at angle 0 (east of the centre).
            self._motion = Arc(centre=(settings.circle_centre_x, settings.circle_centre_y),
                               radius=settings.circle_radius, start_angle_deg=0.0,
                               rate_deg=360.0 / settings.circle_period).at
        else:
            setpoint = (settings.setpoint_x, settings.setpoint_y)
            self._motion = lambda t: _at_rest(setpoint)

    def desired(self, t: float) -> DesiredMotion:
        """Desired position, velocity and acceleration at time t [s]."""
        return DesiredMotion.of(self._motion(float(t)))

    def desired_values(self, t: float) -> tuple:
        """desired(t) as the floats (xd, yd, vxd, vyd, axd, ayd) (what the FMU publishes)."""
        return self._motion(float(t))
