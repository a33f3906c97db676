"""Stored reference results and the comparison of a new run against them.

A reference for (scenario, controller) is two files in <folder>/<scenario>/:
- <controller>.csv: the run down-sampled every REFERENCE_PERIOD seconds, columns "time" and
  REFERENCE_COLUMNS, every value written in full (round-trip) precision;
- <controller>.json: the run's metrics (orchestration.metrics.controller_metrics) and what
  the CSV holds.

Default tolerances, |actual - reference| <= atol + rtol |reference|, per quantity:
positions and angles rtol 1e-6, atol 1e-8 (m or rad); forces rtol 1e-6, atol 1e-6 N; the
error metrics like positions, the control-input norm like forces; sample counts exactly.
A run is deterministic (seeded noise, fixed steps), so on one machine it reproduces its
reference bit for bit; the tolerances absorb rounding differences (libm, BLAS, the order of a
sum), which a stable closed loop keeps at round-off level. They are far below any physical
effect (the paper's smallest error is 2e-4 m).

Not every closed loop keeps rounding at round-off level: sliding-mode control with a pure
sign(sigma) and no sensor noise chatters, and a 1e-13 m change of the initial position moves
its end effector by 0.6 mm within 0.1 s. No implementation but a bit-identical one could
reproduce such a trajectory, so such a reference is compared by its statistics: when a
reference is written, a twin run with the plant's initial x perturbed by a relative
SENSITIVITY_PERTURBATION tells (rounding_sensitivity); if the twin leaves the pointwise
tolerances, the reference records comparison mode "statistical" with the reason, and is
checked on STATISTICAL_METRICS within STATISTICAL_TOLERANCE (twin runs of the nominal SMC
differ by up to 7 % in these).
"""
from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from auvmslib.interface import CONTROLLER_COMPONENT, PLANT_COMPONENT, TRAJECTORY_COMPONENT, \
    column

from orchestration.atomic import write_text_atomic
from orchestration.metrics import Results, Sampling, as_columns, controller_metrics
from orchestration.ssp.results import read_csv, write_csv

REFERENCE_PERIOD = 1.0
REFERENCE_COLUMNS = (
    *(column(TRAJECTORY_COMPONENT, name) for name in ("xd", "yd")),
    *(column(PLANT_COMPONENT, name) for name in ("ee_x", "ee_y", "x", "y", "psi", "q1", "q2")),
    *(column(CONTROLLER_COMPONENT, name) for name in ("ee_x_m", "ee_y_m", "fx_task",
                                                      "fy_task")),
)
FORMAT_VERSION = 1
POINTWISE, STATISTICAL = "pointwise", "statistical"
SENSITIVITY_PERTURBATION = 1e-12
STATISTICAL_METRICS = ("metrics.every_step.true.norm.rms", "metrics.every_step.measured.norm.rms",
                       "metrics.control_input_norm.rms")
TIME_MATCH_TOLERANCE = 1e-6
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


@dataclass(frozen=True)
class Tolerance:
    rtol: float
    atol: float

    def bound(self, reference: float) -> float:
        return self.atol + self.rtol * abs(reference)


POSITION_TOLERANCE = Tolerance(rtol=1e-6, atol=1e-8)
FORCE_TOLERANCE = Tolerance(rtol=1e-6, atol=1e-6)
EXACT = Tolerance(rtol=0.0, atol=0.0)
STATISTICAL_TOLERANCE = Tolerance(rtol=0.25, atol=0.0)
FORCE_COLUMNS = frozenset(column(CONTROLLER_COMPONENT, name) for name in ("fx_task", "fy_task"))


def default_tolerance(variable: str) -> Tolerance:
    """The stated tolerance of a column or metric (module docstring)."""
    if variable.endswith(".n"):
        return EXACT
    if variable in FORCE_COLUMNS or variable.startswith("metrics.control_input_norm"):
        return FORCE_TOLERANCE
    return POSITION_TOLERANCE


@dataclass(frozen=True)
class Difference:
    """One value beyond tolerance: `variable` is a results column (at `time`) or a metric
    ("metrics.<sampling>.<true|measured>.<x|y|norm>.<me|rms|l2|n>", time None)."""

    variable: str
    time: float | None
    reference: float
    actual: float
    tolerance: float

    def describe(self) -> str:
        where = "" if self.time is None else f" at t={self.time:g} s"
        return (f"{self.variable}{where}: reference {self.reference:.10g}, actual "
                f"{self.actual:.10g} (tolerance {self.tolerance:.3g})")


def reference_paths(scenario: str, controller: str, folder: Path) -> tuple[Path, Path]:
    """(<folder>/<scenario>/<controller>.json, ....csv)."""
    for kind, name in (("scenario", scenario), ("controller", controller)):
        if not _NAME.fullmatch(name):
            raise ValueError(f"{kind} name {name!r} must be letters, digits, '_', '.' or '-' "
                             f"(it names a folder or file of the reference)")
    base = Path(folder) / scenario / controller
    return base.with_suffix(".json"), base.with_suffix(".csv")


def _row_indices(time: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Index of each wanted time in `time`, or -1 where the run has no such point."""
    found = np.clip(np.searchsorted(time, wanted - TIME_MATCH_TOLERANCE), 0, len(time) - 1)
    return np.where(np.abs(time[found] - wanted) <= TIME_MATCH_TOLERANCE, found, -1)


def downsample(results: Results, period: float = REFERENCE_PERIOD,
               columns: Sequence[str] = REFERENCE_COLUMNS) -> dict[str, np.ndarray]:
    """The rows of `results` at every multiple of `period` from the run's start."""
    results = as_columns(results)
    missing = [c for c in ("time", *columns) if c not in results]
    if missing:
        raise KeyError(f"results lack the reference columns {missing}")
    time = np.asarray(results["time"], dtype=float)
    count = math.floor((time[-1] - time[0] + TIME_MATCH_TOLERANCE) / period) + 1
    rows = _row_indices(time, time[0] + period * np.arange(count))
    if np.any(rows < 0):
        raise ValueError(f"the reference period {period:g} s is not a multiple of the run's "
                         f"step {time[1] - time[0]:g} s")
    return {c: np.asarray(results[c], dtype=float)[rows] for c in ("time", *columns)}


def rounding_sensitivity(results: Results, twin: Results) -> str | None:
    """Why `results` cannot be reproduced pointwise, or None: `twin` is the same run with the
    plant's initial x perturbed by the relative SENSITIVITY_PERTURBATION; if it leaves the
    pointwise tolerances anywhere, rounding alone would do the same."""
    expected, perturbed = downsample(results), downsample(twin)
    worst = None
    for column in REFERENCE_COLUMNS:
        tol = default_tolerance(column)
        excess = np.abs(perturbed[column] - expected[column]) - tol.atol \
            - tol.rtol * np.abs(expected[column])
        i = int(np.argmax(excess))
        if excess[i] > 0 and (worst is None or excess[i] > worst[0]):
            worst = (excess[i], column, float(expected["time"][i]),
                     abs(float(perturbed[column][i] - expected[column][i])))
    if worst is None:
        return None
    _, column, t, change = worst
    return (f"a relative perturbation of {SENSITIVITY_PERTURBATION:g} of the plant's initial x "
            f"changed {column} by {change:.3g} at t = {t:g} s: the closed loop amplifies "
            f"rounding, so only its statistics are reproducible")


def write_reference(results: Results, scenario: str, controller: str, folder: Path,
                    period: float = REFERENCE_PERIOD,
                    columns: Sequence[str] = REFERENCE_COLUMNS,
                    sensitivity: str | None = None) -> tuple[Path, Path]:
    """Store `results` as the reference of (scenario, controller); returns (json, csv).
    sensitivity: the reason from rounding_sensitivity() if the run is not reproducible
    pointwise (the reference is then compared statistically)."""
    json_path, csv_path = reference_paths(scenario, controller, folder)
    table = downsample(results, period, columns)
    document = {"format": FORMAT_VERSION, "scenario": scenario, "controller": controller,
                "sample_period": period, "columns": list(table),
                "metrics": controller_metrics(results),
                "comparison": ({"mode": POINTWISE} if sensitivity is None
                               else {"mode": STATISTICAL, "reason": sensitivity})}
    write_csv(table, csv_path)
    write_text_atomic(json_path, json.dumps(document, indent=2, allow_nan=False) + "\n")
    return json_path, csv_path


def load_reference(scenario: str, controller: str, folder: Path
                   ) -> tuple[dict, dict[str, np.ndarray]]:
    """(the reference's JSON document, its down-sampled columns)."""
    json_path, csv_path = reference_paths(scenario, controller, folder)
    for path in (json_path, csv_path):
        if not path.is_file():
            raise FileNotFoundError(
                f"no reference {path} for scenario '{scenario}', controller '{controller}': "
                f"create it from a trusted run with orchestration.regression.write_reference")
    document = json.loads(json_path.read_text(encoding="utf-8"))
    if document.get("format") != FORMAT_VERSION:
        raise ValueError(f"{json_path} has format {document.get('format')!r}, expected "
                         f"{FORMAT_VERSION}: regenerate the reference")
    columns = read_csv(csv_path)
    if list(columns) != document["columns"]:
        raise ValueError(f"{csv_path} has columns {list(columns)} but {json_path} lists "
                         f"{document['columns']}: the pair is inconsistent, regenerate it")
    return document, columns


def _numeric_leaves(tree: Mapping, prefix: str) -> Iterator[tuple[str, float]]:
    for key, value in tree.items():
        name = f"{prefix}.{key}"
        if isinstance(value, Mapping):
            yield from _numeric_leaves(value, name)
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            yield name, value


def _comparable_metrics(metrics: Mapping) -> dict[str, float]:
    """The statistics of every sampling and the control-input norm, by variable name."""
    leaves = {}
    for key, sampling in metrics["samplings"].items():
        for kind in ("true", "measured"):
            leaves.update(_numeric_leaves(sampling[kind], f"metrics.{key}.{kind}"))
    leaves.update(_numeric_leaves(metrics["control_input_norm"], "metrics.control_input_norm"))
    return leaves


def _samplings(metrics: Mapping) -> list[Sampling]:
    return [Sampling(key, s["period"], s["start"], s["stop"])
            for key, s in metrics["samplings"].items()]


def compare_to_reference(results: Results, scenario: str, controller: str, folder: Path,
                         rtol: float | None = None, atol: float | None = None
                         ) -> list[Difference]:
    """Every value of `results` (at the reference's times) and of its metrics beyond
    tolerance of the stored reference; empty when the run reproduces it. rtol/atol, when
    given, replace the default tolerances of every variable (default_tolerance). A reference
    in comparison mode "statistical" is compared on STATISTICAL_METRICS only (module doc)."""
    document, reference = load_reference(scenario, controller, folder)
    results = as_columns(results)

    def tolerance(variable: str) -> Tolerance:
        default = default_tolerance(variable)
        return Tolerance(default.rtol if rtol is None else rtol,
                         default.atol if atol is None else atol)

    time = np.asarray(results["time"], dtype=float)
    reference_run = document["metrics"]["run"]
    if not (math.isclose(time[0], reference_run["start_time"], abs_tol=TIME_MATCH_TOLERANCE)
            and math.isclose(time[-1], reference_run["stop_time"],
                             abs_tol=TIME_MATCH_TOLERANCE)):
        raise ValueError(f"the run covers {time[0]:g}..{time[-1]:g} s but the reference "
                         f"'{scenario}/{controller}' covers {reference_run['start_time']:g}.."
                         f"{reference_run['stop_time']:g} s: run the reference's scenario")
    rows = _row_indices(time, reference["time"])
    if np.any(rows < 0):
        t = reference["time"][np.argmax(rows < 0)]
        raise ValueError(f"the run has no point at t = {t:g} s, which the reference "
                         f"'{scenario}/{controller}' holds: use the reference's step")
    missing = [c for c in reference if c != "time" and c not in results]
    if missing:
        raise KeyError(f"the run has no columns {missing}, which the reference "
                       f"'{scenario}/{controller}' holds")

    expected_metrics = _comparable_metrics(document["metrics"])
    actual_metrics = _comparable_metrics(controller_metrics(results,
                                                            _samplings(document["metrics"])))
    if document.get("comparison", {}).get("mode", POINTWISE) == STATISTICAL:
        return [Difference(name, None, expected_metrics[name], actual_metrics[name],
                           STATISTICAL_TOLERANCE.bound(expected_metrics[name]))
                for name in STATISTICAL_METRICS
                if not abs(actual_metrics[name] - expected_metrics[name])
                <= STATISTICAL_TOLERANCE.bound(expected_metrics[name])]

    differences = []
    for column, expected in reference.items():
        if column == "time":
            continue
        actual = np.asarray(results[column], dtype=float)[rows]
        tol = tolerance(column)
        bound = tol.atol + tol.rtol * np.abs(expected)
        beyond = ~(np.abs(actual - expected) <= bound)   # NaN counts as beyond
        differences += [Difference(column, float(reference["time"][i]), float(expected[i]),
                                   float(actual[i]), float(bound[i]))
                        for i in np.flatnonzero(beyond)]

    for variable, expected in expected_metrics.items():
        actual = actual_metrics[variable]
        bound = tolerance(variable).bound(expected)
        if not abs(actual - expected) <= bound:
            differences.append(Difference(variable, None, float(expected), float(actual),
                                          bound))
    return differences


def format_differences(differences: Sequence[Difference], limit: int = 20) -> str:
    """A summary for the command line: the count, then one line per difference (the first
    `limit`, in the order found: by column then time, metrics last)."""
    if not differences:
        return "no differences beyond tolerance"
    noun = "difference" if len(differences) == 1 else "differences"
    lines = [f"{len(differences)} {noun} beyond tolerance:"]
    lines += [f"  {d.describe()}" for d in differences[:limit]]
    if len(differences) > limit:
        lines.append(f"  ... and {len(differences) - limit} more")
    return "\n".join(lines)
