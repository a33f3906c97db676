"""FMI glue shared by every FMU of the project (pythonfmu adapter base class).

It declares the variables of the FMU's table (auvmslib.interface.fmu_variables) with units
and descriptions, refuses invalid values at the moment the host sets them (fmi2Error plus a
log message naming the variable and the value), turns model errors inside a step into
fmi2Error with their message, saves and restores the complete state of an FMU
(fmi2Get/SetFMUstate, serialized as JSON), and completes the modelDescription that pythonfmu
writes (units, UnitDefinitions, ModelStructure/InitialUnknowns).

How a refusal becomes fmi2Error: pythonfmu reports any Python exception as fmi2Fatal and
releases the slave object, so a refusal must not leave Python as an exception. Each FMI entry
point (REFUSABLE_CALLS, also where a subclass overrides one) catches InvalidValue, logs its
message with status error behind REFUSAL_MARKER and returns normally; the FMU's native front
binary (fmus/common/native/auvms_fmi2_shim.c) strips the marker and returns fmi2Error.
"""
from __future__ import annotations

import functools
import json
import math
import operator
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real

from auvmslib.interface import DEFAULT_EXPERIMENT, MODELS, VariableSpec, fmu_variables
from auvmslib.parameters import FINITE, NONNEGATIVE, POSITIVE, REQUIREMENT_TEXT, \
    ParameterError
from auvmslib.signals import UNIT_DEFINITIONS

# Prefix of a refusal's log message; must equal REFUSAL_MARKER in native/auvms_fmi2_shim.c.
REFUSAL_MARKER = "[auvms-refused] "

# The methods pythonfmu calls for FMI functions that may refuse, and what each returns then.
REFUSABLE_CALLS: dict[str, object] = {
    "setup_experiment": None, "enter_initialization_mode": None,
    "exit_initialization_mode": None, "do_step": True, "terminate": None,
    "set_real": None, "set_integer": None, "set_boolean": None, "set_string": None,
    "_set_fmu_state": None,
}

# Tag of a saved FMU state: a state of another format or model is refused, not misread.
STATE_FORMAT = "auvms-fmu-state-1"


class InvalidValue(ValueError):
    """A value the host set that the FMU refuses."""


def _refusing(method, result_when_refused):
    """`method` as an FMI entry point: an InvalidValue raised in it (outside nested entry
    points, e.g. super() calls, which let it pass) becomes a logged refusal."""
    @functools.wraps(method)
    def entry_point(self, *args, **kwargs):
        if self._inside_fmi_call:
            return method(self, *args, **kwargs)
        self._inside_fmi_call = True
        try:
            return method(self, *args, **kwargs)
        except InvalidValue as refusal:
            self.log(REFUSAL_MARKER + str(refusal), Fmi2Status.error)
            return result_when_refused
        finally:
            self._inside_fmi_call = False
    return entry_point


def _make_refusable(cls, include_inherited: bool = False) -> None:
    for name, result in REFUSABLE_CALLS.items():
        if include_inherited or name in cls.__dict__:
            setattr(cls, name, _refusing(getattr(cls, name), result))


class AuvmsSlave(Fmi2Slave):
    """Base of the project's FMUs: declare the variables, implement step(t, h).

    A model of auvmslib.interface.MODELS (the adapter's class name is its model name) takes
    its description, default experiment and variables from there; another one declare()s
    its variables itself."""

    author = "AUVMS co-simulation project"
    license = "MIT"
    version = "0.1.0"

    _inside_fmi_call = False

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _make_refusable(cls)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values: dict[str, float | int | bool] = {}
        self.units: dict[str, str] = {}
        self.parameter_names: list[str] = []
        # Real variables by value reference, for get_real and set_real (called every step).
        self._real_names: dict[int, str] = {}
        self._real_settable: dict[int, tuple[str, str]] = {}  # vr -> (name, requirement)
        # Per list of value references a host exchanges: its reader, or the names of inputs
        # that any finite value may take (None: some need the per-value check).
        self._real_readers: dict[tuple, object] = {}
        self._finite_inputs: dict[tuple, tuple | None] = {}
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
        self.values[name] = spec.start
        if spec.unit:
            self.units[name] = spec.unit
        if causality == Fmi2Causality.parameter:
            self.parameter_names.append(name)
        setter = None
        if causality != Fmi2Causality.output:
            def setter(value, name=name, kind=kind, requirement=spec.requirement):
                self.values[name] = self._checked(name, value, kind, requirement)
        variable = kind(name, causality=causality,
                        variability=Fmi2Variability[spec.variability],
                        description=spec.description or None, start=spec.declared_start,
                        getter=lambda name=name: self.values[name], setter=setter)
        self.register_variable(variable)
        if kind is Real:
            self._real_names[variable.value_reference] = name
            if setter is not None:
                self._real_settable[variable.value_reference] = (name, spec.requirement)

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

    def _checked(self, name: str, value, kind, requirement: str):
        if kind is Boolean:
            return bool(value)
        if kind is Integer:
            return int(value)
        value = float(value)
        ok = math.isfinite(value) and (requirement == FINITE
                                       or (requirement == POSITIVE and value > 0)
                                       or (requirement == NONNEGATIVE and value >= 0))
        if not ok:
            self.fail(f"{name} = {value!r} refused: it must be {REQUIREMENT_TEXT[requirement]}")
        return value

    # -- exchanging values: pythonfmu's get_real / set_real without the per-variable
    # getter indirection (the same checks and errors). A host exchanges the same lists of
    # value references every step, so what a list resolves to is kept per list (at most
    # EXCHANGE_LISTS of them). -----------------------------------------------------------
    EXCHANGE_LISTS = 64

    def get_real(self, vrs) -> list[float]:
        return self._resolved(self._real_readers, vrs, self._real_reader)(self.values)

    def _real_reader(self, vrs: tuple):
        """A function from self.values to the list of the Reals `vrs` (a list: pythonfmu
        reads the result with PyList_GetItem)."""
        try:
            names = [self._real_names[vr] for vr in vrs]
        except KeyError as error:
            raise TypeError(f"Variable with valueReference={error.args[0]} is not of type "
                            "Real!") from None
        pick = operator.itemgetter(*names) if len(names) > 1 else None

        def reader(values):
            return list(pick(values)) if pick else [values[name] for name in names]
        return reader

    def set_real(self, vrs, values) -> None:
        names = self._resolved(self._finite_inputs, vrs, self._finite_input_names)
        if names is not None and all(map(math.isfinite, values)):
            self.values.update(zip(names, map(float, values)))
            return
        settable, checked, accepted = self._real_settable, self._checked, []
        for vr, value in zip(vrs, values):
            entry = settable.get(vr)
            if entry is None:
                self.fail(f"value reference {vr} refused: it is not a Real input or parameter")
            accepted.append((entry[0], checked(entry[0], value, Real, entry[1])))
        self.values.update(accepted)  # all or, refused, none

    def _finite_input_names(self, vrs: tuple) -> tuple | None:
        """The names of the Reals `vrs` if each may take any finite value, else None."""
        entries = [self._real_settable.get(vr) for vr in vrs]
        if all(entry is not None and entry[1] == FINITE for entry in entries):
            return tuple(name for name, _ in entries)
        return None

    def _resolved(self, kept: dict, vrs, resolve):
        """resolve(tuple(vrs)), kept in `kept` per list (the first EXCHANGE_LISTS lists)."""
        key = tuple(vrs)
        try:
            return kept[key]
        except KeyError:
            result = resolve(key)
            if len(kept) < self.EXCHANGE_LISTS:
                kept[key] = result
            return result

    def fail(self, message: str):
        """Refuse the current FMI call: raise InvalidValue, which the FMU reports as
        fmi2Error with `message` logged (status error, category logStatusError)."""
        raise InvalidValue(message)

    # -- stepping --------------------------------------------------------------------------
    def do_step(self, current_time: float, step_size: float) -> bool:
        if not (math.isfinite(step_size) and step_size > 0):
            self.fail(f"communication step {step_size!r} refused: it must be a finite number > 0")
        try:
            self.step(current_time, step_size)
        except InvalidValue:
            raise
        except (ValueError, RuntimeError) as error:  # model errors carry their own message
            self.fail(str(error))
        return True

    def step(self, current_time: float, step_size: float) -> None:
        raise NotImplementedError

    # -- FMU state ------------------------------------------------------------------------
    def internal_state(self):
        """The FMU's state beyond its variables (integrators, filters, generators, ...), as
        plain JSON-able values (copies), e.g. None before exit_initialization_mode.
        Subclasses with such state override this and restore_internal_state."""
        return None

    def restore_internal_state(self, state) -> None:
        """Return to an internal_state(); self.values already hold the saved variables (so
        the model can be rebuilt from its parameters). Raises AttributeError, KeyError,
        TypeError or ValueError if the state does not fit."""

    def _get_fmu_state(self) -> dict:
        return {"format": STATE_FORMAT, "model": self.modelName, "values": dict(self.values),
                "internal": self.internal_state()}

    def _set_fmu_state(self, state) -> None:
        problem = self._state_problem(state)
        if problem:
            self.fail(f"FMU state refused: {problem}")
        current = dict(self.values)
        self.values.update(state["values"])
        try:
            self.restore_internal_state(state["internal"])
        except (AttributeError, KeyError, TypeError, ValueError) as error:
            self.values.update(current)
            self.fail(f"FMU state refused: its internal state does not fit ({error!r})")

    def _state_problem(self, state) -> str:
        """Why `state` cannot be this FMU's saved state ('' if it can)."""
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            reason = state.get("unreadable") if isinstance(state, dict) else None
            return reason or f"not a state saved by this FMU (format {STATE_FORMAT})"
        if state.get("model") != self.modelName:
            return f"it was saved by {state.get('model')!r}, this is {self.modelName!r}"
        values = state.get("values")
        if not isinstance(values, dict) or set(values) != set(self.values):
            return "its variables are not this FMU's"
        return ""

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        return json.dumps(state).encode("utf-8")  # repr of floats: exact round trip

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict:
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
        outputs = []
        for index, node in enumerate(root.find("ModelVariables"), start=1):
            name = node.get("name")
            real = node.find("Real")
            if real is not None and real.get("start") is not None:
                # pythonfmu writes 16 significant digits, which does not round-trip a double.
                real.set("start", repr(float(self.values[name])))
            if name in self.units:
                real.set("unit", self.units[name])
            if node.get("causality") == "output":
                outputs.append(index)
        structure = root.find("ModelStructure")
        if outputs:
            initial = SubElement(structure, "InitialUnknowns")
            for index in outputs:
                SubElement(initial, "Unknown", index=str(index))
        return root


# The base class's entry points, including those it inherits from pythonfmu unchanged.
_make_refusable(AuvmsSlave, include_inherited=True)
