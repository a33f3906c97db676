"""Fixed-step co-simulations of the built FMUs, run by the tests' pure-C host
(tests/native/fmi2_host.c, from a bare environment) or by the same loop through FMPy.

A CoSimulation names instances of the built FMUs with their start values, Real connections
and recorded Real variables. Both runners instantiate and initialize every instance at t = 0,
then at each communication point t = k h record a row, copy every connected output to its
input and step every instance in the order given; both return the recorded columns
("instance.variable", plus "time") and the mean cost of one fmi2DoStep per instance and of
one whole communication step, in microseconds.
"""
from __future__ import annotations

import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from auvmslib.interface import CONNECTIONS, CONTROLLER_COMPONENT, PLANT_COMPONENT, \
    TRAJECTORY_COMPONENT
from auvmslib.signals import PLANT_INPUTS, names
from fmu_helpers import RecordedFmu, extracted
from orchestration.bench import C_HOST_SOURCE
from orchestration.paths import fmu_path

HOST_SOURCE = C_HOST_SOURCE   # tests/native/fmi2_host.c
# What a bare host process gets: no Python variables, no LD_PRELOAD, a minimal PATH.
BARE_ENVIRONMENT = ("env", "-i", "PATH=/usr/bin:/bin")
ACTUATOR_COMMANDS = names(PLANT_INPUTS)

# Plant inputs that turn, drive and bend the arm, with sensor noise on (its generator too).
PLANT_STARTS = {"thrust_cmd_1": 6.0, "thrust_cmd_2": 2.0, "thrust_cmd_3": 1.5,
                "tau_cmd_1": 0.4, "tau_cmd_2": -0.2, "noise_enabled": True,
                "noise_pos_std": 0.01, "noise_ang_std": 0.005, "noise_seed": 7}
# Controller inputs: the plant's initial measured state, the desired point 0.11 m away.
CONTROLLER_STARTS = {"x_m": 1.5669872981077808, "y_m": -0.15, "q1_m": 0.5235987755982988,
                     "q2_m": 1.0471975511965976, "xd": 2.6, "yd": 0.45, "vxd": 0.01}

@dataclass
class Instance:
    name: str
    model: str  # the FMU's model name, e.g. "AuvmsPlant"
    starts: dict = field(default_factory=dict)  # variable name -> start value
    unzipped: Path | None = None  # another unpacked copy of the FMU (e.g. a modified one)

    @property
    def directory(self) -> Path:
        return self.unzipped or extracted(fmu_path(self.model))


@dataclass
class CoSimulation:
    instances: list[Instance]
    connections: list[tuple[str, str, str, str]] = field(default_factory=list)
    recorded: list[tuple[str, str]] = field(default_factory=list)  # (instance, variable)
    step: float = 0.01
    steps: int = 100

    def instance(self, name: str) -> Instance:
        return next(i for i in self.instances if i.name == name)


@dataclass
class Results:
    columns: dict[str, np.ndarray]
    do_step_us: dict[str, float]  # instance -> mean microseconds per fmi2DoStep
    step_us: float  # mean microseconds per communication step (exchange and every doStep)


def closed_loop(controller: str, prefix: str = "", steps: int = 100,
                plant_starts: dict | None = None) -> CoSimulation:
    """Plant, trajectory and `controller` (a model name) wired as the contract's connections
    (auvmslib.interface.CONNECTIONS, docs/interfaces.md), instance names prefixed; records
    the desired and the plant's true end effector, the plant's state and the commands."""
    plant, trajectory, law = (prefix + name for name in (PLANT_COMPONENT, TRAJECTORY_COMPONENT,
                                                         CONTROLLER_COMPONENT))
    connections = [(prefix + start, output, prefix + end, input_)
                   for start, output, end, input_ in CONNECTIONS]
    recorded = ([(trajectory, "xd"), (trajectory, "yd")]
                + [(plant, name) for name in ("ee_x", "ee_y", "x", "y", "psi", "q1", "q2")]
                + [(law, name) for name in ACTUATOR_COMMANDS])
    return CoSimulation([Instance(plant, "AuvmsPlant", dict(plant_starts or {})),
                         Instance(trajectory, "TaskTrajectory"), Instance(law, controller)],
                        connections, recorded, steps=steps)


def merged(*simulations: CoSimulation) -> CoSimulation:
    """One co-simulation running all of them side by side (same step and length)."""
    return CoSimulation([i for s in simulations for i in s.instances],
                        [c for s in simulations for c in s.connections],
                        [r for s in simulations for r in s.recorded],
                        simulations[0].step, simulations[0].steps)


def _variables(instance: Instance) -> dict:
    description = read_model_description(str(instance.directory))
    return {v.name: v for v in description.modelVariables}


# -- the C host -------------------------------------------------------------------------
def host_description(simulation: CoSimulation) -> str:
    """The C host's text description of `simulation` (value references resolved)."""
    variables = {i.name: _variables(i) for i in simulation.instances}
    lines = []
    for instance in simulation.instances:
        description = read_model_description(str(instance.directory))
        lines.append(f"instance {instance.name} {instance.directory} "
                     f"{description.coSimulation.modelIdentifier} {description.guid}")
        for name, value in instance.starts.items():
            variable = variables[instance.name][name]
            lines.append(f"{variable.type.lower()} {instance.name} {variable.valueReference} "
                         f"{float(value)!r}")
    for source, output, target, input_ in simulation.connections:
        lines.append(f"connect {source} {variables[source][output].valueReference} "
                     f"{target} {variables[target][input_].valueReference}")
    for instance, name in simulation.recorded:
        lines.append(f"record {instance} {variables[instance][name].valueReference} "
                     f"{instance}.{name}")
    lines += [f"step {simulation.step!r}", f"steps {simulation.steps}"]
    return "\n".join(lines) + "\n"


def run_c_host(host: Path, simulation: CoSimulation, directory: Path,
               check: bool = True) -> subprocess.CompletedProcess | Results:
    """Run `simulation` in the C host from a bare environment. With check=False the
    finished process is returned as it is (for tests of failures)."""
    description, csv = directory / "system.txt", directory / "results.csv"
    description.write_text(host_description(simulation))
    process = subprocess.run([*BARE_ENVIRONMENT, str(host), str(description), str(csv)],
                             capture_output=True, text=True, timeout=600)
    if not check:
        return process
    if process.returncode != 0:
        raise RuntimeError(f"the C host failed ({process.returncode}):\n{process.stderr}")
    return host_results(csv, process.stdout)


def host_results(csv: Path, stdout: str) -> Results:
    """The C host's results: its CSV and the timing lines it printed."""
    table = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    timing = dict(line.split()[1:] for line in stdout.splitlines()
                  if line.startswith("timing "))
    step_us = float(timing.pop("step"))
    return Results({name: table[name] for name in table.dtype.names},
                   {name: float(value) for name, value in timing.items()}, step_us)


# -- one FMU driven through FMPy --------------------------------------------------------
H = 0.01  # s, the communication step of the driven runs
TEN_SECONDS = 1000  # steps
# Parameters that differ from the defaults, so that a fresh instance must take them from a
# saved state (the plant's noise, with its generator, among them).
NON_DEFAULT_PARAMETERS = {
    "AuvmsPlant": {k: v for k, v in PLANT_STARTS.items() if "cmd" not in k},
    "TaskTrajectory": {"profile": 2}, "RsiflcController": {"Gamma": 3.0},
    "CflcController": {"Kc": 6.0}, "SmcController": {"Ks1": 2.5}, "PidController": {"KI": 4.0}}
BASE_INPUTS = {**{k: v for k, v in PLANT_STARTS.items() if "cmd" in k}, **CONTROLLER_STARTS}


def driven_run(fmu: RecordedFmu, first_step: int, steps: int = TEN_SECONDS) -> np.ndarray:
    """Step an initialized instance from step `first_step` on, every input a slow wave around
    its base value (so that the history matters); returns every output after each step."""
    inputs = [v for v in fmu.variables.values() if v.causality == "input"]
    input_references = [v.valueReference for v in inputs]
    base = np.array([BASE_INPUTS.get(v.name, 0.0) for v in inputs])
    phase = np.arange(len(inputs))
    outputs = [v.valueReference for v in fmu.variables.values() if v.causality == "output"]
    rows = []
    for k in range(first_step, first_step + steps):
        fmu.fmu.setReal(input_references, list(base + 0.05 * np.sin(0.7 * k * H + phase)))
        fmu.fmu.doStep(k * H, H)
        rows.append(fmu.fmu.getReal(outputs))
    return np.array(rows)


# -- the same loop through FMPy ---------------------------------------------------------
def run_fmpy(simulation: CoSimulation) -> Results:
    """Run `simulation` in this process through FMPy's FMU2Slave (each instance from its
    unpacked copy, if it names one)."""
    fmus = {i.name: RecordedFmu(fmu_path(i.model), instance_name=i.name,
                                unzip_directory=i.unzipped) for i in simulation.instances}
    try:
        for instance in simulation.instances:
            fmus[instance.name].initialize(**instance.starts)

        def reference(instance, name):
            return [fmus[instance].variables[name].valueReference]
        links = [(fmus[s].fmu, reference(s, o), fmus[t].fmu, reference(t, i))
                 for s, o, t, i in simulation.connections]
        records = [(fmus[i].fmu, reference(i, n)) for i, n in simulation.recorded]
        rows, spent = [], dict.fromkeys(fmus, 0.0)
        h = simulation.step
        started = time.perf_counter()
        for k in range(simulation.steps):
            rows.append([k * h] + [fmu.getReal(vr)[0] for fmu, vr in records])
            for source, output, target, input_ in links:
                target.setReal(input_, source.getReal(output))
            for name, recorded_fmu in fmus.items():
                before = time.perf_counter()
                recorded_fmu.fmu.doStep(k * h, h)
                spent[name] += time.perf_counter() - before
        elapsed = time.perf_counter() - started
        rows.append([simulation.steps * h] + [fmu.getReal(vr)[0] for fmu, vr in records])
    finally:
        for recorded_fmu in fmus.values():
            recorded_fmu.close()
    table = np.array(rows)
    names = ["time"] + [f"{i}.{n}" for i, n in simulation.recorded]
    return Results({name: table[:, j] for j, name in enumerate(names)},
                   {name: 1e6 * seconds / simulation.steps for name, seconds in spent.items()},
                   1e6 * elapsed / simulation.steps)
