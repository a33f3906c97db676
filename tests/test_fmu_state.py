"""FMU state of every FMU through FMPy (fmi2Get/Set/Free/Serialize/DeSerializeFMUstate): a
rollback repeats the run bit for bit, a serialized state continues identically in a fresh
instance, and states that do not fit are refused with fmi2Error and a message."""
import json
from ctypes import create_string_buffer

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2FMUstate

from cosim_helpers import NON_DEFAULT_PARAMETERS, TEN_SECONDS, H, driven_run
from fmu_helpers import STATUS_ERROR, RecordedFmu
from auvmslib.interface import MODELS
from orchestration.paths import fmu_path

# FMUs whose outputs depend on their history, not only on the time and the inputs.
WITH_MEMORY = ("AuvmsPlant", "RsiflcController", "PidController")


@pytest.mark.parametrize("model", sorted(MODELS))
def test_fmu_declares_state_capabilities(model):
    cosimulation = read_model_description(str(fmu_path(model))).coSimulation
    assert cosimulation.canGetAndSetFMUstate and cosimulation.canSerializeFMUstate


@pytest.mark.parametrize("model", sorted(MODELS))
def test_rollback_and_serialized_state_repeat_the_run_bit_for_bit(model):
    with RecordedFmu(fmu_path(model)) as fmu:
        fmu.initialize(**NON_DEFAULT_PARAMETERS[model])
        driven_run(fmu, 0)
        saved = fmu.fmu.getFMUstate()
        first = driven_run(fmu, TEN_SECONDS)
        fmu.fmu.setFMUstate(saved)
        repeated = driven_run(fmu, TEN_SECONDS)
        if model in WITH_MEMORY:  # without the history, the same steps would differ
            fmu.fmu.reset()
            fmu.initialize(start_time=TEN_SECONDS * H, **NON_DEFAULT_PARAMETERS[model])
            assert not np.array_equal(driven_run(fmu, TEN_SECONDS, steps=100), first[:100])
        serialized = fmu.fmu.serializeFMUstate(saved)
        fmu.fmu.freeFMUstate(saved)
    assert np.array_equal(repeated, first)
    with RecordedFmu(fmu_path(model), instance_name="fresh") as fresh:
        fresh.initialize()  # default parameters: the state brings the saved ones
        state = fresh.fmu.deSerializeFMUstate(serialized)
        fresh.fmu.setFMUstate(state)
        fresh.fmu.freeFMUstate(state)
        assert np.array_equal(driven_run(fresh, TEN_SECONDS), first)
        assert fresh.errors() == []


def test_serialized_state_size_and_round_trip_through_fmpy():
    with RecordedFmu(fmu_path("AuvmsPlant")) as plant:
        plant.initialize(**NON_DEFAULT_PARAMETERS["AuvmsPlant"])
        driven_run(plant, 0, steps=10)
        state = plant.fmu.getFMUstate()
        serialized = plant.fmu.serializeFMUstate(state)  # sized by SerializedFMUstateSize
        again = plant.fmu.serializeFMUstate(plant.fmu.deSerializeFMUstate(serialized, state))
        plant.fmu.freeFMUstate(state)
    assert again == serialized
    content = json.loads(serialized)
    assert content["model"] == "AuvmsPlant" and content["values"]["noise_seed"] == 7
    assert len(content["internal"]["state"]) == 26  # q, qd, actuators, sensor filters
    # the counter-based noise has no generator state: the held sample and its index
    assert content["internal"]["noise_sample_index"] == 10
    assert len(content["internal"]["noise_value"]) == 10


def refused_state_message(fmu: RecordedFmu, state) -> str:
    """Set `state`, which must give fmi2Error and leave the instance in state error
    (docs/fmi-behaviour.md): a step is refused there."""
    with pytest.raises(FMICallException) as refused:
        fmu.fmu.setFMUstate(state)
    assert refused.value.status == STATUS_ERROR
    message = fmu.errors()[-1].text
    with pytest.raises(FMICallException):
        fmu.fmu.doStep(0.0, H)
    assert "fmi2DoStep not allowed in state error" in fmu.errors()[-1].text
    return message


def assert_back_by_a_state_of_its_own(fmu: RecordedFmu, state) -> None:
    """From state error, a state the instance saved itself makes it step again."""
    fmu.fmu.setFMUstate(state)
    fmu.fmu.doStep(0.0, H)


def test_unreadable_and_foreign_states_are_refused_with_a_message():
    with RecordedFmu(fmu_path("AuvmsPlant")) as plant, \
            RecordedFmu(fmu_path("SmcController"), instance_name="smc") as smc:
        plant.initialize()
        smc.initialize()
        plant_state, smc_state = plant.fmu.getFMUstate(), smc.fmu.getFMUstate()
        garbage = plant.fmu.deSerializeFMUstate(b"\xff not a state")
        assert "not readable" in refused_state_message(plant, garbage)
        plant.fmu.freeFMUstate(garbage)
        assert "saved by 'AuvmsPlant'" in refused_state_message(smc, plant_state)
        damaged = json.loads(plant.fmu.serializeFMUstate(plant_state))
        damaged["internal"]["state"] = damaged["internal"]["state"][:5]
        damaged_state = plant.fmu.deSerializeFMUstate(json.dumps(damaged).encode())
        assert "internal.state is not a list of 26 values" in \
            refused_state_message(plant, damaged_state)
        assert_back_by_a_state_of_its_own(plant, plant_state)
        assert_back_by_a_state_of_its_own(smc, smc_state)
        for fmu, state in ((plant, plant_state), (plant, damaged_state), (smc, smc_state)):
            fmu.fmu.freeFMUstate(state)


def test_null_state_and_short_buffer_are_errors_not_crashes():
    with RecordedFmu(fmu_path("TaskTrajectory")) as trajectory:
        trajectory.initialize()
        assert "FMUstate is NULL" in refused_state_message(trajectory, fmi2FMUstate())
        state = trajectory.fmu.getFMUstate()
        size = len(trajectory.fmu.serializeFMUstate(state))
        short = create_string_buffer(size - 1)
        with pytest.raises(FMICallException):
            trajectory.fmu.fmi2SerializeFMUstate(trajectory.fmu.component, state, short,
                                                 size - 1)
        assert "buffer is smaller" in trajectory.errors()[-1].text
        trajectory.fmu.freeFMUstate(state)
