"""A native FMU's binary driven call by call, with the raw FMI statuses and every logged
message: the tests' handle on the FMI glue (fmus/common/native/fmi2/), including the calls a
careful host never makes (NULL pointers, wrong types, calls out of order).

    library = NativeLibrary("AuvmsPlant")
    plant = library.prefix("C")                 # instantiated, set up, initialized
    assert plant.do_step(0.0, 0.01) == OK
    status = plant.call("fmi2DoStep", 5.0, 0.01, 1)
    plant.messages[-1]                          # the one-line reason

Prefixes (as the FMI specification's cases name them): I instantiated; M set up at 0 and in
initialization mode; M10 the same with stop time 10; C initialized; C1 C and one step of
0.01 s; T terminated; E C and then refused (a NaN input, or an unknown value reference).
"""
from __future__ import annotations

import ctypes
import itertools
from ctypes import byref
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CoSimulation)
from fmpy.logging import addLoggerProxy

from fmu_helpers import extracted
from orchestration.native_build import native_fmu_path

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
_names = itertools.count()
# Every instance's messages, by instance name (names are unique): FMPy's logger proxy is one
# per process, so whichever library registered it last receives every instance's messages.
MESSAGES: dict[str, list[tuple[int, str]]] = {}


def _record(environment, instance, status, category, message):
    MESSAGES.setdefault(instance.decode() if instance else "", []).append(
        (status, message.decode()))


def reals(values) -> ctypes.Array:
    return (ctypes.c_double * len(values))(*values)


def integers(values) -> ctypes.Array:
    return (ctypes.c_int * len(values))(*values)


def references(values) -> ctypes.Array:
    return (ctypes.c_uint * len(values))(*values)


class NativeLibrary:
    """One native FMU's binary (from build/fmus/native, or an unpacked copy), loaded once;
    its instances log into their own message lists."""

    def __init__(self, model: str, directory: Path | None = None):
        self.model = model
        self.directory = Path(directory or extracted(native_fmu_path(model)))
        self.description = read_model_description(str(self.directory))
        self.guid = self.description.guid
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.fmu = FMU2Slave(guid=self.guid, unzipDirectory=str(self.directory),
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             instanceName="unused")
        self.functions = self.fmu._functions  # FMPy's ctypes functions, statuses unchecked
        self.messages = MESSAGES
        self._logger = fmi2CallbackLoggerTYPE(_record)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def resources_uri(self, directory: Path | None = None) -> bytes:
        return (Path(directory or self.directory) / "resources").as_uri().encode()

    def instantiate(self, name: str | None = None, guid: bytes | None = None,
                    resources: bytes | None = None, kind: int = fmi2CoSimulation,
                    callbacks=True, logging_on: bool = False) -> "NativeInstance | None":
        """fmi2Instantiate with these arguments (defaults: right ones; callbacks=None passes
        NULL); None when it returns NULL (the messages are then under `name`)."""
        name = f"{self.model}-{next(_names)}" if name is None else name
        self.callbacks.logger = self._logger
        addLoggerProxy(byref(self.callbacks))  # the process-wide proxy (it formats messages)
        handle = self.functions["fmi2Instantiate"](
            None if name is None else name.encode(), kind,
            self.guid.encode() if guid is None else guid,
            self.resources_uri() if resources is None else resources,
            byref(self.callbacks) if callbacks is True else callbacks, 0, int(logging_on))
        return NativeInstance(self, name, handle) if handle else None

    def prefix(self, prefix: str, **parameters) -> "NativeInstance":
        """A new instance brought to `prefix` (module docstring), `parameters` set in
        initialization mode."""
        instance = self.instantiate()
        assert instance is not None, self.messages
        if prefix == "I":
            return instance
        assert instance.call("fmi2SetupExperiment", 0, 0.0, 0.0, int(prefix == "M10"),
                             10.0) == OK
        assert instance.call("fmi2EnterInitializationMode") == OK
        assert instance.set(**parameters) == OK, instance.messages
        if prefix in ("M", "M10"):
            return instance
        assert instance.call("fmi2ExitInitializationMode") == OK, instance.messages
        if prefix == "C1":
            assert instance.do_step(0.0, 0.01) == OK, instance.messages
        elif prefix == "T":
            assert instance.call("fmi2Terminate") == OK
        elif prefix == "E":
            assert instance.get_raw("fmi2GetReal", [99999]) == ERROR
        return instance

    def first_output(self) -> str:
        return next(v.name for v in self.description.modelVariables if v.causality == "output")

    def first_input(self) -> str | None:
        return next((v.name for v in self.description.modelVariables
                     if v.causality == "input"), None)


class NativeInstance:
    """An instance of a NativeLibrary: raw calls return the status, values come back as
    lists."""

    def __init__(self, library: NativeLibrary, name: str, handle: int):
        self.library, self.name, self.handle = library, name, handle

    @property
    def messages(self) -> list[str]:
        return [text for _, text in self.library.messages.get(self.name, [])]

    def last_message(self) -> str:
        return self.messages[-1] if self.messages else ""

    def call(self, function: str, *args) -> int:
        return self.library.functions[function](self.handle, *args)

    def do_step(self, t: float, h: float) -> int:
        return self.call("fmi2DoStep", t, h, 1)

    def reference(self, name: str) -> int:
        return self.library.variables[name].valueReference

    def get_raw(self, function: str, refs, count: int | None = None):
        """Status of a getter of `function` for value references `refs` (its values in
        self.values)."""
        count = len(refs) if count is None else count
        kind = {"fmi2GetReal": ctypes.c_double, "fmi2GetInteger": ctypes.c_int,
                "fmi2GetBoolean": ctypes.c_int, "fmi2GetString": ctypes.c_char_p}[function]
        self.values = (kind * max(count, 1))()
        return self.call(function, references(refs), count, self.values)

    def get(self, *names):
        """The values of `names` (each through its type's getter); AssertionError if refused."""
        out = []
        for name in names:
            variable = self.library.variables[name]
            status = self.get_raw(f"fmi2Get{variable.type}", [variable.valueReference])
            assert status == OK, (status, self.messages)
            out.append(self.values[0] if variable.type != "Boolean" else bool(self.values[0]))
        return out

    def set(self, **values) -> int:
        """Set each variable through its type's setter, one call each; the first status
        worse than OK (or OK)."""
        for name, value in values.items():
            variable = self.library.variables[name]
            array = reals([value]) if variable.type == "Real" else integers([int(value)])
            status = self.call(f"fmi2Set{variable.type}", references([variable.valueReference]),
                               1, array)
            if status != OK:
                return status
        return OK

    def get_state(self) -> ctypes.c_void_p:
        state = ctypes.c_void_p()
        assert self.call("fmi2GetFMUstate", byref(state)) == OK, self.messages
        return state

    def serialize(self, state) -> bytes:
        size = ctypes.c_size_t()
        assert self.call("fmi2SerializedFMUstateSize", state, byref(size)) == OK
        buffer = (ctypes.c_char * size.value)()
        assert self.call("fmi2SerializeFMUstate", state, buffer, size.value) == OK
        return bytes(buffer)

    def deserialize(self, data: bytes) -> ctypes.c_void_p:
        state = ctypes.c_void_p()
        buffer = (ctypes.c_char * max(len(data), 1)).from_buffer_copy(data or b"\0")
        assert self.call("fmi2DeSerializeFMUstate", buffer, len(data), byref(state)) == OK, \
            self.messages
        return state

    def free_state(self, state) -> None:
        assert self.call("fmi2FreeFMUstate", byref(state)) == OK

    def free(self) -> None:
        self.library.functions["fmi2FreeInstance"](self.handle)
