"""Equations of motion of the planar AUVMS in generalized coordinates q = (x, y, psi, q1, q2).

    M(q) qdd + C(q, qd_r) qd_r + D(q, qd_r) qd_r + g(q) = tau + tau_dis,   qd_r = qd - (Vc, 0, 0, 0)

Three bodies: the vehicle (0) and links 1 and 2. Each body b has, at its centre and in its own
frame (x along the vehicle's axis or the link), a diagonal generalized mass M_b = M_RB,b + M_A,b
(rigid body plus added fluid mass: Fossen, Handbook of Marine Craft Hydrodynamics, 2nd ed.,
eqs. 6.50 and 6.51 in 3 DOF) and body velocity nu_b = J_b(q) qd. Projecting each body's
Kirchhoff equations M_b nu_b' + C_b(nu_b) nu_b = tau_b onto q (Kane's method) gives

    M(q)      = sum_b J_b^T M_b J_b
    C(q, qd)  = sum_b J_b^T (M_b Jdot_b + C_b(nu_b) J_b)

with C_b(nu) = [[0, 0, -m22 v], [0, 0, m11 u], [m22 v, -m11 u, 0]], the skew-symmetric
parametrization of Fossen's m2c (its yaw entry is the Munk moment (m22 - m11) u v). Since every
C_b is skew-symmetric, Mdot - 2C is skew-symmetric. A constant irrotational current enters
through the relative velocity only (Fossen sec. 10.3): the rigid-body terms are invariant
under a constant velocity offset, the fluid terms depend on the velocity through the water.

Vehicle damping is Fossen's linear-plus-quadratic D(nu_r); the links' drag is cross-flow
strip theory (Morison drag with the normal relative velocity, integrated along the link by
Gauss-Legendre quadrature). Restoring forces vanish in this plane (neutral buoyancy, vertical
joint axes): g(q) = 0.
"""
from __future__ import annotations

import math

import numpy as np

from . import spd5
from .parameters import PlantParameters

N_DOF = 5
N_THRUSTERS = 4


def thruster_matrix(params: PlantParameters) -> np.ndarray:
    """B in (X_b, Y_b, N) = B f for thrusters T1..T4 (interfaces.md)."""
    ty, tx = params.thruster_y, params.thruster_x
    return np.array([[1.0, 1.0, 0.0, 0.0],
                     [0.0, 0.0, 1.0, 1.0],
                     [-ty, ty, tx, -tx]])


class ArmGeometry:
    """Positions of the arm's joints and link directions at configuration q, relative to the
    vehicle's origin and expressed in the inertial frame."""

    __slots__ = ("angles", "base", "elbow", "tip", "e1", "e2")

    def __init__(self, params: PlantParameters, q: np.ndarray):
        psi, q1, q2 = q[2], q[3], q[4]
        self.angles = (psi, psi + q1, psi + q1 + q2)
        c, s = math.cos(psi), math.sin(psi)
        self.base = np.array([c * params.base_x - s * params.base_y,
                              s * params.base_x + c * params.base_y])
        self.e1 = np.array([math.cos(self.angles[1]), math.sin(self.angles[1])])
        self.e2 = np.array([math.cos(self.angles[2]), math.sin(self.angles[2])])
        self.elbow = self.base + params.l1 * self.e1
        self.tip = self.elbow + params.l2 * self.e2


def _perp(v: np.ndarray) -> np.ndarray:
    """S v with S = [[0, -1], [1, 0]]: v turned by +90 degrees."""
    return np.array([-v[1], v[0]])


def point_jacobian(offset: np.ndarray, pivots: list[np.ndarray | None]) -> np.ndarray:
    """2x5 Jacobian of the inertial velocity of a point at `offset` from the vehicle origin.

    pivots[k] is the pivot of revolute coordinate k (psi, q1, q2), or None if the point does
    not move with that coordinate; column k is then S (offset - pivot)."""
    jac = np.zeros((2, N_DOF))
    jac[0, 0] = jac[1, 1] = 1.0
    for k, pivot in enumerate(pivots):
        if pivot is not None:
            jac[:, 2 + k] = _perp(offset - pivot)
    return jac


def end_effector_kinematics(params: PlantParameters, q, qd) -> tuple:
    """(p_ee, p_ee', J row x, J row y, Jdot qd) as tuples of floats: the inertial end-effector
    position and velocity (interfaces.md), the rows of J(q) with p_ee' = J qd, and the
    end effector's acceleration at qdd = 0 (centripetal terms)."""
    bx, by, l1, l2 = params.base_x, params.base_y, params.l1, params.l2
    psi, theta1 = q[2], q[2] + q[3]
    theta2 = theta1 + q[4]
    c0, s0 = math.cos(psi), math.sin(psi)
    base_x, base_y = c0 * bx - s0 * by, s0 * bx + c0 * by
    link1_x, link1_y = l1 * math.cos(theta1), l1 * math.sin(theta1)
    link2_x, link2_y = l2 * math.cos(theta2), l2 * math.sin(theta2)
    tip_x, tip_y = base_x + link1_x + link2_x, base_y + link1_y + link2_y
    # Column k of a revolute coordinate: S (tip - pivot), S = [[0, -1], [1, 0]].
    row_x = (1.0, 0.0, -tip_y, -(link1_y + link2_y), -link2_y)
    row_y = (0.0, 1.0, tip_x, link1_x + link2_x, link2_x)
    xd, yd, w0, dq1, dq2 = qd
    w1 = w0 + dq1
    w2 = w1 + dq2
    velocity = (xd + row_x[2] * w0 + row_x[3] * dq1 + row_x[4] * dq2,
                yd + row_y[2] * w0 + row_y[3] * dq1 + row_y[4] * dq2)
    jdot_qd = (-(w0 * w0 * base_x + w1 * w1 * link1_x + w2 * w2 * link2_x),
               -(w0 * w0 * base_y + w1 * w1 * link1_y + w2 * w2 * link2_y))
    return (q[0] + tip_x, q[1] + tip_y), velocity, row_x, row_y, jdot_qd


def end_effector(params: PlantParameters, q) -> np.ndarray:
    """Inertial end-effector position p_ee(q) (interfaces.md)."""
    return np.array(end_effector_kinematics(params, q, (0.0,) * N_DOF)[0])


def end_effector_jacobian(params: PlantParameters, q) -> np.ndarray:
    """J(q), 2x5, with p_ee' = J qd."""
    return np.array(end_effector_kinematics(params, q, (0.0,) * N_DOF)[2:4])


def end_effector_jdot_qd(params: PlantParameters, q, qd) -> np.ndarray:
    """Jdot qd: the end effector's acceleration at zero qdd (centripetal terms)."""
    return np.array(end_effector_kinematics(params, q, qd)[4])


def arm_rows(params_geometry: tuple, psi: float, q1: float, q2: float) -> tuple:
    """The entries of J = d nu / d qd (nine rows: u, v, w of vehicle, link 1, link 2) and the
    lever terms of the centripetal accelerations, at the angles psi, q1, q2.

    Rows (u, v) of body b: the x, y columns are R(theta_b)^T; a revolute column with lever d
    (from its pivot to the body's centre) is (d x e_b, d . e_b); rows w are (0, 0, 1, [1, [1]]):
        u0 = ( c0,  s0,  0,  0,  0)     u1 = ( c1,  s1, A1,  0,  0)     u2 = ( c2,  s2, A2, a2,  0)
        v0 = (-s0,  c0,  0,  0,  0)     v1 = (-s1,  c1, B1, h1,  0)     v2 = (-s2,  c2, B2, b2, h2)
    Returns (c0, s0, c1, s1, c2, s2, A1, B1, A2, a2, B2, b2, bd1, bc1, bd2, bc2, l1c2, l1s2):
    bd, bc = the base offset's dot and cross products with each link's axis, l1c2, l1s2 =
    l1 cos q2, l1 sin q2."""
    bx, by, h1, h2, l1 = params_geometry
    c0, s0 = math.cos(psi), math.sin(psi)
    c1, s1 = math.cos(psi + q1), math.sin(psi + q1)
    c2, s2 = math.cos(psi + q1 + q2), math.sin(psi + q1 + q2)
    cq1, sq1 = math.cos(q1), math.sin(q1)
    cq12, sq12 = math.cos(q1 + q2), math.sin(q1 + q2)
    l1c2, l1s2 = l1 * math.cos(q2), l1 * math.sin(q2)
    # Base offset projected on the links' axes: R_b^T R(psi) (bx, by) = (dot, -cross).
    bd1, bc1 = bx * cq1 + by * sq1, bx * sq1 - by * cq1
    bd2, bc2 = bx * cq12 + by * sq12, bx * sq12 - by * cq12
    return (c0, s0, c1, s1, c2, s2, bc1, bd1 + h1, bc2 + l1s2, l1s2, bd2 + l1c2 + h2, l1c2 + h2,
            bd1, bc1, bd2, bc2, l1c2, l1s2)


def packed_mass(rows: tuple, h1: float, h2: float, masses: tuple) -> tuple:
    """sum over the nine rows of m_row J_row^T J_row, packed as in auvmslib.spd5, for the
    rows of arm_rows() and the row masses (m11, m22, m33 of vehicle, link 1, link 2)."""
    c0, s0, c1, s1, c2, s2, a_1, b_1, a_2, a2, b_2, b2 = rows[:12]
    mu0, mv0, mw0, mu1, mv1, mw1, mu2, mv2, mw2 = masses
    return (mu0 * c0 * c0 + mv0 * s0 * s0 + mu1 * c1 * c1 + mv1 * s1 * s1
            + mu2 * c2 * c2 + mv2 * s2 * s2,
            (mu0 - mv0) * c0 * s0 + (mu1 - mv1) * c1 * s1 + (mu2 - mv2) * c2 * s2,
            mu1 * c1 * a_1 - mv1 * s1 * b_1 + mu2 * c2 * a_2 - mv2 * s2 * b_2,
            -mv1 * s1 * h1 + mu2 * c2 * a2 - mv2 * s2 * b2,
            -mv2 * s2 * h2,
            mu0 * s0 * s0 + mv0 * c0 * c0 + mu1 * s1 * s1 + mv1 * c1 * c1
            + mu2 * s2 * s2 + mv2 * c2 * c2,
            mu1 * s1 * a_1 + mv1 * c1 * b_1 + mu2 * s2 * a_2 + mv2 * c2 * b_2,
            mv1 * c1 * h1 + mu2 * s2 * a2 + mv2 * c2 * b2,
            mv2 * c2 * h2,
            mw0 + mu1 * a_1 * a_1 + mv1 * b_1 * b_1 + mw1 + mu2 * a_2 * a_2
            + mv2 * b_2 * b_2 + mw2,
            mv1 * b_1 * h1 + mw1 + mu2 * a_2 * a2 + mv2 * b_2 * b2 + mw2,
            mv2 * b_2 * h2 + mw2,
            mv1 * h1 * h1 + mw1 + mu2 * a2 * a2 + mv2 * b2 * b2 + mw2,
            mv2 * b2 * h2 + mw2,
            mv2 * h2 * h2 + mw2)


def quadratic_form(packed: tuple, x) -> float:
    """x^T A x for a packed symmetric 5x5 A."""
    a00, a01, a02, a03, a04, a11, a12, a13, a14, a22, a23, a24, a33, a34, a44 = packed
    x0, x1, x2, x3, x4 = x
    return (a00 * x0 * x0 + a11 * x1 * x1 + a22 * x2 * x2 + a33 * x3 * x3 + a44 * x4 * x4
            + 2.0 * (x0 * (a01 * x1 + a02 * x2 + a03 * x3 + a04 * x4)
                     + x1 * (a12 * x2 + a13 * x3 + a14 * x4) + x2 * (a23 * x3 + a24 * x4)
                     + a34 * x3 * x4))


class AuvmsDynamics:
    """M, C, D, g and the actuator maps of the AUVMS for one parameter set.

    terms() evaluates M(q) and n(q, qd_r) in scalar closed form, M = sum over the nine rows of
    m_row J_row^T J_row and n = J^T (h + d); the simulation calls it four times per RK4
    sub-step, so it avoids numpy's per-call cost on tiny arrays. The matrix forms
    (body_jacobians, coriolis_matrix) are the reference the closed forms are tested against."""

    def __init__(self, params: PlantParameters, hydrodynamics: bool = True):
        self.params = params
        self.hydrodynamics = bool(hydrodynamics)
        p = params
        iz1, iz2 = p.link_inertias
        # Diagonals of M_RB,b and M_A,b: (surge / axial, sway / transverse, yaw).
        self.m_rb = np.array([[p.m_v, p.m_v, p.Iz_v], [p.m1, p.m1, iz1], [p.m2, p.m2, iz2]])
        if self.hydrodynamics:
            a1, a2 = p.link_added_masses
            ai1, ai2 = p.link_added_inertias
            self.m_a = np.array([[-p.X_udot, -p.Y_vdot, -p.N_rdot],
                                 [0.0, a1, ai1], [0.0, a2, ai2]])
        else:
            self.m_a = np.zeros((3, 3))
        self.m_total = self.m_rb + self.m_a
        self.B = thruster_matrix(p)
        # Scalars of the closed forms: geometry, row masses, damping coefficients; per link
        # half length and drag coefficient 0.5 rho Cd (2 r) per unit length.
        self.geometry = (p.base_x, p.base_y, 0.5 * p.l1, 0.5 * p.l2, p.l1)
        self._masses = tuple(self.m_total.ravel().tolist())
        self._rigid_masses, self._added_masses = (tuple(self.m_rb.ravel().tolist()),
                                                  tuple(self.m_a.ravel().tolist()))
        self._damping = (p.X_u, p.X_uu, p.Y_v, p.Y_vv, p.N_r, p.N_rr,
                         0.5 * p.l1, p.rho * p.Cd1 * p.r1, 0.5 * p.l2, p.rho * p.Cd2 * p.r2)

    # -- kinematics of the three bodies: the matrix form -----------------------------------
    def body_jacobians(self, q: np.ndarray, qd: np.ndarray | None = None):
        """J_b (3x5) of each body (nu_b = J_b qd, in the body's frame) and, if qd is given,
        Jdot_b. Returns (J, Jdot) stacked as (3, 3, 5) arrays (Jdot None without qd)."""
        p = self.params
        g = ArmGeometry(p, q)
        origin = np.zeros(2)
        centre1 = g.base + 0.5 * p.l1 * g.e1
        centre2 = g.elbow + 0.5 * p.l2 * g.e2
        jp = (point_jacobian(origin, [None, None, None]),
              point_jacobian(centre1, [origin, g.base, None]),
              point_jacobian(centre2, [origin, g.base, g.elbow]))
        rates = None
        if qd is not None:
            rates = (qd[2], qd[2] + qd[3], qd[2] + qd[3] + qd[4])
            # Jpdot columns: S (v_point - v_pivot) = -(sum of w_k times the chain's lever arms).
            w0, w1, w2 = rates
            arm1 = w1 * 0.5 * p.l1 * g.e1
            arm2 = w2 * 0.5 * p.l2 * g.e2
            elbow_arm = w1 * p.l1 * g.e1
            jpdot = (np.zeros((2, N_DOF)), np.zeros((2, N_DOF)), np.zeros((2, N_DOF)))
            jpdot[1][:, 2] = -(w0 * g.base + arm1)
            jpdot[1][:, 3] = -arm1
            jpdot[2][:, 2] = -(w0 * g.base + elbow_arm + arm2)
            jpdot[2][:, 3] = -(elbow_arm + arm2)
            jpdot[2][:, 4] = -arm2
        jac = np.zeros((3, 3, N_DOF))
        jac_dot = np.zeros((3, 3, N_DOF)) if qd is not None else None
        for b in range(3):
            c, s = math.cos(g.angles[b]), math.sin(g.angles[b])
            rt = np.array([[c, s], [-s, c]])  # R(theta_b)^T
            jac[b, :2] = rt @ jp[b]
            jac[b, 2, 2:2 + b + 1] = 1.0  # theta_b = psi (+ q1 (+ q2))
            if qd is not None:
                # d/dt R^T = -w R^T S, so Jdot = -w R^T S Jp + R^T Jpdot.
                rts = np.array([[s, -c], [c, s]])  # R^T S
                jac_dot[b, :2] = -rates[b] * (rts @ jp[b]) + rt @ jpdot[b]
        return jac, jac_dot

    @staticmethod
    def body_coriolis(m_diag: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """Fossen's skew-symmetric C_b(nu) for a diagonal body mass (m11, m22, m33)."""
        u, v = nu[0], nu[1]
        return np.array([[0.0, 0.0, -m_diag[1] * v],
                         [0.0, 0.0, m_diag[0] * u],
                         [m_diag[1] * v, -m_diag[0] * u, 0.0]])

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, qd) such that Mdot - 2C is skew-symmetric (qd: velocity through the water)."""
        jac, jac_dot = self.body_jacobians(q, qd)
        c = np.zeros((N_DOF, N_DOF))
        for b in range(3):
            nu = jac[b] @ qd
            c += jac[b].T @ (self.m_total[b][:, None] * jac_dot[b]
                             + self.body_coriolis(self.m_total[b], nu) @ jac[b])
        return c

    # -- the terms of the equations of motion: closed forms --------------------------------
    def terms(self, q, qd, current=(0.0, 0.0),
              include_damping: bool = True) -> tuple[tuple, tuple]:
        """(M(q) packed as in auvmslib.spd5, n(q, qd_r) = C qd_r + D qd_r + g) as tuples of
        floats, qd_r = qd - (current, 0, 0, 0) (relative_velocity); without include_damping
        n lacks D qd_r. q, qd: sequences of 5 floats.

        n = J^T f with the body-frame forces f = h + d of each body: h = M_b Jdot_b qd_r +
        C_b(nu_b) nu_b (Fossen's m2c; its yaw entry is the Munk moment (m22 - m11) u v), d
        the damping forces: Fossen's linear plus quadratic vehicle damping, and each link's
        cross-flow drag as force and moment at its centre. g = 0 in this plane."""
        rows = arm_rows(self.geometry, q[2], q[3], q[4])
        c0, s0, c1, s1, c2, s2, a_1, b_1, a_2, a2, b_2, b2, bd1, bc1, bd2, bc2, l1c2, l1s2 = rows
        _, _, h1, h2, _ = self.geometry
        masses = self._masses
        mass = packed_mass(rows, h1, h2, masses)
        mu0, mv0, _, mu1, mv1, _, mu2, mv2, _ = masses
        # nu = J qd_r, row by row (arm_rows).
        xd, yd, w0, dq1, dq2 = qd
        if self.hydrodynamics:
            xd, yd = xd - current[0], yd - current[1]
        w1 = w0 + dq1
        w2 = w1 + dq2
        u0, v0 = c0 * xd + s0 * yd, -s0 * xd + c0 * yd
        u1, v1 = c1 * xd + s1 * yd + a_1 * w0, -s1 * xd + c1 * yd + b_1 * w0 + h1 * dq1
        u2 = c2 * xd + s2 * yd + a_2 * w0 + a2 * dq1
        v2 = -s2 * xd + c2 * yd + b_2 * w0 + b2 * dq1 + h2 * dq2
        # Centripetal acceleration of each link's centre at qdd = 0 in its own frame:
        # R_b^T a with a = -(w0^2 R base + w1^2 (h1 or l1) e1 [+ w2^2 h2 e2]).
        w00, w11 = w0 * w0, w1 * w1
        a1u, a1v = -(w00 * bd1 + w11 * h1), w00 * bc1
        a2u = -(w00 * bd2 + w11 * l1c2 + w2 * w2 * h2)
        a2v = w00 * bc2 + w11 * l1s2
        f0, f1, f2 = (mu0 - mv0) * v0 * w0, (mu0 - mv0) * u0 * w0, (mv0 - mu0) * u0 * v0
        f3 = mu1 * a1u + (mu1 - mv1) * v1 * w1
        f4 = mv1 * a1v + (mu1 - mv1) * u1 * w1
        f5 = (mv1 - mu1) * u1 * v1
        f6 = mu2 * a2u + (mu2 - mv2) * v2 * w2
        f7 = mv2 * a2v + (mu2 - mv2) * u2 * w2
        f8 = (mv2 - mu2) * u2 * v2
        if include_damping and self.hydrodynamics:
            x_u, x_uu, y_v, y_vv, n_r, n_rr, half1, coeff1, half2, coeff2 = self._damping
            f0 -= (x_u + x_uu * abs(u0)) * u0
            f1 -= (y_v + y_vv * abs(v0)) * v0
            f2 -= (n_r + n_rr * abs(w0)) * w0
            force, moment = cross_flow_drag(v1, w1, half1, coeff1)
            f4, f5 = f4 + force, f5 + moment
            force, moment = cross_flow_drag(v2, w2, half2, coeff2)
            f7, f8 = f7 + force, f8 + moment
        bias = (c0 * f0 - s0 * f1 + c1 * f3 - s1 * f4 + c2 * f6 - s2 * f7,
                s0 * f0 + c0 * f1 + s1 * f3 + c1 * f4 + s2 * f6 + c2 * f7,
                f2 + a_1 * f3 + b_1 * f4 + f5 + a_2 * f6 + b_2 * f7 + f8,
                h1 * f4 + f5 + a2 * f6 + b2 * f7 + f8,
                h2 * f7 + f8)
        return mass, bias

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) = M_RB(q) + M_A(q), symmetric positive definite."""
        return spd5.unpacked(self.terms(q, (0.0,) * N_DOF)[0])

    def bias_vector(self, q: np.ndarray, qd_r: np.ndarray) -> np.ndarray:
        """n(q, qd_r) = C(q, qd_r) qd_r + D(q, qd_r) qd_r + g(q)."""
        return np.array(self.terms(q, qd_r)[1])

    def damping_vector(self, q: np.ndarray, qd_r: np.ndarray) -> np.ndarray:
        """D(q, qd_r) qd_r: vehicle linear and quadratic damping plus link cross-flow drag, as
        generalized forces on the left-hand side (dissipative: qd_r . D qd_r >= 0)."""
        undamped = self.terms(q, qd_r, include_damping=False)[1]
        return self.bias_vector(q, qd_r) - np.array(undamped)

    def relative_velocity(self, qd, current) -> tuple:
        """qd_r = qd - (Vx, Vy, 0, 0, 0): velocity through the water (qd without hydrodynamics)."""
        if not self.hydrodynamics:
            return tuple(qd)
        return (qd[0] - current[0], qd[1] - current[1], qd[2], qd[3], qd[4])

    def accelerations(self, q, qd, tau, current) -> tuple:
        """qdd from M(q) qdd = tau - n(q, qd_r)."""
        mass, n = self.terms(q, qd, current)
        return spd5.solve(spd5.factor(mass), (tau[0] - n[0], tau[1] - n[1], tau[2] - n[2],
                                              tau[3] - n[3], tau[4] - n[4]))

    def body_wrench(self, thrust) -> tuple[float, float, float]:
        """(X_b, Y_b, N) = B f: the body-frame wrench of the thruster forces f (interfaces.md)."""
        ty, tx = self.params.thruster_y, self.params.thruster_x
        f1, f2, f3, f4 = thrust
        return f1 + f2, f3 + f4, -ty * f1 + ty * f2 + tx * f3 - tx * f4

    def kinetic_energy(self, q, qd, current) -> float:
        """Kinetic energy of the bodies (absolute velocity) and of the added fluid mass
        (velocity through the water): (qd^T M_RB qd + qd_r^T M_A qd_r) / 2."""
        rows = arm_rows(self.geometry, q[2], q[3], q[4])
        _, _, h1, h2, _ = self.geometry
        rigid = packed_mass(rows, h1, h2, self._rigid_masses)
        added = packed_mass(rows, h1, h2, self._added_masses)
        return 0.5 * (quadratic_form(rigid, qd)
                      + quadratic_form(added, self.relative_velocity(qd, current)))


_GAUSS2 = 1.0 / math.sqrt(3.0)


def cross_flow_drag(v: float, w: float, half: float, coeff: float) -> tuple[float, float]:
    """Strip-theory drag of a link whose normal velocity is v + w sigma, sigma in [-half, half]
    measured from its centre: (force, moment about the centre) on the left-hand side,
    coeff times the integrals of v_n |v_n| and sigma v_n |v_n|.

    Exact: the interval is split where v_n changes sign, and on each piece the integrands are
    polynomials of degree <= 3, which two-point Gauss-Legendre integrates exactly."""
    if w != 0.0 and -half < -v / w < half:
        force_lo, moment_lo = _gauss_piece(v, w, -half, -v / w)
        force_hi, moment_hi = _gauss_piece(v, w, -v / w, half)
        return coeff * (force_lo + force_hi), coeff * (moment_lo + moment_hi)
    # One piece, symmetric about the centre (the common case, written out).
    sigma = half * _GAUSS2
    vn_1, vn_2 = v - w * sigma, v + w * sigma
    density_1, density_2 = half * vn_1 * abs(vn_1), half * vn_2 * abs(vn_2)
    return coeff * (density_1 + density_2), coeff * (sigma * (density_2 - density_1))


def _gauss_piece(v: float, w: float, lo: float, hi: float) -> tuple[float, float]:
    """Two-point Gauss-Legendre integrals of v_n |v_n| and sigma v_n |v_n| over [lo, hi]."""
    mid, rad = 0.5 * (lo + hi), 0.5 * (hi - lo)
    sigma_1, sigma_2 = mid - rad * _GAUSS2, mid + rad * _GAUSS2
    vn_1, vn_2 = v + w * sigma_1, v + w * sigma_2
    density_1, density_2 = rad * vn_1 * abs(vn_1), rad * vn_2 * abs(vn_2)
    return density_1 + density_2, sigma_1 * density_1 + sigma_2 * density_2
