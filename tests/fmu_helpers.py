"""Run a built FMU through FMPy's FMU2Slave with a logger that records every message.

    with RecordedFmu(fmu_path("AuvmsPlant")) as plant:
        plant.initialize(m_v=160.0)
        plant.set(thrust_cmd_1=5.0)
        plant.fmu.doStep(0.0, 0.01)
        print(plant.get("x"), plant.messages)

Each FMU file is extracted once per process (and per build of it); instances are freed on
leaving the `with` block.
"""
from __future__ import annotations

import atexit
import shutil
import tempfile
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

STATUS_ERROR = 3
STATUS_FATAL = 4

_extracted: dict[tuple, Path] = {}
# FMPy's logger proxy calls the logger registered last in the process, also for FMUs
# instantiated with FMPy's default callbacks: every registered logger must outlive them.
_registered_callbacks: list = []


@dataclass(frozen=True)
class LogMessage:
    instance: str
    status: int
    category: str | None
    text: str


class InstantiationFailed(RuntimeError):
    """fmi2Instantiate returned NULL; `messages` holds what the FMU logged."""

    def __init__(self, fmu: Path, messages: list[LogMessage]):
        super().__init__(f"fmi2Instantiate of {fmu} failed: "
                         + " | ".join(m.text for m in messages))
        self.messages = messages


def extracted(fmu: Path) -> Path:
    """The directory the FMU file is unpacked in (unpacked anew when the file changed)."""
    stat = Path(fmu).stat()
    key = (str(Path(fmu).resolve()), stat.st_mtime_ns, stat.st_size)
    if key not in _extracted:
        directory = Path(tempfile.mkdtemp(prefix=f"{Path(fmu).stem}-"))
        atexit.register(shutil.rmtree, directory, ignore_errors=True)
        _extracted[key] = Path(extract(str(fmu), unzipdir=str(directory)))
    return _extracted[key]


class RecordedFmu:
    """One co-simulation instance of `fmu` whose log messages land in self.messages.

    `unzip_directory` overrides where the FMU is unpacked (e.g. a damaged copy). Instances
    alive at the same time need distinct names: FMPy's logger proxy calls only the logger
    registered last in the process, which routes each message by its instance name."""

    _alive: dict[str, "RecordedFmu"] = {}

    def __init__(self, fmu: Path, instance_name: str = "instance", logging_on: bool = False,
                 unzip_directory: Path | None = None):
        self.messages: list[LogMessage] = []
        self.instance_name = instance_name
        self.fmu_path = Path(fmu)
        self.directory = directory = unzip_directory or extracted(fmu)
        description = read_model_description(str(directory))
        self.variables = {v.name: v for v in description.modelVariables}
        self._callbacks = fmi2CallbackFunctions()  # FMPy keeps only a pointer: hold it
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._record)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self._callbacks))  # formats the variadic message for Python
        _registered_callbacks.append(self._callbacks)
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=str(directory),
                             modelIdentifier=description.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        try:
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        except Exception:
            self.fmu.freeLibrary()
            raise InstantiationFailed(fmu, self.messages) from None
        self._alive[instance_name] = self

    def _record(self, environment, instance, status, category, message):
        name = instance.decode()
        self._alive.get(name, self).messages.append(
            LogMessage(name, status, category.decode() if category else None, message.decode()))

    def errors(self) -> list[LogMessage]:
        return [m for m in self.messages if m.status >= STATUS_ERROR]

    def initialize(self, start_time: float = 0.0, **parameters) -> None:
        """setupExperiment, enter initialization mode, set `parameters`, exit it."""
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**parameters)
        self.fmu.exitInitializationMode()

    def set(self, **values) -> None:
        """Set variables by name, each with the FMI setter of its type, one call each."""
        for name, value in values.items():
            variable = self.variables[name]
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                      "Boolean": self.fmu.setBoolean}[variable.type]
            setter([variable.valueReference], [value])

    def get(self, *names) -> list:
        getters = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                   "Boolean": self.fmu.getBoolean}
        return [getters[self.variables[n].type]([self.variables[n].valueReference])[0]
                for n in names]

    def close(self) -> None:
        self._alive.pop(self.instance_name, None)
        self.fmu.freeInstance()  # also unloads the library

    def __enter__(self) -> "RecordedFmu":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()
