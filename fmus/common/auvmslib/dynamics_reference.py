"""The AUVMS equations of motion in readable matrix form: the reference for auvmslib.dynamics.

auvmslib.dynamics evaluates the equations in unrolled scalar arithmetic, because the simulation
calls them several hundred thousand times per run. This module writes the same model the way a
reader of Fossen (Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., 2021) and
of the paper (Londhe et al., IEEE J. Oceanic Eng., 2016) would check it: numpy matrices per
body, assembled by the bodies' Jacobians. It is slow (tens of numpy calls per evaluation), it is
not used by the simulation, and the tests assert that the two agree to rounding.

Generalized coordinates q = (eta, zeta): eta = (x, y, psi) places the vehicle in the inertial
frame, zeta = (q1, q2) are the joint angles; qd is their rate (inertial xdot, ydot). The paper's
dynamics, eq. (1), with the partitions of eqs. (2)-(6):

    (1)  M(q) qdd + C(q, qd) qd + D(q, qd) qd + G(q) + F(q, qd) = tau + tau_dis
    (2)  M = [[M_v, H^T], [H, M_m]]      (3)  C = [[C_v, 0], [0, C_m]]
    (4)  D = [[D_v, 0], [0, D_m]]        (5)  F = (F_v, F_m)
    (6)  G = (G_v, G_m),  tau = (tau_v, tau_m)

The model behind it has three bodies b (0: the vehicle, 1 and 2: the links). Each has a frame at
its centre, x along the vehicle's axis or the link, and in that frame the velocity
nu_b = (u_b, v_b, r_b) = J_b(q) qd and Fossen's 3-DOF matrices: M_RB,b (rigid body, CG = CO),
M_A,b (added mass), C_RB,b(nu) and C_A,b(nu_r) in the m2c form, D_b(nu_r). Projecting the
bodies' equations M_b nu_b' + C_b(nu_b) nu_b + D_b nu_b = tau_b onto q (Kane's method, the
principle of virtual work) gives the coupled system

    M(q)      = sum_b J_b^T M_b J_b
    C(q, qd)  = sum_b J_b^T (M_b Jdot_b + C_b(J_b qd) J_b)
    D(q, qd)  = sum_b J_b^T D_b(J_b qd) J_b
    G(q)      = 0        (horizontal plane, neutral buoyancy, vertical joint axes)

written as M qdd + C qd + D qd + G = tau with the full matrices; the paper's (3)-(5) keep the
diagonal blocks of C and D and collect their off-diagonal blocks, the velocity coupling of
vehicle and arm, in F (block_form). A constant irrotational current (V_x, V_y) enters through
the velocity through the water qd_r = qd - (V_x, V_y, 0, 0, 0): the fluid terms (M_A, C_A, D)
see qd_r, the rigid-body terms qd, and since a constant velocity offset changes neither the
rigid-body Coriolis forces nor the accelerations, the whole left-hand side may use qd_r
(Fossen's relative-velocity form): M qdd + C(q, qd_r) qd_r + D(q, qd_r) qd_r + G = tau.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .parameters import PlantParameters

N_DOF = 5
VEHICLE, MANIPULATOR = slice(0, 3), slice(3, 5)  # eta and zeta in q
S = np.array([[0.0, -1.0], [1.0, 0.0]])  # S v: v turned by +90 degrees (planar cross product)
GAUSS_POINTS = 2  # Gauss-Legendre points per piece of a link: exact for the strip integrands


def rotation(angle: float) -> np.ndarray:
    """R(angle): body-frame vector to inertial frame, in the plane."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


# -- one body: Fossen's 3-DOF matrices (u, v, r in the body's frame at its centre) ------------

def rigid_body_mass(m: float, iz: float) -> np.ndarray:
    """M_RB = diag(m, m, Iz): Fossen's 3-DOF rigid-body inertia with the CG at the origin CO."""
    return np.diag([m, m, iz])


def vehicle_added_mass(p: PlantParameters) -> np.ndarray:
    """M_A = -diag(X_udot, Y_vdot, N_rdot): Fossen's 3-DOF added mass of a craft with port-
    starboard and fore-aft symmetry (no coupling derivatives)."""
    return -np.diag([p.X_udot, p.Y_vdot, p.N_rdot])


def vehicle_damping(p: PlantParameters, nu_r: np.ndarray) -> np.ndarray:
    """D(nu_r) = -diag(X_u + X_uu |u_r|, Y_v + Y_vv |v_r|, N_r + N_rr |r|): Fossen's linear plus
    quadratic damping, on the left-hand side (positive: the derivatives are negative)."""
    u, v, r = nu_r
    return -np.diag([p.X_u + p.X_uu * abs(u), p.Y_v + p.Y_vv * abs(v), p.N_r + p.N_rr * abs(r)])


def m2c(mass: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Fossen's m2c in 3 DOF: the Coriolis-centripetal matrix C(nu) of a body with inertia
    [[m11, 0, 0], [0, m22, m23], [0, m23, m33]], skew-symmetric for every nu:

        C(nu) = [[0, 0, -m22 v - m23 r], [0, 0, m11 u], [m22 v + m23 r, -m11 u, 0]]

    The yaw entry of C(nu) nu is (m22 - m11) u v + m23 u r: for M_A the Munk moment."""
    sym = 0.5 * (mass + mass.T)
    u, v, r = nu
    c = np.zeros((3, 3))
    c[0, 2] = -sym[1, 1] * v - sym[1, 2] * r
    c[1, 2] = sym[0, 0] * u
    c[2, 0], c[2, 1] = -c[0, 2], -c[1, 2]
    return c


@functools.lru_cache(maxsize=8)
def gauss_legendre(points: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Nodes and weights of the `points`-point Gauss-Legendre rule on [-1, 1]."""
    nodes, weights = np.polynomial.legendre.leggauss(points)
    return tuple(nodes.tolist()), tuple(weights.tolist())


def strip_integral(density: Callable[[float], np.ndarray], half: float,
                   kinks: tuple[float, ...] = (), points: int = GAUSS_POINTS) -> np.ndarray:
    """The integral of density(sigma) over a link, sigma in [-half, half] from its centre, by
    Gauss-Legendre quadrature on the pieces between the kinks (where the integrand is not
    smooth)."""
    nodes, weights = gauss_legendre(points)
    edges = [-half, *sorted(k for k in kinks if -half < k < half), half]
    total = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        mid, rad = 0.5 * (lo + hi), 0.5 * (hi - lo)
        total = total + sum(w * rad * density(mid + rad * x) for x, w in zip(nodes, weights))
    return total


def strip_direction(sigma: float) -> np.ndarray:
    """t(sigma) = (0, 1, sigma): how the body velocity (u, v, r) moves the link's strip at
    sigma along its normal (v_n = t . nu), and how a normal force there loads (X, Y, N)."""
    return np.array([0.0, 1.0, sigma])


def link_added_mass(added_mass_per_length: float, length: float) -> np.ndarray:
    """M_A of a slender link by strip theory: each strip carries its 2-D transverse added mass
    along the normal and none along the axis, M_A = integral of m_a' t t^T over the link
    = diag(0, m_a' l, m_a' l^3 / 12)."""
    return strip_integral(lambda s: added_mass_per_length * np.outer(strip_direction(s),
                                                                     strip_direction(s)),
                          0.5 * length)


def link_damping(nu_r: np.ndarray, length: float, drag_per_length: float) -> np.ndarray:
    """D(nu_r) of a link by the cross-flow principle (strip theory): the strip at sigma feels
    the drag c_d v_n |v_n| along its normal, v_n = v_r + r sigma (r: the link's yaw rate),
    c_d = 0.5 rho Cd times the link's diameter, so

        D(nu_r) = c_d * integral of |v_n(sigma)| t t^T dsigma,

    symmetric and positive semi-definite, with D nu_r = c_d * integral of v_n |v_n| t (the
    axial flow causes no drag). Quadrature split where v_n changes sign."""
    _, v, r = nu_r
    kinks = (-v / r,) if r != 0.0 else ()
    return strip_integral(lambda s: drag_per_length * abs(v + r * s)
                          * np.outer(strip_direction(s), strip_direction(s)),
                          0.5 * length, kinks)


@dataclass(frozen=True)
class Body:
    """One body: its inertia at its centre (3x3, frame of the body) and its damping law."""

    name: str
    M_RB: np.ndarray
    M_A: np.ndarray
    damping: Callable[[np.ndarray], np.ndarray]  # D(nu_r), 3x3

    @property
    def M(self) -> np.ndarray:
        return self.M_RB + self.M_A


def bodies(p: PlantParameters, hydrodynamics: bool = True) -> tuple[Body, Body, Body]:
    """The vehicle and the two links; without hydrodynamics M_A = 0 and D = 0."""
    zero = np.zeros((3, 3))
    iz1, iz2 = p.link_inertias
    vehicle = Body("vehicle", rigid_body_mass(p.m_v, p.Iz_v), vehicle_added_mass(p),
                   lambda nu_r: vehicle_damping(p, nu_r))
    links = []
    for name, m, iz, length, radius, ca, cd in (("link 1", p.m1, iz1, p.l1, p.r1, p.Ca1, p.Cd1),
                                                ("link 2", p.m2, iz2, p.l2, p.r2, p.Ca2, p.Cd2)):
        sectional_added_mass = ca * p.rho * math.pi * radius**2  # 2-D circle, per unit length
        drag = 0.5 * p.rho * cd * 2.0 * radius  # per unit length, times v_n |v_n|
        links.append(Body(name, rigid_body_mass(m, iz),
                          link_added_mass(sectional_added_mass, length),
                          lambda nu_r, length=length, drag=drag: link_damping(nu_r, length, drag)))
    result = (vehicle, *links)
    if not hydrodynamics:
        result = tuple(Body(b.name, b.M_RB, zero, lambda nu_r: zero) for b in result)
    return result


# -- actuators --------------------------------------------------------------------------------

def thrusters(p: PlantParameters) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """(position, direction) in the vehicle frame of T1..T4: T1, T2 at (0, +-thruster_y) push
    along +x_b, T3, T4 at (+-thruster_x, 0) along +y_b."""
    ex, ey = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    return ((np.array([0.0, p.thruster_y]), ex), (np.array([0.0, -p.thruster_y]), ex),
            (np.array([p.thruster_x, 0.0]), ey), (np.array([-p.thruster_x, 0.0]), ey))


def thruster_configuration_matrix(p: PlantParameters) -> np.ndarray:
    """B with tau_b = (X_b, Y_b, N) = B f: Fossen's thrust configuration matrix, column i the
    force direction d_i of thruster i and its moment r_i x d_i about the vehicle's origin."""
    return np.column_stack([[d[0], d[1], r[0] * d[1] - r[1] * d[0]] for r, d in thrusters(p)])


# -- kinematics of the chain ------------------------------------------------------------------

# The pivot of each revolute coordinate (psi, q1, q2), and per point how many of them turn it.
PIVOTS = ("origin", "base", "elbow")
TURNED_BY = {"origin": 0, "base": 1, "centre 1": 2, "elbow": 2, "centre 2": 3, "tip": 3}
BODY_CENTRES = ("origin", "centre 1", "centre 2")


def chain_points(p: PlantParameters, q: np.ndarray) -> dict[str, np.ndarray]:
    """Inertial positions of the vehicle's origin, the arm's base, the links' centres, the
    elbow and the tip (the end effector)."""
    psi, q1, q2 = q[2], q[3], q[4]
    e1 = np.array([math.cos(psi + q1), math.sin(psi + q1)])
    e2 = np.array([math.cos(psi + q1 + q2), math.sin(psi + q1 + q2)])
    origin = np.array([q[0], q[1]])
    base = origin + rotation(psi) @ np.array([p.base_x, p.base_y])
    elbow = base + p.l1 * e1
    return {"origin": origin, "base": base, "centre 1": base + 0.5 * p.l1 * e1, "elbow": elbow,
            "centre 2": elbow + 0.5 * p.l2 * e2, "tip": elbow + p.l2 * e2}


def point_jacobian(points: dict[str, np.ndarray], name: str) -> np.ndarray:
    """Jp (2x5) with the inertial velocity of the point = Jp qd: the translation (x, y) moves
    it one to one, each revolute coordinate k that turns it by S (point - pivot_k)."""
    jac = np.zeros((2, N_DOF))
    jac[0, 0] = jac[1, 1] = 1.0
    for k in range(TURNED_BY[name]):
        jac[:, 2 + k] = S @ (points[name] - points[PIVOTS[k]])
    return jac


def point_jacobian_rate(points: dict[str, np.ndarray], name: str, qd: np.ndarray) -> np.ndarray:
    """d/dt Jp along qd: column k is S (velocity of the point - velocity of pivot_k)."""
    rate = np.zeros((2, N_DOF))
    velocity = point_jacobian(points, name) @ qd
    for k in range(TURNED_BY[name]):
        rate[:, 2 + k] = S @ (velocity - point_jacobian(points, PIVOTS[k]) @ qd)
    return rate


def body_angles(q: np.ndarray) -> tuple[float, float, float]:
    """Heading of each body in the inertial frame: psi, psi + q1, psi + q1 + q2."""
    return q[2], q[2] + q[3], q[2] + q[3] + q[4]


def body_jacobians(p: PlantParameters, q: np.ndarray, qd: np.ndarray | None = None):
    """J_b (3x5) of each body, nu_b = J_b qd in the body's frame, and if qd is given its time
    derivative Jdot_b; as (3, 3, 5) arrays (Jdot None without qd).

    Rows (u, v): R(theta_b)^T Jp_b of the body's centre; row r: the body's yaw rate, the sum of
    the rates of the coordinates that turn it. With R' = r_b S R,
    Jdot_b[(u, v)] = R^T Jpdot_b - r_b R^T S Jp_b; row r is constant."""
    points = chain_points(p, q)
    angles = body_angles(q)
    jac = np.zeros((3, 3, N_DOF))
    jac_dot = None if qd is None else np.zeros((3, 3, N_DOF))
    for b, centre in enumerate(BODY_CENTRES):
        rt = rotation(angles[b]).T
        jp = point_jacobian(points, centre)
        jac[b, :2] = rt @ jp
        jac[b, 2, 2:3 + b] = 1.0
        if qd is not None:
            rate = jac[b, 2] @ qd
            jac_dot[b, :2] = rt @ point_jacobian_rate(points, centre, qd) - rate * (rt @ S @ jp)
    return jac, jac_dot


def end_effector_position(p: PlantParameters, q: np.ndarray) -> np.ndarray:
    """p_ee(q): the tip of link 2 in the inertial frame."""
    return chain_points(p, q)["tip"]


def end_effector_jacobian(p: PlantParameters, q: np.ndarray) -> np.ndarray:
    """J(q), 2x5, p_ee' = J qd (the paper's eq. (8))."""
    return point_jacobian(chain_points(p, q), "tip")


def end_effector_jdot_qd(p: PlantParameters, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Jdot qd: the end effector's acceleration at qdd = 0."""
    return point_jacobian_rate(chain_points(p, q), "tip", qd) @ qd


def vehicle_frame(psi: float) -> np.ndarray:
    """P(psi) = blockdiag(R(psi), 1, 1, 1) with qd = P (u, v, r, dq1, dq2): the map from the
    vehicle's body-frame velocities to qd. The paper writes the blocks of (2) in these
    coordinates, where they depend on zeta only: P^T M(q) P = M(zeta)."""
    frame = np.eye(N_DOF)
    frame[:2, :2] = rotation(psi)
    return frame


# -- the coupled system -----------------------------------------------------------------------

@dataclass(frozen=True)
class BlockForm:
    """The paper's partition of eq. (1) into vehicle (eta) and manipulator (zeta) blocks, at one
    (q, qd_r); every block as it enters (1) with the velocity through the water qd_r."""

    M_v: np.ndarray  # (2): 3x3, vehicle inertia including the carried arm's and added mass
    H: np.ndarray    # (2): 2x3, inertial coupling: H etadd on the arm, H^T zetadd on the vehicle
    M_m: np.ndarray  # (2): 2x2, manipulator inertia including added mass
    C_v: np.ndarray  # (3): 3x3, Coriolis and centripetal terms of the vehicle's own velocity
    C_m: np.ndarray  # (3): 2x2, those of the arm's own velocity
    D_v: np.ndarray  # (4): 3x3, damping of the vehicle's own velocity (hull and links' drag)
    D_m: np.ndarray  # (4): 2x2, damping of the arm's own velocity
    F_v: np.ndarray  # (5): 3, velocity coupling on the vehicle: off-diagonal C and D times zetad
    F_m: np.ndarray  # (5): 2, velocity coupling on the arm: off-diagonal C and D times etad
    G_v: np.ndarray  # (6): 3, restoring forces (zero in this plane)
    G_m: np.ndarray  # (6): 2

    @property
    def M(self) -> np.ndarray:
        """(2): M = [[M_v, H^T], [H, M_m]]."""
        return np.block([[self.M_v, self.H.T], [self.H, self.M_m]])

    @property
    def C(self) -> np.ndarray:
        """(3): C = [[C_v, 0], [0, C_m]]."""
        return np.block([[self.C_v, np.zeros((3, 2))], [np.zeros((2, 3)), self.C_m]])

    @property
    def D(self) -> np.ndarray:
        """(4): D = [[D_v, 0], [0, D_m]]."""
        return np.block([[self.D_v, np.zeros((3, 2))], [np.zeros((2, 3)), self.D_m]])

    @property
    def F(self) -> np.ndarray:
        """(5): F = (F_v, F_m)."""
        return np.concatenate([self.F_v, self.F_m])

    @property
    def G(self) -> np.ndarray:
        """(6): G = (G_v, G_m)."""
        return np.concatenate([self.G_v, self.G_m])

    def left_hand_side(self, qdd: np.ndarray, qd_r: np.ndarray) -> np.ndarray:
        """(1): M qdd + C qd_r + D qd_r + G + F, to equal tau + tau_dis."""
        return self.M @ qdd + self.C @ qd_r + self.D @ qd_r + self.G + self.F


class AuvmsReference:
    """M, C, D, G, the actuator map and the energy of the AUVMS for one parameter set, by matrix
    products over the three bodies (same interface of quantities as auvmslib.dynamics)."""

    def __init__(self, params: PlantParameters, hydrodynamics: bool = True):
        self.params = params
        self.hydrodynamics = bool(hydrodynamics)
        self.bodies = bodies(params, self.hydrodynamics)
        self.B = thruster_configuration_matrix(params)

    def relative_velocity(self, qd: np.ndarray, current) -> np.ndarray:
        """qd_r = qd - (V_x, V_y, 0, 0, 0); qd itself without hydrodynamics."""
        qd = np.asarray(qd, float)
        if not self.hydrodynamics:
            return qd
        return qd - np.array([current[0], current[1], 0.0, 0.0, 0.0])

    def body_velocities(self, q: np.ndarray, qd: np.ndarray) -> list[np.ndarray]:
        """nu_b = J_b qd of each body, in its frame."""
        jac, _ = body_jacobians(self.params, q)
        return [jac[b] @ qd for b in range(3)]

    # -- inertia ----------------------------------------------------------------------------
    def _projected_mass(self, q: np.ndarray, which: str) -> np.ndarray:
        jac, _ = body_jacobians(self.params, q)
        return sum(jac[b].T @ getattr(body, which) @ jac[b] for b, body in enumerate(self.bodies))

    def rigid_body_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M_RB(q) = sum_b J_b^T M_RB,b J_b."""
        return self._projected_mass(q, "M_RB")

    def added_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M_A(q) = sum_b J_b^T M_A,b J_b."""
        return self._projected_mass(q, "M_A")

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) = M_RB(q) + M_A(q) of eq. (1), symmetric positive definite (the paper's
        Property 1, eq. (14))."""
        return self._projected_mass(q, "M")

    def mass_matrix_rate(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Mdot = d/dt M(q) along qd = sum_b (Jdot_b^T M_b J_b + J_b^T M_b Jdot_b)."""
        jac, jac_dot = body_jacobians(self.params, q, qd)
        return sum(jac_dot[b].T @ body.M @ jac[b] + jac[b].T @ body.M @ jac_dot[b]
                   for b, body in enumerate(self.bodies))

    # -- velocity terms ---------------------------------------------------------------------
    def _projected_coriolis(self, q: np.ndarray, qd: np.ndarray, which: str) -> np.ndarray:
        jac, jac_dot = body_jacobians(self.params, q, qd)
        total = np.zeros((N_DOF, N_DOF))
        for b, body in enumerate(self.bodies):
            mass = getattr(body, which)
            total += jac[b].T @ (mass @ jac_dot[b] + m2c(mass, jac[b] @ qd) @ jac[b])
        return total

    def rigid_body_coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C_RB(q, qd) = sum_b J_b^T (M_RB,b Jdot_b + C_RB,b(J_b qd) J_b), at the absolute qd."""
        return self._projected_coriolis(q, qd, "M_RB")

    def added_mass_coriolis_matrix(self, q: np.ndarray, qd_r: np.ndarray) -> np.ndarray:
        """C_A(q, qd_r) = sum_b J_b^T (M_A,b Jdot_b + C_A,b(J_b qd_r) J_b), at the velocity
        through the water (Jdot_b depends on the angular rates only, which the current leaves
        alone)."""
        return self._projected_coriolis(q, qd_r, "M_A")

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, qd) = C_RB(q, qd) + C_A(q, qd) at one velocity, the C of eq. (1) with
        Mdot - 2C skew-symmetric (the paper's Property 2, eq. (15))."""
        return self._projected_coriolis(q, qd, "M")

    def damping_matrix(self, q: np.ndarray, qd_r: np.ndarray) -> np.ndarray:
        """D(q, qd_r) = sum_b J_b^T D_b(J_b qd_r) J_b: symmetric positive semi-definite."""
        jac, _ = body_jacobians(self.params, q)
        return sum(jac[b].T @ body.damping(jac[b] @ qd_r) @ jac[b]
                   for b, body in enumerate(self.bodies))

    def restoring_forces(self, q: np.ndarray) -> np.ndarray:
        """G(q) = 0: weight and buoyancy act along the vertical joint axes and cancel."""
        return np.zeros(N_DOF)

    def bias(self, q: np.ndarray, qd: np.ndarray, current=(0.0, 0.0)) -> np.ndarray:
        """n = C(q, qd_r) qd_r + D(q, qd_r) qd_r + G(q): everything of eq. (1) but M qdd."""
        qd_r = self.relative_velocity(qd, current)
        return (self.coriolis_matrix(q, qd_r) @ qd_r + self.damping_matrix(q, qd_r) @ qd_r
                + self.restoring_forces(q))

    def block_form(self, q: np.ndarray, qd: np.ndarray, current=(0.0, 0.0)) -> BlockForm:
        """The paper's eqs. (2)-(6) at (q, qd): the blocks of M, C, D and G, and F collecting
        the off-diagonal blocks of C and D, all at the velocity through the water."""
        qd_r = self.relative_velocity(qd, current)
        m, g = self.mass_matrix(q), self.restoring_forces(q)
        c, d = self.coriolis_matrix(q, qd_r), self.damping_matrix(q, qd_r)
        v, a = VEHICLE, MANIPULATOR
        coupling = c + d
        return BlockForm(M_v=m[v, v], H=m[a, v], M_m=m[a, a], C_v=c[v, v], C_m=c[a, a],
                         D_v=d[v, v], D_m=d[a, a], F_v=coupling[v, a] @ qd_r[a],
                         F_m=coupling[a, v] @ qd_r[v], G_v=g[v], G_m=g[a])

    # -- forces and motion ------------------------------------------------------------------
    def generalized_forces(self, q: np.ndarray, thrust, joint_torques,
                           disturbance=(0.0,) * N_DOF) -> np.ndarray:
        """tau + tau_dis of eq. (1): the thrusters' body wrench tau_b = B f acts on the vehicle,
        so by virtual work it enters as J_0(q)^T tau_b; the joint torques act on zeta; the
        disturbance (inertial X, Y, N, joint 1, joint 2) is already generalized."""
        jac, _ = body_jacobians(self.params, q)
        tau = jac[0].T @ (self.B @ np.asarray(thrust, float))
        tau[MANIPULATOR] += np.asarray(joint_torques, float)
        return tau + np.asarray(disturbance, float)

    def accelerations(self, q: np.ndarray, qd: np.ndarray, tau, current=(0.0, 0.0)) -> np.ndarray:
        """qdd solving eq. (1): M(q) qdd = tau - n."""
        return np.linalg.solve(self.mass_matrix(q), np.asarray(tau, float)
                               - self.bias(q, qd, current))

    def kinetic_energy(self, q: np.ndarray, qd: np.ndarray, current=(0.0, 0.0)) -> float:
        """T = sum_b (nu_b^T M_RB,b nu_b + nu_r,b^T M_A,b nu_r,b) / 2: the bodies at their
        absolute velocity, the fluid they carry at the velocity through the water."""
        qd = np.asarray(qd, float)
        qd_r = self.relative_velocity(qd, current)
        return 0.5 * (qd @ self.rigid_body_mass_matrix(q) @ qd
                      + qd_r @ self.added_mass_matrix(q) @ qd_r)

    def momentum(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """(p_x, p_y, L_z) of the rigid bodies (no fluid): linear momentum sum_b m_b v_b and
        angular momentum about the inertial origin sum_b (m_b r_b x v_b + Iz_b r_b)."""
        points = chain_points(self.params, q)
        total = np.zeros(3)
        for b, (centre, body) in enumerate(zip(BODY_CENTRES, self.bodies)):
            m, iz = body.M_RB[0, 0], body.M_RB[2, 2]
            r, v = points[centre], point_jacobian(points, centre) @ qd
            total += [m * v[0], m * v[1], m * (r[0] * v[1] - r[1] * v[0]) + iz * qd[2:3 + b].sum()]
        return total

    def momentum_rate(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """d/dt momentum(q, qd) at the accelerations qdd: the sum of the external forces and
        moments on the rigid bodies (zero for free motion in vacuum, joint torques included)."""
        points = chain_points(self.params, q)
        total = np.zeros(3)
        for b, (centre, body) in enumerate(zip(BODY_CENTRES, self.bodies)):
            m, iz = body.M_RB[0, 0], body.M_RB[2, 2]
            r = points[centre]
            a = point_jacobian(points, centre) @ qdd + point_jacobian_rate(points, centre, qd) @ qd
            total += [m * a[0], m * a[1], m * (r[0] * a[1] - r[1] * a[0]) + iz * qdd[2:3 + b].sum()]
        return total
