"""The FMI behaviour of the native FMUs (the glue fmus/common/native/fmi2/, the same for all
six): the state machine, every argument and value check with its message, the bound on the
work of a step, non-finite outputs, FMU states (round trips, and refusals of damaged,
foreign and other builds' states), instantiation arguments and resource paths, and
instances that share a process without interfering. The cases follow the project's FMI
specification (the cases of issue 13's findings, section 2.5), run through FMPy's ctypes
functions with raw statuses (tests/native_fmi.py)."""
from __future__ import annotations

import ctypes
import math
import shutil
import struct
import time
from ctypes import byref

import pytest

from auvmslib.interface import MODELS
from native_fmi import DISCARD, ERROR, OK, NativeLibrary, integers, reals, references

MODEL_NAMES = sorted(MODELS)
CONTROLLERS = ("CflcController", "PidController", "RsiflcController", "SmcController")
H = 0.01


@pytest.fixture(scope="module")
def libraries() -> dict[str, NativeLibrary]:
    return {model: NativeLibrary(model) for model in MODEL_NAMES}


@pytest.fixture(params=MODEL_NAMES)
def library(request, libraries) -> NativeLibrary:
    return libraries[request.param]


@pytest.fixture
def plant(libraries) -> NativeLibrary:
    return libraries["AuvmsPlant"]


def refused(instance, status: int, *fragments: str) -> None:
    """`status` is fmi2Error and the last message holds every fragment."""
    assert status == ERROR, (status, instance.messages)
    for fragment in fragments:
        assert fragment in instance.last_message(), instance.messages


# -- the state machine ------------------------------------------------------------------
@pytest.mark.parametrize("prefix, state", [("I", "instantiated"), ("M", "initializationMode"),
                                           ("T", "terminated")])
def test_a_step_outside_step_complete_is_refused(library, prefix, state):
    fmu = library.prefix(prefix)
    refused(fmu, fmu.do_step(0.0, H), f"fmi2DoStep not allowed in state {state}")
    refused(fmu, fmu.do_step(0.0, H), "fmi2DoStep not allowed in state error (call fmi2Reset "
                                      "or fmi2SetFMUstate first)")
    assert fmu.call("fmi2Reset") == OK  # ... and the instance is usable again
    refused(fmu, fmu.do_step(0.0, H), "not allowed in state instantiated")


def test_calls_out_of_order_are_refused_and_change_nothing(library):
    fmu = library.prefix("C1")
    output = library.first_output()
    before = fmu.get(output)
    refused(fmu, fmu.call("fmi2ExitInitializationMode"), "fmi2ExitInitializationMode not "
            "allowed in state stepComplete")
    assert fmu.get(output) == before  # getters work in error: the last consistent values
    for function, args, fragment in (
            ("fmi2EnterInitializationMode", (), "not allowed in state stepComplete"),
            ("fmi2SetupExperiment", (0, 0.0, 3.0, 0, 0.0), "not allowed in state")):
        other = library.prefix("C")
        refused(other, other.call(function, *args), fragment)
    fresh = library.prefix("I")
    refused(fresh, fresh.call("fmi2EnterInitializationMode"),
            "fmi2SetupExperiment must be called before fmi2EnterInitializationMode")
    for prefix in ("I", "M", "T", "E"):
        other = library.prefix(prefix)
        refused(other, other.call("fmi2Terminate"), "fmi2Terminate not allowed in state")
    fresh = library.prefix("I")
    refused(fresh, fresh.get_raw("fmi2GetReal", [fresh.reference(output)]),
            "fmi2GetReal not allowed in state instantiated")


def test_setup_experiment_may_be_repeated_before_initialization(library):
    fmu = library.prefix("I")
    assert fmu.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
    assert fmu.call("fmi2SetupExperiment", 0, 0.0, 5.0, 0, 0.0) == OK  # the last one counts
    assert fmu.call("fmi2EnterInitializationMode") == OK
    assert fmu.call("fmi2ExitInitializationMode") == OK
    assert fmu.do_step(5.0, H) == OK


def test_reset_from_every_state_gives_a_fresh_instance(library):
    fresh = library.prefix("C1")
    expected = fresh.get(library.first_output())
    for prefix in ("I", "M", "C1", "T", "E"):
        fmu = library.prefix(prefix)
        assert fmu.call("fmi2Reset") == OK, prefix
        assert fmu.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
        assert fmu.call("fmi2EnterInitializationMode") == OK
        assert fmu.call("fmi2ExitInitializationMode") == OK
        assert fmu.do_step(0.0, H) == OK
        assert fmu.get(library.first_output()) == expected, prefix


def test_status_queries(library):
    fmu = library.prefix("C1")
    status = ctypes.c_int()
    assert fmu.call("fmi2GetStatus", 0, byref(status)) == DISCARD  # fmi2DoStepStatus
    assert "no asynchronous step" in fmu.last_message()
    real = ctypes.c_double()
    assert fmu.call("fmi2GetRealStatus", 2, byref(real)) == OK  # fmi2LastSuccessfulTime
    assert real.value == H
    flag = ctypes.c_int(7)
    assert fmu.call("fmi2GetBooleanStatus", 3, byref(flag)) == OK and flag.value == 0
    refused(fmu, fmu.call("fmi2GetRealStatus", 2, None), "fmi2GetRealStatus: value is NULL")
    other = library.prefix("C1")
    refused(other, other.call("fmi2GetStatus", 7, byref(status)), "unknown status kind 7")
    other = library.prefix("M")
    refused(other, other.call("fmi2GetBooleanStatus", 3, byref(flag)),
            "not allowed in state initializationMode")
    other = library.prefix("C1")
    refused(other, other.call("fmi2CancelStep"), "no asynchronous step in progress")


def test_derivative_functions_are_refused_with_the_capability(library):
    fmu = library.prefix("C")
    refused(fmu, fmu.call("fmi2GetDirectionalDerivative", None, 0, None, 0, None, None),
            "providesDirectionalDerivative = false")
    fmu = library.prefix("C")
    refused(fmu, fmu.call("fmi2SetRealInputDerivatives", None, 0, None, None),
            "canInterpolateInputs = false")
    fmu = library.prefix("C")
    refused(fmu, fmu.call("fmi2GetRealOutputDerivatives", None, 0, None, None),
            "MaxOutputDerivativeOrder = 0")


# -- value references, types, pointers, which variable may be set when ------------------
def test_value_references_types_and_pointers(library):
    output = library.first_output()
    vr = library.variables[output].valueReference
    fmu = library.prefix("C")
    refused(fmu, fmu.get_raw("fmi2GetReal", [9999]),
            f"value reference 9999 is not a variable of {library.model}")
    for function, kind in (("fmi2GetInteger", "an Integer"), ("fmi2GetBoolean", "a Boolean"),
                           ("fmi2GetString", "a String")):
        fmu = library.prefix("C")
        refused(fmu, fmu.get_raw(function, [vr]), f"({output}) is a Real, not {kind}")
    fmu = library.prefix("C")
    refused(fmu, fmu.call("fmi2GetReal", None, 1, reals([0.0])),
            "fmi2GetReal: vr is NULL (nvr = 1)")
    fmu = library.prefix("C")
    refused(fmu, fmu.call("fmi2GetReal", references([vr]), 1, None),
            "fmi2GetReal: value is NULL (nvr = 1)")
    fmu = library.prefix("C")
    assert fmu.call("fmi2GetReal", None, 0, None) == OK
    assert fmu.call("fmi2SetReal", None, 0, None) == OK
    refused(fmu, fmu.call("fmi2SetReal", references([vr]), 1, reals([1.0])),
            f"{output} is an output: outputs cannot be set")
    fmu = library.prefix("C")
    refused(fmu, fmu.call("fmi2SetString", references([vr]), 1, None), "value is NULL")


def test_which_variable_may_be_set_when(plant):
    fmu = plant.prefix("I")
    refused(fmu, fmu.set(thrust_cmd_1=1.0), "thrust_cmd_1 is an input: inputs can be set "
                                            "from fmi2EnterInitializationMode on")
    fmu = plant.prefix("C")
    refused(fmu, fmu.set(m_v=10.0), "m_v is a fixed parameter: it can be set only before "
                                    "fmi2ExitInitializationMode")
    assert fmu.get("m_v") == [153.75]
    fmu = plant.prefix("C")
    refused(fmu, fmu.set(thrust_cmd_1=math.nan), "thrust_cmd_1 = nan refused: it must be a "
                                                 "finite number")
    for prefix in ("T", "E"):
        fmu = plant.prefix(prefix)
        refused(fmu, fmu.set(thrust_cmd_1=1.0), "fmi2SetReal not allowed in state")
    fmu = plant.prefix("E")
    assert fmu.get("thrust_cmd_1") == [0.0]  # the refused NaN was not taken
    fmu = plant.prefix("I")
    assert fmu.set(m_v=160.0) == OK  # parameters: before initialization too


def test_a_set_of_several_values_takes_all_or_none(plant):
    fmu = plant.prefix("M")
    status = fmu.call("fmi2SetReal", references([fmu.reference("thrust_cmd_1"),
                                                 fmu.reference("m_v")]), 2, reals([1.0, -1.0]))
    refused(fmu, status, "m_v = -1.0 refused: it must be a finite number > 0")
    assert fmu.get("thrust_cmd_1", "m_v") == [0.0, 153.75]


@pytest.mark.parametrize("name, value, fragment", [
    ("noise_seed", -1, "noise_seed = -1 refused: it must be in 0..2147483647"),
    ("noise_seed", -2**31, "it must be in 0..2147483647"),
    ("max_substeps_per_step", 0, "max_substeps_per_step = 0 refused: it must be in 1.."),
    ("hydrodynamics", 2, "hydrodynamics = 2 refused: an fmi2Boolean is 0 or 1"),
    ("noise_enabled", -1, "an fmi2Boolean is 0 or 1"),
    ("h_max", 0.0, "h_max = 0.0 refused: it must be a finite number > 0"),
    ("T_motor", -0.1, "T_motor = -0.1 refused: it must be a finite number >= 0"),
])
def test_parameter_values_are_checked_when_set(plant, name, value, fragment):
    fmu = plant.prefix("M")
    refused(fmu, fmu.set(**{name: value}), fragment)


def test_type_mismatches_in_setters(plant):
    for function, name, fragment in (
            ("fmi2SetInteger", "m_v", "(m_v) is a Real, not an Integer"),
            ("fmi2SetBoolean", "noise_seed", "(noise_seed) is an Integer, not a Boolean"),
            ("fmi2SetInteger", None, "value reference 9999 is not a variable of AuvmsPlant")):
        fmu = plant.prefix("M")
        vr = 9999 if name is None else fmu.reference(name)
        refused(fmu, fmu.call(function, references([vr]), 1, integers([1])), fragment)
    fmu = plant.prefix("C")
    refused(fmu, fmu.get_raw("fmi2GetReal", [fmu.reference("noise_seed")]),
            "(noise_seed) is an Integer, not a Real")


def test_integer_range_ends_are_taken(plant, libraries):
    fmu = plant.prefix("M", noise_seed=2**31 - 1, noise_enabled=True)
    assert fmu.call("fmi2ExitInitializationMode") == OK and fmu.do_step(0.0, H) == OK
    trajectory = libraries["TaskTrajectory"].prefix("M")
    refused(trajectory, trajectory.set(profile=99), "profile = 99 refused: it must be in 1..3")


def test_setup_experiment_values_are_checked(library):
    for args, fragment in (((0, 0.0, math.nan, 0, 0.0), "startTime nan must be a finite"),
                           ((0, 0.0, math.inf, 0, 0.0), "startTime inf must be a finite"),
                           ((0, 0.0, 0.0, 1, -1.0), "stopTime -1 is before startTime 0"),
                           ((0, 0.0, 0.0, 1, math.nan), "stopTime nan must be a finite"),
                           ((1, -1.0, 0.0, 0, 0.0), "tolerance -1 must be a finite number > 0")):
        fmu = library.prefix("I")
        refused(fmu, fmu.call("fmi2SetupExperiment", *args), fragment)


def test_debug_logging_categories_are_checked(library):
    fmu = library.prefix("I")
    categories = (ctypes.c_char_p * 1)(b"nosuch")
    refused(fmu, fmu.call("fmi2SetDebugLogging", 1, 1, categories),
            "unknown log category 'nosuch' (categories: logStatusWarning, logStatusDiscard, "
            "logStatusError, logStatusFatal, logAll)")
    fmu = library.prefix("I")
    refused(fmu, fmu.call("fmi2SetDebugLogging", 1, 2, None), "categories is NULL")
    fmu = library.prefix("I")
    categories = (ctypes.c_char_p * 2)(b"logStatusError", b"logAll")
    assert fmu.call("fmi2SetDebugLogging", 1, 2, categories) == OK


# -- stepping ---------------------------------------------------------------------------
def test_communication_step_and_point_are_checked(library):
    for h in (-0.01, 0.0, math.nan, math.inf):
        fmu = library.prefix("C")
        refused(fmu, fmu.do_step(0.0, h), "communication step", "refused: it must be a "
                                                                 "finite number > 0")
    for t in (5.0, 0.0, math.nan):
        fmu = library.prefix("C1")
        refused(fmu, fmu.do_step(t, H), "is not the current time 0.01")
    fmu = library.prefix("C")
    assert fmu.do_step(0.0, 1e-300) == OK


def test_communication_points_do_not_drift(library):
    fmu = library.prefix("C")
    step = fmu.library.functions["fmi2DoStep"]
    assert all(step(fmu.handle, k * H, H, 1) == OK for k in range(18000))


def test_a_step_beyond_the_stop_time_is_refused_at_once(library):
    fmu = library.prefix("M10")
    assert fmu.call("fmi2ExitInitializationMode") == OK
    started = time.perf_counter()
    refused(fmu, fmu.do_step(0.0, 1e6), "the step to t = 1e+06 s goes beyond the declared "
                                        "stop time 10 s")
    assert time.perf_counter() - started < 1.0
    fmu = library.prefix("M10")
    assert fmu.call("fmi2ExitInitializationMode") == OK
    assert all(fmu.do_step(k * H, H) == OK for k in range(1000))  # up to t = 10 s
    refused(fmu, fmu.do_step(10.0, H), "beyond the declared stop time 10 s")


@pytest.mark.parametrize("parameters", [
    dict(dist_tau1=1e6), dict(h_max=1e-9), dict(max_turn_per_substep=1e-12, r0=1.0),
    dict(r0=1e100)], ids=["dist_tau1", "h_max", "max_turn", "r0"])
def test_the_work_of_a_step_is_bounded(plant, parameters):
    fmu = plant.prefix("M", **parameters)
    assert fmu.call("fmi2ExitInitializationMode") == OK
    started = time.perf_counter()
    status = OK
    for k in range(3):
        status = fmu.do_step(k * H, H)
        if status != OK:
            break
    assert time.perf_counter() - started < 2.0
    refused(fmu, status, "needs more than 10000 RK4 sub-steps (max_substeps_per_step)")


def test_non_finite_initial_outputs_are_an_error_at_initialization(plant):
    fmu = plant.prefix("M", r0=1e300)  # a finite state whose kinetic energy overflows
    refused(fmu, fmu.call("fmi2ExitInitializationMode"), "non-finite output kinetic_energy "
            "= inf at t = 0 s")


def test_a_raised_bound_takes_the_step(plant):
    fmu = plant.prefix("M", h_max=1e-6, max_substeps_per_step=20000)
    assert fmu.call("fmi2ExitInitializationMode") == OK
    assert fmu.do_step(0.0, H) == OK


def test_a_diverging_step_is_an_error_and_the_state_stays(plant):
    fmu = plant.prefix("M", dist_tau1=1e307)
    assert fmu.call("fmi2ExitInitializationMode") == OK
    saved = fmu.get_state()
    before = fmu.get("q1", "dq1")
    refused(fmu, fmu.do_step(0.0, H), "non-finite state at t = 0.005 s in the step from "
                                      "t = 0 s to t = 0.01 s")
    assert fmu.get("q1", "dq1") == before
    assert fmu.call("fmi2SetFMUstate", saved) == OK  # back to the saved state: usable
    assert fmu.set(thrust_cmd_1=1.0) == OK


@pytest.mark.parametrize("model", CONTROLLERS)
def test_non_finite_outputs_are_an_error(libraries, model):
    fmu = libraries[model].prefix("C")
    assert fmu.set(x_m=1e308, xd=-1e308) == OK
    refused(fmu, fmu.do_step(0.0, H), "non-finite output", "at t = 0.01 s (largest inputs: "
            "xd = -1e+308, x_m = 1e+308, ")
    assert fmu.get("thrust_cmd_1") == [0.0]  # nothing published


def test_outputs_in_initialization_mode_follow_the_parameters(libraries):
    plant = libraries["AuvmsPlant"].prefix("M", x0=2.0)
    assert plant.get("x", "x_m", "ee_x") == [2.0, 2.0, 2.9330127018922196]
    assert plant.set(x0=3.0) == OK
    assert plant.get("x") == [3.0]
    trajectory = libraries["TaskTrajectory"].prefix("M")
    assert trajectory.get("xd", "yd") == [2.5, 0.5]


# -- FMU states ---------------------------------------------------------------------------
def run(fmu, first: int, steps: int) -> list[float]:
    """Steps k = first .. first + steps - 1 with an input wave; every output afterwards."""
    library = fmu.library
    inputs = [n for n, v in library.variables.items() if v.causality == "input"]
    outputs = [n for n, v in library.variables.items() if v.causality == "output"]
    for k in range(first, first + steps):
        values = {name: 0.3 * math.sin(0.05 * k + i) + (2.0 if name in ("xd", "x_m") else 0)
                  for i, name in enumerate(inputs)}
        if values:
            assert fmu.set(**values) == OK
        assert fmu.do_step(k * H, H) == OK, fmu.messages
    return fmu.get(*outputs)


def test_a_saved_state_continues_bit_for_bit_here_and_in_a_fresh_instance(library):
    noise = dict(noise_enabled=True, noise_pos_std=0.01, noise_seed=7) \
        if library.model == "AuvmsPlant" else {}
    fmu = library.prefix("M", **noise)
    assert fmu.call("fmi2ExitInitializationMode") == OK
    run(fmu, 0, 50)
    state = fmu.get_state()
    expected = run(fmu, 50, 50)
    assert fmu.call("fmi2SetFMUstate", state) == OK
    assert run(fmu, 50, 50) == expected  # rolled back and repeated
    data = fmu.serialize(state)
    fresh = library.prefix("I")  # other parameters (defaults), other mode: the state decides
    copy = fresh.deserialize(data)
    assert fresh.call("fmi2SetFMUstate", copy) == OK, fresh.messages
    assert run(fresh, 50, 50) == expected
    for handle in (state, copy):
        fmu.free_state(handle)


def test_a_state_saved_before_initialization_returns_there(plant):
    fmu = plant.prefix("I")
    state = fmu.get_state()
    assert fmu.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
    assert fmu.call("fmi2EnterInitializationMode") == OK
    assert fmu.call("fmi2ExitInitializationMode") == OK
    assert fmu.do_step(0.0, H) == OK
    assert fmu.call("fmi2SetFMUstate", state) == OK
    refused(fmu, fmu.do_step(0.0, H), "not allowed in state instantiated")


def test_a_state_set_from_error_leaves_error(plant):
    reference = plant.prefix("C1")
    expected = run(reference, 1, 1)
    fmu = plant.prefix("C1")
    state = fmu.get_state()
    assert fmu.set(thrust_cmd_1=math.nan) == ERROR
    assert fmu.call("fmi2SetFMUstate", state) == OK
    assert run(fmu, 1, 1) == expected


def _checksummed(data: bytearray) -> bytes:
    """The state bytes with their FNV-1a 64 checksum recomputed (fmu_state.c)."""
    value = 0xcbf29ce484222325
    for byte in data[:-8]:
        value = ((value ^ byte) * 0x100000001b3) % 2**64
    data[-8:] = struct.pack("<Q", value)
    return bytes(data)


def _edited(data: bytes, offset: int, fmt: str, value) -> bytes:
    edited = bytearray(data)
    struct.pack_into(fmt, edited, offset, value)
    return _checksummed(edited)


def test_damaged_foreign_and_other_builds_states_are_refused(plant, libraries):
    fmu = plant.prefix("C1")
    data = fmu.serialize(fmu.get_state())
    x_offset = 176 + 8 * fmu.reference("x")
    n_variables = len(plant.variables)
    cases = [
        (data[:100], "no FMU state of an AUVMS native FMU"),
        (data[:-1] + bytes([data[-1] ^ 1]), "its checksum does not match its bytes"),
        (_edited(data, x_offset, "<d", math.nan), "values.x is nan, not a finite number"),
        (_edited(data, 176 + 8 * fmu.reference("m_v"), "<d", -1.0),
         "values.m_v is -1.0, not a finite number > 0"),
        (_edited(data, 176 + 8 * fmu.reference("noise_seed"), "<d", 1.5),
         "values.noise_seed is 1.5, not a whole number"),
        (_edited(data, 176 + 8 * fmu.reference("hydrodynamics"), "<d", 2.0),
         "values.hydrodynamics is 2, not 0 or 1"),
        (_edited(data, 176 + 8 * (n_variables + 3), "<d", math.inf),
         "internal state state[2] is inf"),
        (_edited(data, 136, "<I", 7), "mode 7"),
        (_edited(data, 16, "<I", 2), "format version 2, this FMU reads version 1"),
        (_edited(data, 88, "<38s", b"{00000000-0000-0000-0000-000000000000}"),
         "saved by another build of AuvmsPlant"),
        (libraries["TaskTrajectory"].prefix("C").serialize(
            libraries["TaskTrajectory"].prefix("C").get_state()),
         "it was saved by 'TaskTrajectory', this is 'AuvmsPlant'"),
    ]
    for bytes_, fragment in cases:
        target = plant.prefix("C1")
        before = target.get("x", "m_v")
        state = target.deserialize(bytes_)
        refused(target, target.call("fmi2SetFMUstate", state), "FMU state refused", fragment)
        assert target.get("x", "m_v") == before  # nothing taken
        assert target.call("fmi2SetFMUstate", target.deserialize(data)) == OK  # usable


def test_fmu_state_arguments_are_checked(plant):
    fmu = plant.prefix("C")
    refused(fmu, fmu.call("fmi2GetFMUstate", None), "fmi2GetFMUstate: FMUstate is NULL")
    fmu = plant.prefix("C")
    refused(fmu, fmu.call("fmi2SetFMUstate", None), "fmi2SetFMUstate: FMUstate is NULL")
    fmu = plant.prefix("C")
    state = fmu.get_state()
    size = fmu.serialize(state)
    small = (ctypes.c_char * 10)()
    refused(fmu, fmu.call("fmi2SerializeFMUstate", state, small, 10),
            f"the buffer of 10 bytes is smaller than the state's {len(size)}")
    fmu = plant.prefix("C")
    null = ctypes.c_void_p()
    assert fmu.call("fmi2FreeFMUstate", byref(null)) == OK  # freeing NULL: nothing to do
    again = fmu.get_state()
    assert fmu.call("fmi2GetFMUstate", byref(again)) == OK  # reused
    fmu.free_state(again)


# -- instantiation ----------------------------------------------------------------------
def test_instantiation_arguments_are_checked(library, tmp_path):
    missing = (tmp_path / "missing" / "resources").as_uri().encode()
    for kwargs, fragment in (
            (dict(guid=b"{00000000-0000-0000-0000-000000000000}"),
             f"GUID {{00000000-0000-0000-0000-000000000000}} is not this FMU's "
             f"({library.guid})"),
            (dict(kind=0), "only Co-Simulation is implemented"),
            (dict(resources=missing), "is not a folder of this FMU (there is no such folder)"),
            (dict(resources=b"http://example.org/resources"), "only file: URIs"),
            (dict(resources=library.resources_uri() + b"/../binaries"),
             "it holds no build.txt of this build"),
            (dict(name=""), "instanceName is missing")):
        name = kwargs.pop("name", f"{library.model}-refused")
        assert library.instantiate(name=name, **kwargs) is None, kwargs
        assert fragment in library.messages[name][-1][1], (fragment, library.messages[name])
    for kwargs in (dict(guid=None), dict(resources=None)):
        functions = library.functions["fmi2Instantiate"]
        name = f"{library.model}-null"
        guid = None if "guid" in kwargs else library.guid.encode()
        resources = None if "resources" in kwargs else library.resources_uri()
        assert not functions(name.encode(), 1, guid, resources, byref(library.callbacks), 0, 0)
        assert library.messages[name][-1][0] == ERROR
    assert not library.functions["fmi2Instantiate"](None, 1, library.guid.encode(),
                                                     library.resources_uri(),
                                                     byref(library.callbacks), 0, 0)
    assert not library.functions["fmi2Instantiate"](b"x", 1, library.guid.encode(),
                                                     library.resources_uri(), None, 0, 0)
    assert library.functions["fmi2DoStep"](None, 0.0, H, 1) == ERROR  # NULL instance


def test_the_resources_folder_must_be_this_builds(plant, tmp_path):
    """A host may pass a copy of the resources folder (any path); one of another build (its
    build.txt names another GUID) is refused."""
    copy = tmp_path / "elsewhere" / "res"
    shutil.copytree(plant.directory / "resources", copy)
    fmu = plant.instantiate(resources=copy.as_uri().encode())
    assert fmu is not None and fmu.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
    note = copy / "build.txt"
    note.write_text(note.read_text().replace(plant.guid, "{00000000-0000-0000-0000-0000}"))
    assert plant.instantiate(name="other-build", resources=copy.as_uri().encode()) is None
    assert "it holds no build.txt of this build" in plant.messages["other-build"][-1][1]


@pytest.mark.parametrize("folder", ["plant ü copy", "100%", "a%20b", "with space"])
def test_instances_from_folders_with_any_name(plant, tmp_path, folder):
    copy = tmp_path / folder
    shutil.copytree(plant.directory, copy)
    library = NativeLibrary("AuvmsPlant", copy)
    fmu = library.prefix("C")
    assert fmu.do_step(0.0, H) == OK


# -- instances side by side -------------------------------------------------------------
def test_instances_of_every_fmu_in_one_process_give_what_each_gives_alone(libraries):
    """Two instances of each FMU, with different parameters, stepped interleaved, each
    equal to a lone instance: every value lives in its instance."""
    variants = {"AuvmsPlant": ({}, {"m_v": 170.0, "noise_enabled": True}),
                "TaskTrajectory": ({}, {"profile": 2}), "RsiflcController": ({}, {"Gamma": 3.0}),
                "CflcController": ({}, {"Kc": 6.0}), "SmcController": ({}, {"Ks1": 2.5}),
                "PidController": ({}, {"KI": 4.0})}
    alone = {}
    for model, (first, second) in variants.items():
        for index, parameters in enumerate((first, second)):
            fmu = libraries[model].prefix("M", **parameters)
            assert fmu.call("fmi2ExitInitializationMode") == OK
            alone[model, index] = run(fmu, 0, 100)
    together = {}
    for model, (first, second) in variants.items():
        for index, parameters in enumerate((first, second)):
            fmu = libraries[model].prefix("M", **parameters)
            assert fmu.call("fmi2ExitInitializationMode") == OK
            together[model, index] = fmu
    results = {}
    for k in range(0, 100, 10):  # interleaved, ten steps at a time
        for key, fmu in together.items():
            results[key] = run(fmu, k, 10)
    assert results == alone
