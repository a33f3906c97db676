"""Refused values and failed steps of a built FMU end the FMI call with fmi2Error and one
clear log message, change nothing, move the instance to state error (from which a saved
FMU state or fmi2Reset bring it back, docs/fmi-behaviour.md), and never bring the host down
(through FMPy). The whole table of FMI cases is tests/fmi_spec.py (tests/test_fmi_spec.py).

The mechanism under test: auvmsfmi.slave logs a refusal behind REFUSAL_MARKER and the FMU's
native shim (fmus/common/native/auvms_fmi2_shim.c) turns the call into fmi2Error."""
import itertools
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException

from auvmsfmi.slave import REFUSAL_MARKER, AuvmsSlave
from fmu_helpers import STATUS_ERROR, InstantiationFailed, RecordedFmu, extracted
from orchestration.build import BACKEND_SUFFIX


@pytest.fixture
def plant(plant_fmu):
    with RecordedFmu(plant_fmu, instance_name="plant") as fmu:
        yield fmu


def refused(fmu: RecordedFmu, call, *args):
    """Run a call expected to be refused; returns the messages it logged."""
    before = len(fmu.messages)
    with pytest.raises(FMICallException) as failure:
        call(*args)
    assert failure.value.status == STATUS_ERROR, f"{failure.value} (expected fmi2Error)"
    return fmu.messages[before:]


def assert_one_clean_error(messages, *fragments):
    assert len(messages) == 1, messages
    message = messages[0]
    assert (message.status, message.category, message.instance) == (
        STATUS_ERROR, "logStatusError", "plant")
    assert REFUSAL_MARKER not in message.text and "Fatal" not in message.text
    for fragment in fragments:
        assert fragment in message.text, (fragment, message.text)


@pytest.mark.parametrize("value, shown", [(math.nan, "nan"), (math.inf, "inf"),
                                          (-math.inf, "-inf")])
def test_non_finite_input_is_an_error_naming_variable_and_value(plant, value, shown):
    plant.initialize()
    messages = refused(plant, lambda: plant.set(thrust_cmd_1=value))
    assert_one_clean_error(messages, f"thrust_cmd_1 = {shown} refused", "finite number")


def refused_in_state_error(fmu: RecordedFmu, call, *args):
    """`call`, made in state error, must be refused as not allowed there."""
    refused(fmu, call, *args)
    assert "not allowed in state error" in fmu.errors()[-1].text


@pytest.mark.parametrize("name, value, requirement", [
    ("m_v", -1.0, "> 0"), ("l1", 0.0, "> 0"), ("r2", -0.1, "> 0"),
    ("T_thruster", -0.1, ">= 0"), ("h_max", 0.0, "> 0")])
def test_meaningless_parameter_is_an_error_naming_it_and_its_value(plant, name, value,
                                                                   requirement):
    default = float(plant.variables[name].start)
    plant.fmu.setupExperiment(startTime=0.0)
    plant.fmu.enterInitializationMode()
    messages = refused(plant, lambda: plant.set(**{name: value}))
    assert_one_clean_error(messages, f"{name} = {value!r} refused", requirement)
    # The refused value was not stored (getters answer in state error), and the instance
    # is in state error: initialization cannot go on.
    assert plant.get(name) == [default]
    refused_in_state_error(plant, plant.fmu.exitInitializationMode)


def test_a_refused_set_changes_nothing_and_a_saved_state_brings_the_instance_back(plant):
    plant.initialize()
    saved = plant.fmu.getFMUstate()
    refused(plant, lambda: plant.set(thrust_cmd_1=math.nan))
    assert plant.get("thrust_cmd_1") == [0.0]  # the refused value was not taken
    refused_in_state_error(plant, plant.fmu.doStep, 0.0, 0.01)
    plant.fmu.setFMUstate(saved)
    plant.fmu.freeFMUstate(saved)
    plant.set(thrust_cmd_1=20.0, thrust_cmd_2=20.0)
    for k in range(10):
        plant.fmu.doStep(k * 0.01, 0.01)
    thrust_1, u = plant.get("thrust_1", "u")
    assert 0.0 < thrust_1 < 20.0 and u > 0.0  # lagging thrusters push the vehicle forward
    assert len(plant.errors()) == 2  # the refusal and the step refused in state error


def test_a_set_of_several_values_takes_all_or_none_and_names_the_refused_one(plant):
    """A host sets the same list of inputs every step (what a list resolves to is kept);
    inputs and parameters in one call are each held to their own requirement."""
    names = ("thrust_cmd_1", "thrust_cmd_2", "tau_cmd_1")
    refs = [plant.variables[name].valueReference for name in names]
    m_v = float(plant.variables["m_v"].start)
    plant.fmu.setupExperiment(startTime=0.0)
    plant.fmu.enterInitializationMode()
    messages = refused(plant, plant.fmu.setReal, [refs[0], plant.variables["m_v"].valueReference],
                       [1.0, -1.0])
    assert_one_clean_error(messages, "m_v = -1.0 refused", "> 0")
    assert plant.get("thrust_cmd_1", "m_v") == [0.0, m_v]
    plant.fmu.reset()
    plant.initialize()
    for _ in range(3):
        plant.fmu.setReal(refs, [1.0, 2.0, 3.0])
    messages = refused(plant, plant.fmu.setReal, refs, [4.0, math.nan, 5.0])
    assert_one_clean_error(messages, "thrust_cmd_2 = nan refused")
    assert plant.get(*names) == [1.0, 2.0, 3.0]


def test_values_go_through_more_lists_of_references_than_are_kept(plant):
    plant.initialize()
    refs = [plant.variables[name].valueReference
            for name in ("thrust_cmd_1", "thrust_cmd_2", "thrust_cmd_3", "tau_cmd_1", "tau_cmd_2")]
    lists = [list(chosen) for size in range(1, 5) for chosen in itertools.permutations(refs, size)]
    assert len(lists) > AuvmsSlave.EXCHANGE_LISTS
    for i, chosen in enumerate(lists):
        values = [float(i + j) for j in range(len(chosen))]
        plant.fmu.setReal(chosen, values)
        assert plant.fmu.getReal(chosen) == values


def test_a_rule_between_parameters_is_refused_at_exit_initialization_mode(plant):
    # The sign rule of the damping derivatives is checked when the model is built from all
    # parameters: each value alone is admissible.
    plant.fmu.setupExperiment(startTime=0.0)
    plant.fmu.enterInitializationMode()
    plant.set(X_u=5.0)
    messages = refused(plant, plant.fmu.exitInitializationMode)
    assert_one_clean_error(messages, "X_u = 5.0 is invalid", "<= 0")


def test_non_finite_state_ends_the_step_with_an_error_saying_when(plant):
    # Admissible but absurd: a 1e300 N.m joint torque integrated in one 0.01 s RK4 step.
    plant.initialize(torque_max=1e300, h_max=10.0)
    plant.fmu.doStep(0.0, 0.01)
    saved = plant.fmu.getFMUstate()
    dq1_before, = plant.get("dq1")
    plant.set(tau_cmd_1=1e300)
    messages = refused(plant, plant.fmu.doStep, 0.01, 0.01)
    assert_one_clean_error(messages, "non-finite", "from t = 0.01 s to t = 0.02 s")
    # The failed step changed nothing; from the state saved before it, a sane command steps.
    assert plant.get("dq1") == [dq1_before]
    plant.fmu.setFMUstate(saved)
    plant.fmu.freeFMUstate(saved)
    plant.set(tau_cmd_1=1.0)
    plant.fmu.doStep(0.01, 0.01)
    assert all(math.isfinite(v) for v in plant.get("q1", "dq1", "kinetic_energy"))
    assert plant.get("dq1")[0] > dq1_before  # the joint accelerates under the sane torque


def test_refusal_is_logged_even_with_logging_off(plant):
    # RecordedFmu instantiates with loggingOn=False; pythonfmu alone would log nothing.
    plant.initialize()
    before = len(plant.messages)
    with pytest.raises(FMICallException) as failure:
        plant.fmu.cancelStep()
    assert failure.value.status == STATUS_ERROR
    assert [(m.status, m.text) for m in plant.messages[before:]] == [
        (STATUS_ERROR, "fmi2CancelStep not allowed in state stepComplete: no asynchronous "
                       "step in progress (the FMUs step synchronously)")]


def test_unknown_value_references_are_errors_not_fatal(plant):
    plant.initialize()
    messages = refused(plant, plant.fmu.setString, [9999], ["no such variable"])
    assert_one_clean_error(messages, "value reference 9999 is not a variable of AuvmsPlant")
    refused_in_state_error(plant, plant.fmu.doStep, 0.0, 0.01)


def built_module(fmu: RecordedFmu, name: str):
    """The FMU's own copy of the bundled module `name` (e.g. "auvmslib.plant") in this
    process: its build-unique name is in resources/slavemodule.txt."""
    adapter = (fmu.directory / "resources" / "slavemodule.txt").read_text().strip()
    package, _, rest = name.partition(".")
    return sys.modules[f"{package}_b{adapter.rpartition('_b')[2]}" + (f".{rest}" if rest else "")]


def test_any_python_exception_is_an_error_naming_it_and_the_step_is_undone(plant,
                                                                           monkeypatch):
    plant.initialize()
    plant.set(thrust_cmd_1=30.0)
    plant.fmu.doStep(0.0, 0.01)
    saved = plant.fmu.getFMUstate()
    before = plant.get("x", "thrust_1")
    model = built_module(plant, "auvmslib.plant").AuvmsPlantModel

    def broken(self, step):
        self.time += step  # an effect the failed call must undo
        return 1 / 0
    monkeypatch.setattr(model, "step", broken)
    messages = refused(plant, plant.fmu.doStep, 0.01, 0.01)
    assert_one_clean_error(messages, "internal error in fmi2DoStep: ZeroDivisionError: "
                                     "division by zero (please report it)")
    assert plant.get("x", "thrust_1") == before
    monkeypatch.undo()
    plant.fmu.setFMUstate(saved)
    plant.fmu.freeFMUstate(saved)
    plant.fmu.doStep(0.01, 0.01)
    with RecordedFmu(plant.fmu_path, instance_name="twin") as twin:
        twin.initialize()
        twin.set(thrust_cmd_1=30.0)
        twin.fmu.doStep(0.0, 0.01)
        twin.fmu.doStep(0.01, 0.01)
        assert twin.get("x", "thrust_1") == plant.get("x", "thrust_1")


def test_missing_pythonfmu_binary_fails_instantiate_naming_the_path(plant_fmu, tmp_path):
    copy = tmp_path / "AuvmsPlant"
    shutil.copytree(extracted(plant_fmu), copy)
    backend = copy / "binaries" / "linux64" / f"AuvmsPlant{BACKEND_SUFFIX}"
    backend.unlink()
    with pytest.raises(InstantiationFailed) as failure:
        RecordedFmu(plant_fmu, instance_name="plant", unzip_directory=copy)
    assert_one_clean_error(failure.value.messages, "cannot load the FMU's pythonfmu binary",
                           str(backend), "No such file")


def test_missing_adapter_module_fails_instantiate_not_the_host(plant_fmu, tmp_path):
    """pythonfmu would call a class it could not find (a crash): the shim checks first."""
    copy = tmp_path / "AuvmsPlant"
    shutil.copytree(extracted(plant_fmu), copy)
    module = (copy / "resources" / "slavemodule.txt").read_text().strip()
    (copy / "resources" / f"{module}.py").unlink()
    with pytest.raises(InstantiationFailed) as failure:
        RecordedFmu(plant_fmu, instance_name="plant", unzip_directory=copy)
    assert_one_clean_error(failure.value.messages, "is an incomplete resources folder",
                           "slavemodule.txt")


SURVIVAL_SCRIPT = """
import math, sys
sys.path[:0] = {paths!r}
from fmpy.fmi1 import FMICallException
from fmu_helpers import RecordedFmu
statuses = []
with RecordedFmu({fmu!r}) as plant:
    plant.initialize()
    for call in (lambda: plant.set(thrust_cmd_1=math.nan), lambda: plant.set(h_max=0.0)):
        try:
            call()
        except FMICallException as error:
            statuses.append(error.status)
    plant.fmu.reset()
    plant.initialize()
    plant.set(thrust_cmd_1=1.0)
    plant.fmu.doStep(0.0, 0.01)
    statuses.append(plant.get("thrust_1")[0] > 0)
with RecordedFmu({fmu!r}) as plant:
    plant.fmu.setupExperiment(startTime=0.0)
    plant.fmu.enterInitializationMode()
    try:
        plant.fmu.setString([9999], ["x"])
    except FMICallException as error:
        statuses.append(error.status)
print(statuses)
"""


def test_host_process_survives_refusals_to_a_clean_exit(plant_fmu):
    root = Path(__file__).resolve().parent.parent
    script = SURVIVAL_SCRIPT.format(paths=[str(root / "tests"), str(root / "fmus" / "common")],
                                    fmu=str(plant_fmu))
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[3, 3, True, 3]", result.stdout + result.stderr
