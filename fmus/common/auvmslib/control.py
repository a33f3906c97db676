"""Task-space control machinery shared by the four controllers (one implementation for all).

From the measured state it computes the end effector's position and velocity, the nominal
model's operational-space terms (Khatib's form, docs/paper.md):

    M_mu = (J M^-1 J^T)^-1                          task inertia
    H    = M_mu (J M^-1 n(q, qd) - Jdot qd)         task bias, (C_mu + D_mu) mud + G_mu + F_mu
    Jbar = M^-1 J^T M_mu                            dynamically consistent inverse of J

and maps a task force F (the controller's law) to generalized forces

    tau = J^T F + (I - J^T Jbar^T) tau_0,   tau_0 = M qdd_0 + n,
    qdd_0 = qdd_ref + Kp (q_ref - q) + Kd (qd_ref - qd),

where the null-space reference is consistent with the task: the arm in its rest pose, yaw
psi_rest, and the vehicle where that pose puts the end effector on the desired point, moving
with the desired velocity. The vehicle's share goes to the thrusters through the body frame
and the pseudo-inverse of B, then each thruster and joint command is saturated.

Everything runs once per communication step on 2- and 5-vectors, so it is written in scalar
arithmetic on tuples of floats (numpy's per-call cost would dominate).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from . import spd5
from .dynamics import AuvmsDynamics, end_effector_kinematics
from .parameters import NONNEGATIVE, POSITIVE, PlantParameters, param_field, validate_fields, \
    validate_parameters

# Plant parameters that describe the plant's integration, sensors and actuator lags: the
# controllers' nominal model has no use for them.
PLANT_ONLY_PARAMETERS = ("T_thruster", "T_motor", "T_sensor", "sensor_period", "h_max",
                         "max_turn_per_substep", "max_substeps_per_step")
NOMINAL_MODEL_PARAMETERS = tuple(f.name for f in fields(PlantParameters)
                                 if f.name not in PLANT_ONLY_PARAMETERS)
# Plant parameters that a controller takes as its own command limits: it clips its thrust
# and torque commands at them (the plant saturates at its own values).
COMMAND_LIMIT_PARAMETERS = ("thrust_max", "torque_max")


@dataclass(frozen=True)
class TaskControlSettings:
    """Settings every controller shares: model error and null-space posture."""

    model_scale: float = param_field(1.0, "1", "the controller's model is this fraction of the "
                                     "nominal parameters (0.8 in the paper's uncertain case)",
                                     POSITIVE)
    rest_psi: float = param_field(0.0, "rad", "null-space reference yaw")
    rest_q1: float = param_field(math.radians(30.0), "rad", "null-space rest angle of joint 1")
    rest_q2: float = param_field(math.radians(60.0), "rad", "null-space rest angle of joint 2")
    posture_kp: float = param_field(1.0, "1/s2", "null-space posture stiffness (per unit mass)",
                                    NONNEGATIVE)
    posture_kd: float = param_field(2.0, "1/s", "null-space posture damping (per unit mass)",
                                    NONNEGATIVE)

    def validate(self) -> "TaskControlSettings":
        return validate_fields(self)


@dataclass(slots=True)
class TaskState:
    """What a control law needs at one instant (all from the measured state). Vectors are
    pairs (x, y) of floats, matrices pairs of rows."""

    q: tuple               # generalized coordinates (x, y, psi, q1, q2)
    qd: tuple              # generalized velocities (inertial xdot, ydot, r, dq1, dq2)
    mu: tuple              # end-effector position
    mud: tuple             # end-effector velocity J qd
    e: tuple               # mu_d - mu
    edot: tuple            # mud_d - mud
    mudd_d: tuple          # desired end-effector acceleration
    M_mu: tuple            # task inertia (nominal model)
    M_mu_inv: tuple        # its inverse, J M^-1 J^T
    H: tuple               # task bias (nominal model)


@dataclass(slots=True)
class TaskTerms:
    """The nominal model's terms at that instant that the force mapping needs."""

    mass: tuple            # M(q), packed (auvmslib.spd5)
    bias: tuple            # n(q, qd)
    jac: tuple             # rows x and y of the end-effector Jacobian J
    jac_bar: tuple         # columns x and y of Jbar = M^-1 J^T M_mu


@dataclass
class Command:
    thrust: tuple          # thruster commands T1..T4 [N]
    torque: tuple          # joint torque commands [N m]


def generalized_state(measured) -> tuple[tuple, tuple]:
    """(q, qd) from the measured (x, y, psi, u, v, r, q1, q2, dq1, dq2)."""
    x, y, psi, u, v, r, q1, q2, dq1, dq2 = measured
    c, s = math.cos(psi), math.sin(psi)
    return (x, y, psi, q1, q2), (c * u - s * v, s * u + c * v, r, dq1, dq2)


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]


def mat2_vec(m, v) -> tuple[float, float]:
    """m v for a 2x2 m given as rows."""
    return m[0][0] * v[0] + m[0][1] * v[1], m[1][0] * v[0] + m[1][1] * v[1]


def _clip(value: float, limit: float) -> float:
    return -limit if value < -limit else limit if value > limit else value


def thruster_pseudo_inverse(params: PlantParameters) -> tuple:
    """pinv(B) of dynamics.thruster_matrix in closed form, one row per thruster T1..T4.

    The rows of B are orthogonal for this layout, so B B^T = diag(2, 2, 2 (ty^2 + tx^2)) and
    pinv(B) = B^T (B B^T)^-1 (validate_parameters refuses tx = ty = 0). Unlike an SVD
    (np.linalg.pinv, which also leaves 1e-16 where the zeros belong) the closed form is the
    same bit for bit in the native model code."""
    ty, tx = params.thruster_y, params.thruster_x
    yaw = 2.0 * (ty * ty + tx * tx)
    return (0.5, 0.0, -ty / yaw), (0.5, 0.0, ty / yaw), (0.0, 0.5, tx / yaw), (0.0, 0.5, -tx / yaw)


class TaskSpaceController:
    """The shared machinery; a control law supplies the task force."""

    def __init__(self, params: PlantParameters = PlantParameters(),
                 settings: TaskControlSettings = TaskControlSettings()):
        self.params = validate_parameters(params)
        self.settings = settings.validate()
        self.nominal = AuvmsDynamics(params.scaled(settings.model_scale), hydrodynamics=True)
        self.B_pinv = thruster_pseudo_inverse(params)
        s, p = settings, params
        a1, a12 = s.rest_q1, s.rest_q1 + s.rest_q2
        # End-effector offset of the rest pose in the body frame, then turned by rest_psi.
        rest_x = p.base_x + p.l1 * math.cos(a1) + p.l2 * math.cos(a12)
        rest_y = p.base_y + p.l1 * math.sin(a1) + p.l2 * math.sin(a12)
        c, sn = math.cos(s.rest_psi), math.sin(s.rest_psi)
        self.rest_offset = (c * rest_x - sn * rest_y, sn * rest_x + c * rest_y)

    def task_state(self, desired, measured) -> tuple[TaskState, TaskTerms]:
        """TaskState and the operational-space terms kept for the force mapping; desired and
        measured are sequences of floats."""
        q, qd = generalized_state(measured)
        mass, bias = self.nominal.terms(q, qd)
        mu, mud, jac_x, jac_y, jdot_qd = end_effector_kinematics(self.params, q, qd)
        factors = spd5.factor(mass)
        minv_jx, minv_jy = spd5.solve(factors, jac_x), spd5.solve(factors, jac_y)
        minv_n = spd5.solve(factors, bias)
        # M_mu^-1 = J M^-1 J^T (symmetric), M_mu its 2x2 inverse.
        a00, a01, a11 = _dot(jac_x, minv_jx), _dot(jac_x, minv_jy), _dot(jac_y, minv_jy)
        det = a00 * a11 - a01 * a01
        m00, m01, m11 = a11 / det, -a01 / det, a00 / det
        m_mu = ((m00, m01), (m01, m11))
        h_mu = mat2_vec(m_mu, (_dot(jac_x, minv_n) - jdot_qd[0], _dot(jac_y, minv_n) - jdot_qd[1]))
        x0, x1, x2, x3, x4 = minv_jx
        y0, y1, y2, y3, y4 = minv_jy
        jac_bar = ((x0 * m00 + y0 * m01, x1 * m00 + y1 * m01, x2 * m00 + y2 * m01,
                    x3 * m00 + y3 * m01, x4 * m00 + y4 * m01),
                   (x0 * m01 + y0 * m11, x1 * m01 + y1 * m11, x2 * m01 + y2 * m11,
                    x3 * m01 + y3 * m11, x4 * m01 + y4 * m11))
        state = TaskState(q=q, qd=qd, mu=mu, mud=mud,
                          e=(desired[0] - mu[0], desired[1] - mu[1]),
                          edot=(desired[2] - mud[0], desired[3] - mud[1]),
                          mudd_d=(desired[4], desired[5]), M_mu=m_mu,
                          M_mu_inv=((a00, a01), (a01, a11)), H=h_mu)
        return state, TaskTerms(mass, bias, (jac_x, jac_y), jac_bar)

    def posture_force(self, desired, state: TaskState, terms: TaskTerms) -> tuple:
        """tau_0 = M qdd_0 + n towards the task-consistent reference configuration."""
        s = self.settings
        kp, kd = s.posture_kp, s.posture_kd
        # qdd_0 = qdd_ref + kp (q_ref - q) + kd (qd_ref - qd), with q_ref = (desired - rest
        # offset, rest_psi, rest_q1, rest_q2), qd_ref = (vd, 0, 0, 0), qdd_ref = (ad, 0, 0, 0).
        q0, q1, q2, q3, q4 = state.q
        v0, v1, v2, v3, v4 = state.qd
        qdd_0 = (desired[4] + kp * (desired[0] - self.rest_offset[0] - q0)
                 + kd * (desired[2] - v0),
                 desired[5] + kp * (desired[1] - self.rest_offset[1] - q1)
                 + kd * (desired[3] - v1),
                 kp * (s.rest_psi - q2) - kd * v2,
                 kp * (s.rest_q1 - q3) - kd * v3,
                 kp * (s.rest_q2 - q4) - kd * v4)
        m0, m1, m2, m3, m4 = spd5.multiply(terms.mass, qdd_0)
        n0, n1, n2, n3, n4 = terms.bias
        return m0 + n0, m1 + n1, m2 + n2, m3 + n3, m4 + n4

    def command(self, task_force, desired, state: TaskState, terms: TaskTerms) -> Command:
        """Generalized forces for the task force plus the null-space posture,
        tau = J^T F + (I - J^T Jbar^T) tau_0, allocated to thrusters (body frame,
        pseudo-inverse of B) and joints, saturated."""
        tau_0 = self.posture_force(desired, state, terms)
        jac_x, jac_y = terms.jac
        # J^T (F - Jbar^T tau_0) + tau_0
        f_x = task_force[0] - _dot(terms.jac_bar[0], tau_0)
        f_y = task_force[1] - _dot(terms.jac_bar[1], tau_0)
        tau = [jx * f_x + jy * f_y + t for jx, jy, t in zip(jac_x, jac_y, tau_0)]
        psi = state.q[2]
        c, s = math.cos(psi), math.sin(psi)
        x_b, y_b, n_b = c * tau[0] + s * tau[1], -s * tau[0] + c * tau[1], tau[2]
        p = self.params
        limit = p.thrust_max
        return Command(thrust=tuple([_clip(b0 * x_b + b1 * y_b + b2 * n_b, limit)
                                     for b0, b1, b2 in self.B_pinv]),
                       torque=(_clip(tau[3], p.torque_max), _clip(tau[4], p.torque_max)))

