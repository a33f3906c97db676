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
joint axes): g(q) = 0 keeps the slot.
"""
from __future__ import annotations

import math

import numpy as np

from .parameters import PlantParameters

N_DOF = 5
N_THRUSTERS = 4


def thruster_matrix(params: PlantParameters) -> np.ndarray:
    """B in (X_b, Y_b, N) = B f for thrusters T1..T4 (interfaces.md)."""
    ty, tx = params.thruster_y, params.thruster_x
    return np.array([[1.0, 1.0, 0.0, 0.0],
                     [0.0, 0.0, 1.0, 1.0],
                     [-ty, ty, tx, -tx]])


def rotation(psi: float) -> np.ndarray:
    """R(psi): body-fixed to inertial rotation in the plane."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]])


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


def end_effector(params: PlantParameters, q: np.ndarray) -> np.ndarray:
    """Inertial end-effector position p_ee(q) (interfaces.md)."""
    return q[:2] + ArmGeometry(params, q).tip


def end_effector_jacobian(params: PlantParameters, q: np.ndarray) -> np.ndarray:
    """J(q), 2x5, with p_ee' = J qd."""
    g = ArmGeometry(params, q)
    return point_jacobian(g.tip, [np.zeros(2), g.base, g.elbow])


def end_effector_jdot_qd(params: PlantParameters, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Jdot qd: the end effector's acceleration at zero qdd (centripetal terms)."""
    g = ArmGeometry(params, q)
    w0, w1, w2 = qd[2], qd[2] + qd[3], qd[2] + qd[3] + qd[4]
    return -(w0**2 * g.base + w1**2 * params.l1 * g.e1 + w2**2 * params.l2 * g.e2)


class AuvmsDynamics:
    """M, C, D, g and the actuator maps of the AUVMS for one parameter set."""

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
        # Per link: half length and drag coefficient 0.5 rho Cd (2 r) per unit length.
        self._links = ((0.5 * p.l1, p.rho * p.Cd1 * p.r1), (0.5 * p.l2, p.rho * p.Cd2 * p.r2))

    # -- kinematics of the three bodies ----------------------------------------------------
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

    # -- the terms of the equations of motion ----------------------------------------------
    def body_terms(self, q: np.ndarray, qd_r: np.ndarray):
        """(J, nu, h): the nine body-frame velocity rows J (9x5, rows (u, v, w) of vehicle,
        link 1, link 2), the body velocities nu = J qd_r, and the inertial body-frame forces
        h = M_b Jdot_b qd_r + C_b(nu_b) nu_b, so that C(q, qd_r) qd_r = J^T h.

        Scalar closed forms of the terms of body_jacobians(), which this fast path is tested
        against."""
        p = self.params
        m = self.m_total
        _, _, psi, q1, q2 = q
        xd, yd, w0, dq1, dq2 = qd_r
        w1, w2 = w0 + dq1, w0 + dq1 + dq2
        c0, s0 = math.cos(psi), math.sin(psi)
        c1, s1 = math.cos(psi + q1), math.sin(psi + q1)
        c2, s2 = math.cos(psi + q1 + q2), math.sin(psi + q1 + q2)
        cq2, sq2 = math.cos(q2), math.sin(q2)
        cq1, sq1 = math.cos(q1), math.sin(q1)
        cq12, sq12 = math.cos(q1 + q2), math.sin(q1 + q2)
        bx, by = p.base_x, p.base_y
        h1, h2, l1 = 0.5 * p.l1, 0.5 * p.l2, p.l1
        # Base offset projected on the links' axes: R_b^T R(psi) (bx, by) = (dot, -cross).
        b_dot_e1, b_cross_e1 = bx * cq1 + by * sq1, bx * sq1 - by * cq1
        b_dot_e2, b_cross_e2 = bx * cq12 + by * sq12, bx * sq12 - by * cq12
        # Rows (u, v) of body b: x, y columns are R_b^T; a revolute column with lever d
        # (from its pivot to the body centre) is (d x e_b, d . e_b).
        jac = np.array([
            [c0, s0, 0.0, 0.0, 0.0],
            [-s0, c0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0, 0.0],
            [c1, s1, b_cross_e1, 0.0, 0.0],
            [-s1, c1, b_dot_e1 + h1, h1, 0.0],
            [0.0, 0.0, 1.0, 1.0, 0.0],
            [c2, s2, b_cross_e2 + l1 * sq2, l1 * sq2, 0.0],
            [-s2, c2, b_dot_e2 + l1 * cq2 + h2, l1 * cq2 + h2, h2],
            [0.0, 0.0, 1.0, 1.0, 1.0]])
        nu = jac @ qd_r
        u0, v0, u1, v1, u2, v2 = nu[0], nu[1], nu[3], nu[4], nu[6], nu[7]
        # Centripetal acceleration of each centre at qdd = 0, in the body's own frame:
        # a = -(w0^2 Rb + w1^2 (l1 or h1) e1 [+ w2^2 h2 e2]), then R_b^T a.
        a1u = -(w0 * w0 * b_dot_e1 + w1 * w1 * h1)
        a1v = w0 * w0 * b_cross_e1
        a2u = -(w0 * w0 * b_dot_e2 + w1 * w1 * l1 * cq2 + w2 * w2 * h2)
        a2v = w0 * w0 * b_cross_e2 + w1 * w1 * l1 * sq2
        # h = M_b (R^T a0 + w (v, -u)) + C_b(nu) nu, i.e. per body (Fossen's m2c yaw term is
        # the Munk moment (m22 - m11) u v):
        h = np.empty(9)
        for b, (u, v, w, au, av) in enumerate(((u0, v0, w0, 0.0, 0.0), (u1, v1, w1, a1u, a1v),
                                               (u2, v2, w2, a2u, a2v))):
            m11, m22 = m[b, 0], m[b, 1]
            h[3 * b] = m11 * au + (m11 - m22) * v * w
            h[3 * b + 1] = m22 * av + (m11 - m22) * u * w
            h[3 * b + 2] = (m22 - m11) * u * v
        return jac, nu, h

    def body_damping(self, nu: np.ndarray) -> np.ndarray:
        """Body-frame damping forces D_b(nu_b) nu_b (9): Fossen's linear plus quadratic
        vehicle damping, and each link's cross-flow drag as force and moment at its centre."""
        h = np.zeros(9)
        if not self.hydrodynamics:
            return h
        p = self.params
        u0, v0, w0 = nu[0], nu[1], nu[2]
        h[0] = -(p.X_u + p.X_uu * abs(u0)) * u0
        h[1] = -(p.Y_v + p.Y_vv * abs(v0)) * v0
        h[2] = -(p.N_r + p.N_rr * abs(w0)) * w0
        for b, (half, coeff) in ((1, self._links[0]), (2, self._links[1])):
            h[3 * b + 1], h[3 * b + 2] = cross_flow_drag(nu[3 * b + 1], nu[3 * b + 2], half, coeff)
        return h

    def mass_matrices(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M_RB(q), M_A(q)): rigid-body and added-mass parts of M(q)."""
        jac, _, _ = self.body_terms(q, np.zeros(N_DOF))
        return (jac.T @ (self.m_rb.reshape(9, 1) * jac), jac.T @ (self.m_a.reshape(9, 1) * jac))

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) = M_RB(q) + M_A(q), symmetric positive definite."""
        jac, _, _ = self.body_terms(q, np.zeros(N_DOF))
        return jac.T @ (self.m_total.reshape(9, 1) * jac)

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

    def damping_vector(self, q: np.ndarray, qd_r: np.ndarray) -> np.ndarray:
        """D(q, qd_r) qd_r: vehicle linear and quadratic damping plus link cross-flow drag, as
        generalized forces on the left-hand side (dissipative: qd_r . D qd_r >= 0)."""
        jac, nu, _ = self.body_terms(q, qd_r)
        return jac.T @ self.body_damping(nu)

    def restoring_vector(self, q: np.ndarray) -> np.ndarray:
        """g(q): zero in the horizontal plane with neutral buoyancy."""
        return np.zeros(N_DOF)

    def thrust_to_generalized(self, q: np.ndarray, thrust: np.ndarray) -> np.ndarray:
        """Generalized force of thruster forces f: J_0^T B f (body-frame wrench to inertial)."""
        x_b, y_b, n = self.B @ thrust
        c, s = math.cos(q[2]), math.sin(q[2])
        return np.array([c * x_b - s * y_b, s * x_b + c * y_b, n, 0.0, 0.0])

    def bias_vector(self, q: np.ndarray, qd_r: np.ndarray) -> np.ndarray:
        """n(q, qd_r) = C(q, qd_r) qd_r + D(q, qd_r) qd_r + g(q)."""
        jac, nu, h = self.body_terms(q, qd_r)
        return jac.T @ (h + self.body_damping(nu)) + self.restoring_vector(q)

    def relative_velocity(self, qd: np.ndarray, current: np.ndarray) -> np.ndarray:
        """qd_r = qd - (Vx, Vy, 0, 0, 0): velocity through the water (qd without hydrodynamics)."""
        qd_r = qd.copy()
        if self.hydrodynamics:
            qd_r[:2] -= current
        return qd_r

    def mass_and_bias(self, q: np.ndarray, qd_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M(q), n(q, qd_r)) from one evaluation of the body terms."""
        jac, nu, h = self.body_terms(q, qd_r)
        mass = jac.T @ (self.m_total.reshape(9, 1) * jac)
        return mass, jac.T @ (h + self.body_damping(nu)) + self.restoring_vector(q)

    def accelerations(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray,
                      current: np.ndarray) -> np.ndarray:
        """qdd from M(q) qdd = tau - n(q, qd_r)."""
        mass, bias = self.mass_and_bias(q, self.relative_velocity(qd, current))
        return np.linalg.solve(mass, tau - bias)

    def kinetic_energy(self, q: np.ndarray, qd: np.ndarray, current: np.ndarray) -> float:
        """Kinetic energy of the bodies (absolute velocity) and of the added fluid mass
        (velocity through the water)."""
        m_rb, m_a = self.mass_matrices(q)
        qd_r = self.relative_velocity(qd, current)
        return 0.5 * (qd @ m_rb @ qd + qd_r @ m_a @ qd_r)


_GAUSS2 = 1.0 / math.sqrt(3.0)


def cross_flow_drag(v: float, w: float, half: float, coeff: float) -> tuple[float, float]:
    """Strip-theory drag of a link whose normal velocity is v + w sigma, sigma in [-half, half]
    measured from its centre: (force, moment about the centre) on the left-hand side,
    coeff times the integrals of v_n |v_n| and sigma v_n |v_n|.

    Exact: the interval is split where v_n changes sign, and on each piece the integrands are
    polynomials of degree <= 3, which two-point Gauss-Legendre integrates exactly."""
    pieces = [(-half, half)]
    if w != 0.0:
        root = -v / w
        if -half < root < half:
            pieces = [(-half, root), (root, half)]
    force = moment = 0.0
    for lo, hi in pieces:
        mid, rad = 0.5 * (lo + hi), 0.5 * (hi - lo)
        for sigma in (mid - rad * _GAUSS2, mid + rad * _GAUSS2):
            vn = v + w * sigma
            density = rad * vn * abs(vn)
            force += density
            moment += sigma * density
    return coeff * force, coeff * moment
