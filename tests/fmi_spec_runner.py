"""Run an FMI call script (tests/fmi_spec.py, SCRIPT FORMAT in tests/test_fmi_spec.py) on one
FMU through FMPy's typed ctypes functions, printing what each call returned:

    python tests/fmi_spec_runner.py SCRIPT

One process per FMU, so that a crash shows as the missing lines and the exit signal. The
twin in C is tests/native/fmi_spec_host.c; both print the same lines.
"""
from __future__ import annotations

import ctypes
import sys
import time
from ctypes import byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2FMUstate)
from fmpy.logging import addLoggerProxy

SLOTS = 8  # FMU states a script can hold


def out(line: str) -> None:
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def logger(environment, instance, status, category, message):
    text = message.decode("utf-8", "replace") if message else ""
    out(f"log {status} {' '.join(text.split())}")


def string(token: str):
    """A token as a C string argument (None for @null)."""
    return None if token == "@null" else b"" if token == "@empty" else token.encode()


def items(token: str, kind):
    """A comma list as a ctypes array (None for @null)."""
    if token == "@null":
        return None
    values = [] if token == "@empty" else token.split(",")
    if kind is c_char_p:
        return (c_char_p * max(1, len(values)))(*(v.encode() for v in values))
    convert = float if kind is c_double else int
    return (kind * max(1, len(values)))(*(convert(v) for v in values))


class Runner:
    def __init__(self, directory: str, identifier: str):
        self.fmu = FMU2Slave(guid="", unzipDirectory=directory, modelIdentifier=identifier,
                             instanceName="runner")  # loads the library, instantiates nothing
        self.dll = self.fmu.dll
        self.callbacks = fmi2CallbackFunctions()  # FMPy keeps only a pointer: hold it
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))
        self.no_logger = fmi2CallbackFunctions()
        self.no_logger.allocateMemory = self.callbacks.allocateMemory
        self.no_logger.freeMemory = self.callbacks.freeMemory
        self.live = self.stale = None
        self.handle = None
        self.states = [fmi2FMUstate() for _ in range(SLOTS)]

    def function(self, name: str):
        return getattr(self.dll, f"fmi2{name[0].upper()}{name[1:]}")

    def run(self, command: str, args: list[str]) -> str:
        """Run one command; returns its result line (status, values)."""
        if command == "instantiate":
            name, fmu_type, guid, uri, callbacks, logging_on = args
            functions = {"ok": byref(self.callbacks), "null": None,
                         "nologger": byref(self.no_logger)}[callbacks]
            component = self.dll.fmi2Instantiate(string(name), int(fmu_type), string(guid),
                                                 string(uri), functions, 0, int(logging_on))
            if component:
                self.live = self.handle = component
            return "0" if component else "-1"
        if command == "free":
            self.dll.fmi2FreeInstance(self.handle)
            self.stale, self.live = self.handle, None
            self.handle = None
            return "0"
        if command == "handle":
            self.handle = {"null": None, "stale": self.stale, "live": self.live}[args[0]]
            return "0"
        c = c_void_p(self.handle)
        if command in ("enterInitializationMode", "exitInitializationMode", "terminate",
                       "reset", "cancelStep"):
            return str(self.function(command)(c))
        if command == "setupExperiment":
            tolerance_defined, tolerance, start, stop_defined, stop = args
            return str(self.dll.fmi2SetupExperiment(c, int(tolerance_defined), float(tolerance),
                                                    float(start), int(stop_defined),
                                                    float(stop)))
        if command == "doStep":
            return str(self.dll.fmi2DoStep(c, float(args[0]), float(args[1]), 1))
        if command == "steps":
            count, start, h = int(args[0]), float(args[1]), float(args[2])
            done, status = 0, 0
            while done < count:
                status = self.dll.fmi2DoStep(c, start + done * h, h, 1)
                if status != 0:
                    break
                done += 1
            return f"{status} {done}"
        kinds = {"Real": c_double, "Integer": c_int, "Boolean": c_int, "String": c_char_p}
        if command[:3] in ("get", "set") and command[3:] in kinds:
            kind = kinds[command[3:]]
            nvr, vr = int(args[0]), items(args[1], c_uint)
            if command.startswith("get"):
                buffer = None if args[2] == "@null" else (kind * max(1, nvr))()
                status = self.function(command)(c, vr, c_size_t(nvr), buffer)
                values = [] if buffer is None or status > 1 else list(buffer)[:nvr]
                shown = [repr(v) if kind is c_double else (v or b"").decode()
                         if kind is c_char_p else str(v) for v in values]
                return " ".join([str(status), *shown])
            return str(self.function(command)(c, vr, c_size_t(nvr), items(args[2], kind)))
        if command.endswith("Status"):
            kind = {"getStatus": c_int, "getRealStatus": c_double, "getIntegerStatus": c_int,
                    "getBooleanStatus": c_int, "getStringStatus": c_char_p}[command]
            buffer = None if args[1] == "@null" else kind()
            status = self.function(command)(c, int(args[0]),
                                            None if buffer is None else byref(buffer))
            value = "" if buffer is None or status != 0 else f" {buffer.value!r}" \
                if kind is c_double else f" {buffer.value}"
            return f"{status}{value}"
        if command in ("getFMUstate", "freeFMUstate"):
            return str(self.function(command)(c, byref(self.states[int(args[0])])))
        if command == "setFMUstate":
            state = None if args[0] == "@null" else self.states[int(args[0])]
            return str(self.dll.fmi2SetFMUstate(c, state))
        if command == "serialize":
            state, size = self.states[int(args[0])], c_size_t()
            status = self.dll.fmi2SerializedFMUstateSize(c, state, byref(size))
            if status > 1:
                return str(status)
            data = ctypes.create_string_buffer(size.value)
            status = self.dll.fmi2SerializeFMUstate(c, state, data, size)
            return f"{status} {data.raw.hex()}"
        if command == "deserialize":
            data = bytes.fromhex(args[1])
            return str(self.dll.fmi2DeSerializeFMUstate(
                c, ctypes.create_string_buffer(data, max(1, len(data))), c_size_t(len(data)),
                byref(self.states[int(args[0])])))
        if command == "setDebugLogging":
            return str(self.dll.fmi2SetDebugLogging(c, int(args[0]), c_size_t(int(args[1])),
                                                    items(args[2], c_char_p)))
        vr, order, value = (c_uint * 1)(int(args[0])), (c_int * 1)(1), (c_double * 1)(0.0)
        if command == "getDirectionalDerivative":
            return str(self.dll.fmi2GetDirectionalDerivative(c, vr, 1, vr, 1, value, value))
        if command in ("setRealInputDerivatives", "getRealOutputDerivatives"):
            return str(self.function(command)(c, vr, c_size_t(1), order, value))
        raise ValueError(f"unknown command {command}")


def main(path: str) -> int:
    runner = None
    with open(path, encoding="utf-8") as script:
        for line in script:
            tokens = line.split()
            if not tokens:
                continue
            command, args = tokens[0], tokens[1:]
            if command == "load":
                runner = Runner(*args)
                continue
            if command == "case":
                if runner.live:
                    runner.dll.fmi2FreeInstance(runner.live)
                runner.live = runner.stale = runner.handle = None
                out(f"case {args[0]}")
                continue
            started = time.perf_counter()
            result = runner.run(command, args)
            out(f"call {result} seconds={time.perf_counter() - started:.6f}")
    if runner.live:
        runner.dll.fmi2FreeInstance(runner.live)
    out("done")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
