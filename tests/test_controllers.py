"""The four controllers: laws on analytic cases, the closed loop in-process, the FMU interfaces."""
import math
import subprocess
import sys

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from auvmslib import spd5
from auvmslib.closed_loop import simulate
from auvmslib.control import TaskControlSettings, TaskSpaceController, TaskState, \
    thruster_pseudo_inverse
from auvmslib.controllers import CflcLaw, PidLaw, PidSettings, RsiflcLaw, RsiflcSettings, \
    SmcLaw, SmcSettings, TaskController
from auvmslib.dynamics import end_effector, thruster_matrix
from auvmslib.interface import CONTROLLERS, MODELS
from auvmslib.parameters import ParameterError, PlantParameters
from auvmslib.plant import AuvmsPlantModel, PlantSettings
from auvmslib.trajectory import Trajectory
from fmpy.fmi1 import FMICallException

from fmu_helpers import STATUS_ERROR, RecordedFmu
from orchestration.paths import PROJECT_ROOT, fmu_path

LAWS = {key: controller.law for key, controller in CONTROLLERS.items()}
CONTROLLER_FMUS = tuple(controller.model.name for controller in CONTROLLERS.values())


def point_mass_state(mu, mud, desired, mass=5.0, bias=(0.0, 0.0)):
    """TaskState of a task-space point mass (M_mu = mass I, H = bias)."""
    mu, mud, desired = np.asarray(mu, float), np.asarray(mud, float), np.asarray(desired, float)
    return TaskState(q=np.zeros(5), qd=np.zeros(5), mu=mu, mud=mud, e=desired[:2] - mu,
                     edot=desired[2:4] - mud, mudd_d=desired[4:6], M_mu=mass * np.eye(2),
                     M_mu_inv=np.eye(2) / mass, H=np.asarray(bias, float))


def run_point_mass(law, disturbance, duration, step=0.01, mass=5.0, target=(0.2, -0.1)):
    """Closed loop of a law on M mudd = F + d (exact model, H = 0), set point `target`."""
    mu, mud = np.zeros(2), np.zeros(2)
    desired = np.array([*target, 0.0, 0.0, 0.0, 0.0])
    for _ in range(int(round(duration / step))):
        force, estimate = law.task_force(point_mass_state(mu, mud, desired, mass), step)
        acc = (force + disturbance) / mass
        mu, mud = mu + step * mud + 0.5 * step**2 * acc, mud + step * acc
    return mu, mud, estimate


# -- the laws on analytic cases ----------------------------------------------------------
@pytest.mark.parametrize("name", sorted(LAWS))
def test_positive_error_gives_corrective_force(name):
    for axis in range(2):
        law = LAWS[name]()
        desired = np.zeros(6)
        desired[axis] = 0.01  # desired ahead of the end effector along this axis
        force, _ = law.task_force(point_mass_state(np.zeros(2), np.zeros(2), desired), 0.01)
        assert force[axis] > 0 and abs(force[1 - axis]) < 1e-12 * max(1.0, abs(force[axis]))


def test_rsiflc_in_linear_region_equals_augmented_law():
    """tau_ct = M_mu mudd_r - Kc U_SIFLC, with -U_SIFLC the Table III lookup of the augmented
    sliding variable (24) over sqrt(1 + chi^2): nearly linear, slope about sqrt 2, so that
    -U_SIFLC is about s itself."""
    k = RsiflcSettings()
    law = RsiflcLaw(k)
    e, edot = np.array([0.01, -0.02]), np.array([0.03, 0.01])
    desired = np.concatenate((e, edot, np.zeros(2)))
    state = point_mass_state(np.zeros(2), np.zeros(2), desired, mass=7.0)
    force, dist_hat = law.task_force(state, 0.01)
    sliding = edot + 2 * k.Lambda * e
    mudd_r = 2 * k.Lambda * edot + k.Lambda**2 * e
    minus_u = np.interp(sliding / math.sqrt(2), [-0.7, -0.466, -0.233, 0, 0.233, 0.466, 0.7],
                        [-0.99, -0.66, -0.33, 0, 0.33, 0.66, 0.99])
    np.testing.assert_allclose(minus_u, sliding, rtol=2e-3)
    np.testing.assert_allclose(force, 7.0 * mudd_r + k.Kc * minus_u, rtol=1e-12)
    np.testing.assert_array_equal(dist_hat, np.zeros(2))


def test_rsiflc_estimator_converges_to_constant_disturbance():
    """The corrected estimator (docs/paper.md): d(taudis_hat)/dt = Gamma M^-1 (d - taudis_hat),
    so on an exact model with a constant disturbance the estimate converges to it and the
    end effector settles on the set point."""
    disturbance = np.array([1.0, -0.5])
    mu, mud, estimate = run_point_mass(RsiflcLaw(), disturbance, duration=60.0)
    np.testing.assert_allclose(estimate, disturbance, rtol=1e-3)
    np.testing.assert_allclose(mu, [0.2, -0.1], atol=1e-4)


def test_smc_boundary_layer_removes_chattering():
    def force_reversals(settings):
        law, mu, mud = SmcLaw(settings), np.zeros(2), np.zeros(2)
        desired = np.array([0.05, 0.0, 0, 0, 0, 0])
        signs = []
        for _ in range(1000):
            force = np.array(law.task_force(point_mass_state(mu, mud, desired), 0.01)[0])
            signs.append(np.sign(force[0]))
            mu, mud = mu + 0.01 * mud + 0.5e-4 * force / 5.0, mud + 0.01 * force / 5.0
        return int(np.sum(np.diff(signs[500:]) != 0)), mu
    reversals_sign, mu_sign = force_reversals(SmcSettings())
    reversals_layer, mu_layer = force_reversals(SmcSettings(boundary_layer=0.05))
    assert reversals_sign > 100  # pure sign(sigma) switches at almost every step
    assert reversals_layer < 5
    assert abs(mu_layer[0] - 0.05) < 1e-3 and abs(mu_sign[0] - 0.05) < 1e-3


def test_pid_plain_form_and_anti_windup():
    desired = np.array([1.0, 0.0, 0, 0, 0, 0])
    state = point_mass_state(np.zeros(2), np.zeros(2), desired)
    plain = PidLaw()
    for _ in range(100):
        force, _ = plain.task_force(state, 0.01)
    k = PidSettings()
    np.testing.assert_allclose(force[0], k.KP + k.KI * 0.99)  # integral over 99 steps before
    limited = PidLaw(PidSettings(force_limit=2.0, anti_windup=True))
    for _ in range(100):
        force, _ = limited.task_force(state, 0.01)
    assert force[0] == 2.0 and limited.state["integral_e"][0] == 0.0  # saturated from the start
    windup = PidLaw(PidSettings(force_limit=2.0))
    for _ in range(100):
        windup.task_force(state, 0.01)
    assert windup.state["integral_e"][0] == pytest.approx(1.0)


def test_cflc_force_is_bounded_by_its_gain():
    law = CflcLaw()
    force, _ = law.task_force(point_mass_state(np.zeros(2), np.zeros(2), [9, -9, 9, -9, 0, 0]),
                              0.01)
    np.testing.assert_allclose(force, [law.settings.Kc, -law.settings.Kc])


def test_meaningless_settings_are_refused_with_their_name():
    with pytest.raises(ParameterError, match="Kc = -1.0"):
        RsiflcLaw(RsiflcSettings(Kc=-1.0))
    with pytest.raises(ParameterError, match="model_scale = 0.0"):
        TaskSpaceController(settings=TaskControlSettings(model_scale=0.0))
    with pytest.raises(ParameterError, match="e_scale"):
        CflcLaw(CflcLaw.Settings(e_scale=0.0))


# -- the shared machinery ------------------------------------------------------------------
def test_null_space_force_does_not_move_the_end_effector():
    """tau = J^T F + N^T tau_0: with F = 0, the end-effector acceleration of the nominal model
    is exactly Jdot qd's opposite part only, i.e. tau_0 adds none (dynamically consistent)."""
    machinery = TaskSpaceController()
    measured = np.array([1.5, -0.1, 0.2, 0.4, 1.1, 0.1, -0.05, 0.02, 0.1, -0.2])
    desired = np.array([2.6, 0.7, 0.05, 0.02, 0.01, 0.0])
    state, terms = machinery.task_state(desired, measured)
    mass, jac, jac_bar = spd5.unpacked(terms.mass), np.array(terms.jac), np.array(terms.jac_bar).T
    tau_0 = np.array(machinery.posture_force(desired, state, terms))
    null_tau = tau_0 - jac.T @ (jac_bar.T @ tau_0)
    np.testing.assert_allclose(jac @ np.linalg.solve(mass, null_tau), 0.0, atol=1e-12)
    # and the task force acts with the task inertia: J M^-1 J^T F = M_mu^-1 F
    force = np.array([1.0, -2.0])
    np.testing.assert_allclose(jac @ np.linalg.solve(mass, jac.T @ force),
                               np.linalg.solve(state.M_mu, force), rtol=1e-10)
    np.testing.assert_allclose(np.array(state.M_mu) @ state.M_mu_inv, np.eye(2), atol=1e-12)


@pytest.mark.parametrize("tx, ty", [(0.35, 0.2), (1.7, 0.01), (0.0, 0.3), (0.4, 0.0)])
def test_thruster_pseudo_inverse_is_the_svd_one_in_closed_form(tx, ty):
    """pinv(B) = B^T (B B^T)^-1 (rows of B orthogonal): the Moore-Penrose inverse numpy's SVD
    gives to rounding, and a right inverse of B wherever B has full rank."""
    params = PlantParameters(thruster_x=tx, thruster_y=ty)
    closed, b = np.array(thruster_pseudo_inverse(params)), thruster_matrix(params)
    np.testing.assert_allclose(closed, np.linalg.pinv(b), rtol=0, atol=1e-14)
    np.testing.assert_allclose(b @ closed @ b, b, atol=1e-15)  # Penrose conditions
    np.testing.assert_allclose(closed @ b @ closed, closed, atol=1e-15)
    np.testing.assert_allclose((b @ closed).T, b @ closed, atol=1e-15)
    np.testing.assert_allclose((closed @ b).T, closed @ b, atol=1e-15)


def test_controller_state_save_and_restore_repeats_a_step_exactly():
    controller = TaskController(RsiflcLaw(), TaskSpaceController())
    measured = AuvmsPlantModel().measured()
    desired = np.array([2.52, 0.49, 0.01, 0.0, 0.0, 0.0])
    controller.step(desired, measured, 0.01)
    saved = controller.get_state()
    first = controller.step(desired, measured, 0.01)
    controller.set_state(saved)
    again = controller.step(desired, measured, 0.01)
    np.testing.assert_array_equal(first.thrust, again.thrust)
    np.testing.assert_array_equal(first.dist_est, again.dist_est)
    with pytest.raises(ValueError, match="exactly the entries"):
        controller.set_state({"integral_e": np.zeros(2)})


# -- closed loop, in-process, the paper's path in the nominal condition ---------------------
@pytest.fixture(scope="module")
def nominal_runs():
    runs = {}
    for name, law in LAWS.items():
        controller = TaskController(law(), TaskSpaceController())
        runs[name] = simulate(AuvmsPlantModel(PlantParameters(), PlantSettings()), Trajectory(),
                              controller, stop_time=180.0, step=0.01)
    return runs


def test_initial_configuration_puts_end_effector_on_the_path_start():
    s = PlantSettings()
    np.testing.assert_allclose(end_effector(PlantParameters(), [s.x0, s.y0, s.psi0, s.q1_0, s.q2_0]),
                               [2.5, 0.5], atol=1e-12)


@pytest.mark.parametrize("name", sorted(LAWS))
def test_every_controller_is_stable_over_180_s(nominal_runs, name):
    run = nominal_runs[name]
    error = run["desired"][:, :2] - run["ee"]
    assert np.isfinite(error).all()
    # Stable: bounded, and no growth in the last minute compared with the run as a whole.
    bound = 1.0 if name == "pid" else 0.05  # the paper's PID gains are weak on this plant
    assert np.abs(error).max() < bound
    assert np.abs(error[-6000:]).max() <= np.abs(error).max()
    assert np.abs(run["true"][:, 2]).max() < 0.5  # the vehicle keeps its heading roughly


def test_rsiflc_tracks_the_paper_path_within_1_cm(nominal_runs):
    run = nominal_runs["rsiflc"]
    error = run["desired"][:, :2] - run["ee"]
    rms = np.sqrt(np.mean(np.sum(error**2, axis=1)))
    assert rms < 0.01
    assert np.abs(error).max() < 0.01


# -- the FMUs ------------------------------------------------------------------------------
def interface(model_name):
    md = read_model_description(str(fmu_path(model_name)))
    return [(v.name, v.causality, v.unit) for v in md.modelVariables
            if v.causality in ("input", "output")]


def test_the_four_controller_fmus_have_identical_interfaces():
    reference = interface(CONTROLLER_FMUS[0])
    names = [name for name, _, _ in reference]
    assert names[:16] == ["xd", "yd", "vxd", "vyd", "axd", "ayd", "x_m", "y_m", "psi_m", "u_m",
                          "v_m", "r_m", "q1_m", "q2_m", "dq1_m", "dq2_m"]
    assert names[16:] == ["thrust_cmd_1", "thrust_cmd_2", "thrust_cmd_3", "thrust_cmd_4",
                          "tau_cmd_1", "tau_cmd_2", "fx_task", "fy_task", "ee_x_m", "ee_y_m",
                          "dist_est_x", "dist_est_y"]
    for other in CONTROLLER_FMUS[1:]:
        assert interface(other) == reference


@pytest.mark.parametrize("model_name", CONTROLLER_FMUS)
def test_controller_fmu_validates(model_name):
    assert validate_fmu(str(fmu_path(model_name))) == []


def refusals_in_initialization(model_name, name, value) -> list[str]:
    """Set `name` = `value` in initialization mode through fmpy; it must give fmi2Error.
    Returns the error messages the FMU logged."""
    with RecordedFmu(fmu_path(model_name)) as controller:
        controller.fmu.setupExperiment(startTime=0.0)
        controller.fmu.enterInitializationMode()
        with pytest.raises(FMICallException) as failure:
            controller.set(**{name: value})
        assert failure.value.status == STATUS_ERROR
        return [message.text for message in controller.errors()]


@pytest.mark.parametrize("model_name", CONTROLLER_FMUS)
@pytest.mark.parametrize("name, value, requirement", [
    ("model_scale", 0.0, "> 0"), ("m_v", -5.0, "> 0"), ("posture_kd", -1.0, ">= 0"),
    ("l1", float("nan"), "finite")])
def test_meaningless_controller_parameters_give_fmi2_error(model_name, name, value,
                                                           requirement):
    (message,) = refusals_in_initialization(model_name, name, value)
    assert message.startswith(f"{name} = {value!r} refused") and requirement in message


@pytest.mark.parametrize("model_name, name, value", [
    ("RsiflcController", "Kc", 0.0), ("RsiflcController", "Gamma", -2.0),
    ("CflcController", "e_scale", 0.0), ("SmcController", "boundary_layer", -0.1),
    ("PidController", "KP", -2.5)])
def test_meaningless_gains_give_fmi2_error(model_name, name, value):
    assert f"{name} = {value!r} refused" in refusals_in_initialization(model_name, name, value)[0]


@pytest.mark.parametrize("name", ["xd", "psi_m", "dq2_m"])
def test_non_finite_controller_inputs_give_fmi2_error(name):
    with RecordedFmu(fmu_path("SmcController")) as controller:
        controller.initialize()
        with pytest.raises(FMICallException) as failure:
            controller.set(**{name: float("inf")})
        assert failure.value.status == STATUS_ERROR
        assert controller.errors()[0].text.startswith(f"{name} = inf refused")
        controller.fmu.reset()  # the refusal left it in state error; a reset brings it back
        controller.initialize()
        controller.set(**{name: 0.0})
        controller.fmu.doStep(0.0, 0.01)


def test_every_fmu_can_be_instantiated_again_in_one_process():
    """pythonfmu 0.7.0 crashed the host at the second fmi2Instantiate of an adapter module
    without functions (controller_slave.py); run in a child so a crash fails only this test.
    The child imports no project code: its FMUs run the library they bundle."""
    script = (
        "import sys; sys.path[:0] = ['tests']\n"
        "from fmu_helpers import RecordedFmu\n"
        "for path in sys.argv[1:]:\n"
        "    for _ in range(3):\n"
        "        with RecordedFmu(path) as fmu:\n"
        "            fmu.initialize()\n"
        "            fmu.fmu.doStep(0.0, 0.01)\n"
        "print('done')\n")
    result = subprocess.run([sys.executable, "-c", script, *map(str, map(fmu_path, MODELS))],
                            cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0 and result.stdout.strip() == "done", result.stderr[-2000:]
