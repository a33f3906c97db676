"""The project's FMUs and systems as data (docs/interfaces.md): the six models, the
controller registry, the configurations (the systems the orchestration runs: a controller
and the values its system gives its FMU's parameters), the components and connections of a
system, its default experiment and parameter sets, and every FMU's complete, ordered
variable table.

fmu_variables(model_name) is the one definition of an FMU's variables: name, type,
causality, variability, start value, unit, description and the requirement on a value set.
The pythonfmu adapters declare exactly these variables in this order (pythonfmu numbers them
in declaration order, so a variable's value reference is its index in the table), the
factories (auvmslib.factories) accept exactly these parameters, and a native FMU's
modelDescription and C variable table can be generated from it. Signals come from
auvmslib.signals, parameters from the settings dataclasses of the model library.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cache

from .control import COMMAND_LIMIT_PARAMETERS, NOMINAL_MODEL_PARAMETERS, TaskControlSettings
from .controllers import CflcLaw, PidLaw, RsiflcLaw, SmcLaw
from .parameters import FINITE, NONNEGATIVE, POSITIVE, PlantParameters
from .plant import PlantSettings
from .signals import (CONTROLLER_INPUTS, CONTROLLER_OUTPUTS, PLANT_INPUTS, PLANT_MEASURED,
                      PLANT_OUTPUTS, TRAJECTORY_OUTPUTS, UNIT_DEFINITIONS)
from .trajectory import TrajectorySettings
from .tuning import TUNED_PID_POLE, tuned_pid_gains


@dataclass(frozen=True)
class Model:
    """An FMU: its model name (= the adapter's class name and the modelIdentifier), the
    modelDescription's description, and its pythonfmu adapter script (from the project
    root)."""

    name: str
    description: str
    adapter: str


@dataclass(frozen=True)
class Controller:
    """One controller of the registry: its key (command line, result names), its FMU, its
    control law (a class of auvmslib.controllers), how figures and tables label and colour
    it."""

    key: str
    model: Model
    law: type
    label: str
    colour: str


PLANT = Model("AuvmsPlant", "Planar autonomous underwater vehicle-manipulator system (3-DOF "
              "vehicle, 2-link arm) with actuator, sensor and fluid dynamics",
              "fmus/plant/AuvmsPlant.py")
TRAJECTORY = Model("TaskTrajectory", "Desired end-effector trajectory of the planar AUVMS: "
                   "the loop of Londhe et al. 2016, eqs. (47)-(48), a circle or a set point",
                   "fmus/trajectory/TaskTrajectory.py")


def _controller(key: str, name: str, law: type, label: str, colour: str, kind: str,
                equations: str) -> Controller:
    description = (f"{kind} task-space controller of the planar AUVMS end effector (Londhe et "
                   f"al. 2016, {equations})")
    return Controller(key, Model(f"{name}Controller", description,
                                 f"fmus/controller/{name}/{name}Controller.py"),
                      law, label, colour)


# The registry, in the order the command line runs and lists them.
CONTROLLERS: dict[str, Controller] = {c.key: c for c in (
    _controller("rsiflc", "Rsiflc", RsiflcLaw, "RSIFLC", "tab:red",
                "Robust single-input fuzzy logic", "eqs. 24, 27, 35, 36"),
    _controller("cflc", "Cflc", CflcLaw, "CFLC", "tab:blue", "Conventional two-input fuzzy logic",
                "eq. 49"),
    _controller("smc", "Smc", SmcLaw, "SMC", "tab:green", "Sliding-mode", "eq. 51"),
    _controller("pid", "Pid", PidLaw, "PID", "tab:orange", "PID", "eq. 50"),
)}
MODELS: dict[str, Model] = {m.name: m for m in (
    PLANT, TRAJECTORY, *(c.model for c in CONTROLLERS.values()))}


@dataclass(frozen=True)
class Configuration:
    """A system of the project (build/ssp/auvms_<key>.ssp): a controller of the registry, the
    values its system gives the controller FMU's parameters on top of every parameter set
    (none for the paper's four), and how figures and tables label and colour it."""

    key: str
    controller: Controller
    label: str
    colour: str
    parameters: tuple[tuple[str, float], ...] = ()


# The systems, in the order the command line runs and lists them: each controller as the
# paper gives it, then the PID tuned for this plant by a stated method (auvmslib.tuning: a
# triple pole at -TUNED_PID_POLE on the geometric-mean task inertia), a second PID row beside
# the paper's gains: the same FMU, its own system.
PID_TUNED = "pid_tuned"
CONFIGURATIONS: dict[str, Configuration] = {
    **{c.key: Configuration(c.key, c, c.label, c.colour) for c in CONTROLLERS.values()},
    PID_TUNED: Configuration(PID_TUNED, CONTROLLERS["pid"], "PID (tuned)", "tab:purple",
                             tuple(sorted(tuned_pid_gains(pole=TUNED_PID_POLE).items())))}


def label(system: str) -> str:
    """How figures and tables name a system: its configuration's label, else the name
    itself (a user's system)."""
    return CONFIGURATIONS[system].label if system in CONFIGURATIONS else system


def colour(system: str) -> str | None:
    """The system's colour in every figure (None, the default cycle, for others)."""
    return CONFIGURATIONS[system].colour if system in CONFIGURATIONS else None


def controller_of_model(model_name: str) -> Controller:
    """The registry entry whose FMU is `model_name`."""
    for controller in CONTROLLERS.values():
        if controller.model.name == model_name:
            return controller
    raise KeyError(f"{model_name!r} is not a controller FMU (controllers: "
                   f"{', '.join(c.model.name for c in CONTROLLERS.values())})")


# -- systems ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Component:
    """A component of a system: its name in the SSP system and its FMU."""

    name: str
    model: Model


@dataclass(frozen=True)
class Experiment:
    """The paper's run: its default experiment, in every FMU and SSP system."""

    start: float
    stop: float
    step: float


DEFAULT_EXPERIMENT = Experiment(start=0.0, stop=180.0, step=0.01)
TRAJECTORY_COMPONENT, CONTROLLER_COMPONENT, PLANT_COMPONENT = "trajectory", "controller", "plant"
# The connections of the contract: names match across components.
CONNECTIONS: tuple[tuple[str, str, str, str], ...] = (
    *[(TRAJECTORY_COMPONENT, s.name, CONTROLLER_COMPONENT, s.name) for s in TRAJECTORY_OUTPUTS],
    *[(PLANT_COMPONENT, s.name, CONTROLLER_COMPONENT, s.name) for s in PLANT_MEASURED],
    *[(CONTROLLER_COMPONENT, s.name, PLANT_COMPONENT, s.name) for s in PLANT_INPUTS])
# The systems' parameter sets (ssp/parameter_sets/<component>.<set>.ssv): none of the
# paper's disturbances, and the paper's Section V-C scenario. An archive holds <set>.ssd for
# each, binding that set only; its SystemStructure.ssd binds the default set, the scenario
# users run (orchestration/ssp/builder.py).
# Then the conditions that judge the paper's claims (orchestration/conditions.py, which
# writes their files from the paper's): its uncertainties without sensor noise; its noise
# without the bias (zero mean, same std); every model coefficient off by its own seeded
# random factor (model seed 1; plant as without noise); an initial end-effector error of
# 0.05 m per axis (plant as without noise).
NOMINAL_SCENARIO, PAPER_SCENARIO = "nominal", "paper"
PAPER_NO_NOISE, PAPER_ZERO_MEAN_NOISE = "paper_no_noise", "paper_zero_mean_noise"
RANDOM_MODEL, INITIAL_ERROR = "random_model", "initial_error"
PARAMETER_SETS = (NOMINAL_SCENARIO, PAPER_SCENARIO, PAPER_NO_NOISE, PAPER_ZERO_MEAN_NOISE,
                  RANDOM_MODEL, INITIAL_ERROR)
# The sets the paper states; the others differ from `paper` in values only, so the regression
# references and the tests of other engines use these two.
PAPER_PARAMETER_SETS = (NOMINAL_SCENARIO, PAPER_SCENARIO)
DEFAULT_PARAMETER_SET = PAPER_SCENARIO


def system_components(system: str) -> tuple[Component, ...]:
    """The components of the system of the configuration `system` (a controller's key for
    the paper's four), in SSD order."""
    return (Component(TRAJECTORY_COMPONENT, TRAJECTORY),
            Component(CONTROLLER_COMPONENT, CONFIGURATIONS[system].controller.model),
            Component(PLANT_COMPONENT, PLANT))


_COMPONENT_OUTPUTS = {TRAJECTORY_COMPONENT: TRAJECTORY_OUTPUTS,
                      CONTROLLER_COMPONENT: CONTROLLER_OUTPUTS, PLANT_COMPONENT: PLANT_OUTPUTS}


def column(component: str, output: str) -> str:
    """'component.output', the name of an output in the results of a run of a system;
    KeyError unless the component's FMU has that output."""
    if output not in {s.name for s in _COMPONENT_OUTPUTS[component]}:
        raise KeyError(f"'{output}' is not an output of the {component} component")
    return f"{component}.{output}"


# -- variable tables -------------------------------------------------------------------------
TYPES = ("Real", "Integer", "Boolean")
CAUSALITIES = ("input", "output", "parameter")
VARIABILITIES = ("continuous", "discrete", "fixed")
REQUIREMENTS = (FINITE, POSITIVE, NONNEGATIVE)


@dataclass(frozen=True)
class VariableSpec:
    """One variable of an FMU. `start` is the value it has before the host sets it (for an
    output: before the FMU first computes it; FMI 2.0 declares no start for outputs), `unit`
    is "" for none, `requirement` what a Real set must meet (auvmslib.parameters), `minimum`
    and `maximum` the range of an Integer (None: the whole fmi2Integer range)."""

    name: str
    type: str
    causality: str
    variability: str
    start: float | int | bool
    unit: str
    description: str
    requirement: str = FINITE
    minimum: int | None = None
    maximum: int | None = None

    def __post_init__(self):
        for value, allowed in ((self.type, TYPES), (self.causality, CAUSALITIES),
                               (self.variability, VARIABILITIES),
                               (self.requirement, REQUIREMENTS)):
            if value not in allowed:
                raise ValueError(f"variable {self.name}: {value!r} is not one of {allowed}")
        if self.unit and self.unit not in UNIT_DEFINITIONS:
            raise ValueError(f"variable {self.name}: unit {self.unit!r} has no definition in "
                             "UNIT_DEFINITIONS")

    @property
    def declared_start(self):
        """The start value the modelDescription declares (None for an output)."""
        return None if self.causality == "output" else self.start


def signal_variables(signals, causality: str) -> tuple[VariableSpec, ...]:
    """Signals as Real inputs or outputs."""
    return tuple(VariableSpec(s.name, "Real", causality, "continuous", 0.0, s.unit,
                              s.description) for s in signals)


def parameter_variable(name: str, start, unit: str = "", description: str = "",
                       requirement: str = FINITE,
                       limits: tuple[int, int] | None = None) -> VariableSpec:
    """A parameter, typed by its start value (bool: Boolean, int: Integer, float: Real);
    `limits` (minimum, maximum) of an Integer."""
    kind = "Boolean" if isinstance(start, bool) else "Integer" if isinstance(start, int) \
        else "Real"
    minimum, maximum = limits or (None, None)
    return VariableSpec(name, kind, "parameter", "fixed", start, unit, description,
                        requirement, minimum, maximum)


def _field_parameters(field_list, prefix=lambda name: "") -> tuple[VariableSpec, ...]:
    """Parameters from param_field fields; `prefix(name)` begins each description."""
    return tuple(parameter_variable(f.name, f.default, f.metadata["unit"],
                                    prefix(f.name) + f.metadata["description"],
                                    f.metadata["requirement"], f.metadata.get("limits"))
                 for f in field_list)


def plant_parameters() -> tuple[VariableSpec, ...]:
    """The plant FMU's parameters: its scenario settings, then the physical parameters."""
    return _field_parameters(fields(PlantSettings)) + _field_parameters(fields(PlantParameters))


def trajectory_parameters() -> tuple[VariableSpec, ...]:
    return _field_parameters(fields(TrajectorySettings))


def controller_parameters(law: type) -> tuple[VariableSpec, ...]:
    """A controller FMU's parameters: its law's gains (law.Settings), the settings every
    controller shares, and the plant parameters of its nominal model and command limits."""
    nominal = [f for f in fields(PlantParameters) if f.name in NOMINAL_MODEL_PARAMETERS]
    return (_field_parameters(fields(law.Settings)) + _field_parameters(fields(TaskControlSettings))
            + _field_parameters(nominal, lambda name: "command limit: "
                                if name in COMMAND_LIMIT_PARAMETERS else "nominal model: "))


@cache
def fmu_variables(model_name: str) -> tuple[VariableSpec, ...]:
    """Every variable of the FMU `model_name`, in declaration (= value reference) order:
    inputs, outputs, parameters."""
    if model_name == PLANT.name:
        return (signal_variables(PLANT_INPUTS, "input") + signal_variables(PLANT_OUTPUTS, "output")
                + plant_parameters())
    if model_name == TRAJECTORY.name:
        return signal_variables(TRAJECTORY_OUTPUTS, "output") + trajectory_parameters()
    return (signal_variables(CONTROLLER_INPUTS, "input")
            + signal_variables(CONTROLLER_OUTPUTS, "output")
            + controller_parameters(controller_of_model(model_name).law))


def parameter_names(variables) -> frozenset[str]:
    """The names of the parameters among `variables`."""
    return frozenset(v.name for v in variables if v.causality == "parameter")
