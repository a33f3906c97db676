"""Robustness studies (sweeps): what a study is, how it expands into runs, how runs are keyed,
and the presets of the paper's Figs. 15 and 16.

A study = one or more SSP systems (a controller each) x a scenario (parameter set) x the
Cartesian product of its axes x noise seeds. An axis is either a plain parameter
(`--param controller.Kc=0.05,1,10`, the value goes to that SSP path) or a preset's axis (its
value is mapped to one or more parameters per controller, e.g. the Kc preset sets the PID's
KP, KI and KD). Every run is fully described by a `RunSpec` (picklable, self-contained), keyed
by a hash of everything that determines its result (`run_key`).

Value syntax of `--param PATH=VALUES`:
  a,b,c            a list of numbers (or true/false for Boolean parameters)
  lin:A:B:N        N evenly spaced values from A to B (both included)
  log:A:B:N        N logarithmically spaced values from A to B (A, B > 0; both included)
Generated values are rounded to 12 significant digits so that keys are stable. Several
--param give the Cartesian product; `--seeds N` (1..N), `--seeds A-B` or `--seeds a,b,c` set
plant.noise_seed (the Monte Carlo repetitions). Every value is typed by the FMU variable it
sets, with the parser of `run --set` (orchestration/ssp/reader.py typed_value), and a study
has at most MAX_RUNS runs (counted before anything is expanded).

Execution is in orchestration/sweep_exec.py, tables and figures in orchestration/sweep_report.py;
the command line (orchestration/cli.py) runs a study with both.
"""
from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from auvmslib.interface import CONFIGURATIONS, PID_TUNED, PLANT_COMPONENT
from auvmslib.tuning import geometric_mean_inertia, pole_placement_pid, rest_configuration, \
    task_inertia
from auvmslib.parameters import PlantParameters

from orchestration.conditions import HARD_SPREADS, random_model_overrides
from orchestration.errors import UsageError
from orchestration.metrics import METRIC_COLUMNS, check_sampling
from orchestration.paths import SWEEPS_DIR
from orchestration.runs import named_systems, open_system
from orchestration.ssp.master import check_override, plan_run

SEED_PATH = f"{PLANT_COMPONENT}.noise_seed"
# A list of positive values spanning at least this ratio is drawn on a log axis.
LOG_AXIS_RATIO = 20.0
KEY_VERSION = 1
MAX_RUNS = 100_000


@dataclass(frozen=True)
class Axis:
    """One swept dimension: `name` (an SSP path for --param, a preset's axis name otherwise),
    its values in order, whether they are log-spaced (log x-axis), a label for figures, and
    for a list the texts as given (typed by the FMU variable when the study is expanded)."""

    name: str
    values: tuple
    log: bool
    label: str
    texts: tuple | None = None

    @property
    def column(self) -> str:
        return f"axis:{self.name}"


def _number(text: str, context: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"{context}: '{text}' is not a number") from None
    if not math.isfinite(value):
        raise UsageError(f"{context}: '{text}' is not a finite number")
    return value


def _clean(value: float) -> float | int:
    value = float(f"{value:.12g}")
    return value


def parse_values(text: str, context: str) -> tuple[tuple, bool]:
    """(values, log_spaced) of a value spec (module docstring); list items exactly as given
    (_provisional)."""
    text = text.strip()
    if not text:
        raise UsageError(f"{context}: no values (give a,b,c or lin:A:B:N or log:A:B:N)")
    kind, _, rest = text.partition(":")
    if kind in ("lin", "log") and rest:
        parts = rest.split(":")
        if len(parts) != 3:
            raise UsageError(f"{context}: '{text}' must be {kind}:START:STOP:COUNT")
        start, stop = (_number(p, context) for p in parts[:2])
        count = _number(parts[2], context)
        if not count.is_integer():
            raise UsageError(f"{context}: the count '{parts[2]}' in '{text}' is not a whole "
                             "number")
        count = int(count)
        if count < 1:
            raise UsageError(f"{context}: '{text}' is an empty range (count {count}; it must "
                             "be >= 1)")
        if count > MAX_RUNS:
            raise UsageError(f"{context}: '{text}' has {count} values, more than a study may "
                             f"run ({MAX_RUNS})")
        if kind == "log" and (start <= 0 or stop <= 0):
            raise UsageError(f"{context}: '{text}': a log range needs START and STOP > 0")
        if count == 1:
            if start != stop:
                raise UsageError(f"{context}: '{text}' has one value but START != STOP")
            return (_clean(start),), False
        if kind == "lin":
            values = [start + (stop - start) * i / (count - 1) for i in range(count)]
        else:
            ratio = math.log(stop / start)
            values = [start * math.exp(ratio * i / (count - 1)) for i in range(count)]
        values[0], values[-1] = start, stop
        return tuple(_clean(v) for v in values), kind == "log"
    values = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            raise UsageError(f"{context}: '{text}' has an empty item")
        values.append(_provisional(item))
    if len(set(values)) != len(values):
        raise UsageError(f"{context}: '{text}' repeats a value")
    numbers = [v for v in values if isinstance(v, float)]
    log = (len(numbers) == len(values) >= 3 and min(numbers) > 0
           and max(numbers) / min(numbers) >= LOG_AXIS_RATIO)
    return tuple(values), log


def _provisional(item: str):
    """A list item as a number or bool where it reads as one (for figures and the log-axis
    rule), else as its text: the FMU variable's type decides (typed_value, at expand)."""
    if item.lower() in ("true", "false"):
        return item.lower() == "true"
    try:
        number = float(item)
    except ValueError:
        return item
    return number if math.isfinite(number) else item


def parse_param(text: str) -> Axis:
    """`component.variable=VALUES` -> Axis (the path is checked later, against the systems)."""
    path, sep, spec = text.partition("=")
    path = path.strip()
    if not sep or "." not in path:
        raise UsageError(f"--param '{text}' is not of the form component.variable=VALUES")
    values, log = parse_values(spec, f"--param {path}")
    kind, _, rest = spec.strip().partition(":")
    generated = kind in ("lin", "log") and rest
    return Axis(path, values, log, path,
                None if generated else tuple(i.strip() for i in spec.split(",")))


def parse_seeds(text: str) -> tuple[int, ...]:
    """'N' -> 1..N, 'A-B' -> A..B, 'a,b,c' -> those."""
    context = f"--seeds '{text}'"

    def integer(part: str) -> int:
        try:
            return int(part)
        except ValueError:
            raise UsageError(f"{context}: '{part}' is not a whole number") from None
    too_many = UsageError(f"{context}: more seeds than a study may run ({MAX_RUNS})")
    text = text.strip()
    if "," in text:
        seeds = tuple(integer(p.strip()) for p in text.split(","))
        if len(seeds) > MAX_RUNS:
            raise too_many
    elif "-" in text.lstrip("-"):
        first, _, last = text[1:].partition("-") if text.startswith("-") else \
            text.partition("-")
        a, b = integer(("-" if text.startswith("-") else "") + first), integer(last)
        if b < a:
            raise UsageError(f"{context} is an empty range")
        if b - a + 1 > MAX_RUNS:
            raise too_many
        seeds = tuple(range(a, b + 1))
    else:
        n = integer(text)
        if n < 1:
            raise UsageError(f"{context}: the number of seeds must be >= 1")
        if n > MAX_RUNS:
            raise too_many
        seeds = tuple(range(1, n + 1))
    if len(set(seeds)) != len(seeds):
        raise UsageError(f"{context} repeats a seed")
    return seeds


# -- presets ---------------------------------------------------------------------------------
Mapping_ = Callable[[float], dict[str, float]]


@dataclass(frozen=True)
class Preset:
    """A paper figure: an axis whose value each controller maps to its own parameters
    (`mapping[controller]` is a function value -> {path: value}, or a string saying why that
    controller has no analogue), the paper's claim and the range it is made on."""

    name: str
    figure: str
    axis: Axis
    mapping: Mapping[str, Mapping_ | str]
    claim: str
    claim_range: tuple[float, float]
    seeds: int = 3


def _scaled(**nominal: float) -> Mapping_:
    """Each controller.<name> = nominal * value / 5 (the RSIFLC's nominal Kc is 5)."""
    return lambda value: {f"controller.{name}": _clean(base * value / 5.0)
                          for name, base in nominal.items()}


def _direct(name: str) -> Mapping_:
    return lambda value: {f"controller.{name}": value}


def _tuned_pid_pole(value: float) -> dict[str, float]:
    """The tuned PID's method (auvmslib.tuning) with its triple pole at -value: the PID with
    the closed-loop bandwidth of an RSIFLC whose Lambda is value."""
    inertia = geometric_mean_inertia(task_inertia(PlantParameters(), rest_configuration()))
    return {f"controller.{name}": _clean(gain)
            for name, gain in pole_placement_pid(inertia, value).items()}


def _plant(name: str) -> Mapping_:
    return lambda value: {f"{PLANT_COMPONENT}.{name}": value}


def _random_model(spreads=None) -> Mapping_:
    return lambda value: random_model_overrides(int(value), spreads)


_TUNED = dict(CONFIGURATIONS[PID_TUNED].parameters)
_NO_ESTIMATOR = ("has no disturbance estimator, so nothing corresponds to Gamma (only the "
                 "RSIFLC has one; the tuned PID's integral gain stands in for it); sweep one "
                 "of its own parameters with --param instead")
_LAGS_CLAIM = ("the paper gives no actuator lags: its results should hold for the lag "
               "chosen here (0.05 s for the joint motors, 0.1 s for the thrusters) and below")
_NO_SLOPE = ("has no separate error-dynamics slope: {detail}; sweep those with --param instead")

PRESETS = {
    "kc": Preset(
        "kc", "Fig. 15(a): task-error norm against the gain Kc",
        Axis("Kc", (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 80.0), True,
             "Kc (RSIFLC, CFLC); other controllers: their feedback gains x Kc / 5"),
        {"rsiflc": _direct("Kc"), "cflc": _direct("Kc"),
         "smc": _scaled(Ks1=2.0, Ks2=3.0), "pid": _scaled(KP=2.5, KI=3.5, KD=1.0),
         PID_TUNED: _scaled(**_TUNED)},
        "similar control performance for Kc from 0.05 to 80", (0.05, 80.0)),
    "gamma": Preset(
        "gamma", "Fig. 15(b): task-error norm against the estimator gain Gamma",
        Axis("Gamma", (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0), True,
             "Gamma (RSIFLC); tuned PID: its integral gain KI x Gamma / 2"),
        {"rsiflc": _direct("Gamma"), "cflc": "CFLC " + _NO_ESTIMATOR,
         "smc": "SMC " + _NO_ESTIMATOR, "pid": "PID " + _NO_ESTIMATOR,
         PID_TUNED: lambda value: {"controller.KI": _clean(_TUNED["KI"] * value / 2.0)}},
        "control performance almost the same for Gamma from 0.05 to 50", (0.05, 50.0)),
    "lambda": Preset(
        "lambda", "Fig. 16(a): task-error norm against the gain Lambda",
        Axis("Lambda", (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0), False,
             "Lambda (RSIFLC); SMC: sliding-surface slope lambda; tuned PID: its triple pole"),
        {"rsiflc": _direct("Lambda"), "smc": _direct("sliding_lambda"),
         PID_TUNED: _tuned_pid_pole,
         "cflc": "CFLC " + _NO_SLOPE.format(detail="its switching line is set by the ratio "
                                             "edot_scale / e_scale, which also scales its gain"),
         "pid": "PID " + _NO_SLOPE.format(detail="its slope KP / KD cannot change without "
                                           "changing its gains")},
        "satisfactory for Lambda from 2 to 10; the error grows beyond 10", (2.0, 10.0)),
    "inertia": Preset(
        "inertia", "Fig. 16(b): task-error norm against the model (inertia) error",
        Axis("inertia_error_pct", tuple(float(p) for p in range(20, 75, 5)), False,
             "model error (%): controller.model_scale = 1 - error / 100"),
        {c: (lambda value: {"controller.model_scale": _clean(1.0 - value / 100.0)})
         for c in CONFIGURATIONS},
        "good performance even with a 70 % error in the inertia matrix", (20.0, 70.0)),
    # Robustness studies beyond the paper's figures (issue 14); their scenarios have no noise,
    # so one seed each (-s paper_no_noise, or random_model for the Monte Carlo).
    "montecarlo": Preset(
        "montecarlo", "Monte Carlo over random model errors (every coefficient x/ 1.3, "
        "geometry x/ 1.05)",
        Axis("model_seed", tuple(float(s) for s in range(1, 21)), False,
             "model seed (orchestration/conditions.py: random_model_overrides)"),
        {c: _random_model() for c in CONFIGURATIONS},
        "poor knowledge of the system model matrices is sufficient (Conclusion 4)",
        (1.0, 20.0), seeds=1),
    "montecarlo-hard": Preset(
        "montecarlo-hard", "Monte Carlo over random model errors (inertia, added mass and "
        "damping x/ 2, geometry x/ 1.05)",
        Axis("model_seed", tuple(float(s) for s in range(1, 11)), False,
             "model seed (random_model_overrides, spreads x/ 2)"),
        {c: _random_model(HARD_SPREADS) for c in CONFIGURATIONS},
        "poor knowledge of the system model matrices is sufficient (Conclusion 4)",
        (1.0, 10.0), seeds=1),
    "t-motor": Preset(
        "t-motor", "Joint-motor lag: task-error norm against T_motor",
        Axis("T_motor", (0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15, 0.2), False,
             "joint-motor time constant T_motor (s)"),
        {c: _plant("T_motor") for c in CONFIGURATIONS}, _LAGS_CLAIM, (0.0, 0.05), seeds=1),
    "t-thruster": Preset(
        "t-thruster", "Thruster lag: task-error norm against T_thruster",
        Axis("T_thruster", (0.0, 0.05, 0.1, 0.15, 0.2, 0.3), False,
             "thruster time constant T_thruster (s)"),
        {c: _plant("T_thruster") for c in CONFIGURATIONS}, _LAGS_CLAIM, (0.0, 0.1), seeds=1),
}
PRESET_ALIASES = {"fig15a": "kc", "fig15b": "gamma", "fig16a": "lambda", "fig16b": "inertia"}


def preset(name: str) -> Preset:
    name = PRESET_ALIASES.get(name.lower(), name.lower())
    if name not in PRESETS:
        raise UsageError(f"unknown preset '{name}' (presets: {', '.join(PRESETS)}; aliases "
                         f"{', '.join(PRESET_ALIASES)})")
    return PRESETS[name]


# -- runs ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs (sent to a worker as is) and its key."""

    key: str
    study: str
    system: str                 # the system's name, normally the controller
    ssp: str                    # path of the .ssp archive or folder
    scenario: str
    stop_time: float
    step: float
    axes: tuple                 # ((axis name, value), ...)
    seed: int | None
    overrides: tuple            # ((SSP path, value), ...), sorted by path
    digest: str = ""            # ssp_digest of the system
    allow_external_sources: bool = False

    def as_dict(self) -> dict:
        return {"key": self.key, "study": self.study, "system": self.system, "ssp": self.ssp,
                "ssp_digest": self.digest,
                "scenario": self.scenario, "stop_time": self.stop_time, "step": self.step,
                "axes": list(self.axes), "seed": self.seed, "overrides": list(self.overrides),
                "allow_external_sources": self.allow_external_sources}


def ssp_digest(path: str | Path) -> str:
    """SHA-256 of an .ssp archive's bytes (of every file's relative path and bytes, for an
    unpacked folder): a rebuilt FMU is a different system, whose runs are new runs."""
    path = Path(path)
    digest = hashlib.sha256()
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    for file in files:
        if path.is_dir():
            digest.update(str(file.relative_to(path)).encode() + b"\0")
        with open(file, "rb") as stream:
            for block in iter(lambda: stream.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


def run_key(system: str, ssp: str, scenario: str, stop_time: float, step: float,
            overrides: Mapping[str, object], digest: str = "") -> str:
    """Hash of what determines a run's result: the system (its name, its archive's file name
    and content digest, not its folder, so a moved checkout resumes), scenario, stop time,
    step and every parameter override including the seed. Values are normalized by their FMU
    type beforehand."""
    document = {"v": KEY_VERSION, "system": system, "ssp": Path(ssp).name, "digest": digest,
                "scenario": scenario, "stop_time": repr(float(stop_time)),
                "step": repr(float(step)),
                "parameters": {k: repr(v) for k, v in sorted(overrides.items())}}
    text = json.dumps(document, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass
class Study:
    name: str
    scenario: str
    systems: dict[str, Path]            # system name -> .ssp
    axes: list[Axis]
    seeds: tuple[int, ...] | None
    fixed: dict[str, object] = field(default_factory=dict)     # --set overrides
    stop_time: float | None = None
    step: float | None = None
    preset: Preset | None = None
    output: Path | None = None
    allow_external_sources: bool = False

    @property
    def folder(self) -> Path:
        return Path(self.output) if self.output else SWEEPS_DIR / self.name

    def overrides_for(self, system: str, point: Sequence) -> dict[str, object]:
        """Parameter overrides of one axis point (without the seed) for one system, untyped:
        the texts as given (--set, lists) or numbers (ranges, presets)."""
        values = dict(self.fixed)
        for axis, value in zip(self.axes, point):
            if self.preset is not None and axis is self.preset.axis:
                values.update(self.preset.mapping[system](value))
            elif axis.texts is not None:
                values[axis.name] = axis.texts[axis.values.index(value)]
            else:
                values[axis.name] = value
        return values

    def points(self) -> list[tuple]:
        return list(itertools.product(*(a.values for a in self.axes)))

    @property
    def run_count(self) -> int:
        """Counted, not listed: a study too large to list is refused by its count."""
        return len(self.systems) * math.prod(len(a.values) for a in self.axes) * \
            len(self.seeds or (None,))


def _preset_or_refuse(chosen: Preset, controllers: Sequence[str]) -> None:
    for controller in controllers:
        reason = chosen.mapping.get(controller)
        if reason is None or isinstance(reason, str):
            raise UsageError(f"preset '{chosen.name}' for controller '{controller}': "
                             f"{reason or 'no analogous parameter'}")


def define_study(args, systems: dict[str, Path] | None = None) -> Study:
    """The study the command line asks for (checks what can be checked without the FMUs), of
    `systems` (name -> .ssp; default: those of -c or --ssp)."""
    axes = [parse_param(text) for text in (args.param or [])]
    chosen = preset(args.preset) if args.preset else None
    if getattr(args, "ssp", None) and chosen is not None:
        raise UsageError("presets map their parameter per controller: use --param with "
                         "--ssp, or -c with --preset")
    if systems is None:
        systems = named_systems(args.controller, getattr(args, "ssp", None),
                                default=("rsiflc",))
    if chosen is not None:
        _preset_or_refuse(chosen, list(systems))
        axes.insert(0, chosen.axis)
    if not axes:
        raise UsageError("nothing to sweep: give --preset NAME or at least one --param "
                         "component.variable=VALUES")
    names = [a.name for a in axes]
    duplicate = next((n for n in names if names.count(n) > 1), None)
    if duplicate:
        raise UsageError(f"--param {duplicate} is given twice")
    fixed = dict(args.set or {})
    swept = {a.name for a in axes if chosen is None or a is not chosen.axis}
    if chosen is not None:
        for system in systems:
            swept |= set(chosen.mapping[system](chosen.axis.values[0]))
    clash = sorted(swept & (set(fixed) | ({SEED_PATH} if args.seeds is not None else set())))
    if clash:
        raise UsageError(f"{clash[0]} is both swept and set (by --set or --seeds)")
    if SEED_PATH in swept or SEED_PATH in fixed:
        seeds = None
    elif args.seeds is not None:
        seeds = parse_seeds(args.seeds)
    elif chosen is not None:
        seeds = tuple(range(1, chosen.seeds + 1))
    else:
        seeds = (1,)
    scenario = args.scenario
    if args.name:
        name = args.name
    else:
        label = chosen.name if chosen else "_".join(a.name.split(".")[-1] for a in axes)
        name = f"{label}-{scenario}-{'-'.join(systems)}"
    if any(c in name for c in "/\\") or name in ("", ".", ".."):
        raise UsageError(f"study name '{name}' must not contain path separators")
    study = Study(name, scenario, systems, axes, seeds, fixed, args.stop_time, args.step,
                  chosen, args.output, getattr(args, "allow_external_sources", False))
    if study.run_count > MAX_RUNS:
        raise UsageError(f"the study has {study.run_count} runs, more than {MAX_RUNS}: sweep "
                         "fewer values or seeds (or split it into several studies)")
    return study


# -- checks against the SSP systems ----------------------------------------------------------
def expand(study: Study) -> list[RunSpec]:
    """Check every path and value against the systems (their components and FMU
    modelDescriptions; typed as `run --set` types them) and the times, then list the runs
    (system, point, seed order). Raises UsageError / SspError / ValueError before any run."""
    specs = []
    points = study.points()
    for system_name, path in study.systems.items():
        with open_system(path, study.scenario, study.allow_external_sources) as system:
            digest = ssp_digest(path)
            plan = plan_run(system, study.scenario, stop_time=study.stop_time,
                            step_size=study.step)
            stop, step = plan.stop, plan.step
            check_sampling(plan.start, stop, step)
            seeds = study.seeds
            if SEED_PATH not in _variables(system):
                if seeds not in (None, (1,)):
                    raise UsageError(f"--seeds: system '{system_name}' has no {SEED_PATH}")
                seeds = None
            typed = {}              # (path, type, value) -> typed value: each checked once

            def checked(key: str, value):
                memo = (key, type(value), value)
                if memo not in typed:
                    typed[memo] = check_override(system, key, value)
                return typed[memo]
            for point in points:
                overrides = {p: checked(p, v)
                             for p, v in study.overrides_for(system_name, point).items()}
                for seed in (seeds or (None,)):
                    values = dict(overrides)
                    if seed is not None:
                        values[SEED_PATH] = checked(SEED_PATH, seed)
                    key = run_key(system_name, str(path), study.scenario, stop, step, values,
                                  digest)
                    specs.append(RunSpec(key, study.name, system_name, str(path),
                                         study.scenario, float(stop), float(step),
                                         tuple(zip((a.name for a in study.axes), point)),
                                         seed, tuple(sorted(values.items())), digest,
                                         study.allow_external_sources))
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise UsageError("two runs of the study have the same parameters (a value repeats)")
    return specs


def _variables(system) -> set[str]:
    return {f"{c.name}.{v}" for c in system.components.values() for v in c.variables}


# -- command line ----------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The sweep command's own options (the common ones come from orchestration.cli)."""
    parser.add_argument("--preset", help="a paper figure: kc (Fig. 15a), gamma (15b), "
                        "lambda (16a), inertia (16b); or a study of the claims: montecarlo, "
                        "montecarlo-hard (random model errors), t-motor, t-thruster (lags); "
                        "RSIFLC unless -c says otherwise")
    parser.add_argument("--param", action="append", metavar="COMPONENT.VARIABLE=VALUES",
                        help="sweep a parameter (repeatable: Cartesian product); VALUES is "
                             "a,b,c or lin:START:STOP:COUNT or log:START:STOP:COUNT")
    parser.add_argument("--seeds", help="noise seeds (plant.noise_seed): N (1..N), A-B or "
                        "a,b,c (default: 3 for presets, 1 otherwise)")
    parser.add_argument("--ssp", type=Path, action="append",
                        help="sweep this .ssp archive or folder instead of -c (repeatable)")
    parser.add_argument("-j", "--jobs", type=int, help="local worker processes (default: "
                        "all cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask "
                        "distributed scheduler (e.g. tcp://host:8786) instead of locally")
    parser.add_argument("--timeout", type=float, metavar="S", help="fail a run that takes "
                        "longer than S seconds (local execution)")
    parser.add_argument("--retry-failed", action="store_true",
                        help="rerun the runs recorded as failed")
    parser.add_argument("--metric", default="true_norm_l2",
                        help="metric drawn and summarized (a metric column of runs.csv; "
                             "default true_norm_l2)")
    parser.add_argument("-n", "--name", help="study name (default: <preset or parameters>-"
                        "<scenario>-<controllers>)")
    parser.add_argument("-o", "--output", type=Path,
                        help="study folder (default: results/sweeps/<name>/)")
    parser.add_argument("--dry-run", action="store_true",
                        help="check the study and list its runs without running them")


def check_execution_options(args) -> None:
    """UsageError unless the options of how and what to run fit together."""
    if args.metric not in METRIC_COLUMNS:
        raise UsageError(f"--metric {args.metric}: unknown (metrics: "
                         f"{', '.join(METRIC_COLUMNS)})")
    if args.jobs is not None and args.jobs < 1:
        raise UsageError("--jobs must be >= 1")
    if args.timeout is not None and not args.timeout > 0:
        raise UsageError("--timeout must be > 0")
    if args.scheduler and (args.jobs is not None or args.timeout is not None):
        raise UsageError("--jobs and --timeout apply to local execution, not to --scheduler "
                         "(the cluster's workers set the parallelism)")
