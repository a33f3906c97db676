"""The built AuvmsPlant FMU, run through FMPy: the interface of docs/interfaces.md, fmpy validate,
agreement with the model library, reproducible noise, independence of the communication
step, and the reference output fmus/plant/reference/AuvmsPlant_ref.csv."""
import math
import zipfile
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.util import read_csv
from fmpy.validation import validate_fmu

from auvmslib.parameters import PlantParameters
from auvmslib.plant import AuvmsPlantModel, PlantSettings
from fmu_helpers import RecordedFmu
from orchestration import reference
from orchestration.build import BUNDLED_PACKAGES, rewrite_imports
from orchestration.paths import PLANT_REFERENCE_CSV

# -- the contract (docs/interfaces.md), written out so that a change of either side shows -----
MEASURED = ("x", "y", "psi", "u", "v", "r", "q1", "q2", "dq1", "dq2")
MEASURED_UNITS = dict(zip(MEASURED, ("m", "m", "rad", "m/s", "m/s", "rad/s", "rad", "rad",
                                     "rad/s", "rad/s")))
INPUTS = {**{f"thrust_cmd_{i}": "N" for i in range(1, 5)}, "tau_cmd_1": "N.m", "tau_cmd_2": "N.m"}
TRUE_OUTPUTS = {**MEASURED_UNITS, "ee_x": "m", "ee_y": "m", "ee_vx": "m/s", "ee_vy": "m/s",
                **{f"thrust_{i}": "N" for i in range(1, 5)}, "tau_1": "N.m", "tau_2": "N.m",
                "kinetic_energy": "J"}
MEASURED_OUTPUTS = {f"{name}_m": unit for name, unit in MEASURED_UNITS.items()}
OUTPUTS = {**MEASURED_OUTPUTS, **TRUE_OUTPUTS}
# Parameters docs/interfaces.md names: (type, unit or None for no unit).
PARAMETERS = {
    "hydrodynamics": ("Boolean", None), "current_x": ("Real", "m/s"), "current_y": ("Real", "m/s"),
    "dist_X": ("Real", "N"), "dist_Y": ("Real", "N"), "dist_N": ("Real", "N.m"),
    "dist_tau1": ("Real", "N.m"), "dist_tau2": ("Real", "N.m"),
    "noise_enabled": ("Boolean", None), "noise_seed": ("Integer", None),
    "noise_pos_mean": ("Real", "m"), "noise_pos_std": ("Real", "m"),
    "noise_ang_std": ("Real", "rad"),
    "x0": ("Real", "m"), "y0": ("Real", "m"), "psi0": ("Real", "rad"), "q1_0": ("Real", "rad"),
    "q2_0": ("Real", "rad"), "u0": ("Real", "m/s"), "v0": ("Real", "m/s"), "r0": ("Real", "rad/s"),
    "dq1_0": ("Real", "rad/s"), "dq2_0": ("Real", "rad/s"),
    "m_v": ("Real", "kg"), "Iz_v": ("Real", "kg.m2"), "m1": ("Real", "kg"), "m2": ("Real", "kg"),
    "l1": ("Real", "m"), "l2": ("Real", "m"), "r1": ("Real", "m"), "r2": ("Real", "m"),
    "base_x": ("Real", "m"), "base_y": ("Real", "m"),
}

# A scenario that exercises every part of the plant: current, disturbance, noise on every
# channel, a moving start, non-default physical parameters.
SCENARIO = dict(current_x=0.2, current_y=0.1, dist_X=10.0, dist_Y=5.0, dist_N=0.5, dist_tau1=0.2,
                dist_tau2=0.1, noise_enabled=True, noise_seed=42, noise_pos_mean=0.01,
                noise_pos_std=0.01, noise_ang_std=math.radians(0.2), noise_vel_std=0.005,
                noise_rate_std=0.002, noise_joint_std=0.001, noise_joint_rate_std=0.003,
                x0=1.0, y0=-0.5, psi0=0.2, q1_0=0.4, q2_0=0.9, u0=0.1, v0=-0.05, r0=0.02,
                dq1_0=0.1, dq2_0=-0.1, m_v=150.0, l2=0.45, T_thruster=0.08)
NOISY_CHANNELS = [f"{name}_m" for name in MEASURED]  # SCENARIO sets every std > 0


def commands(t: float, torque_amplitude: float = 3.0) -> list[float]:
    """Thruster and joint commands at time t; thruster 1 exceeds its limit of 50 N, and the
    default joint torques spin link 2 faster than 4 rad/s (the sub-step turn limit binds)."""
    return ([60 * math.sin(0.7 * t + i) for i in range(4)]
            + [torque_amplitude * math.sin(0.4 * t + j) for j in range(2)])


def gentle_commands(t: float) -> list[float]:
    """commands() with joint torques small enough that every body turns slower than
    max_turn_per_substep / h_max = 4 rad/s: sub-steps are then h_max long whatever the
    communication step."""
    return commands(t, torque_amplitude=0.5)


def run_fmu(fmu: Path, parameters: dict, step: float, n_steps: int, hold: int = 1,
            command=commands) -> dict:
    """All outputs at t = k step, k = 0..n_steps, with command(t) of the last multiple of
    hold * step held over each step."""
    with RecordedFmu(fmu, instance_name="plant") as plant:
        plant.initialize(**parameters)
        references = [plant.variables[name].valueReference for name in OUTPUTS]
        rows = [plant.fmu.getReal(references)]
        for k in range(n_steps):
            plant.set(**dict(zip(INPUTS, command((k - k % hold) * step))))
            plant.fmu.doStep(k * step, step)
            rows.append(plant.fmu.getReal(references))
        assert plant.errors() == []
    return dict(zip(OUTPUTS, np.array(rows).T))


def library_outputs(model: AuvmsPlantModel) -> dict:
    """The FMU's outputs, named as docs/interfaces.md names them, from the model library."""
    (ee, ee_v), (thrust, torque) = model.end_effector(), model.actuator_outputs()
    values = {f"{name}_m": value for name, value in zip(MEASURED, model.measured())}
    values.update(zip(MEASURED, model.true_measured()))
    values.update(ee_x=ee[0], ee_y=ee[1], ee_vx=ee_v[0], ee_vy=ee_v[1],
                  kinetic_energy=model.kinetic_energy(), tau_1=torque[0], tau_2=torque[1])
    values.update({f"thrust_{i + 1}": thrust[i] for i in range(4)})
    return values


def run_library(parameters: dict, step: float, n_steps: int) -> dict:
    def pick(cls):
        return cls(**{f.name: parameters[f.name] for f in fields(cls) if f.name in parameters})
    model = AuvmsPlantModel(pick(PlantParameters), pick(PlantSettings))
    rows = [library_outputs(model)]
    for k in range(n_steps):
        values = commands(k * step)
        model.set_commands(values[:4], values[4:])
        model.step(step)
        rows.append(library_outputs(model))
    return {name: np.array([row[name] for row in rows]) for name in OUTPUTS}


@pytest.fixture(scope="module")
def description(plant_fmu):
    return read_model_description(str(plant_fmu))


# -- the FMU file ----------------------------------------------------------------------------

def test_fmpy_validate_reports_no_problems(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []


def test_bundled_library_is_the_source_tree(plant_fmu):
    """The FMU must carry the library the other tests check, under the names of its build
    (orchestration/build.py), with only the imports of the bundled packages renamed."""
    with zipfile.ZipFile(plant_fmu) as archive:
        module = archive.read("resources/slavemodule.txt").decode().strip()
        digest = module.rpartition("_b")[2]
        assert module == f"AuvmsPlant_b{digest}" and len(digest) == 12
        names = {name: f"{name}_b{digest}" for name in ("AuvmsPlant", "auvmsfmi", "auvmslib",
                                                        "pythonfmu")}
        for package in BUNDLED_PACKAGES:
            for source in sorted(package.rglob("*.py")):
                relative = source.relative_to(package).as_posix()
                member = f"resources/{names[package.name]}/{relative}"
                assert archive.read(member).decode() == \
                    rewrite_imports(source.read_text(), names), member
        assert not [n for n in archive.namelist() if n.startswith(("resources/auvmslib/",
                                                                   "resources/auvmsfmi/",
                                                                   "resources/pythonfmu/"))]


def test_inputs_and_outputs_are_exactly_those_of_interfaces_md(description):
    by_causality = {"input": {}, "output": {}}
    for v in description.modelVariables:
        if v.causality in by_causality:
            assert v.type == "Real", v.name
            by_causality[v.causality][v.name] = v.unit
    assert by_causality["input"] == INPUTS
    assert by_causality["output"] == OUTPUTS


def test_parameters_of_interfaces_md_exist_with_their_types(description):
    variables = {v.name: v for v in description.modelVariables}
    for name, (kind, unit) in PARAMETERS.items():
        assert name in variables, name
        variable = variables[name]
        assert (variable.causality, variable.type, variable.unit) == ("parameter", kind, unit), name


def test_parameter_start_values_are_the_library_defaults(description):
    """Exactly: a host that applies the declared start values (fmpy's
    apply_default_start_values, an SSP parameter set copied from the modelDescription) must
    run the same plant as one that leaves them alone. Fails while pythonfmu writes Real start
    values with 16 significant digits (x0 = 1.5669872981077808 becomes 1.566987298107781,
    q2_0 likewise); 17 digits or repr() round-trip."""
    variables = {v.name: v for v in description.modelVariables}
    parse = {"Real": float, "Integer": int, "Boolean": lambda text: text == "true"}
    for cls in (PlantSettings, PlantParameters):
        for f in fields(cls):
            variable = variables[f.name]
            assert (variable.unit or "") == f.metadata["unit"], f.name
            assert parse[variable.type](variable.start) == f.default, f.name


# -- runs ------------------------------------------------------------------------------------

def test_fmu_reproduces_the_model_library_bit_for_bit(plant_fmu):
    """Same parameters, same commands held per step: every output (true and measured)
    identical, over a run that saturates a thruster and keeps everything moving."""
    through_fmu = run_fmu(plant_fmu, SCENARIO, 0.01, 1000)
    direct = run_library(SCENARIO, 0.01, 1000)
    assert np.ptp(direct["thrust_1"]) == pytest.approx(100.0, rel=0.01)  # saturated at +-50 N
    for name in OUTPUTS:
        np.testing.assert_array_equal(through_fmu[name], direct[name], err_msg=name)


@pytest.fixture(scope="module")
def seeded_runs(plant_fmu):
    """Two seconds with seed 7, again with seed 7, and with seed 8."""
    return [run_fmu(plant_fmu, {**SCENARIO, "noise_seed": seed}, 0.01, 200) for seed in (7, 7, 8)]


def test_same_seed_gives_the_same_noise(seeded_runs):
    first, again, _ = seeded_runs
    for name in OUTPUTS:
        np.testing.assert_array_equal(first[name], again[name], err_msg=name)


def test_other_seed_gives_other_noise_on_the_same_trajectory(seeded_runs):
    first, _, other = seeded_runs
    for name in TRUE_OUTPUTS:
        np.testing.assert_array_equal(first[name], other[name], err_msg=name)
    for name in NOISY_CHANNELS:
        assert (first[name] != other[name]).all(), name


def runs_at_two_communication_steps(fmu: Path, command) -> tuple[dict, dict]:
    """Five seconds at communication steps 0.01 s and 0.005 s, commands on the 0.01 s grid;
    the second run sampled at the first's times."""
    coarse = run_fmu(fmu, SCENARIO, 0.01, 500, command=command)
    fine = run_fmu(fmu, SCENARIO, 0.005, 1000, hold=2, command=command)
    return coarse, {name: values[::2] for name, values in fine.items()}


def fastest_body_rate(run: dict) -> float:
    return np.abs([run["r"], run["r"] + run["dq1"], run["r"] + run["dq1"] + run["dq2"]]).max()


@pytest.fixture(scope="module")
def step_runs(plant_fmu):
    coarse, fine = runs_at_two_communication_steps(plant_fmu, gentle_commands)
    assert 1.0 < fastest_body_rate(coarse) < 0.02 / 0.005  # moving, turn limit not binding
    return coarse, fine


def test_true_trajectory_does_not_depend_on_communication_step(step_runs):
    coarse, fine = step_runs
    for name in TRUE_OUTPUTS:
        np.testing.assert_allclose(fine[name], coarse[name], rtol=1e-12, atol=1e-12, err_msg=name)


def test_noise_sequence_does_not_depend_on_communication_step(step_runs):
    coarse, fine = step_runs
    for name in NOISY_CHANNELS:
        np.testing.assert_allclose(fine[name], coarse[name], rtol=1e-12, atol=1e-12, err_msg=name)


def test_trajectory_does_not_depend_on_communication_step_when_turn_limit_binds(plant_fmu):
    """Fails with the current plant (differences ~4e-11 from t = 1.27 s): the number of
    sub-steps is chosen per communication step from the rates at its start, so once
    max_turn_per_substep binds, a 0.01 s step and two 0.005 s steps use different sub-step
    grids. See the plant's readme (Integration) for the proposed fix."""
    coarse, fine = runs_at_two_communication_steps(plant_fmu, commands)
    assert fastest_body_rate(coarse) > 0.02 / 0.005
    for name in TRUE_OUTPUTS:
        np.testing.assert_allclose(fine[name], coarse[name], rtol=1e-12, atol=1e-12, err_msg=name)


# -- reference output ------------------------------------------------------------------------

def test_fmu_reproduces_reference_output(plant_fmu):
    """A physics change shows up here as a diff; regenerate the reference with
    `python -m orchestration.reference` only when the change is intended."""
    expected = read_csv(PLANT_REFERENCE_CSV)
    result = reference.simulate(plant_fmu)
    assert expected.dtype.names == result.dtype.names == ("time", *OUTPUTS)
    assert len(result) == len(expected) == 101
    for name in expected.dtype.names:
        np.testing.assert_allclose(result[name], expected[name], rtol=1e-9, atol=1e-9,
                                   err_msg=name)
