"""The native model code as a shared library for the tests, called through ctypes.

build_model_library() compiles every C file of the native model code (fmus/common/native/model/
and the native/ folder of each FMU) with the generated numbers (orchestration.native_codegen)
and the tests' flat interface (tests/native/model_api.c, closed_loop.c) into one library;
NativeModel wraps its functions in Python terms (sequences of floats in, lists out, settings as
the auvmslib dataclasses).
"""
from __future__ import annotations

import ctypes
import math
import shutil
import struct
import subprocess
from dataclasses import fields
from pathlib import Path

from orchestration.paths import PROJECT_ROOT
from orchestration.native_codegen import write_generated

# The flags of the bit-identity rules (fmus/common/native/model/README.md) and the warnings
# the model code must compile without.
C_FLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-pedantic")
FMUS = PROJECT_ROOT / "fmus"
TEST_NATIVE = PROJECT_ROOT / "tests" / "native"


def model_directories() -> list[Path]:
    """The folders of the native model code: the shared one, then each FMU's."""
    return [FMUS / "common" / "native" / "model", FMUS / "plant" / "native",
            FMUS / "trajectory" / "native",
            *sorted(p / "native" for p in (FMUS / "controller").iterdir()
                    if (p / "native").is_dir())]


# Each FMU's adapter to the FMI glue (orchestration/native_build.py compiles it into the FMU).
ADAPTER = "model.c"


def model_sources() -> list[Path]:
    return [source for directory in model_directories() for source in sorted(directory.glob("*.c"))
            if source.name != ADAPTER]


class CompilerMissing(RuntimeError):
    """The C compiler the native model code needs is not on PATH."""


def compile_command(compiler: str, generated: Path) -> list[str]:
    """The compiler's command line up to the sources: flags and include folders."""
    return [compiler, *C_FLAGS, f"-I{generated}",
            *(f"-I{directory}" for directory in model_directories())]


def build_model_library(directory: Path) -> Path:
    """Generate the numbers and compile the model code and the test interface into
    directory/libauvms_model.so (gcc, linked with libm only)."""
    gcc = shutil.which("gcc")
    if gcc is None:
        raise CompilerMissing("the native model tests need gcc on PATH "
                              "(Debian: apt-get install gcc)")
    generated = directory / "generated"
    header, source = write_generated(generated)
    library = directory / "libauvms_model.so"
    command = [*compile_command(gcc, generated), f"-I{TEST_NATIVE}", "-fPIC", "-shared",
               "-o", str(library), *map(str, model_sources()), str(source),
               str(TEST_NATIVE / "model_api.c"), str(TEST_NATIVE / "closed_loop.c"), "-lm"]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"compiling the native model code failed:\n{result.stderr}")
    return library


def field_values(settings) -> list[float]:
    """A settings dataclass's values in field order, as model_api.c takes them."""
    return [float(getattr(settings, f.name)) for f in fields(settings)]


def same_float(a: float, b: float) -> bool:
    """Bit-identical, or both NaN."""
    if math.isnan(a) and math.isnan(b):
        return True
    return struct.pack("<d", a) == struct.pack("<d", b)


_D = ctypes.c_double
_P = ctypes.c_void_p
_DP = ctypes.POINTER(ctypes.c_double)
_MESSAGE = 512  # AUVMS_MESSAGE_SIZE
LAWS = ("rsiflc", "cflc", "smc", "pid")  # model_api.c's LAW_* order
CLOSED_LOOP_COLUMNS = (("desired", 6), ("measured", 10), ("true", 10), ("ee", 2), ("ee_v", 2),
                       ("ee_m", 2), ("thrust", 4), ("torque", 2), ("task_force", 2),
                       ("dist_est", 2), ("kinetic_energy", 1))


def _doubles(values) -> ctypes.Array:
    values = [float(v) for v in values]
    return (_D * len(values))(*values)


class _Handle:
    """An object of the library, freed with it."""

    def __init__(self, library, pointer: int):
        self._free, self.pointer = library.api_free, pointer

    def __del__(self):
        self._free(self.pointer)


class NativeModel:
    """The functions of libauvms_model.so in Python terms."""

    def __init__(self, path: Path):
        self.lib = lib = ctypes.CDLL(str(path))
        signatures = {
            "api_free": (None, [_P]),
            "api_plant_state_size": (ctypes.c_size_t, []),
            "spd5_factor": (None, [_DP, _DP]), "spd5_solve": (None, [_DP, _DP, _DP]),
            "spd5_multiply": (None, [_DP, _DP, _DP]),
            "arm_rows": (None, [_DP, _D, _D, _D, _DP]),
            "packed_mass": (None, [_DP, _D, _D, _DP, _DP]),
            "quadratic_form": (_D, [_DP, _DP]),
            "cross_flow_drag": (None, [_D, _D, _D, _D, _DP, _DP]),
            "api_dynamics_new": (_P, [_DP, ctypes.c_int]),
            "api_dynamics_constants": (None, [_P, _DP]),
            "dynamics_terms": (None, [_P, _DP, _DP, _DP, ctypes.c_int, _DP, _DP]),
            "dynamics_accelerations": (None, [_P, _DP, _DP, _DP, _DP, _DP]),
            "dynamics_body_wrench": (None, [_P, _DP, _DP]),
            "dynamics_kinetic_energy": (_D, [_P, _DP, _DP, _DP]),
            "api_end_effector_kinematics": (None, [_P, _DP, _DP, _DP]),
            "api_lag_rk4": (None, [_D, _D, _DP]),
            "api_plant_new": (_P, [_DP, _DP, ctypes.c_char_p]),
            "plant_set_commands": (None, [_P, _DP, _DP]),
            "plant_step": (ctypes.c_int, [_P, _D, ctypes.c_char_p]),
            "api_plant_outputs": (None, [_P, _DP]),
            "api_plant_get_x": (None, [_P, _DP, _DP]),
            "api_plant_set_x": (None, [_P, _DP]),
            "api_plant_rk4": (None, [_P, _DP, _D, _DP]),
            "api_plant_snapshot": (None, [_P, ctypes.c_char_p]),
            "api_plant_restore": (None, [_P, ctypes.c_char_p]),
            "api_trajectory_new": (_P, [_DP, ctypes.c_char_p]),
            "trajectory_desired": (None, [_P, _D, _DP]),
            "api_controller_new": (_P, [ctypes.c_int, _DP, _DP, _DP, ctypes.c_char_p]),
            "api_controller_step": (ctypes.c_int, [_P, _DP, _DP, _D, _DP, ctypes.c_char_p]),
            "api_controller_law_state": (None, [_P, _DP, _DP]),
            "api_task_state": (None, [_P, _DP, _DP, _DP]),
            "api_task_command": (None, [_P, _DP, _DP, _DP, _DP]),
            "siflc_minus_u": (_D, [_D]), "siflc_u": (_D, [_D]),
            "cflc_output": (ctypes.c_int, [_D, _D, _DP, ctypes.c_char_p]),
            "noise_mix64": (ctypes.c_uint64, [ctypes.c_uint64]),
            "noise_stream_key": (ctypes.c_uint64, [ctypes.c_uint64]),
            "noise_normal": (_D, [ctypes.c_uint64, ctypes.c_uint64, ctypes.c_int]),
            "api_noise_samples": (None, [ctypes.c_uint64, ctypes.c_uint64, ctypes.c_long,
                                         ctypes.c_int, _DP]),
            "api_closed_loop": (ctypes.c_int, [_P, _P, _P, ctypes.c_long, _D, _DP,
                                               ctypes.c_char_p]),
        }
        for name, (restype, argtypes) in signatures.items():
            function = getattr(lib, name)
            function.restype, function.argtypes = restype, argtypes
        self.plant_state_size = lib.api_plant_state_size()

    def _new(self, pointer, message) -> _Handle:
        if not pointer:
            raise ValueError(message.value.decode())
        return _Handle(self.lib, pointer)

    # -- spd5 and dynamics ------------------------------------------------------------------
    def spd5_factor(self, a) -> list[float]:
        out = (_D * 15)()
        self.lib.spd5_factor(_doubles(a), out)
        return list(out)

    def spd5_solve(self, factors, b) -> list[float]:
        out = (_D * 5)()
        self.lib.spd5_solve(_doubles(factors), _doubles(b), out)
        return list(out)

    def spd5_multiply(self, a, x) -> list[float]:
        out = (_D * 5)()
        self.lib.spd5_multiply(_doubles(a), _doubles(x), out)
        return list(out)

    def arm_rows(self, geometry, psi, q1, q2) -> list[float]:
        out = (_D * 18)()
        self.lib.arm_rows(_doubles(geometry), psi, q1, q2, out)
        return list(out)

    def packed_mass(self, rows, h1, h2, masses) -> list[float]:
        out = (_D * 15)()
        self.lib.packed_mass(_doubles(rows), h1, h2, _doubles(masses), out)
        return list(out)

    def quadratic_form(self, packed, x) -> float:
        return self.lib.quadratic_form(_doubles(packed), _doubles(x))

    def cross_flow_drag(self, v, w, half, coeff) -> tuple[float, float]:
        force, moment = _D(), _D()
        self.lib.cross_flow_drag(v, w, half, coeff, ctypes.byref(force), ctypes.byref(moment))
        return force.value, moment.value

    def dynamics(self, params, hydrodynamics: bool = True) -> _Handle:
        return _Handle(self.lib, self.lib.api_dynamics_new(_doubles(field_values(params)),
                                                           int(hydrodynamics)))

    def dynamics_constants(self, dynamics) -> list[float]:
        out = (_D * 42)()
        self.lib.api_dynamics_constants(dynamics.pointer, out)
        return list(out)

    def terms(self, dynamics, q, qd, current=(0.0, 0.0), include_damping=True):
        mass, bias = (_D * 15)(), (_D * 5)()
        self.lib.dynamics_terms(dynamics.pointer, _doubles(q), _doubles(qd), _doubles(current),
                                int(include_damping), mass, bias)
        return list(mass), list(bias)

    def accelerations(self, dynamics, q, qd, tau, current) -> list[float]:
        out = (_D * 5)()
        self.lib.dynamics_accelerations(dynamics.pointer, _doubles(q), _doubles(qd),
                                        _doubles(tau), _doubles(current), out)
        return list(out)

    def body_wrench(self, dynamics, thrust) -> list[float]:
        out = (_D * 3)()
        self.lib.dynamics_body_wrench(dynamics.pointer, _doubles(thrust), out)
        return list(out)

    def kinetic_energy(self, dynamics, q, qd, current) -> float:
        return self.lib.dynamics_kinetic_energy(dynamics.pointer, _doubles(q), _doubles(qd),
                                                _doubles(current))

    def end_effector_kinematics(self, dynamics, q, qd) -> list[float]:
        out = (_D * 16)()
        self.lib.api_end_effector_kinematics(dynamics.pointer, _doubles(q), _doubles(qd), out)
        return list(out)

    def lag_rk4(self, time_constant, h) -> list[float]:
        out = (_D * 10)()
        self.lib.api_lag_rk4(time_constant, h, out)
        return list(out)

    # -- plant ------------------------------------------------------------------------------
    def plant(self, params, settings) -> _Handle:
        message = ctypes.create_string_buffer(_MESSAGE)
        return self._new(self.lib.api_plant_new(_doubles(field_values(params)),
                                                _doubles(field_values(settings)), message),
                         message)

    def plant_set_commands(self, plant, thrust, torque) -> None:
        self.lib.plant_set_commands(plant.pointer, _doubles(thrust), _doubles(torque))

    def plant_step(self, plant, step) -> str | None:
        """None, or the message of the refused step."""
        message = ctypes.create_string_buffer(_MESSAGE)
        return None if self.lib.plant_step(plant.pointer, step, message) else message.value.decode()

    def plant_outputs(self, plant) -> list[float]:
        out = (_D * 31)()
        self.lib.api_plant_outputs(plant.pointer, out)
        return list(out)

    def plant_x(self, plant) -> tuple[float, list[float]]:
        time, x = _D(), (_D * 26)()
        self.lib.api_plant_get_x(plant.pointer, ctypes.byref(time), x)
        return time.value, list(x)

    def plant_set_x(self, plant, x) -> None:
        self.lib.api_plant_set_x(plant.pointer, _doubles(x))

    def plant_rk4(self, plant, x, h) -> list[float]:
        out = (_D * 26)()
        self.lib.api_plant_rk4(plant.pointer, _doubles(x), h, out)
        return list(out)

    def plant_snapshot(self, plant) -> bytes:
        buffer = ctypes.create_string_buffer(self.plant_state_size)
        self.lib.api_plant_snapshot(plant.pointer, buffer)
        return buffer.raw

    def plant_restore(self, plant, snapshot: bytes) -> None:
        self.lib.api_plant_restore(plant.pointer, snapshot)

    # -- trajectory and controllers ---------------------------------------------------------
    def trajectory(self, settings) -> _Handle:
        message = ctypes.create_string_buffer(_MESSAGE)
        return self._new(self.lib.api_trajectory_new(_doubles(field_values(settings)), message),
                         message)

    def desired(self, trajectory, t) -> list[float]:
        out = (_D * 6)()
        self.lib.trajectory_desired(trajectory.pointer, t, out)
        return list(out)

    def controller(self, law: str, law_settings, task_settings, nominal) -> _Handle:
        message = ctypes.create_string_buffer(_MESSAGE)
        return self._new(self.lib.api_controller_new(
            LAWS.index(law), _doubles(field_values(law_settings)),
            _doubles(field_values(task_settings)), _doubles(field_values(nominal)), message),
            message)

    def controller_step(self, controller, desired, measured, step) -> list[float]:
        """thrust (4), torque (2), task force (2), ee measured (2), dist est (2); ValueError
        with the law's message if it refuses."""
        out, message = (_D * 12)(), ctypes.create_string_buffer(_MESSAGE)
        if not self.lib.api_controller_step(controller.pointer, _doubles(desired),
                                            _doubles(measured), step, out, message):
            raise ValueError(message.value.decode())
        return list(out)

    def law_state(self, controller, values=None) -> list[float]:
        out = (_D * 4)()
        self.lib.api_controller_law_state(controller.pointer,
                                          None if values is None else _doubles(values), out)
        return list(out)

    def task_state(self, controller, desired, measured) -> list[float]:
        out = (_D * 70)()
        self.lib.api_task_state(controller.pointer, _doubles(desired), _doubles(measured), out)
        return list(out)

    def task_command(self, controller, force, desired, measured) -> list[float]:
        out = (_D * 11)()
        self.lib.api_task_command(controller.pointer, _doubles(force), _doubles(desired),
                                  _doubles(measured), out)
        return list(out)

    def siflc_minus_u(self, ds) -> float:
        return self.lib.siflc_minus_u(ds)

    def cflc_output(self, e, edot) -> float:
        out, message = _D(), ctypes.create_string_buffer(_MESSAGE)
        if not self.lib.cflc_output(e, edot, ctypes.byref(out), message):
            raise ValueError(message.value.decode())
        return out.value

    # -- noise and the closed loop ------------------------------------------------------------
    def noise_samples(self, key: int, first: int, count: int, channels: int):
        """Samples first .. first + count - 1 as a numpy array (count, channels)."""
        import numpy as np
        out = np.empty((count, channels))
        self.lib.api_noise_samples(key, first, count, channels,
                                   out.ctypes.data_as(_DP))
        return out

    def closed_loop(self, plant, trajectory, controller, n_steps: int, step: float):
        """closed_loop_simulate's rows as a dict of numpy arrays named as simulate's."""
        import numpy as np
        rows = np.empty((n_steps + 1, sum(width for _, width in CLOSED_LOOP_COLUMNS)))
        message = ctypes.create_string_buffer(_MESSAGE)
        if not self.lib.api_closed_loop(plant.pointer, trajectory.pointer, controller.pointer,
                                        n_steps, step, rows.ctypes.data_as(_DP), message):
            raise ValueError(message.value.decode())
        columns, start = {}, 0
        for name, width in CLOSED_LOOP_COLUMNS:
            columns[name] = rows[:, start:start + width]
            start += width
        columns["kinetic_energy"] = columns["kinetic_energy"][:, 0]
        return columns
