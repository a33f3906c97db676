"""The native model code (C, fmus/*/native/) equals the Python model library bit for bit.

The C transcribes auvmslib operation by operation; built with gcc and the bit-identity flags
(tests/native_model.py) and run on the same glibc libm that Python's math module calls, every
result here must be the very same double as Python's (or NaN where Python's is NaN), on
thousands of random states and inputs: the equations of motion, the lags' RK4, one RK4
sub-step and whole plant steps, each control law with its internal state, the fuzzy surfaces,
the trajectory and, finally, 20 s closed loops of all four controllers in both scenarios.
The plant's sensor noise on both sides is the counter-based generator of auvmslib.noise (the
Python plant still draws numpy's until it is wired in, so the tests put it in place).
"""
from __future__ import annotations

import math
import random
import shutil
import subprocess
import time
from dataclasses import fields, replace

import numpy as np
import pytest

from auvmslib import noise, spd5
from auvmslib.control import TaskControlSettings, TaskSpaceController
from auvmslib.controllers import CflcSettings, PidSettings, RsiflcSettings, SmcSettings, \
    TaskController
from auvmslib.dynamics import AuvmsDynamics, arm_rows, cross_flow_drag, \
    end_effector_kinematics, packed_mass, quadratic_form
from auvmslib.fuzzy import cflc_output, siflc_minus_u
from auvmslib.interface import CONTROLLERS
from auvmslib.parameters import ParameterError, PlantParameters
from auvmslib.plant import AuvmsPlantModel, PlantSettings, SimulationError, lag_rk4
from auvmslib.trajectory import LOOP_SEGMENTS, Profile, Trajectory, TrajectorySettings

import native_model
from native_model import same_float

PARAMS = PlantParameters()
NOMINAL_PARAMETERS = PlantParameters()


@pytest.fixture(scope="module")
def native(tmp_path_factory) -> native_model.NativeModel:
    try:
        library = native_model.build_model_library(tmp_path_factory.mktemp("native-model"))
    except native_model.CompilerMissing as error:
        pytest.skip(str(error))
    return native_model.NativeModel(library)


def assert_same(c_values, py_values, what: str = "") -> None:
    """Every value bit-identical (or both NaN); names the first difference."""
    c_values, py_values = list(c_values), list(py_values)
    assert len(c_values) == len(py_values), what
    for i, (a, b) in enumerate(zip(c_values, py_values)):
        if not same_float(float(a), float(b)):
            pytest.fail(f"{what}[{i}]: C {a!r} != Python {b!r} ({abs(a - b) / abs(b):.2g} "
                        f"relative)" if b else f"{what}[{i}]: C {a!r} != Python {b!r}")


def python_plant(params=PARAMS, settings=PlantSettings()) -> AuvmsPlantModel:
    return AuvmsPlantModel(params, settings)


def random_parameters(rng: random.Random) -> PlantParameters:
    """The default vehicle with every parameter changed by up to 30 %, some coefficients and
    lags switched off."""
    changes = {f.name: getattr(PARAMS, f.name) * rng.uniform(0.7, 1.3) for f in fields(PARAMS)
               if f.type == "float"}
    for name in ("Ca1", "Cd2", "thruster_x", "T_thruster", "T_motor", "T_sensor"):
        if rng.random() < 0.2:
            changes[name] = 0.0
    changes["base_y"] = rng.uniform(-0.1, 0.1)
    return replace(PARAMS, **changes)


def random_state(rng: random.Random, speed: float = 1.0) -> tuple[list, list]:
    q = [rng.uniform(-5, 5), rng.uniform(-5, 5)] + [rng.uniform(-math.pi, math.pi)
                                                    for _ in range(3)]
    return q, [rng.uniform(-speed, speed) for _ in range(5)]


# -- generated numbers ----------------------------------------------------------------------
def test_hexadecimal_literals_are_exact():
    from orchestration.native_codegen import c_double
    for value in (0.1, -0.0, 5e-324, 1.7976931348623157e308, math.radians(30.0), 1 / 3):
        assert same_float(float.fromhex(c_double(value)), value)
    with pytest.raises(ValueError, match="non-finite"):
        c_double(math.inf)


def test_generator_writes_once_and_refuses_an_unwritable_folder(tmp_path, capsys):
    from orchestration.native_codegen import HEADER, SOURCE, main
    assert main([str(tmp_path / "out")]) == 0
    written = {name: (tmp_path / "out" / name).stat().st_mtime_ns for name in (HEADER, SOURCE)}
    assert main([str(tmp_path / "out")]) == 0  # unchanged text: files left alone
    assert written == {name: (tmp_path / "out" / name).stat().st_mtime_ns for name in written}
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(written)
    (tmp_path / "file").write_text("")
    capsys.readouterr()
    assert main([str(tmp_path / "file" / "sub")]) == 2
    error = capsys.readouterr().err
    assert error.startswith("error: cannot write the generated C files into ") and \
        error.count("\n") == 1


def test_generated_defaults_are_the_dataclass_defaults(native):
    """The C defaults and field tables, read from the library, are the dataclasses' fields
    in order with their defaults, kinds and requirements."""
    import ctypes

    class Field(ctypes.Structure):  # fmus/common/native/model/fields.h
        _fields_ = [("name", ctypes.c_char_p), ("kind", ctypes.c_int),
                    ("offset", ctypes.c_size_t), ("requirement", ctypes.c_int)]

    from orchestration.native_codegen import REQUIREMENTS, SETTINGS_CLASSES, upper_snake
    kinds = {"float": 0, "int": 1, "bool": 2}
    requirements = {python: i for i, python in enumerate(("finite", "nonnegative", "positive"))}
    assert set(REQUIREMENTS) == set(requirements)
    for cls in SETTINGS_CLASSES:
        upper = upper_snake(cls.__name__)
        table = (Field * len(fields(cls))).in_dll(native.lib, f"{upper}_FIELDS")
        defaults = ctypes.c_char.in_dll(native.lib, f"{upper}_DEFAULTS")
        base = ctypes.addressof(defaults)
        for entry, f in zip(table, fields(cls)):
            assert entry.name.decode() == f.name
            assert entry.kind == kinds[f.type]
            assert entry.requirement == requirements[f.metadata["requirement"]], f.name
            if f.type == "float":
                value = ctypes.c_double.from_address(base + entry.offset).value
                assert same_float(value, f.default), f"{cls.__name__}.{f.name}"
            else:
                assert ctypes.c_int.from_address(base + entry.offset).value == int(f.default)


# -- spd5 and the equations of motion -------------------------------------------------------
def test_spd5_factor_solve_multiply(native):
    rng = np.random.default_rng(1)
    for _ in range(2000):
        lower = np.tril(rng.uniform(-1, 1, (5, 5))) + np.diag(rng.uniform(0.1, 3, 5))
        full = lower @ lower.T
        packed = [float(full[i, j]) for i, j in spd5.PACKED_INDEX]
        b, x = rng.uniform(-10, 10, 5).tolist(), rng.uniform(-10, 10, 5).tolist()
        factors = spd5.factor(packed)
        assert_same(native.spd5_factor(packed), factors, "factor")
        assert_same(native.spd5_solve(factors, b), spd5.solve(factors, b), "solve")
        assert_same(native.spd5_multiply(packed, x), spd5.multiply(packed, x), "multiply")


def test_arm_rows_packed_mass_and_quadratic_form(native):
    rng = random.Random(2)
    for _ in range(2000):
        geometry = [rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.1, 1),
                    rng.uniform(0.1, 1), rng.uniform(0.1, 2)]
        angles = [rng.uniform(-7, 7) for _ in range(3)]
        rows = arm_rows(tuple(geometry), *angles)
        assert_same(native.arm_rows(geometry, *angles), rows, "arm_rows")
        masses = [rng.uniform(0, 200) for _ in range(9)]
        packed = packed_mass(rows, geometry[2], geometry[3], masses)
        assert_same(native.packed_mass(rows, geometry[2], geometry[3], masses), packed, "mass")
        x = [rng.uniform(-3, 3) for _ in range(5)]
        assert_same([native.quadratic_form(packed, x)], [quadratic_form(packed, x)], "x^T A x")


def test_cross_flow_drag_in_one_and_in_two_pieces(native):
    rng = random.Random(3)
    cases = [(rng.uniform(-2, 2), rng.choice([0.0, rng.uniform(-5, 5), rng.uniform(-0.1, 0.1)]),
              rng.uniform(0.05, 0.5), rng.uniform(0, 100)) for _ in range(3000)]
    cases += [(0.3, 0.0, 0.25, 20.0), (0.0, 2.0, 0.25, 20.0), (0.5, -2.0, 0.25, 20.0),
              (math.nan, 1.0, 0.2, 1.0), (1.0, math.nan, 0.2, 1.0), (1.0, math.inf, 0.2, 1.0)]
    split = 0
    for v, w, half, coeff in cases:
        split += w != 0.0 and -half < -v / w < half
        assert_same(native.cross_flow_drag(v, w, half, coeff),
                    cross_flow_drag(v, w, half, coeff), f"drag({v}, {w}, {half}, {coeff})")
    assert split > 300  # both branches are exercised


@pytest.mark.parametrize("hydrodynamics", [True, False], ids=["hydrodynamics", "vacuum"])
def test_equations_of_motion(native, hydrodynamics):
    """Constants, M packed, n with and without damping, qdd, kinetic energy, body wrench and
    the end-effector kinematics on random parameters and states."""
    rng = random.Random(4 + hydrodynamics)
    for trial in range(40):
        params = PARAMS if trial == 0 else random_parameters(rng)
        py, c = AuvmsDynamics(params, hydrodynamics), native.dynamics(params, hydrodynamics)
        assert_same(native.dynamics_constants(c),
                    [*py._rigid_masses, *py._added_masses, *py._masses, *py.geometry,
                     *py._damping], "constants")
        for _ in range(50):
            q, qd = random_state(rng, speed=rng.choice([0.1, 1.0, 5.0]))
            current = (rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5))
            for damping in (True, False):
                mass, bias = py.terms(q, qd, current, include_damping=damping)
                c_mass, c_bias = native.terms(c, q, qd, current, damping)
                assert_same(c_mass, mass, "M")
                assert_same(c_bias, bias, "n")
            tau = [rng.uniform(-100, 100) for _ in range(5)]
            assert_same(native.accelerations(c, q, qd, tau, current),
                        py.accelerations(q, qd, tau, current), "qdd")
            assert_same([native.kinetic_energy(c, q, qd, current)],
                        [py.kinetic_energy(q, qd, current)], "T")
            thrust = [rng.uniform(-60, 60) for _ in range(4)]
            assert_same(native.body_wrench(c, thrust), py.body_wrench(thrust), "B f")
            position, velocity, row_x, row_y, jdot_qd = end_effector_kinematics(params, q, qd)
            assert_same(native.end_effector_kinematics(c, q, qd),
                        [*position, *velocity, *row_x, *row_y, *jdot_qd], "end effector")


def test_lag_rk4_weights(native):
    rng = random.Random(6)
    for _ in range(2000):
        time_constant = rng.choice([0.0, rng.uniform(1e-3, 1.0)])
        h = rng.uniform(0, 0.01)
        lag = lag_rk4(time_constant, h)
        assert_same(native.lag_rk4(time_constant, h), [*lag.gaps, lag.gap, *lag.weights],
                    f"LagRk4({time_constant}, {h})")


# -- the plant -----------------------------------------------------------------------------
def random_plant_settings(rng: random.Random) -> PlantSettings:
    return PlantSettings(
        hydrodynamics=rng.random() < 0.85, current_x=rng.uniform(-0.3, 0.3),
        current_y=rng.uniform(-0.3, 0.3), dist_X=rng.uniform(-10, 10), dist_Y=rng.uniform(-10, 10),
        dist_N=rng.uniform(-1, 1), dist_tau1=rng.uniform(-0.3, 0.3),
        dist_tau2=rng.uniform(-0.3, 0.3), noise_enabled=rng.random() < 0.7,
        noise_seed=rng.randrange(-2**31, 2**31), noise_pos_mean=rng.uniform(-0.02, 0.02),
        noise_pos_std=0.01, noise_ang_std=0.004, noise_vel_std=0.01, noise_rate_std=0.01,
        noise_joint_std=0.003, noise_joint_rate_std=0.01, x0=rng.uniform(-2, 2),
        y0=rng.uniform(-2, 2), psi0=rng.uniform(-3, 3), q1_0=rng.uniform(-2, 2),
        q2_0=rng.uniform(-2, 2), u0=rng.uniform(-0.5, 0.5), v0=rng.uniform(-0.5, 0.5),
        r0=rng.uniform(-2, 2), dq1_0=rng.uniform(-3, 3), dq2_0=rng.uniform(-3, 3))


def plant_outputs(plant: AuvmsPlantModel) -> list[float]:
    """Every output, in api_plant_outputs' order."""
    position, velocity = plant.end_effector()
    thrust, torque = plant.actuator_outputs()
    return [*plant.measured_values(), *plant.true_measured_values(), *position, *velocity,
            *thrust, *torque, plant.kinetic_energy()]


def test_one_rk4_substep_on_random_states(native):
    """AuvmsPlantModel._rk4 from random states (lag states away from their targets), with
    random held commands and every lag on or off."""
    rng = random.Random(7)
    for _ in range(400):
        params, settings = random_parameters(rng), random_plant_settings(rng)
        py, c = python_plant(params, settings), native.plant(params, settings)
        commands = ([rng.uniform(-80, 80) for _ in range(4)], [rng.uniform(-15, 15) for _ in range(2)])
        py.set_commands(*commands)
        native.plant_set_commands(c, *commands)
        q, qd = random_state(rng, speed=2.0)
        x = q + qd + [rng.uniform(-50, 50) for _ in range(4)] + \
            [rng.uniform(-10, 10) for _ in range(2)] + [rng.uniform(-3, 3) for _ in range(10)]
        h = rng.uniform(1e-4, params.h_max)
        lags = (lag_rk4(params.T_thruster, h), lag_rk4(params.T_motor, h),
                lag_rk4(params.T_sensor, h))
        assert_same(native.plant_rk4(c, x, h),
                    py._rk4(x, h, lags, py.dynamics.body_wrench(py.thrust_cmd)), "RK4")


def test_plant_steps_with_lags_turn_limit_saturation_and_noise(native):
    """Whole steps of random plants: communication steps of 1 ms to 0.1 s (several blocks),
    fast rotations (turn-limited sub-steps), commands beyond the limits, lags off, noise on;
    state, time and every output after each step."""
    rng = random.Random(8)
    turn_limited = 0
    for trial in range(60):
        params, settings = random_parameters(rng), random_plant_settings(rng)
        if trial % 3 == 0:
            settings = replace(settings, r0=rng.uniform(4, 8) * rng.choice([-1, 1]))
        py, c = python_plant(params, settings), native.plant(params, settings)
        assert_same(native.plant_outputs(c), plant_outputs(py), "initial outputs")
        for _ in range(15):
            commands = ([rng.uniform(-1.5, 1.5) * params.thrust_max for _ in range(4)],
                        [rng.uniform(-1.5, 1.5) * params.torque_max for _ in range(2)])
            py.set_commands(*commands)
            native.plant_set_commands(c, *commands)
            step = rng.choice([0.001, 0.01, 0.01, 0.0137, 0.05, 0.1])
            turn_limited += py._turn_substeps(py._x[5:10], step / math.ceil(step / params.h_max
                                                                              - 1e-9)) > 1
            py.step(step)
            assert native.plant_step(c, step) is None
            time, x = native.plant_x(c)
            assert_same([time, *x], [py.time, *py._x], "time and state")
            assert_same(native.plant_outputs(c), plant_outputs(py), "outputs")
    assert turn_limited > 20


def test_plant_snapshot_restores_bit_identically(native):
    settings = replace(random_plant_settings(random.Random(9)), noise_enabled=True)
    c = native.plant(PARAMS, settings)
    native.plant_set_commands(c, [20, -10, 5, 0], [1, -1])
    for _ in range(30):
        native.plant_step(c, 0.01)
    snapshot = native.plant_snapshot(c)
    runs = []
    for _ in range(2):
        native.plant_restore(c, snapshot)
        for _ in range(30):
            native.plant_step(c, 0.01)
        runs.append((native.plant_x(c), native.plant_outputs(c)))
    assert runs[0] == runs[1]


def first_refusal(native, py, c, steps: int) -> str:
    """Step both plants by 0.01 s until they refuse, which they must do at the same step
    with the same message (Python raises SimulationError, C returns the message)."""
    for _ in range(steps):
        failure = native.plant_step(c, 0.01)
        try:
            py.step(0.01)
        except SimulationError as error:
            assert failure == str(error)
            return failure
        assert failure is None, f"C refused a step that Python took: {failure}"
    raise AssertionError(f"neither plant refused a step in {steps}")


def test_plant_refusals_leave_the_state_as_it_was(native):
    """An absurd joint disturbance (1e300 N m) drives the state to inf: both forms refuse
    the same step with the same message (Python raises SimulationError, C returns its
    message) and keep the state and time of the last good step."""
    settings = PlantSettings(dist_tau1=1e300, dist_tau2=-1e300)
    py, c = python_plant(PARAMS, settings), native.plant(PARAMS, settings)
    failure = first_refusal(native, py, c, 20)
    assert failure.startswith("non-finite state at t = 0.005 s in the step from t = 0 s to "
                              "t = 0.01 s (last finite state, at t = 0 s: x = ")
    time, x = native.plant_x(c)
    assert (time, x) == (py.time, py._x) and all(map(math.isfinite, x))
    for step, fragment in ((math.nan, "the plant's step size must be finite, not nan"),
                           (1e9, "blocks of at most h_max = 0.005 s")):
        with pytest.raises(SimulationError) as refusal:
            py.step(step)
        assert native.plant_step(c, step) == str(refusal.value)
        assert fragment in str(refusal.value)
    assert native.plant_x(c) == (time, x)


def test_work_per_step_is_bounded_alike(native):
    """max_substeps_per_step is counted before each block: a step that needs more sub-steps
    (a fast turn, a tiny h_max) is refused at once with the same message in both forms, the
    state unchanged; a raised bound takes the step, bit for bit alike."""
    cases = [(PlantParameters(), PlantSettings(r0=1e300)),
             (PlantParameters(), PlantSettings(dist_tau1=1e6)),
             (PlantParameters(h_max=1e-9), PlantSettings()),
             (PlantParameters(max_turn_per_substep=1e-12), PlantSettings(r0=1.0))]
    for params, settings in cases:
        py, c = python_plant(params, settings), native.plant(params, settings)
        started = time.perf_counter()
        failure = first_refusal(native, py, c, 3)
        assert time.perf_counter() - started < 2.0  # refused before integrating
        assert "the plant needs more than 10000 RK4 sub-steps (max_substeps_per_step)" in \
            failure, failure
        assert native.plant_x(c) == (py.time, py._x)
    params = PlantParameters(h_max=1e-6, max_substeps_per_step=20000)
    py, c = python_plant(params, PlantSettings()), native.plant(params, PlantSettings())
    py.step(0.01)
    assert native.plant_step(c, 0.01) is None
    assert native.plant_x(c) == (py.time, py._x)


@pytest.mark.parametrize("change", [dict(m_v=-1.0), dict(l1=0.0), dict(rho=math.nan),
                                    dict(T_sensor=-0.01), dict(X_u=2.5), dict(h_max=math.inf),
                                    dict(N_rr=1e-5), dict(thruster_x=0.0, thruster_y=0.0)])
def test_refused_parameters_give_the_python_message(native, change):
    params = replace(PARAMS, **change)
    with pytest.raises(ParameterError) as python_error:
        AuvmsPlantModel(params)
    with pytest.raises(ValueError) as c_error:
        native.plant(params, PlantSettings())
    assert str(c_error.value) == str(python_error.value)


def test_a_thruster_layout_without_yaw_lever_is_refused_and_one_lever_suffices(native):
    with pytest.raises(ParameterError, match=r"thruster_y = 0.0 is invalid: it must be > 0 when "
                                             r"thruster_x = 0 \(without a lever"):
        AuvmsPlantModel(replace(PARAMS, thruster_x=0.0, thruster_y=0.0))
    for change in (dict(thruster_x=0.0), dict(thruster_y=0.0)):
        params = replace(PARAMS, **change)
        AuvmsPlantModel(params)
        native.plant(params, PlantSettings())


# -- controllers ---------------------------------------------------------------------------
LAW_SETTINGS = {
    "rsiflc": lambda rng: RsiflcSettings(Kc=rng.uniform(0.5, 50), Lambda=rng.uniform(1, 10),
                                         Gamma=rng.uniform(0.1, 20), chi=rng.uniform(0.5, 2),
                                         k1=rng.uniform(0.5, 2), k2=rng.uniform(0.5, 2)),
    "cflc": lambda rng: CflcSettings(Kc=rng.uniform(1, 20), e_scale=rng.uniform(0.02, 0.3),
                                     edot_scale=rng.uniform(0.02, 0.3)),
    "smc": lambda rng: SmcSettings(Ks1=rng.uniform(0, 5), Ks2=rng.uniform(0, 5),
                                   sliding_lambda=rng.uniform(0.5, 5),
                                   boundary_layer=rng.choice([0.0, rng.uniform(0.01, 0.2)])),
    "pid": lambda rng: PidSettings(KP=rng.uniform(0, 5), KI=rng.uniform(0, 5), KD=rng.uniform(0, 3),
                                   force_limit=rng.choice([0.0, rng.uniform(0.05, 2)]),
                                   anti_windup=rng.random() < 0.5),
}


def random_task_settings(rng: random.Random) -> TaskControlSettings:
    return TaskControlSettings(model_scale=rng.uniform(0.5, 1.5), rest_psi=rng.uniform(-1, 1),
                               rest_q1=rng.uniform(-2, 2), rest_q2=rng.uniform(-2, 2),
                               posture_kp=rng.uniform(0, 3), posture_kd=rng.uniform(0, 4))


def random_inputs(rng: random.Random) -> tuple[list, list]:
    q, qd = random_state(rng)
    c, s = math.cos(q[2]), math.sin(q[2])
    measured = [q[0], q[1], q[2], c * qd[0] + s * qd[1], -s * qd[0] + c * qd[1], qd[2],
                q[3], q[4], qd[3], qd[4]]
    desired = [q[0] + rng.uniform(-1.5, 1.5), q[1] + rng.uniform(-1.5, 1.5)] + \
        [rng.uniform(-0.3, 0.3) for _ in range(4)]
    return desired, measured


@pytest.mark.parametrize("law", list(CONTROLLERS))
def test_control_law_with_its_internal_state_over_many_steps(native, law):
    """Random gains and nominal models; inputs that drift step by step (errors from 0 to
    beyond every saturation) over 300 steps: every output and the law's internal states."""
    rng = random.Random(f"{law}-10")
    saturated = 0
    for trial in range(12):
        law_settings, task_settings = LAW_SETTINGS[law](rng), random_task_settings(rng)
        nominal = random_parameters(rng)
        py = TaskController(CONTROLLERS[law].law(law_settings), TaskSpaceController(nominal, task_settings))
        c = native.controller(law, law_settings, task_settings, nominal)
        desired, measured = random_inputs(rng)
        for _ in range(300):
            desired = [v + rng.gauss(0, 0.05) for v in desired]
            measured = [v + rng.gauss(0, 0.02) for v in measured]
            step = rng.choice([0.01, 0.01, 0.005, 0.05])
            out = py.step(desired, measured, step)
            expected = [*out.thrust, *out.torque, *out.task_force, *out.ee_measured,
                        *out.dist_est]
            assert_same(native.controller_step(c, desired, measured, step), expected, law)
            states = [v for value in py.law.state.values() for v in value]
            assert_same(native.law_state(c)[:len(states)], states, "law state")
            saturated += any(abs(t) == nominal.thrust_max for t in out.thrust)
    assert saturated > 100


def test_task_state_terms_and_command(native):
    rng = random.Random(11)
    for _ in range(500):
        task_settings, nominal = random_task_settings(rng), random_parameters(rng)
        py = TaskSpaceController(nominal, task_settings)
        c = native.controller("smc", SmcSettings(), task_settings, nominal)
        desired, measured = random_inputs(rng)
        state, terms = py.task_state(desired, measured)
        flat = [*state.q, *state.qd, *state.mu, *state.mud, *state.e, *state.edot,
                *state.mudd_d, *state.M_mu[0], *state.M_mu[1], *state.M_mu_inv[0],
                *state.M_mu_inv[1], *state.H, *terms.mass, *terms.bias, *terms.jac[0],
                *terms.jac[1], *terms.jac_bar[0], *terms.jac_bar[1]]
        assert_same(native.task_state(c, desired, measured), flat, "task state")
        force = [rng.uniform(-30, 30), rng.uniform(-30, 30)]
        command = py.command(force, desired, state, terms)
        assert_same(native.task_command(c, force, desired, measured),
                    [*py.posture_force(desired, state, terms), *command.thrust,
                     *command.torque], "command")


def test_controller_settings_refused_with_the_python_message(native):
    cases = [("rsiflc", RsiflcSettings(Gamma=-1.0), TaskControlSettings()),
             ("cflc", CflcSettings(e_scale=0.0), TaskControlSettings()),
             ("smc", SmcSettings(), TaskControlSettings(model_scale=math.inf)),
             ("pid", PidSettings(KD=math.nan), TaskControlSettings())]
    for law, law_settings, task_settings in cases:
        with pytest.raises(ParameterError) as python_error:
            TaskController(CONTROLLERS[law].law(law_settings), TaskSpaceController(settings=task_settings))
        with pytest.raises(ValueError) as c_error:
            native.controller(law, law_settings, task_settings, PARAMS)
        assert str(c_error.value) == str(python_error.value)


# -- fuzzy surfaces --------------------------------------------------------------------------
def test_siflc_surface_over_its_whole_input_range(native):
    from auvmslib.fuzzy import SIFLC_TABLE_DS
    points = np.linspace(-1.2, 1.2, 24001).tolist()
    for d in SIFLC_TABLE_DS:
        points += [d, math.nextafter(d, -1), math.nextafter(d, 1)]
    points += [0.0, -0.0, math.inf, -math.inf, math.nan, 1e300, -1e-300]
    for ds in points:
        assert_same([native.siflc_minus_u(ds)], [siflc_minus_u(ds)], f"siflc({ds!r})")


def test_cflc_surface_on_a_dense_grid(native):
    grid = np.linspace(-1.3, 1.3, 131).tolist() + [k / 3 for k in range(-3, 4)] + \
        [math.nextafter(k / 3, 2) for k in range(-3, 4)] + [math.inf, -math.inf]
    for e in grid:
        for edot in grid:
            assert_same([native.cflc_output(e, edot)], [cflc_output(e, edot)],
                        f"cflc({e!r}, {edot!r})")
    with pytest.raises(ValueError) as python_error:
        cflc_output(0.2, math.nan)
    with pytest.raises(ValueError) as c_error:
        native.cflc_output(0.2, math.nan)
    assert str(c_error.value) == str(python_error.value)


# -- trajectory ----------------------------------------------------------------------------
def joint_times() -> list[float]:
    """Times at and around every joint of the loop: exact, within and just beyond the joint
    tolerance on both sides, one ulp apart."""
    times = []
    for joint in [start for start, _ in LOOP_SEGMENTS] + [180.0]:
        for offset in (0.0, 1e-9, 5e-10, 2e-9, 1e-6, 1e-12):
            for t in (joint - offset, joint + offset):
                times += [t, math.nextafter(t, -math.inf), math.nextafter(t, math.inf)]
    return times


def test_trajectory_profiles_at_every_joint_and_random_times(native):
    rng = random.Random(12)
    settings_list = [TrajectorySettings(profile=int(p)) for p in Profile]
    settings_list += [TrajectorySettings(profile=int(Profile.CIRCLE),
                                         circle_centre_x=rng.uniform(-3, 3),
                                         circle_centre_y=rng.uniform(-3, 3),
                                         circle_radius=rng.uniform(0.1, 2),
                                         circle_period=rng.uniform(5, 200)) for _ in range(5)]
    settings_list.append(TrajectorySettings(profile=int(Profile.SETPOINT), setpoint_x=-1.0,
                                            setpoint_y=7.5))
    times = joint_times() + [rng.uniform(-10, 200) for _ in range(3000)] + \
        [k * 0.01 for k in range(18001)] + [math.nan, -math.inf, math.inf, -0.0]
    for settings in settings_list:
        py, c = Trajectory(settings), native.trajectory(settings)
        for t in times:
            if settings.profile == Profile.CIRCLE and math.isinf(t):
                # math.cos(inf) raises where C's cos gives NaN
                with pytest.raises(ValueError, match="math domain error"):
                    py.desired_values(t)
                assert all(map(math.isnan, native.desired(c, t)[:4]))
                continue
            assert_same(native.desired(c, t), py.desired_values(t), f"{settings} at {t!r}")


def test_trajectory_refuses_what_python_refuses(native):
    for change in (dict(profile=7), dict(circle_radius=0.0), dict(setpoint_x=math.nan)):
        with pytest.raises(ParameterError) as python_error:
            TrajectorySettings(**change)
        settings = TrajectorySettings.__new__(TrajectorySettings)
        for f in fields(TrajectorySettings):
            object.__setattr__(settings, f.name, change.get(f.name, f.default))
        with pytest.raises(ValueError) as c_error:
            native.trajectory(settings)
        assert str(c_error.value) == str(python_error.value)


# -- noise -----------------------------------------------------------------------------------
def test_noise_generator_equals_python_on_a_million_draws(native):
    rng = random.Random(13)
    for word in [0, 1, 2**63, 2**64 - 1] + [rng.getrandbits(64) for _ in range(2000)]:
        assert native.lib.noise_mix64(word) == noise.mix64(word)
    for seed in (0, 1, -1, 7, 2**31 - 1, -2**31, 2**63, 2**64 - 1):
        assert native.lib.noise_stream_key(seed % 2**64) == noise.stream_key(seed)
    draws = 0
    for seed, first, count, channels in [(1, 0, 80000, 10), (-5, 2**40, 20000, 7),
                                         (2**33 + 3, 2**64 - 100, 200, 10), (9, 0, 500, 256),
                                         (4, 77, 3000, 1)]:
        key = noise.stream_key(seed)
        c_values = native.noise_samples(key, first, count, channels)
        py_values = [noise.sample(key, (first + k) % 2**64, channels) for k in range(count)]
        assert np.array_equal(c_values, np.array(py_values)), (seed, first, channels)
        draws += count * channels
    assert draws > 1_000_000
    for channel in (0, 1, 9, 255):
        assert same_float(native.lib.noise_normal(3, 12, channel), noise.normal(3, 12, channel))
    assert math.isnan(native.lib.noise_normal(3, 12, 256))


# -- closed loops ----------------------------------------------------------------------------
def scenario_objects(law: str, scenario: str):
    """(plant, trajectory, controller) of the SSP system's parameter set, as the benchmark's
    in-process loop builds them."""
    from orchestration.in_process import closed_loop_objects
    from orchestration.paths import ssp_path
    from orchestration.ssp.format import ssd_for_parameter_set
    from orchestration.ssp.reader import SspSystem
    with SspSystem(ssp_path(law), ssd_for_parameter_set(ssp_path(law), scenario)) as system:
        values = system.parameter_values(scenario)
    return closed_loop_objects(law, values)


@pytest.mark.parametrize("scenario", ["paper", "nominal"])
@pytest.mark.parametrize("law", list(CONTROLLERS))
def test_closed_loop_entirely_in_c_equals_entirely_in_python(native, law, scenario):
    """20 s of trajectory -> controller -> plant in-process, all of it in C against all of
    it in Python: every recorded signal, end-effector positions included, bit for bit."""
    from auvmslib.closed_loop import simulate
    plant, trajectory, controller = scenario_objects(law, scenario)
    c_plant = native.plant(plant.params, plant.settings)
    c_trajectory = native.trajectory(trajectory.settings)
    c_controller = native.controller(law, controller.law.settings, controller.machinery.settings,
                                     controller.machinery.params)
    c_rows = native.closed_loop(c_plant, c_trajectory, c_controller, 2000, 0.01)
    py_rows = simulate(plant, trajectory, controller, 20.0, 0.01)
    assert scenario == "nominal" or plant.settings.noise_enabled
    for name, values in c_rows.items():
        different = np.flatnonzero(np.any(values != py_rows[name].reshape(values.shape),
                                          axis=-1) if values.ndim > 1 else
                                   values != py_rows[name])
        assert different.size == 0, (f"{name} differs first at t = {different[0] * 0.01} s: "
                                     f"C {values[different[0]]} != Python "
                                     f"{py_rows[name][different[0]]}")
    # the end effector moved along the path
    assert np.linalg.norm(c_rows["ee"][-1] - c_rows["ee"][0]) > 0.05


# -- the other compiler ----------------------------------------------------------------------
def test_model_code_compiles_warning_free_for_win64(tmp_path):
    """x86_64-w64-mingw32-gcc (Debian's gcc-mingw-w64-x86-64) with the same flags."""
    compiler = shutil.which("x86_64-w64-mingw32-gcc")
    if compiler is None:
        pytest.skip("x86_64-w64-mingw32-gcc is not installed (Debian: apt-get install "
                    "gcc-mingw-w64-x86-64)")
    from orchestration.native_codegen import write_generated
    generated = tmp_path / "generated"
    _, source = write_generated(generated)
    for path in [*native_model.model_sources(), source]:
        result = subprocess.run([*native_model.compile_command(compiler, generated), "-c",
                                 "-o", str(tmp_path / f"{path.stem}.o"), str(path)],
                                capture_output=True, text=True)
        assert result.returncode == 0, f"{path}:\n{result.stderr}"
