"""Physics of the plant model library (auvmslib.dynamics, auvmslib.plant), without FMI.

Structure checks of the fast path's M and C (symmetry, positive definiteness, Christoffel
symbols from finite differences of M), analytic values, kinematics against the formulas of
docs/interfaces.md, the integrator (classic RK4 of the one right-hand side), and invariants of
simulated motion: energy, momentum, dissipation, drift with a current, the Munk moment, and
convergence in the sub-step length. The matrix reference form and its identities:
test_dynamics_reference.py.
"""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad

from auvmslib.dynamics import (AuvmsDynamics, cross_flow_drag, end_effector,
                               end_effector_jacobian, end_effector_jdot_qd)
from auvmslib.parameters import PlantParameters
from auvmslib.plant import (QD, Q, SENSOR, AuvmsPlantModel, LagRk4, PlantSettings, classic_rk4,
                            lag_rate)

PARAMS = PlantParameters()
N_RANDOM = 25


def random_states(seed: int, n: int = N_RANDOM):
    """n random (q, qd): anywhere in the plane, any angles, moderate velocities."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.concatenate([rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi, 3)])
        yield q, rng.uniform(-1, 1, 5)


@pytest.fixture(params=[False, True], ids=["vacuum", "hydrodynamics"])
def dynamics(request) -> AuvmsDynamics:
    return AuvmsDynamics(PARAMS, hydrodynamics=request.param)


def mass_derivative(dyn: AuvmsDynamics, q: np.ndarray, direction: np.ndarray,
                    eps: float = 1e-3) -> np.ndarray:
    """Directional derivative of M(q) along `direction`: fourth-order central differences
    (truncation ~eps^4, rounding ~1e-16 |M| / eps, both near 1e-12 here)."""
    def at(k):
        return dyn.mass_matrix(q + k * eps * direction)
    return (8 * (at(1) - at(-1)) - (at(2) - at(-2))) / (12 * eps)


def christoffel_product(dyn: AuvmsDynamics, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """sum_ij Gamma_kij qd_i qd_j with Gamma_kij = (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) / 2:
    the velocity terms of Lagrange's equations for T = qd^T M(q) qd / 2, from M alone."""
    unit = np.eye(5)
    partials = [mass_derivative(dyn, q, unit[k]) for k in range(5)]
    m_dot = sum(qd[i] * partials[i] for i in range(5))
    return m_dot @ qd - 0.5 * np.array([qd @ partials[k] @ qd for k in range(5)])


def coriolis_vector(dyn: AuvmsDynamics, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """C(q, qd) qd from the fast path the simulation uses: n - D qd (g = 0)."""
    return dyn.bias_vector(q, qd) - dyn.damping_vector(q, qd)


# -- M and C: structure ----------------------------------------------------------------------

def test_mass_matrix_is_symmetric_positive_definite(dynamics):
    for q, _ in random_states(1):
        mass = dynamics.mass_matrix(q)
        np.testing.assert_allclose(mass, mass.T, rtol=0, atol=1e-12 * np.abs(mass).max())
        eigenvalues = np.linalg.eigvalsh(mass)
        assert eigenvalues.min() > 1e-4 * eigenvalues.max(), (q, eigenvalues)


def test_coriolis_equals_christoffel_symbols_of_mass_matrix(dynamics):
    """Kane's projection of the bodies' Kirchhoff equations must agree with Lagrange's
    equations for the kinetic energy qd^T M(q) qd / 2 (independent: uses M only)."""
    for q, qd in random_states(5):
        expected = christoffel_product(dynamics, q, qd)
        assert np.abs(expected).max() > 1e-2
        np.testing.assert_allclose(coriolis_vector(dynamics, q, qd), expected, rtol=0,
                                   atol=1e-8 * np.abs(expected).max())


def test_moving_with_the_current_feels_no_force():
    dyn = AuvmsDynamics(PARAMS, hydrodynamics=True)
    current = np.array([0.2, -0.1])
    for q, _ in random_states(7, 5):
        qd = np.array([*current, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(dyn.accelerations(q, qd, np.zeros(5), current), 0, atol=1e-15)


def test_damping_is_dissipative():
    dyn = AuvmsDynamics(PARAMS, hydrodynamics=True)
    for q, qd in random_states(8):
        assert qd @ dyn.damping_vector(q, qd) > 0


# -- M: analytic values ----------------------------------------------------------------------

def link_properties(p: PlantParameters):
    """Per link: rigid inertia, added mass, added inertia (docs/parameters.md formulas, Ca = 1)."""
    return [(m * (3 * r**2 + l**2) / 12, p.rho * math.pi * r**2 * l,
             p.rho * math.pi * r**2 * l**3 / 12)
            for m, l, r in ((p.m1, p.l1, p.r1), (p.m2, p.l2, p.r2))]


def test_derived_link_properties_match_the_parameter_table():
    (iz1, a1, ai1), (iz2, a2, ai2) = link_properties(PARAMS)
    np.testing.assert_allclose([iz1, iz2, ai1, ai2], [0.0864, 0.0283, 0.0839, 0.0275], atol=6e-5)
    np.testing.assert_allclose([a1, a2], [PARAMS.m1, PARAMS.m2], rtol=1e-3)  # neutrally buoyant
    np.testing.assert_allclose(PARAMS.link_inertias, [iz1, iz2], rtol=1e-14)
    np.testing.assert_allclose(PARAMS.link_added_masses, [a1, a2], rtol=1e-14)
    np.testing.assert_allclose(PARAMS.link_added_inertias, [ai1, ai2], rtol=1e-14)


def test_vacuum_translational_mass_is_total_mass():
    vacuum = AuvmsDynamics(PARAMS, hydrodynamics=False)
    total = PARAMS.m_v + PARAMS.m1 + PARAMS.m2
    for q, _ in random_states(9):
        np.testing.assert_allclose(vacuum.mass_matrix(q)[:2, :2], total * np.eye(2), rtol=0,
                                   atol=1e-12)


def test_mass_matrix_with_hydrodynamics_in_folded_pose():
    """psi = 0, q1 = 90 deg, q2 = -90 deg: link 1 along +y_b from the base, link 2 along +x_b
    from the elbow. Hand-computed: a link's axial motion carries no added mass."""
    p = PARAMS
    (iz1, a1, ai1), (iz2, a2, ai2) = link_properties(p)
    h1, h2, bx = p.l1 / 2, p.l2 / 2, p.base_x
    assert p.base_y == 0
    mass = AuvmsDynamics(p, hydrodynamics=True).mass_matrix(
        np.array([3.0, -1.0, 0.0, math.pi / 2, -math.pi / 2]))
    link2_about_elbow = iz2 + ai2 + (p.m2 + a2) * h2**2
    expected = {
        (0, 0): p.m_v - p.X_udot + (p.m1 + a1) + p.m2,
        (1, 1): p.m_v - p.Y_vdot + p.m1 + (p.m2 + a2),
        (0, 1): 0.0,
        (0, 2): -(p.m1 + a1) * h1 - p.m2 * p.l1,
        (1, 2): p.m1 * bx + (p.m2 + a2) * (bx + h2),
        (2, 2): (p.Iz_v - p.N_rdot + iz1 + ai1 + (p.m1 + a1) * h1**2 + p.m1 * bx**2
                 + iz2 + ai2 + p.m2 * p.l1**2 + (p.m2 + a2) * (bx + h2)**2),
        (3, 3): iz1 + ai1 + (p.m1 + a1) * h1**2 + p.m2 * p.l1**2 + link2_about_elbow,
        (3, 4): link2_about_elbow,
        (4, 4): link2_about_elbow,
        (0, 4): 0.0,
        (1, 4): (p.m2 + a2) * h2,
    }
    for (i, j), value in expected.items():
        assert mass[i, j] == pytest.approx(value, rel=1e-13, abs=1e-12), (i, j)


def test_vacuum_yaw_inertia_in_straight_pose():
    p = PARAMS
    (iz1, _, _), (iz2, _, _) = link_properties(p)
    d1, d2 = p.base_x + p.l1 / 2, p.base_x + p.l1 + p.l2 / 2
    mass = AuvmsDynamics(p, hydrodynamics=False).mass_matrix(np.zeros(5))
    assert mass[2, 2] == pytest.approx(p.Iz_v + iz1 + p.m1 * d1**2 + iz2 + p.m2 * d2**2,
                                       rel=1e-13)


# -- kinematics, computed independently from docs/interfaces.md --------------------------

def body_centres(p: PlantParameters, q: np.ndarray, qd: np.ndarray):
    """Positions, velocities (inertial) and yaw rates of the centres of vehicle, link 1 and
    link 2, from the chain of docs/interfaces.md, differentiated by hand."""
    x, y, psi, q1, q2 = q
    w = (qd[2], qd[2] + qd[3], qd[2] + qd[3] + qd[4])
    c, s = math.cos(psi), math.sin(psi)

    def turned(v):  # v rotated by +90 degrees
        return np.array([-v[1], v[0]])
    base_offset = np.array([c * p.base_x - s * p.base_y, s * p.base_x + c * p.base_y])
    e1 = np.array([math.cos(psi + q1), math.sin(psi + q1)])
    e2 = np.array([math.cos(psi + q1 + q2), math.sin(psi + q1 + q2)])
    origin, origin_v = np.array([x, y]), qd[:2]
    base, base_v = origin + base_offset, origin_v + w[0] * turned(base_offset)
    elbow, elbow_v = base + p.l1 * e1, base_v + w[1] * p.l1 * turned(e1)
    tip, tip_v = elbow + p.l2 * e2, elbow_v + w[2] * p.l2 * turned(e2)
    centres = [(origin, origin_v, w[0]),
               (base + 0.5 * p.l1 * e1, base_v + 0.5 * w[1] * p.l1 * turned(e1), w[1]),
               (elbow + 0.5 * p.l2 * e2, elbow_v + 0.5 * w[2] * p.l2 * turned(e2), w[2])]
    return centres, (tip, tip_v)


def rigid_masses(p: PlantParameters):
    (iz1, _, _), (iz2, _, _) = link_properties(p)
    return [(p.m_v, p.Iz_v), (p.m1, iz1), (p.m2, iz2)]


def test_end_effector_position_and_velocity_follow_interfaces_formula():
    p = PARAMS
    for q, qd in random_states(10):
        x, y, psi, q1, q2 = q
        expected = (np.array([x, y])
                    + np.array([math.cos(psi) * p.base_x - math.sin(psi) * p.base_y,
                                math.sin(psi) * p.base_x + math.cos(psi) * p.base_y])
                    + p.l1 * np.array([math.cos(psi + q1), math.sin(psi + q1)])
                    + p.l2 * np.array([math.cos(psi + q1 + q2), math.sin(psi + q1 + q2)]))
        np.testing.assert_allclose(end_effector(p, q), expected, rtol=0, atol=1e-14)
        _, (_, tip_v) = body_centres(p, q, qd)
        np.testing.assert_allclose(end_effector_jacobian(p, q) @ qd, tip_v, rtol=0, atol=1e-14)


def test_end_effector_jacobian_and_jdot_equal_finite_differences():
    p, eps = replace(PARAMS, base_y=0.1), 1e-6  # base_y != 0 exercises every term
    unit = np.eye(5)
    for q, qd in random_states(11):
        jac = end_effector_jacobian(p, q)
        fd_jac = np.column_stack([(end_effector(p, q + eps * unit[k])
                                   - end_effector(p, q - eps * unit[k])) / (2 * eps)
                                  for k in range(5)])
        np.testing.assert_allclose(jac, fd_jac, rtol=0, atol=1e-9)
        fd_jdot = (end_effector_jacobian(p, q + eps * qd)
                   - end_effector_jacobian(p, q - eps * qd)) / (2 * eps)
        np.testing.assert_allclose(end_effector_jdot_qd(p, q, qd), fd_jdot @ qd, rtol=0,
                                   atol=1e-8)


def test_vacuum_kinetic_energy_is_sum_over_bodies():
    vacuum = AuvmsDynamics(PARAMS, hydrodynamics=False)
    for q, qd in random_states(12):
        centres, _ = body_centres(PARAMS, q, qd)
        expected = sum(0.5 * m * v @ v + 0.5 * iz * w**2
                       for (_, v, w), (m, iz) in zip(centres, rigid_masses(PARAMS)))
        assert vacuum.kinetic_energy(q, qd, np.zeros(2)) == pytest.approx(expected, rel=1e-13)


# -- link drag -------------------------------------------------------------------------------

def test_cross_flow_drag_equals_numerical_integration():
    rng = np.random.default_rng(13)
    half, coeff = 0.25, 51.25
    cases = [(0.3, 0.0), (0.0, 1.0), (-0.2, 0.4), (0.1, 0.4), (0.1, -0.4), (0.1, 2.0),
             (-0.1, 0.4)]  # root at +-half, inside, outside; w = 0; v = 0
    cases += [tuple(rng.uniform(-1, 1, 2) * (0.5, 3.0)) for _ in range(20)]
    for v, w in cases:
        def density(sigma):
            vn = v + w * sigma
            return vn * abs(vn)
        kink = [-v / w] if w != 0 and -half < -v / w < half else None
        force = coeff * quad(density, -half, half, points=kink, epsabs=1e-14, epsrel=1e-12)[0]
        moment = coeff * quad(lambda s: s * density(s), -half, half, points=kink,
                              epsabs=1e-14, epsrel=1e-12)[0]
        got = cross_flow_drag(v, w, half, coeff)
        np.testing.assert_allclose(got, (force, moment), rtol=1e-11, atol=1e-12,
                                   err_msg=str((v, w)))


# -- simulated motion ------------------------------------------------------------------------

def body_velocity(state: np.ndarray) -> np.ndarray:
    """(u, v) of the vehicle."""
    psi, (xd, yd) = state[2], state[QD][:2]
    return np.array([math.cos(psi) * xd + math.sin(psi) * yd,
                     -math.sin(psi) * xd + math.cos(psi) * yd])


def test_vacuum_free_motion_conserves_kinetic_energy():
    settings = PlantSettings(hydrodynamics=False, u0=0.3, v0=0.1, r0=0.2, dq1_0=0.5, dq2_0=-0.4)
    model = AuvmsPlantModel(PARAMS, settings)
    energy0 = model.kinetic_energy()
    drift = 0.0
    for _ in range(1000):  # 100 s
        model.step(0.1)
        drift = max(drift, abs(model.kinetic_energy() / energy0 - 1))
    assert drift < 1e-8
    assert abs(model.state[3] - settings.q1_0) > 1.0  # the arm really moved


def test_joint_torques_leave_centre_of_mass_and_angular_momentum_unchanged():
    """Joint torques are internal: from rest, the system's centre of mass stays put and its
    angular momentum about a fixed point stays zero (bodies' positions and velocities,
    not M)."""
    settings = PlantSettings(hydrodynamics=False, x0=1.0, y0=-2.0, psi0=0.3, q1_0=0.5, q2_0=1.0)
    model = AuvmsPlantModel(PARAMS, settings)
    model.set_commands(np.zeros(4), [0.05, -0.02])  # joint rates stay below ~3 rad/s
    masses = rigid_masses(PARAMS)
    total = sum(m for m, _ in masses)

    def centre_of_mass_and_momentum():
        centres, _ = body_centres(PARAMS, model.state[Q], model.state[QD])
        com = sum(m * pos for (pos, _, _), (m, _) in zip(centres, masses)) / total
        angular = sum(m * (pos[0] * vel[1] - pos[1] * vel[0]) + iz * w
                      for (pos, vel, w), (m, iz) in zip(centres, masses))
        scale = sum(abs(m * (pos[0] * vel[1] - pos[1] * vel[0])) + abs(iz * w)
                    for (pos, vel, w), (m, iz) in zip(centres, masses))
        return com, angular, scale

    com0, _, _ = centre_of_mass_and_momentum()
    start = model.state[Q].copy()
    for _ in range(100):  # 10 s
        model.step(0.1)
        com, angular, scale = centre_of_mass_and_momentum()
        # RK4 truncation (h^4) leaves about 4e-11 m and 1e-9 of the momentum scale here.
        assert np.abs(com - com0).max() < 1e-9
        assert abs(angular) < 1e-8 * scale
    moved = model.state[Q] - start
    assert np.abs(moved[:2]).max() > 0.01 and abs(moved[3]) > 1.0  # vehicle recoiled, arm turned


def test_hydrodynamic_free_motion_loses_energy_every_step():
    settings = PlantSettings(u0=0.5, v0=0.2, r0=0.3, dq1_0=1.0, dq2_0=-1.0)
    model = AuvmsPlantModel(PARAMS, settings)
    energies = [model.kinetic_energy()]
    for _ in range(2000):  # 20 s at the default communication step
        model.step(0.01)
        energies.append(model.kinetic_energy())
    assert (np.diff(energies) < 0).all()
    assert energies[-1] < 0.2 * energies[0]


def test_vehicle_without_thrust_drifts_with_the_current():
    current = np.array([0.2, 0.1])
    model = AuvmsPlantModel(PARAMS, PlantSettings(current_x=current[0], current_y=current[1]))
    relative_speeds = []
    for k in range(1, 801):  # 80 s
        model.step(0.1)
        if k % 100 == 0:
            relative_speeds.append(np.linalg.norm(model.state[QD][:2] - current))
    assert (np.diff(relative_speeds) < 0).all(), relative_speeds
    assert relative_speeds[-1] < 0.01 * np.linalg.norm(current)
    assert abs(model.state[QD][2]) < 1e-4  # yaw rate settles too


def test_munk_moment_turns_oblique_motion_towards_broadside():
    """u, v > 0 with r = 0 and the arm straight ahead: the added-mass (Munk) moment
    -(m22 - m11) u v, m22 - m11 = X_udot - Y_vdot > 0, starts a negative yaw acceleration
    (the links' own Munk moments and drag add to it with the same sign); the angle between
    body x and the velocity grows."""
    u0, v0 = 0.5, 0.2
    model = AuvmsPlantModel(PARAMS, PlantSettings(u0=u0, v0=v0, q1_0=0.0, q2_0=0.0))
    p = PARAMS
    vehicle_only = -(p.X_udot - p.Y_vdot) * u0 * v0 / (p.Iz_v - p.N_rdot)
    assert vehicle_only < 0
    yaw_acceleration = model.derivatives(model.state)[QD][2]
    assert 0.5 < yaw_acceleration / vehicle_only < 1.5, (yaw_acceleration, vehicle_only)
    drift_angles = []
    for _ in range(30):  # 3 s
        model.step(0.1)
        u, v = body_velocity(model.state)
        drift_angles.append(math.atan2(v, u))
    assert drift_angles[0] > math.atan2(v0, u0)
    assert (np.diff(drift_angles) > 0).all()


def end_effector_path(h_max: float, duration: float) -> np.ndarray:
    """End-effector positions every 0.1 s under constant small commands in the paper's
    current (bounded: the vehicle reaches a steady turn, the arm a steady spin)."""
    params = replace(PARAMS, h_max=h_max, max_turn_per_substep=PARAMS.max_turn_per_substep
                     * h_max / PARAMS.h_max)
    model = AuvmsPlantModel(params, PlantSettings(current_x=0.2, current_y=0.1))
    model.set_commands([5.0, 3.0, 2.0, -1.0], [0.2, -0.1])
    path = []
    for _ in range(round(duration / 0.1)):
        model.step(0.1)
        path.append(model.end_effector()[0])
    return np.array(path)


@pytest.mark.parametrize("duration", [60.0, pytest.param(180.0, marks=pytest.mark.slow)])
def test_end_effector_path_converges_in_substep_length(duration):
    """Halving h_max (and the turn limit with it) moves the path by less than 1e-6 m."""
    coarse = end_effector_path(PARAMS.h_max, duration)
    fine = end_effector_path(PARAMS.h_max / 2, duration)
    assert np.ptp(coarse, axis=0).min() > 1.0  # the path goes somewhere
    assert np.linalg.norm(coarse - fine, axis=1).max() < 1e-6


# -- the integrator: classic RK4 of the one right-hand side -----------------------------------

def test_classic_rk4_is_the_textbook_scheme():
    """On x' = lambda x one step is the degree-4 Taylor polynomial of exp(lambda h); the stage
    index reaches the rate at the nodes t, t + h/2, t + h/2, t + h."""
    for z in (0.1, -0.5, 1.0, -2.0):
        got = classic_rk4(lambda stage, x: [z * x[0]], [1.0], 1.0)[0]
        assert got == pytest.approx(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24, rel=1e-15)
    # x' = t^3 from 0 to 1 (Simpson's rule is exact for cubics): 1/4
    nodes = (0.0, 0.5, 0.5, 1.0)
    assert classic_rk4(lambda stage, x: [nodes[stage]**3], [0.0], 1.0) == [pytest.approx(0.25)]


@pytest.mark.parametrize("time_constant", [0.1, 0.05, 0.01, 0.003, 0.0])
def test_lag_rk4_is_classic_rk4_of_the_lag_law(time_constant):
    """LagRk4's closed form (constant target; targets changing from stage to stage) equals
    classic_rk4 of lag_rate with the real time constant, to rounding."""
    rng = np.random.default_rng(30)
    h = PARAMS.h_max
    lag = LagRk4(time_constant, h)
    state, target = rng.uniform(-10, 10, 6).tolist(), rng.uniform(-10, 10, 6).tolist()
    stage_targets = rng.uniform(-10, 10, (4, 6)).tolist()
    expected = classic_rk4(lambda stage, x: [lag_rate(c, v, time_constant)
                                             for c, v in zip(target, x)], state, h)
    np.testing.assert_allclose(lag.advance(state, target), expected, rtol=1e-14, atol=1e-14)
    expected = classic_rk4(lambda stage, x: [lag_rate(c, v, time_constant)
                                             for c, v in zip(stage_targets[stage], x)], state, h)
    np.testing.assert_allclose(lag.advance_tracking(state, stage_targets), expected,
                               rtol=1e-14, atol=1e-14)
    if time_constant > 0:
        assert np.abs(np.subtract(expected, state)).max() > 1e-3  # the lag moved


@pytest.mark.parametrize("lags", [dict(), dict(T_thruster=0.0, T_motor=0.0, T_sensor=0.0)],
                         ids=["with lags", "without lags"])
def test_fast_substep_is_classic_rk4_of_derivatives(lags):
    """step() arranges RK4 for speed (closed-form lag stages, unrolled mechanics); one fast
    sub-step must equal classic_rk4 on derivatives() to rounding, lags and sensors included,
    from states off equilibrium."""
    params = replace(PARAMS, **lags)
    model = AuvmsPlantModel(params, PlantSettings(current_x=0.2, current_y=0.1, u0=0.3,
                                                  r0=0.2, dq1_0=0.5, dist_X=3.0, dist_tau1=0.1))
    model.set_commands([20.0, -5.0, 8.0, 3.0], [2.0, -1.0])
    for _ in range(20):
        assert model._turn_substeps(model.state[QD], params.h_max) == 1  # one sub-step
        expected = classic_rk4(lambda stage, x: model.derivatives(np.array(x)).tolist(),
                               model.state.tolist(), params.h_max)
        model.step(params.h_max)
        np.testing.assert_allclose(model.state, expected, rtol=1e-13, atol=1e-14)
    if not lags:
        assert np.abs(model.state[10:16]).min() > 0.1  # the actuator lags really moved
        sensed = model.state[SENSOR] - np.array(model.true_measured_values())
        assert np.abs(sensed).max() > 1e-6  # the sensors lag behind the motion
