"""FMI glue shared by every FMU of the project (pythonfmu adapter base class).

docs/fmi-behaviour.md is the specification this implements together with the FMU's native
front binary (fmus/common/native/auvms_fmi2_shim.c). The work is split by what each side
sees:

- The shim sees every call with its raw arguments before pythonfmu's C++ touches them: it
  holds the FMI state machine (which function is allowed in which state, the error and fatal
  states), refuses NULL pointers and bad fmi2Instantiate arguments, checks that a Boolean is
  0 or 1, and answers the functions the FMUs do not implement.
- This class knows the variables: it declares them (auvmslib.interface.fmu_variables) with
  units, ranges and descriptions, applies the rules of which variable may be set in which
  state and every value check, keeps the FMU's time and the experiment (communication
  points, stop time), computes outputs in initialization mode, and saves, checks and
  restores the complete FMU state.

An adapter (fmus/*/<Model>.py) implements hooks, never the FMI entry points themselves:
make_model() (the model object from the parameters), initial_outputs(), step(t, h) (returns
the outputs after the step), optionally checkpoint()/rollback() (a cheap undo of step) and
internal_state()/restore_internal_state().

How a refusal becomes fmi2Error: pythonfmu reports any Python exception as fmi2Fatal and
releases the slave object. So every entry point catches every exception, undoes what the
call did, logs one message with status error behind REFUSAL_MARKER (or INTERRUPT_MARKER for a
KeyboardInterrupt) and returns normally; the shim strips the marker and returns fmi2Error.
"""
from __future__ import annotations

import json
import math
import operator
import re
import sys
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real

from auvmslib.interface import DEFAULT_EXPERIMENT, MODELS, VariableSpec, fmu_variables
from auvmslib.parameters import FINITE, INT32_RANGE, NONNEGATIVE, POSITIVE, \
    REQUIREMENT_TEXT, ParameterError
from auvmslib.signals import UNIT_DEFINITIONS

# Prefixes of the messages the shim reads (the same strings in auvms_fmi2_shim.c): a refused
# call, a call a KeyboardInterrupt ended, and the state an instance is in after
# fmi2SetFMUstate (the shim cannot know it otherwise).
REFUSAL_MARKER = "[auvms-refused] "
INTERRUPT_MARKER = "[auvms-interrupted] "
MODE_MARKER = "[auvms-mode] "

# The FMI states this side tracks (docs/fmi-behaviour.md); error and fatal live in the shim,
# which lets through only the calls FMI allows in them.
INSTANTIATED = "instantiated"
INITIALIZATION_MODE = "initializationMode"
STEP_COMPLETE = "stepComplete"
TERMINATED = "terminated"
MODES = (INSTANTIATED, INITIALIZATION_MODE, STEP_COMPLETE, TERMINATED)
STEPPED_MODES = (STEP_COMPLETE, TERMINATED)  # the model exists

# A communication point or the stop time matches the FMU's time within this relative
# tolerance (of max(1, |t|)): a master's t_k = k h differs from a sum of steps by rounding.
TIME_TOLERANCE = 1e-9

# Tag of a saved FMU state: a state of another format, model or build is refused, not
# misread.
STATE_FORMAT = "auvms-fmu-state-2"

# The pythonfmu methods that are FMI entry points: this class implements them all; an
# adapter implements the hooks instead.
ENTRY_POINTS = frozenset({
    "setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
    "terminate", "get_real", "get_integer", "get_boolean", "get_string", "set_real",
    "set_integer", "set_boolean", "set_string", "_get_fmu_state", "_set_fmu_state",
    "_fmu_state_to_bytes", "_fmu_state_from_bytes"})

# Models an FMU's bundle was built for carry the build digest in their package name
# (orchestration/build.py names this package auvmsfmi_b<digest> inside an FMU).
_BUILT_PACKAGE = re.compile(r"auvmsfmi_b([0-9a-f]{12})")


def build_digest(package: str) -> str | None:
    """The build digest in the name of this package inside an FMU, None outside one."""
    match = _BUILT_PACKAGE.fullmatch(package)
    return match.group(1) if match else None


BUILD_DIGEST = build_digest(__name__.partition(".")[0])


class InvalidValue(ValueError):
    """A call the FMU refuses; the message names the rule."""


class Variable:
    """What the entry points need of one variable."""

    __slots__ = ("name", "type", "causality", "requirement", "limits")

    def __init__(self, spec: VariableSpec):
        self.name, self.type, self.causality = spec.name, spec.type, spec.causality
        self.requirement = spec.requirement
        self.limits = (spec.minimum if spec.minimum is not None else INT32_RANGE[0],
                       spec.maximum if spec.maximum is not None else INT32_RANGE[1])

    def problem(self, value) -> str:
        """Why `value` (of this variable's Python type) cannot be this variable's ('' if it
        can)."""
        if self.type == "Real":
            requirement = self.requirement
            if math.isfinite(value) and (requirement == FINITE
                                         or (requirement == POSITIVE and value > 0)
                                         or (requirement == NONNEGATIVE and value >= 0)):
                return ""
            return f"it must be {REQUIREMENT_TEXT[requirement]}"
        if self.type == "Integer":
            low, high = self.limits
            return "" if low <= value <= high else f"it must be in {low}..{high}"
        return ""

    def state_problem(self, value) -> str:
        """Why `value` read from a saved state is not a value of this variable ('' if it
        is); JSON's types: a Real is an int or float, an Integer an int, a Boolean a bool."""
        kinds = {"Real": (int, float), "Integer": (int,), "Boolean": (bool,)}[self.type]
        if isinstance(value, bool) != (self.type == "Boolean") or not isinstance(value, kinds):
            return f"values.{self.name} is {value!r}, not {_a(self.type)}"
        problem = "" if self.type == "Boolean" else self.problem(value)
        return f"values.{self.name} = {value!r}: {problem}" if problem else ""


def _a(kind: str) -> str:
    return f"an {kind}" if kind[0] in "AEIOU" else f"a {kind}"


class AuvmsSlave(Fmi2Slave):
    """Base of the project's FMUs: declares the variables and implements the FMI entry
    points (docs/fmi-behaviour.md) on the hooks of an adapter.

    A model of auvmslib.interface.MODELS (the adapter's class name is its model name) takes
    its description, default experiment and variables from there; another one declare()s
    its variables itself."""

    author = "AUVMS co-simulation project"
    license = "MIT"
    version = "0.1.0"

    # Read on the hot path as plain attributes: the FMI state (one of MODES), and whether the
    # outputs must be computed before a get (in initialization mode, after a set).
    mode = INSTANTIATED
    _outputs_stale = False

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        overridden = sorted(ENTRY_POINTS & set(vars(cls)))
        if overridden:
            raise TypeError(f"{cls.__name__} overrides the FMI entry points {overridden} of "
                            "AuvmsSlave: implement its hooks (make_model, initial_outputs, "
                            "step, ...) instead")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # Inside an FMU, pythonfmu put its resources folder first on sys.path to import the
        # adapter, once per instance; once imported, nothing is loaded from there again.
        if BUILD_DIGEST is not None and sys.path and sys.path[0] == self.resources:
            del sys.path[0]
        self.values: dict[str, float | int | bool] = {}
        self.start_values: dict[str, float | int | bool] = {}
        self.units: dict[str, str] = {}
        self.parameter_names: list[str] = []
        self.variables: dict[int, Variable] = {}  # by value reference
        self.limits: dict[str, tuple[int, int]] = {}  # declared Integer ranges, by name
        self.output_names: tuple[str, ...] = ()
        self.model = None
        self.time = self.start_time = 0.0
        self.stop_time: float | None = None
        self._experiment_set = False
        self._time_tolerance = TIME_TOLERANCE
        self._stop_limit = math.inf
        # Per list of value references a host exchanges (the same lists every step): the
        # reader of the Reals, the names of the inputs (None: not all are Real inputs).
        self._real_readers: dict[tuple, object] = {}
        self._input_lists: dict[tuple, tuple | None] = {}
        if self.modelName in MODELS:
            self.description = MODELS[self.modelName].description
            self.default_experiment = DefaultExperiment(
                start_time=DEFAULT_EXPERIMENT.start, stop_time=DEFAULT_EXPERIMENT.stop,
                step_size=DEFAULT_EXPERIMENT.step)
            for spec in fmu_variables(self.modelName):  # value reference = index
                self.declare(spec)

    # -- declaring variables ---------------------------------------------------------------
    def declare(self, spec: VariableSpec) -> None:
        """Register one Real, Integer or Boolean variable, its value stored in self.values."""
        kind = {"Real": Real, "Integer": Integer, "Boolean": Boolean}[spec.type]
        name, causality = spec.name, Fmi2Causality[spec.causality]
        self.values[name] = self.start_values[name] = spec.start
        if spec.unit:
            self.units[name] = spec.unit
        if causality == Fmi2Causality.parameter:
            self.parameter_names.append(name)
        if causality == Fmi2Causality.output:
            self.output_names += (name,)
        if spec.type == "Integer" and (spec.minimum is not None or spec.maximum is not None):
            self.limits[name] = (spec.minimum, spec.maximum)
        variable = kind(name, causality=causality,
                        variability=Fmi2Variability[spec.variability],
                        description=spec.description or None, start=spec.declared_start,
                        getter=lambda name=name: self.values[name], setter=lambda value: None)
        self.register_variable(variable)
        self.variables[variable.value_reference] = Variable(spec)

    def parameter_values(self) -> dict[str, float | int | bool]:
        """The current value of every parameter, by name."""
        return {name: self.values[name] for name in self.parameter_names}

    def from_parameters(self, factory, *args):
        """factory(*args, self.parameter_values()): a model object (auvmslib.factories);
        a value the model refuses fails the current FMI call."""
        try:
            return factory(*args, self.parameter_values())
        except ParameterError as error:
            self.fail(str(error))

    def fail(self, message: str):
        """Refuse the current FMI call: raise InvalidValue, which the FMU reports as
        fmi2Error with `message` logged (status error, category logStatusError)."""
        raise InvalidValue(message)

    # -- the adapter's hooks ---------------------------------------------------------------
    def make_model(self):
        """The model object from the current parameters (see from_parameters), or None."""
        return None

    def initial_outputs(self) -> tuple | None:
        """The outputs at the start time, in declaration order, from self.model; None: the
        outputs keep their start values."""
        return None

    def step(self, current_time: float, step_size: float) -> tuple:
        """Advance self.model from current_time by step_size with the inputs in self.values;
        return the outputs at the end, in declaration order."""
        raise NotImplementedError

    def checkpoint(self):
        """A cheap token from which rollback() undoes what step() changed (None: step
        changes nothing that rollback must undo)."""
        return None

    def rollback(self, token) -> None:
        """Undo step() back to checkpoint()'s token."""

    def internal_state(self):
        """The state of self.model beyond the variables (integrators, filters, ...) as plain
        JSON-able values (copies); called only while the model exists."""
        return None

    def restore_internal_state(self, state) -> None:
        """Make self.model from the parameters in self.values and return it to an
        internal_state(); raise ValueError (or KeyError, TypeError) if it does not fit."""
        self.model = self.make_model()

    # -- refusals --------------------------------------------------------------------------
    def _failed(self, function: str, error: BaseException, result=None):
        """End the entry point `function` after `error`: one message for the shim."""
        marker = REFUSAL_MARKER
        if isinstance(error, (InvalidValue, ParameterError)):
            message = str(error)
        elif isinstance(error, KeyboardInterrupt):
            marker, message = INTERRUPT_MARKER, (f"interrupted (KeyboardInterrupt): {function} "
                                                 "was not carried out")
        elif isinstance(error, (ValueError, RuntimeError)):  # model errors say what happened
            message = f"{function}: {error}"
        else:
            message = (f"internal error in {function}: {type(error).__name__}: {error} "
                       "(please report it)")
        self.log(marker + " ".join(message.split()), Fmi2Status.error)
        return result

    def _variable(self, vr, kind: str) -> Variable:
        variable = self.variables.get(vr)
        if variable is None:  # pythonfmu passes an fmi2ValueReference as a C int
            self.fail(f"value reference {vr % 2**32} is not a variable of {self.modelName}")
        if variable.type != kind:
            self.fail(f"value reference {vr} ({variable.name}) is {_a(variable.type)}, not "
                      f"{_a(kind)}")
        return variable

    # -- the experiment and the state machine ----------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        try:
            if not math.isfinite(start_time):
                self.fail(f"fmi2SetupExperiment: startTime {start_time!r} must be a finite "
                          "number")
            if stop_time is not None:
                if not math.isfinite(stop_time):
                    self.fail(f"fmi2SetupExperiment: stopTime {stop_time!r} must be a finite "
                              "number")
                if stop_time < start_time:
                    self.fail(f"fmi2SetupExperiment: stopTime {stop_time!r} is before "
                              f"startTime {start_time!r}")
            if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0):
                self.fail(f"fmi2SetupExperiment: tolerance {tolerance!r} must be a finite "
                          "number > 0")
            self._set_time(start_time, start_time, stop_time)
            self._experiment_set = True
        except BaseException as error:
            self._failed("fmi2SetupExperiment", error)

    def _set_time(self, time: float, start_time: float, stop_time: float | None) -> None:
        self.time, self.start_time, self.stop_time = time, start_time, stop_time
        self._time_tolerance = TIME_TOLERANCE * max(1.0, abs(time))
        self._stop_limit = math.inf if stop_time is None else \
            stop_time + TIME_TOLERANCE * max(1.0, abs(stop_time))

    def enter_initialization_mode(self):
        try:
            if not self._experiment_set:
                self.fail("fmi2SetupExperiment must be called before "
                          "fmi2EnterInitializationMode")
            self.mode, self._outputs_stale = INITIALIZATION_MODE, True
        except BaseException as error:
            self._failed("fmi2EnterInitializationMode", error)

    def exit_initialization_mode(self):
        try:
            model = self.make_model()
            saved, self.model = self.model, model
            try:
                outputs = self.initial_outputs()
                if outputs is not None:
                    self._check_outputs(outputs)
            except BaseException:
                self.model = saved
                raise
            if outputs is not None:
                self.values.update(zip(self.output_names, outputs))
            self.mode, self._outputs_stale = STEP_COMPLETE, False
        except BaseException as error:
            self._failed("fmi2ExitInitializationMode", error)

    def _refresh_outputs(self) -> None:
        """In initialization mode: the outputs as exitInitializationMode will give them,
        from the current parameters and inputs."""
        model = self.make_model()
        saved, self.model = self.model, model
        try:
            outputs = self.initial_outputs()
        finally:
            self.model = saved
        if outputs is not None:
            self._check_outputs(outputs)
            self.values.update(zip(self.output_names, outputs))
        self._outputs_stale = False

    def terminate(self):
        try:
            self.mode = TERMINATED
        except BaseException as error:
            self._failed("fmi2Terminate", error)

    def do_step(self, current_time, step_size):
        try:
            if not 0.0 < step_size < math.inf:
                self.fail(f"communication step {step_size!r} refused: it must be a finite "
                          "number > 0")
            if not abs(current_time - self.time) <= self._time_tolerance:
                self.fail(f"fmi2DoStep: currentCommunicationPoint {current_time!r} is not the "
                          f"current time {self.time!r} of the FMU (the end of its last step)")
            end = current_time + step_size
            if end > self._stop_limit:
                self.fail(f"fmi2DoStep: the step to t = {end:.17g} s goes beyond the declared "
                          f"stop time {self.stop_time:.17g} s (fmi2SetupExperiment)")
            token = self.checkpoint()
            try:
                outputs = self.step(current_time, step_size)
                if not all(map(math.isfinite, outputs)):
                    self._check_outputs(outputs, end)
            except BaseException:
                self.rollback(token)
                raise
            self.values.update(zip(self.output_names, outputs))
            self.time, self._time_tolerance = end, TIME_TOLERANCE * max(1.0, abs(end))
            return True
        except BaseException as error:
            return self._failed("fmi2DoStep", error, True)

    def _check_outputs(self, outputs, t: float | None = None) -> None:
        """Refuse outputs that are not all finite, naming the first and the largest inputs."""
        for name, value in zip(self.output_names, outputs):
            if not math.isfinite(value):
                inputs = sorted(((abs(value), name) for name, value in self.values.items()
                                 if self._is_input(name)), reverse=True)[:3]
                shown = ", ".join(f"{n} = {self.values[n]:g}" for _, n in inputs)
                when = f"t = {self.time if t is None else t:.17g} s"
                self.fail(f"non-finite output {name} = {value} at {when}"
                          + (f" (largest inputs: {shown})" if shown else ""))

    def _is_input(self, name: str) -> bool:
        return any(v.name == name and v.causality == "input" for v in self.variables.values())

    # -- exchanging values (the hot path: a host exchanges the same lists every step) -----
    EXCHANGE_LISTS = 64  # lists of value references kept per instance

    def get_real(self, vrs):
        try:
            if self._outputs_stale:
                self._refresh_outputs()
            key = tuple(vrs)
            reader = self._real_readers.get(key)
            if reader is None:
                reader = self._keep(self._real_readers, key, self._real_reader(key))
            return reader(self.values)
        except BaseException as error:
            return self._failed("fmi2GetReal", error, [0.0] * len(vrs))

    def _real_reader(self, vrs: tuple):
        """A function from self.values to the list of the Reals `vrs` (a list: pythonfmu
        reads the result with PyList_GetItem)."""
        names = [self._variable(vr, "Real").name for vr in vrs]
        if len(names) == 1:
            name, = names
            return lambda values: [values[name]]
        pick = operator.itemgetter(*names) if names else (lambda values: ())
        return lambda values: list(pick(values))

    def _keep(self, kept: dict, key: tuple, value):
        if len(kept) < self.EXCHANGE_LISTS:
            kept[key] = value
        return value

    def set_real(self, vrs, values):
        try:
            if self.mode is STEP_COMPLETE:
                key = tuple(vrs)
                names = self._input_lists.get(key, False)
                if names is False:
                    names = self._keep(self._input_lists, key, self._input_names(key))
                if names is not None and all(map(math.isfinite, values)):
                    self.values.update(zip(names, values))
                    return
            self._set(vrs, values, "Real")
        except BaseException as error:
            self._failed("fmi2SetReal", error)

    def _input_names(self, vrs: tuple) -> tuple | None:
        """The names of `vrs` if all are Real inputs, else None."""
        variables = [self.variables.get(vr) for vr in vrs]
        if all(v is not None and v.type == "Real" and v.causality == "input"
               for v in variables):
            return tuple(v.name for v in variables)
        return None

    def _set(self, vrs, values, kind: str) -> None:
        """Set the variables `vrs` of type `kind` to `values`: all, or (refused) none."""
        accepted = []
        for vr, value in zip(vrs, values):
            variable = self._variable(vr, kind)
            name = variable.name
            if variable.causality == "output":
                self.fail(f"{name} is an output: outputs cannot be set")
            if variable.causality == "input" and self.mode == INSTANTIATED:
                self.fail(f"{name} is an input: inputs can be set from "
                          "fmi2EnterInitializationMode on")
            if variable.causality == "parameter" and self.mode in STEPPED_MODES:
                self.fail(f"{name} is a fixed parameter: it can be set only before "
                          "fmi2ExitInitializationMode")
            problem = variable.problem(value)
            if problem:
                self.fail(f"{name} = {value!r} refused: {problem}")
            accepted.append((name, value))
        self.values.update(accepted)
        if self.mode == INITIALIZATION_MODE:
            self._outputs_stale = True

    def set_integer(self, vrs, values):
        try:
            self._set(vrs, values, "Integer")
        except BaseException as error:
            self._failed("fmi2SetInteger", error)

    def set_boolean(self, vrs, values):
        try:
            self._set(vrs, [bool(value) for value in values], "Boolean")
        except BaseException as error:
            self._failed("fmi2SetBoolean", error)

    def set_string(self, vrs, values):
        try:
            self._set(vrs, values, "String")
        except BaseException as error:
            self._failed("fmi2SetString", error)

    def _get(self, vrs, kind: str) -> list:
        return [self.values[self._variable(vr, kind).name] for vr in vrs]

    def get_integer(self, vrs):
        try:
            return self._get(vrs, "Integer")
        except BaseException as error:
            return self._failed("fmi2GetInteger", error, [0] * len(vrs))

    def get_boolean(self, vrs):
        try:
            return self._get(vrs, "Boolean")
        except BaseException as error:
            return self._failed("fmi2GetBoolean", error, [False] * len(vrs))

    def get_string(self, vrs):
        try:
            return self._get(vrs, "String")
        except BaseException as error:
            return self._failed("fmi2GetString", error, [""] * len(vrs))

    # -- FMU state ------------------------------------------------------------------------
    def _get_fmu_state(self):
        try:
            internal = self.internal_state() if self.mode in STEPPED_MODES else None
            return {"format": STATE_FORMAT, "model": self.modelName, "build": BUILD_DIGEST,
                    "mode": self.mode, "experiment_set": self._experiment_set,
                    "start_time": self.start_time, "stop_time": self.stop_time,
                    "time": self.time, "values": dict(self.values), "internal": internal}
        except BaseException as error:
            return self._failed("fmi2GetFMUstate", error)

    def _set_fmu_state(self, state):
        try:
            problem = self._state_problem(state)
            if problem:
                self.fail(f"FMU state refused: {problem}")
            saved = (dict(self.values), self.model, self.mode, self._experiment_set,
                     self.time, self.start_time, self.stop_time)
            self.values.update((v.name, float(state["values"][v.name]) if v.type == "Real"
                                else state["values"][v.name]) for v in self.variables.values())
            try:
                if state["internal"] is None:
                    self.model = None
                else:
                    self.restore_internal_state(state["internal"])
            except BaseException as error:
                self.values.update(saved[0])
                self.model = saved[1]
                if isinstance(error, (AttributeError, KeyError, TypeError, ValueError)):
                    self.fail(f"FMU state refused: its internal state does not fit ({error})")
                raise
            self.mode = MODES[MODES.index(state["mode"])]  # the constant: compared by identity
            self._experiment_set = state["experiment_set"]
            self._set_time(float(state["time"]), float(state["start_time"]),
                           None if state["stop_time"] is None else float(state["stop_time"]))
            self._outputs_stale = self.mode == INITIALIZATION_MODE
            self.log(f"{MODE_MARKER}{self.mode} {self.time!r}", Fmi2Status.ok)
        except BaseException as error:
            self._failed("fmi2SetFMUstate", error)

    def _state_problem(self, state) -> str:
        """Why `state` cannot be this FMU's saved state ('' if it can)."""
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            reason = state.get("unreadable") if isinstance(state, dict) else None
            return reason or f"not a state saved by this FMU (format {STATE_FORMAT})"
        if state.get("model") != self.modelName:
            return f"it was saved by {state.get('model')!r}, this is {self.modelName!r}"
        if state.get("build") != BUILD_DIGEST:
            return (f"it was saved by another build of {self.modelName} (build "
                    f"{state.get('build')}; this is build {BUILD_DIGEST})")
        mode = state.get("mode")
        if mode not in MODES:
            return f"mode {mode!r} is not one of {', '.join(MODES)}"
        if not isinstance(state.get("experiment_set"), bool):
            return f"experiment_set is {state.get('experiment_set')!r}, not a Boolean"
        for key in ("start_time", "time", "stop_time"):
            value = state.get(key)
            if not (value is None and key == "stop_time") and not _finite_number(value):
                return f"{key} is {value!r}, not a finite number"
        values = state.get("values")
        if not isinstance(values, dict) or set(values) != set(self.values):
            return "its variables are not this FMU's"
        for variable in self.variables.values():
            problem = variable.state_problem(values[variable.name])
            if problem:
                return problem
        internal = state.get("internal")
        if mode not in STEPPED_MODES:
            return "" if internal is None else f"a state in mode {mode} has no internal state"
        return _shape_problem(internal, self._internal_shape(), "internal")

    def _internal_shape(self):
        """internal_state() of a model made from the start values: what a saved internal
        state must look like (the same for every parameter value)."""
        cls = type(self)
        if "_internal_shape_of_class" not in vars(cls):
            model, values = self.model, self.values
            try:
                self.values = dict(self.start_values)
                self.model = self.make_model()
                cls._internal_shape_of_class = self.internal_state()
            finally:
                self.model, self.values = model, values
        return cls._internal_shape_of_class

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return json.dumps(state).encode("utf-8")  # repr of floats: exact round trip

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        """The saved state in `data`. Bytes that are no state give a state that
        fmi2SetFMUstate refuses with the reason: raising here would be fmi2Fatal and destroy
        the instance (pythonfmu), and a static method cannot log."""
        try:
            return json.loads(data.decode("utf-8"))
        except ValueError as error:  # UnicodeDecodeError and JSONDecodeError alike
            return {"unreadable": f"the serialized FMU state is not readable ({error})"}

    # -- modelDescription completion -------------------------------------------------------
    def to_xml(self, model_options=dict()) -> Element:
        root = super().to_xml(model_options)
        used_units = sorted(set(self.units.values()))
        if used_units:
            definitions = Element("UnitDefinitions")
            for unit in used_units:
                node = SubElement(definitions, "Unit", name=unit)
                SubElement(node, "BaseUnit", {k: str(v) for k, v in UNIT_DEFINITIONS[unit].items()})
            root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
        outputs, parameters = [], []
        for index, node in enumerate(root.find("ModelVariables"), start=1):
            name = node.get("name")
            real = node.find("Real")
            if real is not None and real.get("start") is not None:
                # pythonfmu writes 16 significant digits, which does not round-trip a double.
                real.set("start", repr(float(self.values[name])))
            if name in self.units:
                real.set("unit", self.units[name])
            if name in self.limits:
                integer = node.find("Integer")
                for attribute, limit in zip(("min", "max"), self.limits[name]):
                    if limit is not None:
                        integer.set(attribute, str(limit))
            if node.get("causality") == "output":
                outputs.append(index)
            elif node.get("causality") == "parameter":
                parameters.append(str(index))
        structure = root.find("ModelStructure")
        # No direct feedthrough: an output changes only in fmi2DoStep, and its initial value
        # depends on the parameters only (docs/fmi-behaviour.md).
        for unknown in structure.iterfind("Outputs/Unknown"):
            unknown.set("dependencies", "")
        if outputs:
            initial = SubElement(structure, "InitialUnknowns")
            for index in outputs:
                SubElement(initial, "Unknown", index=str(index), dependencies=" ".join(parameters))
        return root


def _finite_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)


def _shape_problem(value, template, where: str) -> str:
    """Why `value` (from JSON) does not have the shape and types of `template` ('' if it
    does): the same keys, list lengths, and leaf types (a float leaf takes any finite
    number)."""
    if isinstance(template, dict):
        if not isinstance(value, dict) or set(value) != set(template):
            return f"{where} has not the entries {sorted(template)}"
        for key, entry in template.items():
            problem = _shape_problem(value[key], entry, f"{where}.{key}")
            if problem:
                return problem
        return ""
    if isinstance(template, (list, tuple)):
        if not isinstance(value, list) or len(value) != len(template):
            return f"{where} is not a list of {len(template)} values"
        for index, (item, entry) in enumerate(zip(value, template)):
            problem = _shape_problem(item, entry, f"{where}[{index}]")
            if problem:
                return problem
        return ""
    if isinstance(template, bool):
        return "" if isinstance(value, bool) else f"{where} is {value!r}, not a Boolean"
    if isinstance(template, int):
        return "" if isinstance(value, int) and not isinstance(value, bool) else \
            f"{where} is {value!r}, not an integer"
    if isinstance(template, float):
        return "" if _finite_number(value) else f"{where} is {value!r}, not a finite number"
    if template is None:
        return "" if value is None else f"{where} is {value!r}, not null"
    return "" if type(value) is type(template) else f"{where} is {value!r}"
