"""The FMI behaviour of docs/fmi-behaviour.md as data: every case is a call sequence, each
call with the status it must return, fragments its log messages must hold and the values it
must give. tests/test_fmi_spec.py runs every case against every built variant of every FMU
(the pythonfmu FMUs, the native C FMUs) in two hosts: FMPy's ctypes functions
(tests/fmi_spec_runner.py) and a C program (tests/native/fmi_spec_host.c), both reading the
same script (SCRIPT FORMAT below).

A case starts from nothing: its calls include the instantiation (the prefixes I, M, C, ...
below). Arguments are literals or the symbols of this module, which the script writer
resolves per FMU: V("m_v") (a variable's value reference), INPUT / OUTPUT (the FMU's first
Real input / output), OUTPUTS (all of its outputs), GUID, RESOURCES (its resource URI),
COPY("name") (the URI of its resources copied into a folder of that name), NULL, BUF (a
value buffer), STATE(...) (serialized state bytes edited from a state of the FMU itself).
A case that names an input skips FMUs without one; `models` restricts it to some FMUs,
`variants` to some variants, `requires` to FMUs with that variable.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# fmi2Status values, and what an fmi2Instantiate "returns" in the scripts.
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
INSTANCE, NO_INSTANCE = 0, -1
CO_SIMULATION, MODEL_EXCHANGE = 1, 0
PLANT, TRAJECTORY = "AuvmsPlant", "TaskTrajectory"
CONTROLLERS = ("RsiflcController", "CflcController", "SmcController", "PidController")
PYTHONFMU, NATIVE = "pythonfmu", "native"
NAN, INF = math.nan, math.inf
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED_STATUS = 0, 1, 2, 3

# -- symbols -------------------------------------------------------------------------------


@dataclass(frozen=True)
class V:
    """The value reference of the variable `name`."""
    name: str


@dataclass(frozen=True)
class Symbol:
    name: str


INPUT, OUTPUT, OUTPUTS = Symbol("INPUT"), Symbol("OUTPUT"), Symbol("OUTPUTS")
GUID, RESOURCES, NULL, BUF = Symbol("GUID"), Symbol("RESOURCES"), Symbol("NULL"), Symbol("BUF")


@dataclass(frozen=True)
class COPY:
    """The resource URI of a copy of the FMU's resources in a folder named `folder`."""
    folder: str


@dataclass(frozen=True)
class STATE:
    """Serialized FMU-state bytes: the FMU's own state after `steps` steps of 0.01 s (from
    the prefix C), JSON-decoded, with `edit` applied (a tuple of (path, value): path a tuple
    of keys and indices into the state), encoded again; or the bytes `raw`."""
    edit: tuple = ()
    raw: bytes | None = None
    steps: int = 1


# -- calls and cases ---------------------------------------------------------------------


@dataclass(frozen=True)
class Call:
    """One FMI call (the script command `function` with `args`) and what it must give."""
    function: str
    args: tuple = ()
    status: int = OK
    fragments: tuple[str, ...] = ()  # each must be in a message logged during the call
    values: tuple | None = None  # the values it returns (Reals compared to 1e-12 rel.)
    record: str | None = None  # remember the values under this label ...
    same_as: str | None = None  # ... or compare them with the values of that label
    within: float | None = None  # returns within this many seconds (bounded work)


@dataclass(frozen=True)
class Case:
    id: str
    calls: tuple[Call, ...]
    rule: str  # the rule of docs/fmi-behaviour.md, in words
    models: tuple[str, ...] | None = None  # None: every FMU
    variants: tuple[str, ...] = (PYTHONFMU, NATIVE)
    requires: str | None = None  # a variable the FMU must have (else the case is skipped)
    source: str = ""  # issue 13 item / findings row


def call(function: str, *args, status: int = OK, fragment: str | tuple = (), **expect) -> Call:
    fragments = (fragment,) if isinstance(fragment, str) else tuple(fragment)
    return Call(function, args, status, fragments, **expect)


def error(function: str, *args, fragment: str | tuple, **expect) -> Call:
    return call(function, *args, status=ERROR, fragment=fragment, **expect)


def not_allowed(function: str, state: str, *args) -> Call:
    """`function` refused because FMI does not allow it in `state`."""
    return error(function, *args, fragment=f"fmi2{function[0].upper()}{function[1:]} not "
                                           f"allowed in state {state}")


def instantiate(name: str = "instance", fmu_type: int = CO_SIMULATION, guid=GUID,
                resources=RESOURCES, callbacks: str = "ok", status: int = INSTANCE,
                fragment=()) -> Call:
    return call("instantiate", name, fmu_type, guid, resources, callbacks, 1, status=status,
                fragment=fragment)


def setup(start: float = 0.0, stop: float | None = None, tolerance: float | None = None,
          **expect) -> Call:
    return call("setupExperiment", int(tolerance is not None), tolerance or 0.0, start,
                int(stop is not None), 0.0 if stop is None else stop, **expect)


def do_step(t: float, h: float = 0.01, **expect) -> Call:
    return call("doStep", t, h, **expect)


def set_real(references, values, **expect) -> Call:
    return call("setReal", len(references), tuple(references), tuple(values), **expect)


def get_real(references, **expect) -> Call:
    return call("getReal", len(references), tuple(references), BUF, **expect)


ENTER, EXIT = call("enterInitializationMode"), call("exitInitializationMode")
TERMINATE, RESET = call("terminate"), call("reset")
INITIALIZE = (setup(), ENTER, EXIT)  # an instantiated instance, initialized at t = 0

# Prefixes (the findings' names): I instantiated; M initialization mode; M10 the same with
# stop time 10 s; C step complete at t = 0; C1 after one step; T terminated; E in state
# error (after a refused set of an output, which every FMU has).
I = (instantiate(),)
M = I + (setup(), ENTER)
M10 = I + (setup(stop=10.0), ENTER)
C = M + (EXIT,)
C1 = C + (do_step(0.0),)
T = C + (TERMINATE,)
REFUSED_SET = error("setReal", 1, (OUTPUT,), (1.0,), fragment="is an output")
E = C + (REFUSED_SET,)
BACK_TO_WORK = (RESET, *INITIALIZE, do_step(0.0))  # fmi2Reset makes the instance usable


def case(id: str, rule: str, *calls: Call | tuple, **options) -> Case:
    flat = []
    for item in calls:
        flat.extend(item if isinstance(item, tuple) else (item,))
    return Case(id, tuple(flat), rule, **options)


# -- the cases -----------------------------------------------------------------------------
STATE_NAMES = {"I": "instantiated", "M": "initializationMode", "C": "stepComplete",
               "T": "terminated", "E": "error"}
PREFIXES = {"I": I, "M": M, "C": C, "C1": C1, "T": T, "E": E}

CASES: list[Case] = []
add = CASES.append

# The state machine: a call FMI does not allow is refused and moves the instance to error.
for prefix, state in (("I", "instantiated"), ("M", "initializationMode"), ("T", "terminated"),
                      ("E", "error")):
    add(case(f"state-dostep-{prefix}", "fmi2DoStep only in stepComplete",
             PREFIXES[prefix], not_allowed("doStep", state, 0.0, 0.01),
             not_allowed("doStep", "error", 0.0, 0.01), BACK_TO_WORK, source="8.1, 8.8"))
add(case("state-dostep-after-reset", "fmi2Reset returns to instantiated",
         C1, RESET, not_allowed("doStep", "instantiated", 0.0, 0.01), source="8.16"))
add(case("state-exit-twice", "fmi2ExitInitializationMode only in initializationMode",
         C1, get_real((OUTPUTS,), record="after one step"),
         not_allowed("exitInitializationMode", "stepComplete"),
         get_real((OUTPUTS,), same_as="after one step"), source="8.7"))
add(case("state-enter-twice", "fmi2EnterInitializationMode only in instantiated",
         C, not_allowed("enterInitializationMode", "stepComplete"), source="8.10"))
add(case("state-enter-without-setup", "fmi2SetupExperiment comes first",
         I, error("enterInitializationMode", fragment="fmi2SetupExperiment must be called "
                  "before fmi2EnterInitializationMode"), source="8.10"))
add(case("state-setup-twice", "fmi2SetupExperiment may be repeated in instantiated: the "
         "last one counts", I, setup(0.0), setup(5.0), ENTER, EXIT, do_step(5.0),
         error("doStep", 0.01, 0.01, fragment="is not the current time")))
for prefix, state in (("M", "initializationMode"), ("C", "stepComplete")):
    add(case(f"state-setup-{prefix}", "fmi2SetupExperiment only in instantiated",
             PREFIXES[prefix], not_allowed("setupExperiment", state, 0, 0.0, 3.0, 0, 0.0),
             source="8.10"))
for prefix, state in (("I", "instantiated"), ("M", "initializationMode"), ("T", "terminated"),
                      ("E", "error")):
    add(case(f"state-terminate-{prefix}", "fmi2Terminate only in stepComplete",
             PREFIXES[prefix], not_allowed("terminate", state), source="8.8"))
add(case("state-get-I", "no getter before fmi2EnterInitializationMode (values are defined "
         "from there on)", I, not_allowed("getReal", "instantiated", 1, (OUTPUT,), BUF),
         source="8.12"))
add(case("state-get-T", "getters in terminated", C1, get_real((OUTPUTS,), record="end"),
         TERMINATE, get_real((OUTPUTS,), same_as="end")))
add(case("state-get-E", "getters in error give the last consistent values",
         C1, get_real((OUTPUTS,), record="before"), REFUSED_SET,
         get_real((OUTPUTS,), same_as="before")))
for prefix, state in (("T", "terminated"), ("E", "error")):
    add(case(f"state-set-{prefix}", "no setter in terminated and error",
             PREFIXES[prefix], not_allowed("setReal", state, 1, (OUTPUT,), (1.0,))))
for prefix in ("I", "M", "C1", "T", "E"):
    add(case(f"state-reset-{prefix}", "fmi2Reset from every state: the start values, no "
             "experiment", C1, get_real((OUTPUTS,), record="fresh"), RESET,
             PREFIXES[prefix][1:], RESET, INITIALIZE, do_step(0.0),
             get_real((OUTPUTS,), same_as="fresh")))
add(case("state-setfmustate-E", "fmi2SetFMUstate brings an instance back from error",
         C1, call("getFMUstate", 0), do_step(0.01), get_real((OUTPUTS,), record="next"),
         call("setFMUstate", 0), REFUSED_SET, call("setFMUstate", 0), do_step(0.01),
         get_real((OUTPUTS,), same_as="next")))
add(case("state-setfmustate-mode", "an FMU state returns the instance to the state it was "
         "saved in", I, call("getFMUstate", 0), INITIALIZE, do_step(0.0),
         call("setFMUstate", 0), not_allowed("doStep", "instantiated", 0.0, 0.01),
         source="8.9"))
add(case("state-cancel", "no asynchronous steps", C1,
         error("cancelStep", fragment=("fmi2CancelStep not allowed",
                                       "no asynchronous step in progress")), source="8.21"))
add(case("state-null-component", "a NULL component: fmi2Error (nothing can be logged)",
         C, call("handle", "null"), call("doStep", 0.0, 0.01, status=ERROR),
         call("getReal", 1, (OUTPUT,), BUF, status=ERROR), call("handle", "live"),
         do_step(0.0), source="8.21"))
add(case("state-freed-component", "a handle the FMU did not return (or freed): fmi2Error",
         C, call("free"), call("handle", "stale"), call("doStep", 0.0, 0.01, status=ERROR),
         call("free"), source="2.4"))

# Status queries.
add(case("status-dostep", "no asynchronous step: fmi2Discard", C1,
         call("getStatus", DO_STEP_STATUS, BUF, status=DISCARD,
              fragment="no asynchronous step"), do_step(0.01), source="8.19"))
add(case("status-time", "fmi2LastSuccessfulTime", C1,
         call("getRealStatus", LAST_SUCCESSFUL_TIME, BUF, values=(0.01,)), TERMINATE,
         call("getRealStatus", LAST_SUCCESSFUL_TIME, BUF, values=(0.01,))))
add(case("status-terminated", "the FMUs never ask to terminate", C1,
         call("getBooleanStatus", TERMINATED_STATUS, BUF, values=(0,))))
add(case("status-integer", "no Integer status", C1,
         call("getIntegerStatus", DO_STEP_STATUS, BUF, status=DISCARD)))
add(case("status-null", "NULL value pointer", C1,
         error("getRealStatus", LAST_SUCCESSFUL_TIME, NULL, fragment="value is NULL"),
         source="8.17"))
add(case("status-kind", "unknown status kind", C1,
         error("getStatus", 7, BUF, fragment="unknown status kind 7")))
add(case("status-M", "status queries only in stepComplete and terminated", M,
         not_allowed("getBooleanStatus", "initializationMode", TERMINATED_STATUS, BUF)))

# Value references and types.
add(case("vr-get-unknown", "a value reference of no variable", C,
         error("getReal", 1, (9999,), BUF, fragment="value reference 9999 is not a variable "
               "of"), BACK_TO_WORK, source="8.2"))
add(case("vr-get-type", "the getter of another type", C,
         error("getReal", 1, (V("noise_seed"),), BUF, fragment="is an Integer, not a Real"),
         models=(PLANT,), source="8.2"))
for getter, kind in (("getInteger", "an Integer"), ("getBoolean", "a Boolean"),
                     ("getString", "a String")):
    add(case(f"vr-{getter}-of-real", "the getter of another type", C,
             error(getter, 1, (V("m_v"),), BUF, fragment=f"is a Real, not {kind}"),
             models=(PLANT,), source="8.2"))
add(case("vr-set-string", "no String variables", C,
         error("setString", 1, (OUTPUT,), ("x",), fragment="is a Real, not a String"),
         source="8.3"))
add(case("vr-setinteger-on-real", "the setter of another type", M,
         error("setInteger", 1, (V("m_v"),), (1,), fragment="is a Real, not an Integer"),
         models=(PLANT,), source="8.3"))
add(case("vr-setboolean-on-integer", "the setter of another type", M,
         error("setBoolean", 1, (V("noise_seed"),), (1,), fragment="is an Integer, not a "
               "Boolean"), models=(PLANT,), source="8.3"))
add(case("vr-setinteger-unknown", "a value reference of no variable", M,
         error("setInteger", 1, (9999,), (1,), fragment="value reference 9999 is not a "
               "variable of"), source="8.3"))
add(case("null-vr", "NULL arrays with nvr > 0", C,
         error("getReal", 1, NULL, BUF, fragment="vr is NULL"), source="8.17"))
add(case("null-value", "NULL arrays with nvr > 0", C,
         error("getReal", 1, (OUTPUT,), NULL, fragment="value is NULL"), source="8.17"))
add(case("null-set-value", "NULL arrays with nvr > 0", C,
         error("setReal", 1, (OUTPUT,), NULL, fragment="value is NULL"), source="8.17"))
add(case("nvr-0", "nvr = 0: nothing to do, no pointer read", C,
         call("getReal", 0, NULL, NULL), call("setReal", 0, NULL, NULL), do_step(0.0),
         source="8.21"))

# Which variable may be set when.
add(case("set-output", "outputs cannot be set", C,
         error("setReal", 1, (OUTPUT,), (1.0,), fragment="is an output"), source="8.21"))
add(case("set-input-I", "inputs from fmi2EnterInitializationMode on", I,
         error("setReal", 1, (INPUT,), (1.0,), fragment="is an input: inputs can be set from "
               "fmi2EnterInitializationMode on"), source="8.13"))
add(case("set-input-M", "inputs in initializationMode", M, set_real((INPUT,), (1.0,)), EXIT,
         get_real((INPUT,), values=(1.0,))))
add(case("set-parameter-I", "parameters in instantiated", I,
         set_real((V("m_v"),), (150.0,)), setup(), ENTER,
         get_real((V("m_v"),), values=(150.0,)), models=(PLANT,)))
add(case("set-fixed-C", "fixed parameters only before fmi2ExitInitializationMode", C,
         error("setReal", 1, (V("m_v"),), (10.0,), fragment="m_v is a fixed parameter: it can "
               "be set only before fmi2ExitInitializationMode"),
         get_real((V("m_v"),), values=(153.75,)), models=(PLANT,), source="8.5"))
add(case("set-fixed-C-integer", "fixed parameters only before fmi2ExitInitializationMode", C,
         error("setInteger", 1, (V("profile"),), (2,), fragment="profile is a fixed "
               "parameter"), models=(TRAJECTORY,), source="8.5"))
add(case("set-nonfinite-input", "Reals are finite", C,
         error("setReal", 1, (V("thrust_cmd_1"),), (NAN,), fragment="thrust_cmd_1 = nan "
               "refused"), get_real((V("thrust_cmd_1"),), values=(0.0,)), models=(PLANT,)))
add(case("set-all-or-nothing", "a set call takes all its values or none", M,
         error("setReal", 2, (V("thrust_cmd_1"), V("m_v")), (1.0, -1.0),
               fragment="m_v = -1.0 refused"),
         get_real((V("thrust_cmd_1"), V("m_v")), values=(0.0, 153.75)), models=(PLANT,)))
for value in (-1, -2147483648):
    add(case(f"int-range-{value}", "Integers within their declared min..max", M,
             error("setInteger", 1, (V("noise_seed"),), (value,),
                   fragment="must be in 0..2147483647"), models=(PLANT,), source="8.4"))
add(case("int-max", "Integers within their declared min..max", M,
         call("setInteger", 1, (V("noise_seed"),), (2147483647,)), EXIT, do_step(0.0),
         call("getInteger", 1, (V("noise_seed"),), BUF, values=(2147483647,)),
         models=(PLANT,)))
for value in (2, -1):
    add(case(f"bool-{value}", "an fmi2Boolean is 0 or 1", M,
             error("setBoolean", 1, (V("hydrodynamics"),), (value,),
                   fragment="an fmi2Boolean is 0 or 1"),
             call("getBoolean", 1, (V("hydrodynamics"),), BUF, values=(1,)),
             models=(PLANT,), source="8.14"))
add(case("bool-false", "an fmi2Boolean is 0 or 1", M,
         call("setBoolean", 1, (V("hydrodynamics"),), (0,)),
         call("getBoolean", 1, (V("hydrodynamics"),), BUF, values=(0,)), EXIT, do_step(0.0),
         models=(PLANT,)))
for value in (99, 0):
    add(case(f"profile-{value}", "Integers within their declared min..max", M,
             error("setInteger", 1, (V("profile"),), (value,), fragment="must be in 1..3"),
             models=(TRAJECTORY,), source="8.15"))
add(case("parameter-rule-at-exit", "rules between parameters at "
         "fmi2ExitInitializationMode", M, set_real((V("X_u"),), (5.0,)),
         error("exitInitializationMode", fragment="X_u = 5.0 is invalid"),
         not_allowed("doStep", "error", 0.0, 0.01), models=(PLANT,)))

# fmi2SetupExperiment.
for label, arguments, fragments in (
        ("start-nan", dict(start=NAN), ("startTime", "must be a finite number")),
        ("start-inf", dict(start=INF), ("startTime", "must be a finite number")),
        ("stop-before-start", dict(start=0.0, stop=-1.0), ("is before startTime",)),
        ("stop-nan", dict(start=0.0, stop=NAN), ("stopTime", "must be a finite number")),
        ("tolerance", dict(start=0.0, tolerance=-1.0), ("tolerance", "finite number > 0"))):
    add(case(f"setup-{label}", "fmi2SetupExperiment's values", I,
             setup(**arguments, status=ERROR, fragment=fragments), source="8.11"))

# fmi2DoStep: step size, communication point, stop time, bounded work.
for label, h in (("negative", -0.01), ("zero", 0.0), ("nan", NAN), ("inf", INF)):
    add(case(f"step-size-{label}", "the communication step is a finite number > 0", C,
             error("doStep", 0.0, h, fragment=("communication step",
                                               "must be a finite number > 0")),
             source="8.21"))
add(case("step-tiny", "any positive step", C, do_step(0.0, 1e-300), do_step(1e-300)))
for label, t in (("ahead", 5.0), ("behind", 0.0), ("nan", NAN)):
    add(case(f"step-point-{label}", "currentCommunicationPoint is the FMU's time", C1,
             error("doStep", t, 0.01, fragment=("currentCommunicationPoint",
                                                "is not the current time")),
             source="8.6"))
add(case("step-point-drift", "communication points t_k = k h of a master: within the time "
         "tolerance, no drift over 18 000 steps", C,
         call("steps", 18000, 0.0, 0.01, values=(18000,)),
         call("getRealStatus", LAST_SUCCESSFUL_TIME, BUF, values=(180.0,))))
add(case("step-stop-far", "no step beyond the declared stop time", M10, EXIT,
         error("doStep", 0.0, 1e6, fragment="beyond the declared stop time", within=1.0),
         source="2.2"))
add(case("step-stop-just", "no step beyond the declared stop time", M10, EXIT,
         call("steps", 999, 0.0, 0.01, values=(999,)), do_step(9.99),
         error("doStep", 10.0, 0.01, fragment="beyond the declared stop time"),
         source="2.3"))
for label, parameters in (("disturbance", (("dist_tau1", 1e6),)),
                          ("h_max", (("h_max", 1e-9),)),
                          ("turn", (("max_turn_per_substep", 1e-12), ("r0", 1.0))),
                          ("rate", (("r0", 1e100),))):
    add(case(f"step-work-{label}", "bounded work per step (max_substeps_per_step)", M,
             set_real([V(n) for n, _ in parameters], [v for _, v in parameters]), EXIT,
             error("doStep", 0.0, 0.01, fragment="needs more than", within=2.0),
             models=(PLANT,), requires="max_substeps_per_step", source="2.1, 2.4, 2.5, 2.7"))
add(case("step-work-raised", "bounded work per step (max_substeps_per_step)", M,
         set_real((V("h_max"),), (1e-6,)),
         call("setInteger", 1, (V("max_substeps_per_step"),), (20000,)), EXIT, do_step(0.0),
         models=(PLANT,), requires="max_substeps_per_step"))
add(case("step-diverge", "a non-finite state ends the step with an error saying when", M,
         set_real((V("dist_tau1"),), (1e307,)), EXIT,
         error("doStep", 0.0, 0.01, fragment="non-finite state"), BACK_TO_WORK,
         models=(PLANT,), requires="max_substeps_per_step", source="9.2"))
add(case("output-nonfinite", "outputs are finite", C,
         set_real((V("x_m"), V("xd")), (1e308, -1e308)),
         error("doStep", 0.0, 0.01, fragment="non-finite output"), BACK_TO_WORK,
         models=CONTROLLERS, source="8.20"))

# Values in initialization mode.
add(case("init-outputs", "outputs in initializationMode, from the current parameters", M,
         set_real((V("x0"),), (2.0,)),
         get_real((V("x"), V("x_m"), V("ee_x")), values=(2.0, 2.0, 2.9330127018922196)),
         EXIT, get_real((V("x"), V("x_m"), V("ee_x")), values=(2.0, 2.0, 2.9330127018922196)),
         models=(PLANT,), source="8.12"))
add(case("init-outputs-trajectory", "outputs in initializationMode", M,
         get_real((V("xd"), V("yd")), values=(2.5, 0.5)),
         call("setInteger", 1, (V("profile"),), (3,)),
         get_real((V("xd"), V("yd")), values=(2.6, 0.6)), models=(TRAJECTORY,),
         source="8.12"))
add(case("init-outputs-controller", "a controller's outputs are 0 before its first step",
         M, get_real((V("thrust_cmd_1"), V("fx_task")), values=(0.0, 0.0)), EXIT,
         get_real((V("thrust_cmd_1"), V("fx_task")), values=(0.0, 0.0)), models=CONTROLLERS))

# FMU state.
add(case("fmustate-garbage", "fmi2SetFMUstate judges the bytes", C1,
         call("deserialize", 0, STATE(raw=b"not a state at all")),
         error("setFMUstate", 0, fragment="state"), source="8.9"))
add(case("fmustate-null", "a NULL state", C1, error("setFMUstate", NULL, fragment="NULL")))
for label, edit, fragment in (
        ("real-string", ((("values", "x"), "abc"),), "values.x is 'abc', not a Real"),
        ("boolean-string", ((("values", "hydrodynamics"), "yes"),),
         "values.hydrodynamics is 'yes', not a Boolean"),
        ("integer-float", ((("values", "noise_seed"), 1.5),), "values.noise_seed is 1.5"),
        ("integer-range", ((("values", "noise_seed"), -5),), "must be in 0..2147483647"),
        ("real-requirement", ((("values", "m_v"), -1.0),), "values.m_v = -1.0"),
        ("internal-inf", ((("internal", "state", 3), INF),), "internal.state[3] is inf"),
        ("internal-length", ((("internal", "state"), [0.0] * 5),),
         "internal.state is not a list of 26 values"),
        ("internal-time", ((("internal", "time"), "later"),), "internal.time is 'later'"),
        ("mode", ((("mode",), "running"),), "mode 'running' is not one of"),
        ("build", ((("build",), "000000000000"),), "another build of AuvmsPlant"),
        ("model", ((("model",), "SmcController"),), "saved by 'SmcController'")):
    add(case(f"fmustate-{label}", "a state with wrongly typed values is refused at "
             "fmi2SetFMUstate", C1, get_real((V("x"),), record="x"),
             call("deserialize", 0, STATE(edit)),
             error("setFMUstate", 0, fragment=("FMU state refused", fragment)),
             get_real((V("x"),), same_as="x"), models=(PLANT,), variants=(PYTHONFMU,),
             source="8.9"))
add(case("fmustate-serialized", "a serialized state continues in a fresh instance", C1,
         do_step(0.01), get_real((OUTPUTS,), record="2 steps"), RESET, INITIALIZE,
         call("deserialize", 0, STATE(steps=2)), call("setFMUstate", 0),
         get_real((OUTPUTS,), same_as="2 steps")))

# fmi2Instantiate's arguments.
for label, arguments, fragment in (
        ("guid-wrong", dict(guid="{00000000-0000-0000-0000-000000000000}"), "GUID"),
        ("guid-null", dict(guid=NULL), "GUID"),
        ("model-exchange", dict(fmu_type=MODEL_EXCHANGE), "Co-Simulation"),
        ("resources-null", dict(resources=NULL), "resource location"),
        ("resources-missing", dict(resources="file:///nonexistent/resources"),
         "resource location"),
        ("resources-http", dict(resources="http://example.com/resources"),
         "resource location"),
        ("name-null", dict(name=NULL), "instanceName"),
        ("name-empty", dict(name=""), "instanceName"),
        ("functions-null", dict(callbacks="null"), ()),
        ("logger-null", dict(callbacks="nologger"), ())):
    add(case(f"instantiate-{label}", "fmi2Instantiate checks its arguments",
             instantiate(**arguments, status=NO_INSTANCE, fragment=fragment),
             instantiate(), INITIALIZE, do_step(0.0), source="8.18"))
for folder in ("plant ü copy", "100%", "with space", "a%41b"):
    add(case(f"instantiate-path-{folder.replace(' ', '_')}", "resource URIs are "
             "percent-decoded",
             instantiate(resources=COPY(folder)), INITIALIZE, do_step(0.0),
             source="6.10, 6.11"))
add(case("instantiate-path-a%20b", "a folder whose path holds %20 (pythonfmu 0.7.0 decodes "
         "it twice)", instantiate(resources=COPY("a%20b"), status=NO_INSTANCE,
                                 fragment="%20"), variants=(PYTHONFMU,), source="8.18"))
add(case("instantiate-path-a%20b-native", "resource URIs are percent-decoded",
         instantiate(resources=COPY("a%20b")), INITIALIZE, do_step(0.0), variants=(NATIVE,)))
add(case("instantiate-two", "instances of one FMU are independent",
         instantiate("first"), INITIALIZE, do_step(0.0), get_real((OUTPUTS,), record="one"),
         call("free"), instantiate("second"), INITIALIZE, do_step(0.0),
         get_real((OUTPUTS,), same_as="one")))

# fmi2SetDebugLogging and functions the FMUs do not provide.
add(case("debug-logging-unknown", "the declared log categories", I,
         error("setDebugLogging", 1, 1, ("nosuch",), fragment="unknown log category")))
add(case("debug-logging-null", "NULL categories with nCategories > 0", I,
         error("setDebugLogging", 1, 2, NULL, fragment="categories is NULL")))
add(case("debug-logging-ok", "the declared log categories", I,
         call("setDebugLogging", 1, 1, ("logStatusError",)), INITIALIZE, do_step(0.0)))
add(case("directional-derivative", "not provided (providesDirectionalDerivative = false)", C,
         error("getDirectionalDerivative", OUTPUT, fragment="not provided")))
add(case("input-derivatives", "not provided (canInterpolateInputs = false)", C,
         error("setRealInputDerivatives", OUTPUT, fragment="not provided")))
add(case("output-derivatives", "not provided (MaxOutputDerivativeOrder = 0)", C1,
         error("getRealOutputDerivatives", OUTPUT, fragment="not provided")))
add(case("output-derivatives-M", "fmi2GetRealOutputDerivatives from stepComplete on", M,
         not_allowed("getRealOutputDerivatives", "initializationMode", OUTPUT)))

CASE_IDS = [c.id for c in CASES]
assert len(set(CASE_IDS)) == len(CASE_IDS), "case ids must be unique"
