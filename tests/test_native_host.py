"""The FMUs in a pure-C FMI 2.0 host started with `env -i` and a bare PATH (no Python in the
host, no LD_PRELOAD): each FMU and the closed loop run there and give FMPy's results; a
refused input is an error with its message, not a crashed host (a missing Python:
tests/test_fmu_portability.py). Also the compliance checks fmpy validate does not make."""
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description

from cosim_helpers import CONTROLLER_STARTS, PLANT_STARTS, CoSimulation, Instance, \
    closed_loop, run_c_host, run_fmpy
from auvmslib.interface import CONTROLLERS as REGISTRY, MODELS
from orchestration.build import RUNTIME_NOTE, python_runtime
from orchestration.paths import fmu_path

CONTROLLERS = tuple(c.model.name for c in REGISTRY.values())
def assert_same_results(c_results, fmpy_results, tolerance):
    assert c_results.columns.keys() == fmpy_results.columns.keys()
    for name, values in fmpy_results.columns.items():
        np.testing.assert_allclose(c_results.columns[name], values, rtol=0, atol=tolerance,
                                   err_msg=name)


def single(model, starts, recorded, steps):
    return CoSimulation([Instance("fmu", model, starts)],
                        recorded=[("fmu", name) for name in recorded], steps=steps)


def test_plant_10_s_in_the_c_host_equals_fmpy(c_host, tmp_path):
    simulation = single("AuvmsPlant", PLANT_STARTS,
                        ["x", "y", "psi", "q1", "q2", "x_m", "psi_m", "ee_x", "ee_y",
                         "thrust_1", "kinetic_energy"], steps=1000)
    c_results = run_c_host(c_host, simulation, tmp_path)
    fmpy_results = run_fmpy(simulation)
    assert np.ptp(c_results.columns["fmu.psi"]) > 0.1  # the plant really moved
    assert_same_results(c_results, fmpy_results, 1e-12)


def test_trajectory_in_the_c_host_equals_fmpy(c_host, tmp_path):
    simulation = single("TaskTrajectory", {}, ["xd", "yd", "vxd", "vyd", "axd", "ayd"],
                        steps=3100)  # past the velocity jump at 30 s
    assert_same_results(run_c_host(c_host, simulation, tmp_path), run_fmpy(simulation), 0.0)


@pytest.mark.parametrize("model", CONTROLLERS)
def test_controller_in_the_c_host_equals_fmpy(c_host, tmp_path, model):
    simulation = single(model, CONTROLLER_STARTS,
                        ["thrust_cmd_1", "thrust_cmd_3", "tau_cmd_1", "fx_task", "dist_est_x"],
                        steps=200)
    c_results = run_c_host(c_host, simulation, tmp_path)
    assert np.abs(c_results.columns["fmu.fx_task"]).max() > 0.1  # it does control
    assert_same_results(c_results, run_fmpy(simulation), 0.0)


def test_closed_loop_in_the_c_host_equals_fmpy(c_host, tmp_path):
    simulation = closed_loop("RsiflcController", steps=500)
    c_results = run_c_host(c_host, simulation, tmp_path)
    assert_same_results(c_results, run_fmpy(simulation), 0.0)
    columns = c_results.columns
    tracking_error = np.hypot(columns["plant.ee_x"] - columns["trajectory.xd"],
                              columns["plant.ee_y"] - columns["trajectory.yd"])
    assert np.ptp(columns["trajectory.yd"]) > 0.01  # the path moves ...
    assert tracking_error.max() < 0.02  # ... and the end effector follows: the loop is closed


def test_refused_parameter_in_the_c_host_is_an_error_with_its_message(c_host, tmp_path):
    simulation = single("AuvmsPlant", {"m_v": -1.0}, ["x"], steps=1)
    process = run_c_host(c_host, simulation, tmp_path, check=False)
    assert process.returncode == 1  # the host's own exit after fmi2Error, not a crash
    assert "m_v = -1.0 refused" in process.stderr
    assert "fmi2SetReal of fmu returned status 3" in process.stderr


# -- compliance (fmpy validate itself: each FMU's own test module) ------------------------
@pytest.mark.parametrize("model", sorted(MODELS))
def test_every_real_has_a_unit_with_its_definition(model):
    description = read_model_description(str(fmu_path(model)))
    defined = {unit.name for unit in description.unitDefinitions}
    reals = [v for v in description.modelVariables if v.type == "Real"]
    assert reals and all(v.unit in defined for v in reals), \
        [v.name for v in reals if v.unit not in defined]


@pytest.mark.parametrize("model", sorted(MODELS))
def test_fmu_documents_the_python_it_runs_on(model):
    with zipfile.ZipFile(fmu_path(model)) as fmu:
        note = fmu.read(RUNTIME_NOTE).decode()
    runtime = python_runtime()
    assert runtime["program"] in note and runtime["libpython"] in note
