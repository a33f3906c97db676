"""The AUVMS plant: rigid-body and fluid dynamics, actuators, sensors, noise, integration.

State (26 values): q (5), qd (5), thruster forces (4), joint torques (2), sensor filter
states (10) of the measured quantities (x, y, psi, u, v, r, q1, q2, dq1, dq2). One classic
RK4 integrates all of them together, with sub-steps no longer than h_max and short enough that
no body turns more than max_turn_per_substep in one sub-step; so any communication step a
master chooses is integrated alike. Actuator commands are held over a step; each actuator
is a first-order lag towards its saturated command. Sensor noise is sample k of the
counter-based generator of auvmslib.noise (docs/noise.md) seeded by noise_seed, drawn at
t = k sensor_period and held until the next sample: a pure function of the seed and the
sample index, so it does not depend on the communication step and needs no saved state.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from . import noise
from .dynamics import N_THRUSTERS, AuvmsDynamics, end_effector_kinematics
from .parameters import INT32_RANGE, NONNEGATIVE, PlantParameters, param_field, \
    validate_fields, validate_parameters
from .signals import MEASURED_QUANTITIES, THRUSTS, TORQUES, names

if TYPE_CHECKING:  # the conveniences returning arrays import numpy when called: FMUs need none
    import numpy as np

N_JOINTS = 2
N_MEASURED = len(MEASURED_QUANTITIES)

# Layout of the integrated state vector.
Q = slice(0, 5)
QD = slice(5, 10)
THRUST = slice(10, 14)
TORQUE = slice(14, 16)
SENSOR = slice(16, 26)
STATE_SIZE = 26
STATE_NAMES = (("x", "y", "psi", "q1", "q2", "xdot", "ydot", "r", "dq1", "dq2")
               + names(THRUSTS) + names(TORQUES)
               + tuple(f"sensor_{name}" for name in MEASURED_QUANTITIES))


# The seeds an FMU accepts: the generator takes any integer, the FMUs the non-negative
# fmi2Integers, so that a -1 meant as "random" (as in other tools) is refused, not a stream.
SEED_LIMITS = (0, INT32_RANGE[1])


class SimulationError(RuntimeError):
    """The integration produced a non-finite state; the message says when."""


@dataclass(frozen=True)
class PlantSettings:
    """Scenario settings of the plant: environment, noise and initial state."""

    hydrodynamics: bool = param_field(True, "", "false: no added mass, no damping, no current "
                                      "(rigid bodies in vacuum)")
    current_x: float = param_field(0.0, "m/s", "constant irrotational current, inertial x")
    current_y: float = param_field(0.0, "m/s", "constant irrotational current, inertial y")
    dist_X: float = param_field(0.0, "N", "constant external disturbance, inertial X force")
    dist_Y: float = param_field(0.0, "N", "constant external disturbance, inertial Y force")
    dist_N: float = param_field(0.0, "N.m", "constant external disturbance, yaw moment")
    dist_tau1: float = param_field(0.0, "N.m", "constant external disturbance, joint 1 torque")
    dist_tau2: float = param_field(0.0, "N.m", "constant external disturbance, joint 2 torque")
    noise_enabled: bool = param_field(False, "", "sensor noise on/off")
    noise_seed: int = param_field(1, "", "seed of the sensor-noise generator (each seed "
                                  "its own stream)", limits=SEED_LIMITS)
    noise_pos_mean: float = param_field(0.0, "m", "mean of the noise on x_m, y_m")
    noise_pos_std: float = param_field(0.0, "m", "standard deviation of the noise on x_m, y_m",
                                       NONNEGATIVE)
    noise_ang_std: float = param_field(0.0, "rad", "standard deviation of the noise on psi_m",
                                       NONNEGATIVE)
    noise_vel_std: float = param_field(0.0, "m/s", "standard deviation of the noise on u_m, v_m",
                                       NONNEGATIVE)
    noise_rate_std: float = param_field(0.0, "rad/s", "standard deviation of the noise on r_m",
                                        NONNEGATIVE)
    noise_joint_std: float = param_field(0.0, "rad", "standard deviation of the noise on q1_m, "
                                         "q2_m", NONNEGATIVE)
    noise_joint_rate_std: float = param_field(0.0, "rad/s", "standard deviation of the noise on "
                                              "dq1_m, dq2_m", NONNEGATIVE)
    x0: float = param_field(1.5669872981077808, "m", "initial vehicle x")
    y0: float = param_field(-0.15, "m", "initial vehicle y")
    psi0: float = param_field(0.0, "rad", "initial yaw")
    q1_0: float = param_field(math.radians(30.0), "rad", "initial joint 1 angle")
    q2_0: float = param_field(math.radians(60.0), "rad", "initial joint 2 angle")
    u0: float = param_field(0.0, "m/s", "initial surge velocity")
    v0: float = param_field(0.0, "m/s", "initial sway velocity")
    r0: float = param_field(0.0, "rad/s", "initial yaw rate")
    dq1_0: float = param_field(0.0, "rad/s", "initial joint 1 rate")
    dq2_0: float = param_field(0.0, "rad/s", "initial joint 2 rate")

    def validate(self) -> "PlantSettings":
        return validate_fields(self)

    @property
    def disturbance(self) -> tuple[float, ...]:
        return tuple(float(v) for v in (self.dist_X, self.dist_Y, self.dist_N, self.dist_tau1,
                                        self.dist_tau2))

    @property
    def noise_mean(self) -> tuple[float, ...]:
        return (float(self.noise_pos_mean),) * 2 + (0.0,) * 8

    @property
    def noise_std(self) -> tuple[float, ...]:
        return tuple(float(v) for v in (
            self.noise_pos_std, self.noise_pos_std, self.noise_ang_std, self.noise_vel_std,
            self.noise_vel_std, self.noise_rate_std, self.noise_joint_std, self.noise_joint_std,
            self.noise_joint_rate_std, self.noise_joint_rate_std))


class SensorNoise:
    """Gaussian noise, one draw of all channels per sensor sample, held between samples:
    the value of sample k is mean + std * (sample k of auvmslib.noise for the seed)."""

    def __init__(self, seed: int, period: float, mean: tuple, std: tuple, enabled: bool):
        self.period, self.mean, self.std, self.enabled = period, mean, std, enabled
        self.key = noise.stream_key(seed)
        self.sample_index = -1
        self.value = (0.0,) * N_MEASURED  # Python floats: added to the sensed values

    def at(self, t: float) -> tuple:
        """The noise held at time t: that of sample floor(t / period). The held sample only
        moves forward (a time before it keeps it)."""
        if not self.enabled:
            return self.value
        index = math.floor(t / self.period + 1e-9)
        if index > self.sample_index:
            normals = noise.sample(self.key, index, N_MEASURED)
            self.value = tuple([m + s * n for m, s, n in zip(self.mean, self.std, normals)])
            self.sample_index = index
        return self.value


def measured_quantities(q, qd) -> list:
    """(x, y, psi, u, v, r, q1, q2, dq1, dq2): the quantities the sensors measure."""
    c, s = math.cos(q[2]), math.sin(q[2])
    return [q[0], q[1], q[2], c * qd[0] + s * qd[1], -s * qd[0] + c * qd[1], qd[2],
            q[3], q[4], qd[3], qd[4]]


def _saturated(values, limit: float, count: int) -> list[float]:
    """`count` values clipped to [-limit, limit], as floats (NaN passes through)."""
    clipped = [-limit if v < -limit else limit if v > limit else float(v) for v in values]
    if len(clipped) != count:
        raise ValueError(f"expected {count} commands, got {len(clipped)}")
    return clipped


def lag_rate(target: float, value: float, time_constant: float) -> float:
    """The law of every actuator and sensor lag: x' = (target - x) / T. T = 0 is no lag: the
    output is the target itself and the unused state stays (x' = 0)."""
    return (target - value) / time_constant if time_constant > 0 else 0.0


def classic_rk4(rate, x: list, h: float) -> list:
    """One classic (textbook) RK4 step h of x' = rate(stage, x), x a list of floats, stages
    0..3 at t, t + h/2, t + h/2, t + h (rate(stage, .) holds what differs between stages)."""
    slopes, stage_x = [], x
    for stage, step in enumerate((0.5 * h, 0.5 * h, h, None)):
        slopes.append(rate(stage, stage_x))
        if step is not None:
            stage_x = [a + step * k for a, k in zip(x, slopes[-1])]
    sixth = h / 6.0
    return [a + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4) for a, k1, k2, k3, k4 in zip(x, *slopes)]


def _unit(k: int) -> list[float]:
    return [1.0 if i == k else 0.0 for i in range(5)]


class LagRk4:
    """classic_rk4 over a sub-step h of the lag law x' = (target - x) / T (lag_rate), in closed
    form.

    The law is linear and time-invariant: in time measured in units of T it reads
    x' = target - x (lag_rate with T = 1) and the sub-step is a = h / T, so RK4 of it is a
    weighted sum, found by running classic_rk4 once on the law:
    - towards a constant target c, stage i is c - (c - x) gaps[i] and the new value is
      c - (c - x) gap (the run from x = 1 towards 0, its stage values the gaps);
    - towards a target y_i that changes from stage to stage (a sensor following the motion),
      the new value is weights[0] x + sum_i weights[i] y_i (the run on the coefficients of
      (x, y_1, y_2, y_3, y_4)).
    T = 0: no lag (the state is unused and stays)."""

    def __init__(self, time_constant: float, h: float):
        self.active = time_constant > 0
        a = h / time_constant if self.active else 0.0
        stage_values = []

        def towards_zero(stage, value):
            stage_values.append(value[0])
            return [lag_rate(0.0, value[0], 1.0)]

        def towards_stage_target(stage, coefficients):
            return [lag_rate(y, v, 1.0) for y, v in zip(_unit(stage + 1), coefficients)]

        self.gap = classic_rk4(towards_zero, [1.0], a)[0]
        self.gaps = tuple(stage_values)
        self.weights = tuple(classic_rk4(towards_stage_target, _unit(0), a))

    def advance(self, state: list, target) -> list:
        """The lag states after the sub-step towards a constant target."""
        if not self.active:
            return state
        gap = self.gap
        return [c - (c - v) * gap for v, c in zip(state, target)]

    def advance_tracking(self, state: list, stage_targets: list) -> list:
        """The lag states after the sub-step towards the targets at the four RK4 stages."""
        if not self.active:
            return state
        w0, w1, w2, w3, w4 = self.weights
        return [w0 * v + w1 * y1 + w2 * y2 + w3 * y3 + w4 * y4
                for v, y1, y2, y3, y4 in zip(state, *stage_targets)]


@functools.lru_cache(maxsize=64)
def lag_rk4(time_constant: float, h: float) -> LagRk4:
    """LagRk4 per (T, h): the weights are computed once per sub-step length."""
    return LagRk4(time_constant, h)


class AuvmsPlantModel:
    """The plant as a stepped system: set commands, step, read outputs."""

    def __init__(self, params: PlantParameters = PlantParameters(),
                 settings: PlantSettings = PlantSettings()):
        self.params = validate_parameters(params)
        self.settings = settings.validate()
        self.dynamics = AuvmsDynamics(params, settings.hydrodynamics)
        # Python floats, not numpy scalars: the equations of motion run in scalar arithmetic.
        self.current = ((float(settings.current_x), float(settings.current_y))
                        if settings.hydrodynamics else (0.0, 0.0))
        self.disturbance = settings.disturbance
        self.noise = SensorNoise(settings.noise_seed, params.sensor_period, settings.noise_mean,
                                 settings.noise_std, settings.noise_enabled)
        self.thrust_cmd = [0.0] * N_THRUSTERS
        self.torque_cmd = [0.0] * N_JOINTS
        self.time = 0.0
        self.state = self.initial_state()

    # The state lives in a list of Python floats: the integrator and the outputs work in
    # scalar arithmetic, where numpy scalars would cost several times more per operation.
    @property
    def state(self) -> np.ndarray:
        """The 26 integrated states (a copy; layout Q, QD, THRUST, TORQUE, SENSOR)."""
        import numpy
        return numpy.array(self._x)

    @state.setter
    def state(self, value) -> None:
        self._x = [float(v) for v in value]

    def initial_state(self) -> list[float]:
        s = self.settings
        q = [float(v) for v in (s.x0, s.y0, s.psi0, s.q1_0, s.q2_0)]
        c, sn = math.cos(s.psi0), math.sin(s.psi0)
        qd = [float(v) for v in (c * s.u0 - sn * s.v0, sn * s.u0 + c * s.v0, s.r0, s.dq1_0,
                                 s.dq2_0)]
        # actuators at rest, sensors settled at the start
        return q + qd + [0.0] * (SENSOR.start - THRUST.start) + measured_quantities(q, qd)

    def set_commands(self, thrust_cmd, torque_cmd) -> None:
        """Commanded thruster forces (4) and joint torques (2), held until the next call."""
        self.thrust_cmd = _saturated(thrust_cmd, self.params.thrust_max, N_THRUSTERS)
        self.torque_cmd = _saturated(torque_cmd, self.params.torque_max, N_JOINTS)

    # -- right-hand side -------------------------------------------------------------------
    def _accelerations(self, q, qd, wrench, torque) -> tuple:
        """qdd at (q, qd) with the body-frame thruster wrench (X_b, Y_b, N) and joint torques."""
        c, s = math.cos(q[2]), math.sin(q[2])
        x_b, y_b, n = wrench
        d = self.disturbance
        tau = (c * x_b - s * y_b + d[0], s * x_b + c * y_b + d[1], n + d[2],
               torque[0] + d[3], torque[1] + d[4])
        return self.dynamics.accelerations(q, qd, tau, self.current)

    def _actuator_outputs(self, state):
        """Actual thrust and torque: the lag states, or the commands if a lag is zero."""
        p = self.params
        thrust = state[THRUST] if p.T_thruster > 0 else self.thrust_cmd
        torque = state[TORQUE] if p.T_motor > 0 else self.torque_cmd
        return thrust, torque

    def derivatives(self, state) -> np.ndarray:
        """The right-hand side of the 26 state equations: the mechanics (_accelerations) with
        the actuators' outputs, and the actuator and sensor lags (lag_rate). step() is
        classic_rk4 of exactly this, arranged for speed (_rk4)."""
        import numpy
        p = self.params
        q, qd = [float(v) for v in state[Q]], [float(v) for v in state[QD]]
        thrust, torque = self._actuator_outputs(state)
        targets = ((self.thrust_cmd, THRUST, p.T_thruster), (self.torque_cmd, TORQUE, p.T_motor),
                   (measured_quantities(q, qd), SENSOR, p.T_sensor))
        dx = numpy.empty(STATE_SIZE)
        dx[Q] = qd
        dx[QD] = self._accelerations(q, qd, self.dynamics.body_wrench(thrust), torque)
        for target, lag_slice, time_constant in targets:
            dx[lag_slice] = [lag_rate(y, float(v), time_constant)
                             for y, v in zip(target, state[lag_slice])]
        return dx

    # -- integration -----------------------------------------------------------------------
    @staticmethod
    def _fastest_turn_rate(qd) -> float:
        """The fastest yaw rate of the three bodies (vehicle, link 1, link 2)."""
        return max(abs(qd[2]), abs(qd[2] + qd[3]), abs(qd[2] + qd[3] + qd[4]))

    def _turns(self, qd, block: float) -> float:
        """How many sub-steps of a block no body may exceed max_turn_per_substep in, before
        rounding up (may be inf, or below 1)."""
        return self._fastest_turn_rate(qd) * block / self.params.max_turn_per_substep - 1e-9

    def _turn_substeps(self, qd, block: float) -> int:
        """Sub-steps of a block so that no body turns more than max_turn_per_substep in one."""
        return max(1, math.ceil(self._turns(qd, block)))

    def step(self, step: float) -> None:
        """Advance the state by `step` seconds with the commands held.

        The step is cut into equal blocks no longer than h_max, each integrated by RK4 in as
        many sub-steps as the turn limit asks from the state at the block's start; so a step
        of 0.01 s and two of 0.005 s take the same sub-steps (bit-identical results).

        The work is bounded: before each block, the sub-steps it needs are counted against
        max_substeps_per_step, and after each block the state must be finite. Either failure
        raises SimulationError and leaves the model as it was (state, time, commands)."""
        p = self.params
        if not math.isfinite(step):
            raise SimulationError(f"the plant's step size must be finite, not {step!r}")
        budget = p.max_substeps_per_step
        if not step / p.h_max - 1e-9 <= budget:  # every block takes at least one sub-step
            raise SimulationError(
                f"the plant needs more than {budget} RK4 sub-steps (max_substeps_per_step) "
                f"{self._span(step)}: {step / p.h_max:g} blocks of at most h_max = "
                f"{p.h_max:g} s (raise max_substeps_per_step or h_max, or shorten the "
                "communication step)")
        blocks = max(1, math.ceil(step / p.h_max - 1e-9))
        block = step / blocks
        command_wrench = self.dynamics.body_wrench(self.thrust_cmd)  # held over the step
        x, used = self._x, 0
        for index in range(blocks):
            turns = self._turns(x[QD], block)
            if not (used < budget and turns <= budget - used):
                raise SimulationError(self._too_fast(x, turns, index, block, step))
            n = max(1, math.ceil(turns))
            used += n
            h = block / n
            lags = lag_rk4(p.T_thruster, h), lag_rk4(p.T_motor, h), lag_rk4(p.T_sensor, h)
            try:
                new = x
                for _ in range(n):
                    new = self._rk4(new, h, lags, command_wrench)
            except (ValueError, OverflowError, ZeroDivisionError):
                new = None  # math.cos(inf), a zero pivot: the motion left the numbers
            if new is None or not all(map(math.isfinite, new)):
                raise SimulationError(self._diverged(x, index, block, step))
            x = new
        self._x = x
        self.time += step

    # The messages of a failed step (the C plant writes the same).
    def _span(self, step: float) -> str:
        return f"in the step from t = {self.time:g} s to t = {self.time + step:g} s"

    def _too_fast(self, x: list, turns: float, index: int, block: float, step: float) -> str:
        p = self.params
        return (f"the plant needs more than {p.max_substeps_per_step} RK4 sub-steps "
                f"(max_substeps_per_step) {self._span(step)}: at t = "
                f"{self.time + index * block:g} s the fastest body turns at "
                f"{self._fastest_turn_rate(x[QD]):g} rad/s, {turns:g} sub-steps of at most "
                f"max_turn_per_substep = {p.max_turn_per_substep:g} rad in the next {block:g} s "
                "(raise max_substeps_per_step or shorten the communication step)")

    def _diverged(self, x: list, index: int, block: float, step: float) -> str:
        values = ", ".join(f"{name} = {value:g}" for name, value in zip(STATE_NAMES[:10], x))
        return (f"non-finite state at t = {self.time + (index + 1) * block:g} s "
                f"{self._span(step)} (last finite state, at t = {self.time + index * block:g} s: "
                f"{values})")

    def _rk4(self, x: list, h: float, lags: tuple, command_wrench: tuple) -> list:
        """classic_rk4 of derivatives() over one sub-step h of all 26 states (as a list of
        floats), with the LagRk4 of thrusters, motors and sensors for h and the body wrench of
        the commands; written out for speed.

        The actuator and sensor lags are linear, so their RK4 stages are weighted sums (LagRk4)
        of the lag state, the command or the sensed quantities at the four stages; only the
        mechanics needs the equations of motion (_accelerations) at each stage."""
        thrust, torque = self._actuator_outputs(x)
        thrust_lag, torque_lag, sensor_lag = lags
        # Actuator outputs at stage i: command - (command - output) * gaps[i]; linear in the
        # forces, so the thrusters' body-frame wrench follows the same weights.
        x_c, y_c, n_c = command_wrench
        x_f, y_f, n_f = self.dynamics.body_wrench(thrust)
        x_g, y_g, n_g = x_c - x_f, y_c - y_f, n_c - n_f
        (t1_c, t2_c), (t1, t2) = self.torque_cmd, torque
        t1_g, t2_g = t1_c - t1, t2_c - t2
        gaps, torque_gaps = thrust_lag.gaps, torque_lag.gaps
        accelerations = self._accelerations
        # The stages written out on scalars: list comprehensions would cost more than the
        # arithmetic they hold.
        q0, q1, q2, q3, q4, v0, v1, v2, v3, v4 = x[0:10]
        q, qd = (q0, q1, q2, q3, q4), (v0, v1, v2, v3, v4)
        stage_q, stage_qd, stage_qdd = [q], [qd], []
        for i, weight in enumerate((0.5 * h, 0.5 * h, h)):
            g, g_t = gaps[i], torque_gaps[i]
            d0, d1, d2, d3, d4 = qd
            a0, a1, a2, a3, a4 = qdd = accelerations(
                q, qd, (x_c - x_g * g, y_c - y_g * g, n_c - n_g * g),
                (t1_c - t1_g * g_t, t2_c - t2_g * g_t))
            stage_qdd.append(qdd)
            q = (q0 + weight * d0, q1 + weight * d1, q2 + weight * d2, q3 + weight * d3,
                 q4 + weight * d4)
            qd = (v0 + weight * a0, v1 + weight * a1, v2 + weight * a2, v3 + weight * a3,
                  v4 + weight * a4)
            stage_q.append(q)
            stage_qd.append(qd)
        g, g_t = gaps[3], torque_gaps[3]
        stage_qdd.append(accelerations(q, qd, (x_c - x_g * g, y_c - y_g * g, n_c - n_g * g),
                                       (t1_c - t1_g * g_t, t2_c - t2_g * g_t)))
        sixth = h / 6.0
        new = [a + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
               for a, k1, k2, k3, k4 in zip(x[0:5], *stage_qd)]
        new += [a + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                for a, k1, k2, k3, k4 in zip(x[5:10], *stage_qdd)]
        new += thrust_lag.advance(x[10:14], self.thrust_cmd)
        new += torque_lag.advance(x[14:16], self.torque_cmd)
        sensed = [measured_quantities(a, b) for a, b in zip(stage_q, stage_qd)]
        new += sensor_lag.advance_tracking(x[16:26], sensed)
        return new

    # -- outputs ---------------------------------------------------------------------------
    def true_measured(self) -> np.ndarray:
        """The true values of the measured quantities."""
        import numpy
        return numpy.array(self.true_measured_values())

    def true_measured_values(self) -> list[float]:
        """true_measured() as a list of Python floats."""
        return measured_quantities(self._x[Q], self._x[QD])

    def measured(self) -> np.ndarray:
        """What the sensors report now: filtered quantities plus the held noise sample."""
        import numpy
        return numpy.array(self.measured_values())

    def measured_values(self) -> list[float]:
        """measured() as a list of Python floats (what an FMU adapter publishes)."""
        sensed = self._x[SENSOR] if self.params.T_sensor > 0 else self.true_measured_values()
        return [a + b for a, b in zip(sensed, self.noise.at(self.time))]

    def end_effector(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """True end-effector position and velocity, (x, y) each."""
        position, velocity, _, _, _ = end_effector_kinematics(self.params, self._x[Q],
                                                              self._x[QD])
        return position, velocity

    def actuator_outputs(self) -> tuple[list[float], list[float]]:
        """The actual thruster forces (4) and joint torques (2)."""
        return self._actuator_outputs(self._x)

    def kinetic_energy(self) -> float:
        return self.dynamics.kinetic_energy(self._x[Q], self._x[QD], self.current)

    # -- complete state (an FMU's saved state, a master's rollback) --------------------------
    def snapshot(self) -> dict:
        """Everything that evolves, as plain JSON-able values (copies): restore() on a model
        with the same parameters continues bit-identically from here."""
        return {"time": self.time, "state": list(self._x),
                "thrust_cmd": list(self.thrust_cmd), "torque_cmd": list(self.torque_cmd),
                "noise_sample_index": self.noise.sample_index,
                "noise_value": list(self.noise.value)}

    def restore(self, snapshot: dict) -> None:
        """Return to a snapshot(); ValueError (the model unchanged) if it does not fit."""
        sizes = {"state": STATE_SIZE, "thrust_cmd": N_THRUSTERS, "torque_cmd": N_JOINTS,
                 "noise_value": N_MEASURED}
        lists = {name: [float(v) for v in snapshot[name]] for name in sizes}
        for name, size in sizes.items():
            if len(lists[name]) != size:
                raise ValueError(f"plant snapshot: {name} must have {size} values, "
                                 f"not {len(lists[name])}")
        self.time = float(snapshot["time"])
        self._x = lists["state"]
        self.thrust_cmd = lists["thrust_cmd"]
        self.torque_cmd = lists["torque_cmd"]
        self.noise.value = tuple(lists["noise_value"])
        self.noise.sample_index = int(snapshot["noise_sample_index"])

    def checkpoint(self) -> tuple:
        """What rollback() needs to undo the steps and commands that follow: references, not
        copies (step() and set_commands() replace these objects, they never change them)."""
        noise = self.noise
        return self._x, self.time, self.thrust_cmd, self.torque_cmd, noise.sample_index, \
            noise.value

    def rollback(self, checkpoint: tuple) -> None:
        """Return to a checkpoint() (of this model)."""
        noise = self.noise
        self._x, self.time, self.thrust_cmd, self.torque_cmd, noise.sample_index, \
            noise.value = checkpoint
