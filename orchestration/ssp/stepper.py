"""The master's stepping loop in C (orchestration/ssp/stepper.c): its build command and binding.

orchestration/build.py compiles stepper.c with gcc into build/native/ (build_stepper); the
master (orchestration/ssp/master.py) runs its steps with it when a build of the current source
is there (library()), and with its own Python loop otherwise or when a run is instrumented.
Both loops make the same FMI calls with the same arguments in the same order, so they give the
same results bit for bit (tests/test_ssp.py).
"""
from __future__ import annotations

import ctypes
import functools
import hashlib
from pathlib import Path

from fmpy import sharedLibraryExtension

from orchestration.paths import NATIVE_DIR

SOURCE = Path(__file__).with_name("stepper.c")
LIBRARY = NATIVE_DIR / f"auvms_stepper{sharedLibraryExtension}"
COMPILER = "gcc"
FLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-fPIC", "-shared", "-fvisibility=hidden",
         "-Wall", "-Wextra", "-Werror")
# Failure.where
FAILED_STEP, FAILED_GET, FAILED_SET = 1, 2, 3


class Transfer(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("instance", ctypes.c_void_p),
                ("references", ctypes.c_void_p), ("count", ctypes.c_size_t),
                ("values", ctypes.c_void_p)]


class Loop(ctypes.Structure):
    """stepper.c's Loop, field for field."""
    _fields_ = [("components", ctypes.c_size_t), ("do_steps", ctypes.c_void_p),
                ("instances", ctypes.c_void_p),
                ("gets", ctypes.c_size_t), ("sets", ctypes.c_size_t),
                ("get", ctypes.c_void_p), ("set", ctypes.c_void_p),
                ("routes", ctypes.c_size_t), ("route_to", ctypes.c_void_p),
                ("route_from", ctypes.c_void_p), ("route_size", ctypes.c_void_p),
                ("transforms", ctypes.c_size_t), ("transform_to", ctypes.c_void_p),
                ("transform_from", ctypes.c_void_p), ("factor", ctypes.c_void_p),
                ("offset", ctypes.c_void_p),
                ("recorded", ctypes.c_size_t), ("record_from", ctypes.c_void_p),
                ("record_real", ctypes.c_void_p), ("table", ctypes.c_void_p)]


class Failure(ctypes.Structure):
    _fields_ = [("where", ctypes.c_int), ("index", ctypes.c_size_t), ("status", ctypes.c_int),
                ("k", ctypes.c_longlong)]


def source_digest() -> str:
    return hashlib.sha256(SOURCE.read_bytes()).hexdigest()


def compile_command(output: Path) -> list[str]:
    """The compiler command that builds the loop into `output` (orchestration/build.py runs
    it when the library is stale)."""
    return [COMPILER, *FLAGS, f'-DSTEPPER_DIGEST="{source_digest()}"', "-o", str(output),
            str(SOURCE)]


@functools.cache
def library() -> ctypes.CDLL | None:
    """The built loop if it is a build of the current stepper.c, else None."""
    if not LIBRARY.is_file():
        return None
    try:
        loaded = ctypes.CDLL(str(LIBRARY))
    except OSError:
        return None
    loaded.auvms_stepper_digest.restype = ctypes.c_char_p
    if loaded.auvms_stepper_digest().decode() != source_digest():
        return None
    loaded.auvms_steps.restype = ctypes.c_int
    loaded.auvms_steps.argtypes = [ctypes.POINTER(Loop), ctypes.c_double, ctypes.c_double,
                                   ctypes.c_longlong, ctypes.c_longlong, ctypes.c_longlong,
                                   ctypes.c_longlong, ctypes.POINTER(ctypes.c_longlong),
                                   ctypes.POINTER(Failure)]
    return loaded


def make_loop(do_steps, gets, sets, routes, transforms, recorded, table) -> Loop:
    """A Loop of do_steps [(fmi2DoStep, instance)], gets and sets [(fmi2Get<Type> or
    fmi2Set<Type>, instance, value references, count, values)], routes [(input address,
    output address, bytes)], transforms [(input address, output address, factor, offset)],
    recorded columns [(address, is a double)] and the results table (a C-ordered float64
    numpy array). It holds the ctypes arrays it points into (Loop.arrays)."""
    def array(ctype, values):
        return (ctype * max(1, len(values)))(*values)

    def transfers(calls):
        return array(Transfer, [Transfer(_address(function), instance,
                                         ctypes.addressof(references), count,
                                         ctypes.addressof(values))
                                for function, instance, references, count, values in calls])

    void_p, double = ctypes.c_void_p, ctypes.c_double
    arrays = {
        "do_steps": array(void_p, [_address(f) for f, _ in do_steps]),
        "instances": array(void_p, [instance for _, instance in do_steps]),
        "get": transfers(gets), "set": transfers(sets),
        "route_to": array(void_p, [r[0] for r in routes]),
        "route_from": array(void_p, [r[1] for r in routes]),
        "route_size": array(ctypes.c_size_t, [r[2] for r in routes]),
        "transform_to": array(void_p, [x[0] for x in transforms]),
        "transform_from": array(void_p, [x[1] for x in transforms]),
        "factor": array(double, [x[2] for x in transforms]),
        "offset": array(double, [x[3] for x in transforms]),
        "record_from": array(void_p, [address for address, _ in recorded]),
        "record_real": array(ctypes.c_int, [int(real) for _, real in recorded])}
    loop = Loop(components=len(do_steps), gets=len(gets), sets=len(sets), routes=len(routes),
                transforms=len(transforms), recorded=len(recorded), table=table.ctypes.data,
                **{name: ctypes.addressof(value) for name, value in arrays.items()})
    loop.arrays = arrays
    return loop


def _address(function) -> int:
    """The C address of a ctypes function."""
    return ctypes.cast(function, ctypes.c_void_p).value
