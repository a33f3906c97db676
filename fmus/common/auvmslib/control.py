"""Task-space control machinery shared by the four controllers (one implementation for all).

From the measured state it computes the end effector's position and velocity, the nominal
model's operational-space terms (Khatib's form, paper-notes.md):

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
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .dynamics import AuvmsDynamics, end_effector, end_effector_jacobian, \
    end_effector_jdot_qd, thruster_matrix
from .parameters import NONNEGATIVE, POSITIVE, PlantParameters, param_field, validate_fields, \
    validate_parameters

# Plant parameters that describe the plant's integration, sensors and actuator lags: the
# controllers' nominal model has no use for them.
PLANT_ONLY_PARAMETERS = ("T_thruster", "T_motor", "T_sensor", "sensor_period", "h_max",
                         "max_turn_per_substep")
NOMINAL_MODEL_PARAMETERS = tuple(f.name for f in fields(PlantParameters)
                                 if f.name not in PLANT_ONLY_PARAMETERS)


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


@dataclass
class TaskState:
    """What a control law needs at one instant (all from the measured state)."""

    q: np.ndarray          # generalized coordinates (x, y, psi, q1, q2)
    qd: np.ndarray         # generalized velocities (inertial xdot, ydot, r, dq1, dq2)
    mu: np.ndarray         # end-effector position
    mud: np.ndarray        # end-effector velocity J qd
    e: np.ndarray          # mu_d - mu
    edot: np.ndarray       # mud_d - mud
    mudd_d: np.ndarray     # desired end-effector acceleration
    M_mu: np.ndarray       # task inertia (nominal model)
    H: np.ndarray          # task bias (nominal model)


@dataclass
class Command:
    thrust: np.ndarray     # thruster commands T1..T4 [N]
    torque: np.ndarray     # joint torque commands [N m]


def generalized_state(measured: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, qd) from the measured (x, y, psi, u, v, r, q1, q2, dq1, dq2)."""
    x, y, psi, u, v, r, q1, q2, dq1, dq2 = measured
    c, s = math.cos(psi), math.sin(psi)
    return (np.array([x, y, psi, q1, q2]),
            np.array([c * u - s * v, s * u + c * v, r, dq1, dq2]))


class TaskSpaceController:
    """The shared machinery; a control law supplies the task force."""

    def __init__(self, params: PlantParameters = PlantParameters(),
                 settings: TaskControlSettings = TaskControlSettings()):
        self.params = validate_parameters(params)
        self.settings = settings.validate()
        self.nominal = AuvmsDynamics(params.scaled(settings.model_scale), hydrodynamics=True)
        self.B_pinv = np.linalg.pinv(thruster_matrix(params))
        s, p = settings, params
        a1, a12 = s.rest_q1, s.rest_q1 + s.rest_q2
        # End-effector offset of the rest pose in the body frame.
        self.rest_offset = np.array([p.base_x + p.l1 * math.cos(a1) + p.l2 * math.cos(a12),
                                     p.base_y + p.l1 * math.sin(a1) + p.l2 * math.sin(a12)])

    def task_state(self, desired: np.ndarray, measured: np.ndarray):
        """TaskState and the operational-space quantities kept for the force mapping."""
        p = self.params
        q, qd = generalized_state(measured)
        mass, bias = self.nominal.mass_and_bias(q, qd)
        jac = end_effector_jacobian(p, q)
        solved = np.linalg.solve(mass, np.column_stack((jac.T, bias)))  # M^-1 [J^T, n]
        minv_jt, minv_n = solved[:, :2], solved[:, 2]
        m_mu = np.linalg.inv(jac @ minv_jt)
        h_mu = m_mu @ (jac @ minv_n - end_effector_jdot_qd(p, q, qd))
        mu, mud = end_effector(p, q), jac @ qd
        state = TaskState(q=q, qd=qd, mu=mu, mud=mud, e=desired[0:2] - mu,
                          edot=desired[2:4] - mud, mudd_d=desired[4:6], M_mu=m_mu, H=h_mu)
        return state, (mass, bias, jac, minv_jt @ m_mu)

    def posture_force(self, desired: np.ndarray, state: TaskState, mass: np.ndarray,
                      bias: np.ndarray) -> np.ndarray:
        """tau_0 = M qdd_0 + n towards the task-consistent reference configuration."""
        s = self.settings
        c, sn = math.cos(s.rest_psi), math.sin(s.rest_psi)
        offset = np.array([c * self.rest_offset[0] - sn * self.rest_offset[1],
                           sn * self.rest_offset[0] + c * self.rest_offset[1]])
        q_ref = np.array([desired[0] - offset[0], desired[1] - offset[1], s.rest_psi,
                          s.rest_q1, s.rest_q2])
        qd_ref = np.array([desired[2], desired[3], 0.0, 0.0, 0.0])
        qdd_ref = np.array([desired[4], desired[5], 0.0, 0.0, 0.0])
        qdd_0 = qdd_ref + s.posture_kp * (q_ref - state.q) + s.posture_kd * (qd_ref - state.qd)
        return mass @ qdd_0 + bias

    def command(self, task_force: np.ndarray, desired: np.ndarray, state: TaskState,
                terms) -> Command:
        """Generalized forces for the task force plus the null-space posture, allocated to
        thrusters (body frame, pseudo-inverse of B) and joints, saturated."""
        mass, bias, jac, jac_bar = terms
        tau_0 = self.posture_force(desired, state, mass, bias)
        tau = jac.T @ task_force + tau_0 - jac.T @ (jac_bar.T @ tau_0)
        psi = state.q[2]
        c, s = math.cos(psi), math.sin(psi)
        wrench_body = np.array([c * tau[0] + s * tau[1], -s * tau[0] + c * tau[1], tau[2]])
        p = self.params
        return Command(thrust=np.clip(self.B_pinv @ wrench_body, -p.thrust_max, p.thrust_max),
                       torque=np.clip(tau[3:5], -p.torque_max, p.torque_max))


def nominal_parameters(values: dict) -> PlantParameters:
    """PlantParameters with the nominal-model fields taken from `values` (others default)."""
    return replace(PlantParameters(), **{name: values[name] for name in NOMINAL_MODEL_PARAMETERS})
