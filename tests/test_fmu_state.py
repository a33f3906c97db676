"""FMU state of every FMU through FMPy (fmi2Get/Set/Free/Serialize/DeSerializeFMUstate): a
rollback repeats the run bit for bit, a serialized state continues identically in a fresh
instance, and states that do not fit are refused with fmi2Error and a message."""
import json
import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2FMUstate

from cosim_helpers import CONTROLLER_STARTS, PLANT_STARTS
from fmu_helpers import STATUS_ERROR, RecordedFmu
from orchestration.build import FMU_SOURCES, fmu_path

H = 0.01
TEN_SECONDS = 1000  # steps
# Parameters that differ from the defaults, so that a fresh instance must take them from the
# state (the plant's noise, with its generator, among them).
PARAMETERS = {"AuvmsPlant": {k: v for k, v in PLANT_STARTS.items() if "cmd" not in k},
              "TaskTrajectory": {"profile": 2},
              "RsiflcController": {"Gamma": 3.0}, "CflcController": {"Kc": 6.0},
              "SmcController": {"Ks1": 2.5}, "PidController": {"KI": 4.0}}
BASE_INPUTS = {**{k: v for k, v in PLANT_STARTS.items() if "cmd" in k}, **CONTROLLER_STARTS}
# FMUs whose outputs depend on their history, not only on the time and the inputs.
WITH_MEMORY = ("AuvmsPlant", "RsiflcController", "PidController")


def run(fmu: RecordedFmu, first_step: int, steps: int = TEN_SECONDS) -> np.ndarray:
    """Step from step `first_step` on with every input a slow wave around its base value (so
    that the run's history matters); every output after each step."""
    inputs = [v for v in fmu.variables.values() if v.causality == "input"]
    input_references = [v.valueReference for v in inputs]
    base = np.array([BASE_INPUTS.get(v.name, 0.0) for v in inputs])
    phase = np.arange(len(inputs))
    outputs = [v.valueReference for v in fmu.variables.values() if v.causality == "output"]
    rows = []
    for k in range(first_step, first_step + steps):
        fmu.fmu.setReal(input_references, list(base + 0.05 * np.sin(0.7 * k * H + phase)))
        fmu.fmu.doStep(k * H, H)
        rows.append(fmu.fmu.getReal(outputs))
    return np.array(rows)


@pytest.mark.parametrize("model", sorted(FMU_SOURCES))
def test_fmu_declares_state_capabilities(model):
    cosimulation = read_model_description(str(fmu_path(model))).coSimulation
    assert cosimulation.canGetAndSetFMUstate and cosimulation.canSerializeFMUstate


@pytest.mark.parametrize("model", sorted(FMU_SOURCES))
def test_rollback_and_serialized_state_repeat_the_run_bit_for_bit(model):
    with RecordedFmu(fmu_path(model)) as fmu:
        fmu.initialize(**PARAMETERS[model])
        run(fmu, 0)
        saved = fmu.fmu.getFMUstate()
        first = run(fmu, TEN_SECONDS)
        fmu.fmu.setFMUstate(saved)
        repeated = run(fmu, TEN_SECONDS)
        if model in WITH_MEMORY:  # without the rollback, the same steps would differ
            assert not np.array_equal(run(fmu, TEN_SECONDS, steps=100), first[:100])
        serialized = fmu.fmu.serializeFMUstate(saved)
        fmu.fmu.freeFMUstate(saved)
    assert np.array_equal(repeated, first)
    with RecordedFmu(fmu_path(model), instance_name="fresh") as fresh:
        fresh.initialize()  # default parameters: the state brings the saved ones
        state = fresh.fmu.deSerializeFMUstate(serialized)
        fresh.fmu.setFMUstate(state)
        fresh.fmu.freeFMUstate(state)
        assert np.array_equal(run(fresh, TEN_SECONDS), first)
        assert fresh.errors() == []


def test_serialized_state_size_and_round_trip_through_fmpy():
    with RecordedFmu(fmu_path("AuvmsPlant")) as plant:
        plant.initialize(**PARAMETERS["AuvmsPlant"])
        run(plant, 0, steps=10)
        state = plant.fmu.getFMUstate()
        serialized = plant.fmu.serializeFMUstate(state)  # sized by SerializedFMUstateSize
        again = plant.fmu.serializeFMUstate(plant.fmu.deSerializeFMUstate(serialized, state))
        plant.fmu.freeFMUstate(state)
    assert again == serialized
    content = json.loads(serialized)
    assert content["model"] == "AuvmsPlant" and content["values"]["noise_seed"] == 7
    assert len(content["internal"]["state"]) == 26  # q, qd, actuators, sensor filters
    assert content["internal"]["noise_rng"]["bit_generator"] == "PCG64"


def refused_state_message(fmu: RecordedFmu, state) -> str:
    """Set `state`, which must give fmi2Error; the instance must still step."""
    with pytest.raises(FMICallException) as refused:
        fmu.fmu.setFMUstate(state)
    assert refused.value.status == STATUS_ERROR
    fmu.fmu.doStep(0.0, H)  # still usable
    return fmu.errors()[-1].text


def test_unreadable_and_foreign_states_are_refused_with_a_message():
    with RecordedFmu(fmu_path("AuvmsPlant")) as plant, \
            RecordedFmu(fmu_path("SmcController"), instance_name="smc") as smc:
        plant.initialize()
        smc.initialize()
        garbage = plant.fmu.deSerializeFMUstate(b"\xff not a state")
        assert "not readable" in refused_state_message(plant, garbage)
        plant.fmu.freeFMUstate(garbage)
        plant_state = plant.fmu.getFMUstate()
        assert "saved by 'AuvmsPlant'" in refused_state_message(smc, plant_state)
        damaged = json.loads(plant.fmu.serializeFMUstate(plant_state))
        damaged["internal"]["state"] = damaged["internal"]["state"][:5]
        damaged_state = plant.fmu.deSerializeFMUstate(json.dumps(damaged).encode())
        assert "does not fit" in refused_state_message(plant, damaged_state)
        for state in (plant_state, damaged_state):
            plant.fmu.freeFMUstate(state)


def test_null_state_is_an_error_not_a_crash():
    with RecordedFmu(fmu_path("TaskTrajectory")) as trajectory:
        trajectory.initialize()
        assert "FMUstate is NULL" in refused_state_message(trajectory, fmi2FMUstate())
