"""Equations of motion of the planar AUVMS in generalized coordinates q = (x, y, psi, q1, q2):
the fast path the simulation and the controllers run.

    M(q) qdd + C(q, qd_r) qd_r + D(q, qd_r) qd_r + g(q) = tau + tau_dis,   qd_r = qd - (Vc, 0, 0, 0)

(the paper's eq. (1), its F folded into C and D). Three bodies: the vehicle (0) and links 1 and
2. Each body b has, at its centre and in its own frame (x along the vehicle's axis or the
link), a diagonal generalized mass M_b = M_RB,b + M_A,b (rigid body plus added fluid mass) and
body velocity nu_b = (u_b, v_b, r_b) = J_b(q) qd. Projecting each body's Kirchhoff equations
M_b nu_b' + C_b(nu_b) nu_b = tau_b onto q (Kane's method) gives

    M(q)      = sum_b J_b^T M_b J_b
    C(q, qd)  = sum_b J_b^T (M_b Jdot_b + C_b(nu_b) J_b)

with C_b(nu) = [[0, 0, -m22 v], [0, 0, m11 u], [m22 v, -m11 u, 0]], Fossen's m2c (its yaw entry
is the Munk moment (m22 - m11) u v). Since every C_b is skew-symmetric, Mdot - 2C is
skew-symmetric. A constant irrotational current enters through the relative velocity only: the
rigid-body terms are invariant under a constant velocity offset, the fluid terms depend on the
velocity through the water.

Vehicle damping is Fossen's linear-plus-quadratic D(nu_r); the links' drag is cross-flow
strip theory (Morison drag with the normal relative velocity, integrated along the link by
Gauss-Legendre quadrature). Restoring forces vanish in this plane (neutral buoyancy, vertical
joint axes): g(q) = 0.

Everything here is unrolled scalar arithmetic on Python floats, for speed. The same equations
in readable matrix form, per body and in the paper's block form, are in
auvmslib.dynamics_reference; the tests assert that the two agree to rounding.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from . import spd5
from .parameters import PlantParameters

if TYPE_CHECKING:  # the functions returning arrays import numpy when called: FMUs need none
    import numpy as np

N_DOF = 5
N_THRUSTERS = 4


def thruster_matrix(params: PlantParameters) -> np.ndarray:
    """B in (X_b, Y_b, N) = B f for thrusters T1..T4 (docs/interfaces.md)."""
    import numpy
    ty, tx = params.thruster_y, params.thruster_x
    return numpy.array([[1.0, 1.0, 0.0, 0.0],
                        [0.0, 0.0, 1.0, 1.0],
                        [-ty, ty, tx, -tx]])


def end_effector_kinematics(params: PlantParameters, q, qd) -> tuple:
    """(p_ee, p_ee', J row x, J row y, Jdot qd) as tuples of floats: the inertial end-effector
    position and velocity (docs/interfaces.md), the rows of J(q) with p_ee' = J qd, and the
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
    xd, yd, r0, dq1, dq2 = qd
    r1 = r0 + dq1
    r2 = r1 + dq2
    velocity = (xd + row_x[2] * r0 + row_x[3] * dq1 + row_x[4] * dq2,
                yd + row_y[2] * r0 + row_y[3] * dq1 + row_y[4] * dq2)
    jdot_qd = (-(r0 * r0 * base_x + r1 * r1 * link1_x + r2 * r2 * link2_x),
               -(r0 * r0 * base_y + r1 * r1 * link1_y + r2 * r2 * link2_y))
    return (q[0] + tip_x, q[1] + tip_y), velocity, row_x, row_y, jdot_qd


def end_effector(params: PlantParameters, q) -> np.ndarray:
    """Inertial end-effector position p_ee(q) (docs/interfaces.md)."""
    import numpy
    return numpy.array(end_effector_kinematics(params, q, (0.0,) * N_DOF)[0])


def end_effector_jacobian(params: PlantParameters, q) -> np.ndarray:
    """J(q), 2x5, with p_ee' = J qd."""
    import numpy
    return numpy.array(end_effector_kinematics(params, q, (0.0,) * N_DOF)[2:4])


def end_effector_jdot_qd(params: PlantParameters, q, qd) -> np.ndarray:
    """Jdot qd: the end effector's acceleration at zero qdd (centripetal terms)."""
    import numpy
    return numpy.array(end_effector_kinematics(params, q, qd)[4])


def arm_rows(params_geometry: tuple, psi: float, q1: float, q2: float) -> tuple:
    """The entries of the body Jacobians J_b = d nu_b / d qd (nine rows: u, v, r of the vehicle,
    link 1 and link 2) and the lever terms of the centripetal accelerations, at psi, q1, q2.

    Rows u, v of body b: the x, y columns are R(theta_b)^T; a revolute column with lever d
    (from its pivot to the body's centre) is (d x e_b, d . e_b); rows r are (0, 0, 1, [1, [1]]).
    Named by row and column (u1_psi: row u1, column psi; h1, h2: the links' half lengths):
        u0 = ( c0, s0,      0,     0,  0)        v0 = (-s0, c0,      0,     0,  0)
        u1 = ( c1, s1, u1_psi,     0,  0)        v1 = (-s1, c1, v1_psi,    h1,  0)
        u2 = ( c2, s2, u2_psi, u2_q1,  0)        v2 = (-s2, c2, v2_psi, v2_q1, h2)
    Returns (c0, s0, c1, s1, c2, s2, u1_psi, v1_psi, u2_psi, u2_q1, v2_psi, v2_q1,
    bd1, bc1, bd2, bc2, l1c2, l1s2): bd, bc = the base offset's dot and cross products with each
    link's axis, l1c2, l1s2 = l1 cos q2, l1 sin q2."""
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
    return (c0, s0, c1, s1, c2, s2,
            bc1, bd1 + h1,  # u1_psi, v1_psi
            bc2 + l1s2, l1s2, bd2 + l1c2 + h2, l1c2 + h2,  # u2_psi, u2_q1, v2_psi, v2_q1
            bd1, bc1, bd2, bc2, l1c2, l1s2)


def packed_mass(rows: tuple, h1: float, h2: float, masses: tuple) -> tuple:
    """M = sum over the nine rows of m_row J_row^T J_row, packed as in auvmslib.spd5, for the
    rows of arm_rows() and the row masses (mu_b, mv_b, mr_b) = (m11, m22, m33) of the vehicle,
    link 1 and link 2."""
    c0, s0, c1, s1, c2, s2, u1_psi, v1_psi, u2_psi, u2_q1, v2_psi, v2_q1 = rows[:12]
    mu0, mv0, mr0, mu1, mv1, mr1, mu2, mv2, mr2 = masses
    return (mu0 * c0 * c0 + mv0 * s0 * s0 + mu1 * c1 * c1 + mv1 * s1 * s1
            + mu2 * c2 * c2 + mv2 * s2 * s2,
            (mu0 - mv0) * c0 * s0 + (mu1 - mv1) * c1 * s1 + (mu2 - mv2) * c2 * s2,
            mu1 * c1 * u1_psi - mv1 * s1 * v1_psi + mu2 * c2 * u2_psi - mv2 * s2 * v2_psi,
            -mv1 * s1 * h1 + mu2 * c2 * u2_q1 - mv2 * s2 * v2_q1,
            -mv2 * s2 * h2,
            mu0 * s0 * s0 + mv0 * c0 * c0 + mu1 * s1 * s1 + mv1 * c1 * c1
            + mu2 * s2 * s2 + mv2 * c2 * c2,
            mu1 * s1 * u1_psi + mv1 * c1 * v1_psi + mu2 * s2 * u2_psi + mv2 * c2 * v2_psi,
            mv1 * c1 * h1 + mu2 * s2 * u2_q1 + mv2 * c2 * v2_q1,
            mv2 * c2 * h2,
            mr0 + mu1 * u1_psi * u1_psi + mv1 * v1_psi * v1_psi + mr1 + mu2 * u2_psi * u2_psi
            + mv2 * v2_psi * v2_psi + mr2,
            mv1 * v1_psi * h1 + mr1 + mu2 * u2_psi * u2_q1 + mv2 * v2_psi * v2_q1 + mr2,
            mv2 * v2_psi * h2 + mr2,
            mv1 * h1 * h1 + mr1 + mu2 * u2_q1 * u2_q1 + mv2 * v2_q1 * v2_q1 + mr2,
            mv2 * v2_q1 * h2 + mr2,
            mv2 * h2 * h2 + mr2)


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
    sub-step, so it avoids numpy's per-call cost on tiny arrays. The matrix form per body
    (auvmslib.dynamics_reference.AuvmsReference) is the reference the closed forms are tested
    against."""

    def __init__(self, params: PlantParameters, hydrodynamics: bool = True):
        self.params = params
        self.hydrodynamics = bool(hydrodynamics)
        p = params
        iz1, iz2 = p.link_inertias
        # Diagonals of M_RB,b and M_A,b per body (vehicle, link 1, link 2), row after row:
        # (surge / axial, sway / transverse, yaw).
        rigid = (p.m_v, p.m_v, p.Iz_v, p.m1, p.m1, iz1, p.m2, p.m2, iz2)
        if self.hydrodynamics:
            a1, a2 = p.link_added_masses
            ai1, ai2 = p.link_added_inertias
            added = (-p.X_udot, -p.Y_vdot, -p.N_rdot, 0.0, a1, ai1, 0.0, a2, ai2)
        else:
            added = (0.0,) * 9
        # Scalars of the closed forms: geometry, row masses, damping coefficients; per link
        # half length and drag coefficient 0.5 rho Cd (2 r) per unit length.
        self.geometry = (p.base_x, p.base_y, 0.5 * p.l1, 0.5 * p.l2, p.l1)
        self._rigid_masses = tuple(float(m) for m in rigid)
        self._added_masses = tuple(float(m) for m in added)
        self._masses = tuple(r + a for r, a in zip(self._rigid_masses, self._added_masses))
        self._damping = (p.X_u, p.X_uu, p.Y_v, p.Y_vv, p.N_r, p.N_rr,
                         0.5 * p.l1, p.rho * p.Cd1 * p.r1, 0.5 * p.l2, p.rho * p.Cd2 * p.r2)

    # -- the terms of the equations of motion: closed forms --------------------------------
    def terms(self, q, qd, current=(0.0, 0.0),
              include_damping: bool = True) -> tuple[tuple, tuple]:
        """(M(q) packed as in auvmslib.spd5, n(q, qd_r) = C qd_r + D qd_r + g) as tuples of
        floats, qd_r = qd - (current, 0, 0, 0) (relative_velocity); without include_damping
        n lacks D qd_r. q, qd: sequences of 5 floats.

        n = J^T f with the body-frame forces f = h + d of each body b, (fu_b, fv_b, fr_b) along
        its rows u, v, r: h = M_b Jdot_b qd_r + C_b(nu_b) nu_b (Fossen's m2c; its yaw entry is
        the Munk moment (m22 - m11) u v), with Jdot_b qd_r = R_b^T times the centripetal
        acceleration (au_b, av_b) of the centre; d the damping forces: Fossen's linear plus
        quadratic vehicle damping, and each link's cross-flow drag as force and moment at its
        centre. g = 0 in this plane. Rows r0, r1, r2 of nu are the bodies' yaw rates."""
        rows = arm_rows(self.geometry, q[2], q[3], q[4])
        (c0, s0, c1, s1, c2, s2, u1_psi, v1_psi, u2_psi, u2_q1, v2_psi, v2_q1,
         bd1, bc1, bd2, bc2, l1c2, l1s2) = rows
        _, _, h1, h2, _ = self.geometry
        masses = self._masses
        mass = packed_mass(rows, h1, h2, masses)
        mu0, mv0, _, mu1, mv1, _, mu2, mv2, _ = masses
        # nu = J qd_r, row by row (arm_rows).
        xd, yd, r0, dq1, dq2 = qd
        if self.hydrodynamics:
            xd, yd = xd - current[0], yd - current[1]
        r1 = r0 + dq1
        r2 = r1 + dq2
        u0, v0 = c0 * xd + s0 * yd, -s0 * xd + c0 * yd
        u1, v1 = c1 * xd + s1 * yd + u1_psi * r0, -s1 * xd + c1 * yd + v1_psi * r0 + h1 * dq1
        u2 = c2 * xd + s2 * yd + u2_psi * r0 + u2_q1 * dq1
        v2 = -s2 * xd + c2 * yd + v2_psi * r0 + v2_q1 * dq1 + h2 * dq2
        # Centripetal acceleration of each link's centre at qdd = 0 in its own frame:
        # R_b^T a with a = -(r0^2 R base + r1^2 (h1 or l1) e1 [+ r2^2 h2 e2]).
        r00, r11 = r0 * r0, r1 * r1
        au1, av1 = -(r00 * bd1 + r11 * h1), r00 * bc1
        au2 = -(r00 * bd2 + r11 * l1c2 + r2 * r2 * h2)
        av2 = r00 * bc2 + r11 * l1s2
        fu0, fv0, fr0 = (mu0 - mv0) * v0 * r0, (mu0 - mv0) * u0 * r0, (mv0 - mu0) * u0 * v0
        fu1 = mu1 * au1 + (mu1 - mv1) * v1 * r1
        fv1 = mv1 * av1 + (mu1 - mv1) * u1 * r1
        fr1 = (mv1 - mu1) * u1 * v1
        fu2 = mu2 * au2 + (mu2 - mv2) * v2 * r2
        fv2 = mv2 * av2 + (mu2 - mv2) * u2 * r2
        fr2 = (mv2 - mu2) * u2 * v2
        if include_damping and self.hydrodynamics:
            x_u, x_uu, y_v, y_vv, n_r, n_rr, half1, coeff1, half2, coeff2 = self._damping
            fu0 -= (x_u + x_uu * abs(u0)) * u0
            fv0 -= (y_v + y_vv * abs(v0)) * v0
            fr0 -= (n_r + n_rr * abs(r0)) * r0
            force, moment = cross_flow_drag(v1, r1, half1, coeff1)
            fv1, fr1 = fv1 + force, fr1 + moment
            force, moment = cross_flow_drag(v2, r2, half2, coeff2)
            fv2, fr2 = fv2 + force, fr2 + moment
        bias = (c0 * fu0 - s0 * fv0 + c1 * fu1 - s1 * fv1 + c2 * fu2 - s2 * fv2,
                s0 * fu0 + c0 * fv0 + s1 * fu1 + c1 * fv1 + s2 * fu2 + c2 * fv2,
                fr0 + u1_psi * fu1 + v1_psi * fv1 + fr1 + u2_psi * fu2 + v2_psi * fv2 + fr2,
                h1 * fv1 + fr1 + u2_q1 * fu2 + v2_q1 * fv2 + fr2,
                h2 * fv2 + fr2)
        return mass, bias

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) = M_RB(q) + M_A(q), symmetric positive definite."""
        return spd5.unpacked(self.terms(q, (0.0,) * N_DOF)[0])

    def bias_vector(self, q: np.ndarray, qd_r: np.ndarray) -> np.ndarray:
        """n(q, qd_r) = C(q, qd_r) qd_r + D(q, qd_r) qd_r + g(q)."""
        import numpy
        return numpy.array(self.terms(q, qd_r)[1])

    def damping_vector(self, q: np.ndarray, qd_r: np.ndarray) -> np.ndarray:
        """D(q, qd_r) qd_r: vehicle linear and quadratic damping plus link cross-flow drag, as
        generalized forces on the left-hand side (dissipative: qd_r . D qd_r >= 0)."""
        import numpy
        undamped = self.terms(q, qd_r, include_damping=False)[1]
        return self.bias_vector(q, qd_r) - numpy.array(undamped)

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
        """(X_b, Y_b, N) = B f: the body-frame wrench of the thruster forces f (docs/interfaces.md)."""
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


def cross_flow_drag(v: float, r: float, half: float, coeff: float) -> tuple[float, float]:
    """Strip-theory drag of a link whose normal velocity through the water is v + r sigma
    (v, r: its sway velocity and yaw rate), sigma in [-half, half] measured from its centre:
    (force, moment about the centre) on the left-hand side, coeff times the integrals of
    v_n |v_n| and sigma v_n |v_n| (D(nu_r) nu_r of dynamics_reference.link_damping).

    Exact: the interval is split where v_n changes sign, and on each piece the integrands are
    polynomials of degree <= 3, which two-point Gauss-Legendre integrates exactly."""
    if r != 0.0 and -half < -v / r < half:
        force_lo, moment_lo = _gauss_piece(v, r, -half, -v / r)
        force_hi, moment_hi = _gauss_piece(v, r, -v / r, half)
        return coeff * (force_lo + force_hi), coeff * (moment_lo + moment_hi)
    # One piece, symmetric about the centre (the common case, written out).
    sigma = half * _GAUSS2
    vn_1, vn_2 = v - r * sigma, v + r * sigma
    density_1, density_2 = half * vn_1 * abs(vn_1), half * vn_2 * abs(vn_2)
    return coeff * (density_1 + density_2), coeff * (sigma * (density_2 - density_1))


def _gauss_piece(v: float, r: float, lo: float, hi: float) -> tuple[float, float]:
    """Two-point Gauss-Legendre integrals of v_n |v_n| and sigma v_n |v_n| over [lo, hi]."""
    mid, rad = 0.5 * (lo + hi), 0.5 * (hi - lo)
    sigma_1, sigma_2 = mid - rad * _GAUSS2, mid + rad * _GAUSS2
    vn_1, vn_2 = v + r * sigma_1, v + r * sigma_2
    density_1, density_2 = rad * vn_1 * abs(vn_1), rad * vn_2 * abs(vn_2)
    return density_1 + density_2, sigma_1 * density_1 + sigma_2 * density_2
