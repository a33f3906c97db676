"""Tracking metrics of one closed-loop run: the paper's Table IV (ME, RMS and L2 norm of the
task-space errors along x and y), the error norm of eq. (52) and the control-input norm of
Fig. 9.

A run's results are a mapping column name -> 1-D array (or a structured array with those
fields, as orchestration.ssp.master.simulate returns): "time" plus "<component>.<variable>"
for every output of the components "trajectory", "controller" and "plant", recorded at EVERY
communication point (output_interval 1: the measured-error alignment below relies on
consecutive rows being consecutive steps); row k holds every output at t_k = time[k].

Two end-effector errors are evaluated:

- true: trajectory.xd - plant.ee_x (and y), both at t_k: the error of the physical arm.
- measured: the error the controller sees, computed from the measured (noisy, biased) state.
  The controller's output controller.ee_x_m at row k was computed from the inputs it received
  at t_{k-1} (Jacobi exchange), so the measured error at t_{k-1} is
  trajectory.xd[k-1] - controller.ee_x_m[k]. The series therefore has one point fewer than
  the run: it ends at t_{n-1} (the controller's reading at the last point is never output).

Every statistic is computed on a stated sampling (`Sampling`): the paper's numbers satisfy
L2 / RMS = sqrt(N) with N about 200, so the authors sampled about 200 points of the 180 s run;
the default here is every 0.9 s (201 true-error points on 0..180 s, 200 measured), and
`EVERY_STEP` evaluates every communication point.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from auvmslib import signals
from auvmslib.interface import CONTROLLER_COMPONENT, PLANT_COMPONENT, TRAJECTORY_COMPONENT, \
    column

Results = Mapping[str, np.ndarray] | np.ndarray

AXES = ("x", "y")
STATISTICS = ("me", "rms", "l2")
STATISTIC_LABELS = {"me": "ME", "rms": "RMS", "l2": "L2"}
ERROR_KINDS = ("true", "measured")

# The paper's Table IV (m), as printed, in its row order (docs/paper.md explains why it is
# not self-consistent).
PAPER_TABLE_IV = {
    "cflc": {"x": {"me": 0.0042, "rms": 0.0012, "l2": 0.0176},
             "y": {"me": 0.0023, "rms": 6.7245e-4, "l2": 0.0095}},
    "pid": {"x": {"me": 0.0385, "rms": 0.0029, "l2": 0.0408},
            "y": {"me": 0.0148, "rms": 0.0023, "l2": 0.0324}},
    "smc": {"x": {"me": 0.0154, "rms": 0.0028, "l2": 0.0395},
            "y": {"me": 0.0033, "rms": 7.5061e-4, "l2": 0.0106}},
    "rsiflc": {"x": {"me": 3.9181e-4, "rms": 8.7681e-4, "l2": 0.0124},
               "y": {"me": 2.003e-4, "rms": 4.7376e-4, "l2": 0.0067}},
}

TABLE_IV_CONTROLLERS = tuple(PAPER_TABLE_IV)

THRUST_COMMANDS = tuple(column(CONTROLLER_COMPONENT, name)
                        for name in signals.names(signals.THRUST_COMMANDS))
JOINT_TORQUE_COMMANDS = tuple(column(CONTROLLER_COMPONENT, name)
                              for name in signals.names(signals.TORQUE_COMMANDS))
DESIRED_COLUMNS = {"x": column(TRAJECTORY_COMPONENT, "xd"),
                   "y": column(TRAJECTORY_COMPONENT, "yd")}
TRUE_EE_COLUMNS = {"x": column(PLANT_COMPONENT, "ee_x"), "y": column(PLANT_COMPONENT, "ee_y")}
MEASURED_EE_COLUMNS = {"x": column(CONTROLLER_COMPONENT, "ee_x_m"),
                       "y": column(CONTROLLER_COMPONENT, "ee_y_m")}

# Times closer than this are the same sampling instant (a master that accumulates t += h
# drifts by far less).
TIME_MATCH_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Sampling:
    """Which points of a run the statistics use: every `period` seconds from `start` to
    `stop` (inclusive; None = the end of the run), or every point when `period` is None."""

    key: str
    period: float | None
    start: float = 0.0
    stop: float | None = None

    def __post_init__(self):
        if self.period is not None and not (math.isfinite(self.period) and self.period > 0):
            raise ValueError(f"sampling '{self.key}': period must be a positive number of "
                             f"seconds or None (every point), got {self.period!r}")
        if self.stop is not None and self.stop < self.start:
            raise ValueError(f"sampling '{self.key}': stop {self.stop} s is before start "
                             f"{self.start} s")

    def describe(self) -> str:
        stop = "the end of the run" if self.stop is None else f"{self.stop:g} s"
        every = "every communication point" if self.period is None else \
            f"every {self.period:g} s"
        return f"{every} from {self.start:g} s to {stop}"

    def indices(self, time: np.ndarray) -> np.ndarray:
        """Indices into `time` of the sampling instants that the series covers."""
        end = time[-1] if self.stop is None else self.stop
        # One step of slack: the measured error ends one step before the run (module doc).
        if end > time[-1] + (time[-1] - time[-2]) + TIME_MATCH_TOLERANCE:
            raise ValueError(f"sampling '{self.key}' ends at {end:g} s but the run ends at "
                             f"{time[-1]:g} s: run the scenario to {end:g} s or sample a "
                             f"shorter window")
        stop = min(end, time[-1])
        if self.period is None:
            inside = (time >= self.start - TIME_MATCH_TOLERANCE) & \
                (time <= stop + TIME_MATCH_TOLERANCE)
            return np.flatnonzero(inside)
        count = math.floor((stop - self.start + TIME_MATCH_TOLERANCE) / self.period) + 1
        wanted = self.start + self.period * np.arange(max(count, 0))
        found = np.clip(np.searchsorted(time, wanted), 0, len(time) - 1)
        before = np.clip(found - 1, 0, len(time) - 1)
        nearest = np.where(np.abs(time[before] - wanted) < np.abs(time[found] - wanted),
                           before, found)
        off = np.abs(time[nearest] - wanted) > TIME_MATCH_TOLERANCE
        if off.any():
            t = wanted[np.argmax(off)]
            raise ValueError(f"sampling '{self.key}' needs t = {t:g} s, which is not a "
                             f"communication point of the run (step {time[1] - time[0]:g} s): "
                             f"choose a period that is a multiple of the step")
        return nearest


# About 200 points on the paper's 180 s run, like the paper's Table IV (module docstring).
PAPER_SAMPLING = Sampling("every_0.9s", 0.9, 0.0, None)
EVERY_STEP = Sampling("every_step", None, 0.0, None)
DEFAULT_SAMPLINGS = (PAPER_SAMPLING, EVERY_STEP)

# Metrics of a run by name, as the sweeps record them (runs.csv): name -> (sampling, error
# kind, series, statistic) of controller_metrics(), or ("control_input_norm", statistic).
# true_norm_l2 is the default of the sweep figures: the L2 norm of ||e(t)|| (eq. 52, the true
# end-effector error) on the paper's sampling (every 0.9 s, about 200 points on 180 s), i.e.
# sqrt(Lx^2 + Ly^2) of the Table IV L2 columns.
METRIC_COLUMNS = {
    "true_norm_l2": (PAPER_SAMPLING.key, "true", "norm", "l2"),
    "true_norm_rms": (PAPER_SAMPLING.key, "true", "norm", "rms"),
    "true_norm_me": (PAPER_SAMPLING.key, "true", "norm", "me"),
    "true_x_l2": (PAPER_SAMPLING.key, "true", "x", "l2"),
    "true_y_l2": (PAPER_SAMPLING.key, "true", "y", "l2"),
    "true_x_me": (PAPER_SAMPLING.key, "true", "x", "me"),
    "true_y_me": (PAPER_SAMPLING.key, "true", "y", "me"),
    "measured_norm_l2": (PAPER_SAMPLING.key, "measured", "norm", "l2"),
    "measured_norm_rms": (PAPER_SAMPLING.key, "measured", "norm", "rms"),
    "true_norm_rms_every_step": (EVERY_STEP.key, "true", "norm", "rms"),
    "tau_norm_rms": ("control_input_norm", "rms"),
    "tau_norm_max": ("control_input_norm", "max"),
}


@dataclass(frozen=True)
class ErrorSeries:
    """Task-space error (desired minus actual) at the instants `time`."""

    time: np.ndarray
    x: np.ndarray
    y: np.ndarray

    @property
    def norm(self) -> np.ndarray:
        """||e|| of eq. (52)."""
        return np.hypot(self.x, self.y)


def as_columns(results: Results) -> Mapping[str, np.ndarray]:
    """`results` as a mapping column -> array; a structured array (as the SSP master's
    simulate returns) becomes a dict of views of its fields."""
    if isinstance(results, np.ndarray):
        if results.dtype.names is None:
            raise TypeError("results must be a mapping column -> array or a structured array "
                            f"with named fields, got a plain array of shape {results.shape}")
        return {name: results[name] for name in results.dtype.names}
    return results


def _column(results: Results, name: str) -> np.ndarray:
    if name not in results:
        raise KeyError(f"results have no column '{name}' (columns are 'time' and "
                       f"'<component>.<variable>'; got {sorted(results)[:8]}...)")
    values = np.asarray(results[name], dtype=float)
    if values.ndim != 1 or len(values) != len(results["time"]):
        raise ValueError(f"column '{name}' must be 1-D with one value per time point "
                         f"({len(results['time'])}), got shape {values.shape}")
    bad = ~np.isfinite(values)
    if bad.any():
        t = np.asarray(results["time"])[np.argmax(bad)]
        raise ValueError(f"column '{name}' is not finite from t = {t:g} s: the run diverged "
                         f"or failed; metrics need a complete run")
    return values


def _time(results: Results) -> np.ndarray:
    if "time" not in results:
        raise KeyError("results have no 'time' column")
    time = np.asarray(results["time"], dtype=float)
    if time.ndim != 1 or len(time) < 2 or np.any(np.diff(time) <= 0):
        raise ValueError("results 'time' must be a 1-D increasing array of at least 2 points")
    return time


def true_error(results: Results) -> ErrorSeries:
    """trajectory.xd - plant.ee_x (and y) at every point of the run."""
    results = as_columns(results)
    time = _time(results)
    x, y = (_column(results, DESIRED_COLUMNS[a]) - _column(results, TRUE_EE_COLUMNS[a])
            for a in AXES)
    return ErrorSeries(time, x, y)


def measured_error(results: Results) -> ErrorSeries:
    """The error from the measured state, aligned with the instant of the measurement:
    trajectory.xd[k-1] - controller.ee_x_m[k], at time[k-1] (module docstring)."""
    results = as_columns(results)
    time = _time(results)
    x, y = (_column(results, DESIRED_COLUMNS[a])[:-1] - _column(results, MEASURED_EE_COLUMNS[a])[1:]
            for a in AXES)
    return ErrorSeries(time[:-1], x, y)


def control_input_norm(results: Results) -> np.ndarray:
    """Euclidean norm of the actuator commands (four thrusts in N, two joint torques in N.m)
    at every point: the paper's Fig. 9."""
    results = as_columns(results)
    commands = np.stack([_column(results, c) for c in THRUST_COMMANDS + JOINT_TORQUE_COMMANDS])
    return np.sqrt(np.sum(commands ** 2, axis=0))


def error_statistics(error: np.ndarray) -> dict[str, float]:
    """ME = max |e|, RMS and L2 = sqrt(sum e^2) of the sampled errors, and their count n."""
    error = np.asarray(error, dtype=float)
    if error.size == 0:
        raise ValueError("no samples to compute error statistics on: the sampling window "
                         "does not overlap the run")
    l2 = float(np.sqrt(np.sum(error ** 2)))
    return {"me": float(np.max(np.abs(error))), "rms": l2 / math.sqrt(error.size),
            "l2": l2, "n": int(error.size)}


def series_statistics(series: ErrorSeries, sampling: Sampling) -> dict:
    """Table IV statistics of x, y and the norm of one error series on one sampling."""
    idx = sampling.indices(series.time)
    if idx.size == 0:
        raise ValueError(f"sampling '{sampling.key}' ({sampling.describe()}) has no point "
                         f"in the run's {series.time[0]:g}..{series.time[-1]:g} s")
    return {"x": error_statistics(series.x[idx]), "y": error_statistics(series.y[idx]),
            "norm": error_statistics(series.norm[idx]),
            "first_time": float(series.time[idx[0]]), "last_time": float(series.time[idx[-1]])}


def check_sampling(start: float, stop: float, step: float,
                   sampling: Sampling = PAPER_SAMPLING) -> None:
    """ValueError unless a run from `start` to `stop` in steps of `step` can be evaluated on
    `sampling`: at least one period long, the period a whole number of steps. The commands
    check it before they simulate."""
    period = sampling.period
    if stop - start < period - TIME_MATCH_TOLERANCE:
        raise ValueError(f"--stop-time {stop:g}: the metrics sample every {period:g} s and "
                         f"need a run of at least {period:g} s")
    if abs(round(period / step) * step - period) > 1e-9:
        raise ValueError(f"--step {step:g}: the metrics sample every {period:g} s (the "
                         "paper's sampling), which must be a whole number of steps")


def paper_sampled(metrics: Mapping, kind: str = "true", axis: str = "x",
                  statistic: str = "rms") -> float:
    """One statistic of controller_metrics(...) at the paper's sampling (PAPER_SAMPLING)."""
    return metrics["samplings"][PAPER_SAMPLING.key][kind][axis][statistic]


def controller_metrics(results: Results,
                       samplings: Sequence[Sampling] = DEFAULT_SAMPLINGS) -> dict:
    """Every metric of one run as a JSON-serializable dict:
    {"run": {...}, "samplings": {key: {"description", "period", "start", "stop",
    "true": {"x"|"y"|"norm": {"me", "rms", "l2", "n"}, "first_time", "last_time"},
    "measured": {...}}}, "control_input_norm": {"max", "rms", "mean"}}.
    """
    if len({s.key for s in samplings}) != len(samplings):
        raise ValueError(f"sampling keys must be unique, got {[s.key for s in samplings]}")
    results = as_columns(results)
    time = _time(results)
    errors = {"true": true_error(results), "measured": measured_error(results)}
    tau = control_input_norm(results)
    return {
        "run": {"start_time": float(time[0]), "stop_time": float(time[-1]),
                "step": float(f"{np.median(np.diff(time)):.12g}"), "points": int(len(time))},
        "samplings": {s.key: {"description": s.describe(), "period": s.period,
                              "start": s.start, "stop": s.stop,
                              **{kind: series_statistics(errors[kind], s)
                                 for kind in ERROR_KINDS}}
                      for s in samplings},
        "control_input_norm": {"max": float(np.max(tau)),
                               "rms": float(np.sqrt(np.mean(tau ** 2))),
                               "mean": float(np.mean(tau))},
    }


def paper_order(controllers: Iterable[str]) -> list[str]:
    """The controllers in Table IV's row order (CFLC, PID, SMC, RSIFLC), then any others in
    the order given."""
    controllers = list(controllers)
    return [c for c in TABLE_IV_CONTROLLERS if c in controllers] + \
        [c for c in controllers if c not in TABLE_IV_CONTROLLERS]


def table_iv_row(metrics: Mapping, sampling_key: str, kind: str) -> list[float]:
    """(x ME, x RMS, x L2, y ME, y RMS, y L2) of one controller's metrics."""
    try:
        stats = metrics["samplings"][sampling_key][kind]
    except KeyError:
        raise KeyError(f"metrics have no '{kind}' statistics on sampling '{sampling_key}' "
                       f"(samplings: {sorted(metrics.get('samplings', {}))})") from None
    return [stats[axis][stat] for axis in AXES for stat in STATISTICS]


def paper_table_iv_row(controller: str) -> list[float]:
    return [PAPER_TABLE_IV[controller][axis][stat] for axis in AXES for stat in STATISTICS]


def metric_values(metrics: Mapping) -> dict[str, float]:
    """The METRIC_COLUMNS of one run's controller_metrics()."""
    values = {}
    for name, where in METRIC_COLUMNS.items():
        if where[0] == "control_input_norm":
            values[name] = metrics["control_input_norm"][where[1]]
        else:
            sampling, kind, series, statistic = where
            values[name] = metrics["samplings"][sampling][kind][series][statistic]
    return values
