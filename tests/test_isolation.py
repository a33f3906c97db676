"""Instances do not share state: all six FMUs and several instances of one in one process
(one interpreter, one module cache) give what each gives alone, in the C host and through
FMPy; fmi2Reset returns an instance to its initial state."""
import numpy as np
import pytest

from cosim_helpers import NON_DEFAULT_PARAMETERS, PLANT_STARTS, CoSimulation, Instance, \
    closed_loop, driven_run, merged, run_c_host, run_fmpy
from fmu_helpers import RecordedFmu
from auvmslib.interface import CONTROLLERS as REGISTRY, MODELS
from orchestration.paths import fmu_path

CONTROLLERS = tuple(c.model.name for c in REGISTRY.values())
STEPS = 300


def loops() -> list[CoSimulation]:
    """One closed loop per controller, each plant with sensor noise of its own seed."""
    return [closed_loop(model, prefix=f"{model}.", steps=STEPS,
                        plant_starts={"noise_enabled": True, "noise_pos_std": 0.002,
                                      "noise_seed": seed})
            for seed, model in enumerate(CONTROLLERS, start=1)]


def assert_columns_equal(together, alone):
    for name, values in alone.columns.items():
        np.testing.assert_array_equal(together.columns[name], values, err_msg=name)


def test_four_closed_loops_in_one_c_host_equal_each_alone(c_host, tmp_path):
    together = run_c_host(c_host, merged(*loops()), tmp_path)  # 12 instances, all six FMUs
    for loop in loops():
        assert_columns_equal(together, run_c_host(c_host, loop, tmp_path))


def test_two_plants_in_one_python_process_equal_each_alone():
    def plant(name, seed, thrust):
        return CoSimulation([Instance(name, "AuvmsPlant",
                                      {**PLANT_STARTS, "noise_seed": seed,
                                       "thrust_cmd_1": thrust})],
                            recorded=[(name, "x_m"), (name, "psi_m"), (name, "q1")], steps=STEPS)
    first, second = plant("first", 1, 6.0), plant("second", 2, -3.0)
    together = run_fmpy(merged(first, second))
    assert not np.array_equal(together.columns["first.x_m"], together.columns["second.x_m"])
    for alone in (first, second):
        assert_columns_equal(together, run_fmpy(alone))


@pytest.mark.parametrize("model", sorted(MODELS))
def test_reset_returns_an_instance_to_its_initial_state(model):
    steps = 200
    with RecordedFmu(fmu_path(model)) as fmu:
        fmu.initialize(**NON_DEFAULT_PARAMETERS[model])
        first = driven_run(fmu, 0, steps)
        fmu.fmu.reset()
        fmu.initialize(**NON_DEFAULT_PARAMETERS[model])
        assert np.array_equal(driven_run(fmu, 0, steps), first)
        fmu.fmu.reset()  # also the parameters return to their start values
        fmu.initialize()
        after_reset = driven_run(fmu, 0, steps)
    with RecordedFmu(fmu_path(model), instance_name="fresh") as fresh:
        fresh.initialize()
        assert np.array_equal(driven_run(fresh, 0, steps), after_reset)
    assert not np.array_equal(after_reset, first)
