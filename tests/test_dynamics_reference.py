"""The readable reference form of the dynamics (auvmslib.dynamics_reference).

1. It equals the fast closed forms the simulation runs (auvmslib.dynamics, auvmslib.plant) on
   thousands of random states, to rounding: M, n, the link drag, the kinetic energy, the
   end-effector kinematics, the thruster map and the generalized forces, the paper's block form.
2. It has the properties a reader of Fossen and of the paper expects: M symmetric positive
   definite, Mdot - 2C skew-symmetric, D positive semi-definite (damping only dissipates), the
   energy balance, conservation of momentum in vacuum, a current entering through the relative
   velocity only, the blocks of the paper's eq. (2) depending on the arm's angles only.
"""
import math

import numpy as np
import pytest

from auvmslib import spd5
from auvmslib import dynamics_reference as ref
from auvmslib.dynamics import (AuvmsDynamics, cross_flow_drag, end_effector_kinematics,
                               thruster_matrix)
from auvmslib.dynamics_reference import AuvmsReference, BlockForm
from auvmslib.parameters import PlantParameters
from auvmslib.plant import QD, Q, THRUST, TORQUE, AuvmsPlantModel, PlantSettings

# base_y != 0 exercises every term of the closed forms (the default arm sits on the axis).
PARAMS = PlantParameters(base_y=0.07)
N_EQUALITY = 1500  # random states per hydrodynamics setting
N_IDENTITY = 100
REL = 1e-12


def random_states(seed: int, n: int):
    """n random (q, qd, current): anywhere in the plane, any angles; velocities mostly
    moderate, one in five fast (up to 5 m/s, 5 rad/s), currents up to 0.5 m/s."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        q = np.concatenate([rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi, 3)])
        speed = 5.0 if k % 5 == 0 else 1.0
        yield q, rng.uniform(-speed, speed, 5), rng.uniform(-0.5, 0.5, 2)


def assert_close(fast, expected, scale=None, rel=REL, what=""):
    """max |fast - expected| <= rel * scale (scale: the size of the terms that make the value,
    by default max |expected|)."""
    fast, expected = np.asarray(fast, float), np.asarray(expected, float)
    scale = np.abs(expected).max() if scale is None else scale
    error = np.abs(fast - expected).max()
    assert error <= rel * max(scale, 1e-300), f"{what}: error {error:.3g}, scale {scale:.3g}"


@pytest.fixture(params=[False, True], ids=["vacuum", "hydrodynamics"])
def models(request):
    return (AuvmsDynamics(PARAMS, hydrodynamics=request.param),
            AuvmsReference(PARAMS, hydrodynamics=request.param))


# -- 1. the fast closed forms equal the reference ----------------------------------------------

def test_fast_terms_and_energy_equal_reference(models):
    """AuvmsDynamics.terms (packed_mass, the bias with and without damping, the link drag
    inside it) and kinetic_energy against the matrix products over the bodies."""
    fast, reference = models
    for q, qd, current in random_states(1, N_EQUALITY):
        mass, bias = fast.terms(q, qd, current)
        _, undamped = fast.terms(q, qd, current, include_damping=False)
        qd_r = reference.relative_velocity(qd, current)
        c, d = reference.coriolis_matrix(q, qd_r), reference.damping_matrix(q, qd_r)
        scale = (np.abs(c) @ np.abs(qd_r) + np.abs(d) @ np.abs(qd_r)).max()
        assert_close(spd5.unpacked(mass), reference.mass_matrix(q), what="M")
        assert_close(undamped, c @ qd_r, scale, what="C qd_r")
        assert_close(bias, reference.bias(q, qd, current), scale, what="n")
        assert_close(fast.kinetic_energy(q, qd, current),
                     reference.kinetic_energy(q, qd, current), what="T")


def test_rigid_body_terms_at_absolute_velocity_equal_the_relative_form(models):
    """Fossen's argument for the relative-velocity form: C_RB(q, qd) qd + C_A(q, qd_r) qd_r
    + D qd_r, each term at the velocity it physically sees, is the fast path's n, which uses
    qd_r throughout."""
    fast, reference = models
    for q, qd, current in random_states(2, N_EQUALITY // 5):
        qd_r = reference.relative_velocity(qd, current)
        split = (reference.rigid_body_coriolis_matrix(q, qd) @ qd
                 + reference.added_mass_coriolis_matrix(q, qd_r) @ qd_r
                 + reference.damping_matrix(q, qd_r) @ qd_r)
        c = reference.coriolis_matrix(q, qd)
        scale = (np.abs(c) @ np.abs(qd)).max() + (np.abs(c) @ np.abs(qd_r)).max()
        assert_close(fast.terms(q, qd, current)[1], split, scale, what="n, Fossen's split")


def test_fast_link_drag_equals_strip_theory_damping_matrix():
    """cross_flow_drag (two symmetric Gauss points, or split at the sign change of v_n) against
    D(nu_r) nu_r of the reference, on random normal velocities and rates, the sign change
    inside and outside the link."""
    rng = np.random.default_rng(3)
    for length, drag in ((PARAMS.l1, PARAMS.rho * PARAMS.Cd1 * PARAMS.r1),
                         (PARAMS.l2, PARAMS.rho * PARAMS.Cd2 * PARAMS.r2)):
        for _ in range(N_EQUALITY):
            nu_r = rng.uniform(-1, 1, 3) * (1.0, 1.0, rng.choice([0.5, 5.0, 50.0]))
            force, moment = cross_flow_drag(nu_r[1], nu_r[2], 0.5 * length, drag)
            expected = ref.link_damping(nu_r, length, drag) @ nu_r
            assert expected[0] == 0.0  # no axial drag
            assert_close((force, moment), expected[1:], what=str(nu_r))
    # uniform flow: the force of the whole link, no moment
    np.testing.assert_allclose(ref.link_damping(np.array([0.3, -0.4, 0.0]), 0.5, 10.0)
                               @ [0.3, -0.4, 0.0], [0.0, -10.0 * 0.5 * 0.16, 0.0], atol=1e-15)


def test_fast_end_effector_kinematics_equals_chain_jacobians():
    for q, qd, _ in random_states(4, N_EQUALITY):
        position, velocity, row_x, row_y, jdot_qd = end_effector_kinematics(PARAMS, q, qd)
        jac = ref.end_effector_jacobian(PARAMS, q)
        assert_close(position, ref.end_effector_position(PARAMS, q), what="p_ee")
        assert_close(np.array([row_x, row_y]), jac, what="J")
        assert_close(velocity, jac @ qd, what="p_ee'")
        assert_close(jdot_qd, ref.end_effector_jdot_qd(PARAMS, q, qd), what="Jdot qd")


def test_thruster_map_from_thruster_geometry():
    """B from the thrusters' positions and directions (column: d_i and r_i x d_i) is the
    thruster_matrix the controllers allocate with, and body_wrench is B f."""
    b = ref.thruster_configuration_matrix(PARAMS)
    np.testing.assert_array_equal(b, thruster_matrix(PARAMS))
    fast = AuvmsDynamics(PARAMS)
    rng = np.random.default_rng(5)
    for thrust in rng.uniform(-50, 50, (200, 4)):
        assert_close(fast.body_wrench(thrust), b @ thrust, what="B f")
    # T1 alone (port side, pushing forward) turns the bow to starboard: N < 0.
    assert b[:, 0].tolist() == [1.0, 0.0, -PARAMS.thruster_y]


def test_plant_accelerations_equal_reference_generalized_forces():
    """The plant's right-hand side for the mechanics (thrust through the vehicle's Jacobian,
    joint torques, disturbance, current) against tau of the reference and M qdd = tau - n."""
    settings = PlantSettings(current_x=0.2, current_y=-0.1, dist_X=10.0, dist_Y=5.0, dist_N=0.5,
                             dist_tau1=0.2, dist_tau2=0.1)
    model = AuvmsPlantModel(PARAMS, settings)
    reference = AuvmsReference(PARAMS)
    rng = np.random.default_rng(6)
    for q, qd, _ in random_states(7, N_EQUALITY // 5):
        state = model.state
        state[Q], state[QD] = q, qd
        state[THRUST], state[TORQUE] = rng.uniform(-50, 50, 4), rng.uniform(-10, 10, 2)
        tau = reference.generalized_forces(q, state[THRUST], state[TORQUE], settings.disturbance)
        expected = reference.accelerations(q, qd, tau, model.current)
        scale = np.abs(np.linalg.solve(reference.mass_matrix(q), np.abs(tau))).max()
        assert_close(model.derivatives(state)[QD], expected, max(scale, np.abs(expected).max()),
                     rel=1e-11, what="qdd")


def test_block_form_of_the_paper_equals_fast_terms(models):
    """Eqs. (2)-(6): M = [[M_v, H^T], [H, M_m]] is the fast M, and the left-hand side of (1)
    with the block-diagonal C and D plus the coupling F is M qdd + n of the fast path."""
    fast, reference = models
    rng = np.random.default_rng(8)
    for q, qd, current in random_states(9, N_EQUALITY // 5):
        blocks = reference.block_form(q, qd, current)
        mass, bias = fast.terms(q, qd, current)
        assert_close(blocks.M, spd5.unpacked(mass), what="M of (2)")
        qdd = rng.uniform(-1, 1, 5)
        qd_r = reference.relative_velocity(qd, current)
        full = spd5.multiply(mass, qdd) + np.array(bias)
        scale = (np.abs(blocks.M) @ np.abs(qdd)).max() + (
            (np.abs(blocks.C) + np.abs(blocks.D)) @ np.abs(qd_r)).max() + np.abs(blocks.F).max()
        assert_close(blocks.left_hand_side(qdd, qd_r), full, scale, what="(1)")
        assert (blocks.M_v.shape, blocks.H.shape, blocks.M_m.shape) == ((3, 3), (2, 3), (2, 2))
        assert blocks.F.shape == (5,) and not blocks.G.any()


def test_spd5_solves_like_numpy():
    reference = AuvmsReference(PARAMS)
    rng = np.random.default_rng(10)
    for q, _, _ in random_states(11, 200):
        mass = reference.mass_matrix(q)
        packed = tuple(mass[i, j] for i, j in spd5.PACKED_INDEX)
        b = rng.uniform(-10, 10, 5)
        x = np.linalg.solve(mass, b)
        assert_close(spd5.solve(spd5.factor(packed), b), x, rel=1e-11, what="solve")
        assert_close(spd5.multiply(packed, x), mass @ x, what="multiply")


# -- 2. the reference's own identities ---------------------------------------------------------

def test_per_body_matrices_are_fossens():
    p = PARAMS
    vehicle, link1, link2 = ref.bodies(p)
    np.testing.assert_array_equal(vehicle.M_RB, np.diag([p.m_v, p.m_v, p.Iz_v]))
    np.testing.assert_array_equal(vehicle.M_A, np.diag([-p.X_udot, -p.Y_vdot, -p.N_rdot]))
    for link, added, inertia in ((link1, p.link_added_masses[0], p.link_added_inertias[0]),
                                 (link2, p.link_added_masses[1], p.link_added_inertias[1])):
        # strip theory of the sectional added mass = the closed forms of the parameters
        np.testing.assert_allclose(link.M_A, np.diag([0.0, added, inertia]), rtol=1e-14,
                                   atol=1e-15)
    nu = np.array([0.4, -0.3, 0.2])
    np.testing.assert_allclose(vehicle.damping(nu) @ nu,
                               [-(p.X_u + p.X_uu * 0.4) * 0.4, -(p.Y_v + p.Y_vv * 0.3) * -0.3,
                                -(p.N_r + p.N_rr * 0.2) * 0.2], rtol=1e-15)
    for body in ref.bodies(p, hydrodynamics=False):
        assert not body.M_A.any() and not body.damping(nu).any()


def test_m2c_is_skew_symmetric_with_the_munk_moment():
    rng = np.random.default_rng(12)
    for _ in range(50):
        m11, m22, m33, m23 = rng.uniform(1, 10, 4)
        mass = np.array([[m11, 0, 0], [0, m22, m23], [0, m23, m33]])
        nu = rng.uniform(-1, 1, 3)
        c = ref.m2c(mass, nu)
        np.testing.assert_array_equal(c, -c.T)
        u, v, r = nu
        assert (c @ nu)[2] == pytest.approx((m22 - m11) * u * v + m23 * u * r, rel=1e-13)
        # Kirchhoff: C(nu) nu = (-r dT/dv..., ) for T = nu^T M nu / 2 in the plane
        p_lin = mass[:2] @ nu  # linear momentum (body frame)
        np.testing.assert_allclose((c @ nu)[:2], r * np.array([-p_lin[1], p_lin[0]]), rtol=1e-13)


def test_body_jacobian_derivatives_equal_finite_differences():
    eps = 1e-6
    for q, qd, _ in random_states(13, N_IDENTITY):
        _, jac_dot = ref.body_jacobians(PARAMS, q, qd)
        plus, _ = ref.body_jacobians(PARAMS, q + eps * qd)
        minus, _ = ref.body_jacobians(PARAMS, q - eps * qd)
        np.testing.assert_allclose(jac_dot, (plus - minus) / (2 * eps), rtol=0,
                                   atol=1e-8 * max(1.0, np.abs(qd).max()))


def test_mass_matrix_is_symmetric_positive_definite(models):
    """Property 1 of the paper, eq. (14); M_RB positive definite, M_A positive semi-definite."""
    _, reference = models
    for q, _, _ in random_states(14, N_IDENTITY):
        mass = reference.mass_matrix(q)
        assert_close(mass, mass.T, what="M - M^T")
        eigenvalues = np.linalg.eigvalsh(mass)
        assert eigenvalues.min() > 1e-4 * eigenvalues.max()
        assert np.linalg.eigvalsh(reference.rigid_body_mass_matrix(q)).min() > 0
        assert np.linalg.eigvalsh(reference.added_mass_matrix(q)).min() > -1e-12


def test_mass_matrix_rate_and_skew_symmetry_of_mdot_minus_2c(models):
    """Mdot (by the Jacobians' derivatives) equals finite differences of M(q) along qd, and
    Mdot - 2C is skew-symmetric: the paper's Property 2, eq. (15)."""
    _, reference = models
    eps = 1e-4
    for q, qd, _ in random_states(15, N_IDENTITY):
        m_dot = reference.mass_matrix_rate(q, qd)
        at = [reference.mass_matrix(q + k * eps * qd) for k in (-2, -1, 1, 2)]
        fd = (8 * (at[2] - at[1]) - (at[3] - at[0])) / (12 * eps)
        assert_close(m_dot, fd, rel=1e-8, what="Mdot")
        n = m_dot - 2 * reference.coriolis_matrix(q, qd)
        assert np.abs(n).max() > 1e-2 * np.abs(m_dot).max()  # not vacuous
        assert_close(n + n.T, 0 * n, np.abs(n).max(), what="Mdot - 2C")


def test_damping_matrix_is_symmetric_positive_semidefinite_and_dissipative():
    reference = AuvmsReference(PARAMS)
    for q, qd, current in random_states(16, N_IDENTITY):
        qd_r = reference.relative_velocity(qd, current)
        d = reference.damping_matrix(q, qd_r)
        assert_close(d, d.T, what="D - D^T")
        assert np.linalg.eigvalsh(d).min() > -1e-12 * np.abs(d).max()
        assert qd_r @ d @ qd_r > 0  # every body moves through the water: it loses energy


def test_energy_balance(models):
    """In the frame moving with the water, T_r = qd_r^T M qd_r / 2 changes by the power of the
    applied forces minus that of damping: dT_r/dt = qd_r^T tau - qd_r^T D qd_r (C does no
    work). Without current T_r is the kinetic energy, whose time derivative along the motion
    is checked by finite differences."""
    _, reference = models
    rng = np.random.default_rng(17)
    for q, qd, current in random_states(18, N_IDENTITY):
        tau = rng.uniform(-20, 20, 5)
        qdd = reference.accelerations(q, qd, tau, current)
        qd_r = reference.relative_velocity(qd, current)
        power_in, dissipated = qd_r @ tau, qd_r @ reference.damping_matrix(q, qd_r) @ qd_r
        rate = qd_r @ reference.mass_matrix(q) @ qdd + 0.5 * qd_r @ reference.mass_matrix_rate(
            q, qd) @ qd_r
        scale = np.abs(qd_r) @ np.abs(tau) + abs(dissipated)
        assert rate == pytest.approx(power_in - dissipated, abs=1e-12 * scale)
        assert dissipated >= 0
        qdd0 = reference.accelerations(q, qd, tau)
        eps = 1e-5

        def energy(k):
            return reference.kinetic_energy(q + k * eps * qd + 0.5 * (k * eps)**2 * qdd0,
                                            qd + k * eps * qdd0)
        fd = (8 * (energy(1) - energy(-1)) - (energy(2) - energy(-2))) / (12 * eps)
        expected = qd @ tau - qd @ reference.damping_matrix(q, qd) @ qd
        assert fd == pytest.approx(expected, abs=1e-7 * (np.abs(qd) @ np.abs(tau) + 1))


def test_momentum_is_conserved_in_vacuum_under_joint_torques():
    """Joint torques are internal: the rigid bodies' linear momentum and angular momentum about
    a fixed point do not change. The generalized momenta M qd of x, y are the linear momentum,
    that of psi the angular momentum about the vehicle's origin."""
    vacuum = AuvmsReference(PARAMS, hydrodynamics=False)
    rng = np.random.default_rng(19)
    for q, qd, _ in random_states(20, N_IDENTITY):
        torques = rng.uniform(-10, 10, 2)
        qdd = vacuum.accelerations(q, qd, vacuum.generalized_forces(q, np.zeros(4), torques))
        momentum = vacuum.momentum(q, qd)
        generalized = vacuum.mass_matrix(q) @ qd
        assert_close(momentum[:2], generalized[:2], what="p")
        assert momentum[2] == pytest.approx(generalized[2] + q[0] * momentum[1]
                                            - q[1] * momentum[0], rel=1e-12, abs=1e-12)
        rate = vacuum.momentum_rate(q, qd, qdd)
        scale = np.abs(vacuum.mass_matrix(q)).max() * (np.abs(qdd).max() + np.abs(qd).max()**2)
        assert_close(rate, np.zeros(3), scale * (1 + np.abs(q[:2]).max()), what="momentum rate")
        # a thruster force is external: it changes the momentum by itself
        f = np.array([10.0, 0.0, 0.0, 0.0])
        qdd_f = vacuum.accelerations(q, qd, vacuum.generalized_forces(q, f, torques))
        force = vacuum.momentum_rate(q, qd, qdd_f)[:2]
        np.testing.assert_allclose(force, 10.0 * np.array([math.cos(q[2]), math.sin(q[2])]),
                                   atol=1e-10)


def test_rigid_body_terms_do_not_feel_a_constant_velocity_offset():
    """C_RB(q, qd) qd is invariant under qd -> qd + (V, 0, 0, 0): why a constant irrotational
    current may enter through qd_r alone."""
    vacuum = AuvmsReference(PARAMS, hydrodynamics=False)
    offset = np.array([0.3, -0.7, 0.0, 0.0, 0.0])
    for q, qd, _ in random_states(21, N_IDENTITY):
        shifted = vacuum.rigid_body_coriolis_matrix(q, qd + offset) @ (qd + offset)
        c = vacuum.rigid_body_coriolis_matrix(q, qd)
        assert_close(shifted, c @ qd, (np.abs(c) @ (np.abs(qd) + np.abs(offset))).max(),
                     what="C_RB qd")


def test_blocks_of_eq_2_depend_on_the_arm_angles_only(models):
    """In the vehicle's body-frame velocities (qd = P(psi) (u, v, r, dq1, dq2)) the paper's
    M_v, H(zeta), M_m(zeta) do not depend on where the vehicle is or how it is turned."""
    _, reference = models
    rng = np.random.default_rng(22)
    for q, _, _ in random_states(23, N_IDENTITY // 4):
        frame = ref.vehicle_frame(q[2])
        body = frame.T @ reference.mass_matrix(q) @ frame
        moved = np.concatenate([rng.uniform(-5, 5, 2), [rng.uniform(-math.pi, math.pi)], q[3:]])
        frame_moved = ref.vehicle_frame(moved[2])
        assert_close(frame_moved.T @ reference.mass_matrix(moved) @ frame_moved, body,
                     what="P^T M P")
        blocks = reference.block_form(q, np.zeros(5))
        assert_close(blocks.M_m, reference.mass_matrix(moved)[3:, 3:], what="M_m(zeta)")


def test_block_form_keeps_the_diagonal_blocks_and_moves_the_coupling_into_f(models):
    _, reference = models
    for q, qd, current in random_states(24, N_IDENTITY // 4):
        blocks = reference.block_form(q, qd, current)
        qd_r = reference.relative_velocity(qd, current)
        c, d = reference.coriolis_matrix(q, qd_r), reference.damping_matrix(q, qd_r)
        assert isinstance(blocks, BlockForm)
        np.testing.assert_array_equal(blocks.C[:3, 3:], 0)
        np.testing.assert_array_equal(blocks.D[3:, :3], 0)
        assert_close(blocks.C @ qd_r + blocks.D @ qd_r + blocks.F, (c + d) @ qd_r,
                     ((np.abs(c) + np.abs(d)) @ np.abs(qd_r)).max(), what="C, D, F")
