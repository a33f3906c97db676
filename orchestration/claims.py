"""What the report evaluates: the statistics of one run beyond Table IV, the linear analysis
of the closed task loop (auvmslib.linear_analysis), and the paper's claims, each judged on
those numbers.

run_statistics(results) is computed right after each run of `python orchestration/run.py`
(JSON-able; conditions.json holds it for every condition and system). linear_study() runs
the model's linear analysis (no simulation): the task inertia and the PID's Routh-Hurwitz
condition, the eigenvalues of the linearized loops, and the RSIFLC's and the tuned PID's
linear stability limits in their gains, the model error and the joint-motor lag. claims()
turns both, and the robustness studies when their results exist (results/sweeps/, see
report.STUDIES), into the rows of the report's claims table: the claim, our number, a
verdict (reproduced / partly / not / not tested) and the reason in one sentence. A verdict
follows from the numbers by the rule stated in its function; the numbers come from the run.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from auvmslib import factories, linear_analysis, tuning
from auvmslib.control import TaskControlSettings
from auvmslib.interface import (CONFIGURATIONS, CONTROLLER_COMPONENT, DEFAULT_EXPERIMENT,
                                INITIAL_ERROR,
                                NOMINAL_SCENARIO, PAPER_NO_NOISE,
                                PAPER_SCENARIO, PAPER_ZERO_MEAN_NOISE, PID_TUNED,
                                PLANT_COMPONENT, RANDOM_MODEL, column, label)
from auvmslib.parameters import PlantParameters

from orchestration.conditions import condition, short_name
from orchestration.metrics import (JOINT_TORQUE_COMMANDS, PAPER_SAMPLING, PAPER_TABLE_IV,
                                   TABLE_IV_CONTROLLERS, THRUST_COMMANDS, as_columns,
                                   controller_metrics, measured_error, paper_sampled,
                                   true_error)

STEP = DEFAULT_EXPERIMENT.step
# The window in which convergence from an initial error is measured: the path's first
# segment (its velocity jumps at 30 s).
CONVERGENCE_WINDOW = 30.0
CONVERGED = 0.002  # m, "converged": the error norm stays below this


# -- one run ---------------------------------------------------------------------------------
SETTLED_FOR = 1.0  # s: a settling time needs at least this much of the window after it


def _settling_time(time: np.ndarray, norm: np.ndarray, level: float) -> float | None:
    """The first time after which `norm` stays at or below `level` to the end of the series
    (None if that leaves less than SETTLED_FOR s, or it ends above)."""
    above = np.flatnonzero(norm > level)
    if above.size == 0:
        return float(time[0])
    if above[-1] == len(norm) - 1 or time[-1] - time[above[-1] + 1] < SETTLED_FOR:
        return None
    return float(time[above[-1] + 1])


def _total_variation(columns, names, duration: float) -> float:
    """sum over the commands of sum |u(k+1) - u(k)|, per second: how much they move."""
    return float(sum(np.abs(np.diff(np.asarray(columns[n], float))).sum() for n in names)
                 / duration)


def run_statistics(results, truth: PlantParameters = PlantParameters()) -> dict:
    """The numbers the report needs of one run (JSON-able): its metrics (Table IV, every
    sampling), control effort and command variation, the share of steps with an actuator at
    its limit (the limits of `truth`), the vehicle's surge and sway, the joint angles, the
    difference between the true and the measured error, convergence on the first
    CONVERGENCE_WINDOW s, the norm of the disturbance estimate (dist_est), and the task
    inertia along the path (every 0.9 s)."""
    columns = as_columns(results)
    time = np.asarray(columns["time"], float)
    duration = float(time[-1] - time[0])
    metrics = controller_metrics(results)
    thrust = np.abs(np.array([columns[c] for c in THRUST_COMMANDS], float))
    torque = np.abs(np.array([columns[c] for c in JOINT_TORQUE_COMMANDS], float))
    at_limit = (thrust >= truth.thrust_max * (1 - 1e-9)).any(axis=0) | \
        (torque >= truth.torque_max * (1 - 1e-9)).any(axis=0)
    plant = {n: np.asarray(columns[column(PLANT_COMPONENT, n)], float)
             for n in ("u", "v", "psi", "q1", "q2")}
    dt = np.diff(time)
    true, measured = true_error(results), measured_error(results)
    idx = PAPER_SAMPLING.indices(measured.time)
    delta_x = true.x[idx] - measured.x[idx]      # both at the measurement instants
    delta_y = true.y[idx] - measured.y[idx]
    window = time <= time[0] + CONVERGENCE_WINDOW + 1e-9
    norm = true.norm[window]
    path_idx = PAPER_SAMPLING.indices(time)
    estimate = np.hypot(*(np.asarray(columns[column(CONTROLLER_COMPONENT, f"dist_est_{a}")],
                                     float) for a in ("x", "y")))
    inertia = [linear_analysis.task_inertia_eigenvalues(
        truth, (0.0, 0.0, plant["psi"][k], plant["q1"][k], plant["q2"][k])).tolist()
        for k in path_idx]
    return {
        "metrics": metrics,
        "effort": {"tau_norm_rms": metrics["control_input_norm"]["rms"],
                   "tau_norm_max": metrics["control_input_norm"]["max"],
                   "thrust_variation": _total_variation(columns, THRUST_COMMANDS, duration),
                   "torque_variation": _total_variation(columns, JOINT_TORQUE_COMMANDS,
                                                        duration),
                   "at_limit_share": float(at_limit.mean())},
        "vehicle": {"u_min": float(plant["u"].min()), "u_max": float(plant["u"].max()),
                    "v_min": float(plant["v"].min()), "v_max": float(plant["v"].max()),
                    "du_rms": float(np.sqrt(np.mean((np.diff(plant["u"]) / dt) ** 2))),
                    "dv_rms": float(np.sqrt(np.mean((np.diff(plant["v"]) / dt) ** 2)))},
        "joints": {f"{q}_{end}_deg": float(np.degrees(getattr(plant[q], end)()))
                   for q in ("q1", "q2") for end in ("min", "max")},
        "true_minus_measured": {"x_rms": float(np.sqrt(np.mean(delta_x ** 2))),
                                "y_rms": float(np.sqrt(np.mean(delta_y ** 2))),
                                "x_mean": float(delta_x.mean()), "y_mean": float(delta_y.mean())},
        "convergence": {"e0": float(norm[0]),
                        "window": float(time[window][-1] - time[0]),
                        "t_10pct": _settling_time(time[window], norm, 0.1 * norm[0])
                        if norm[0] > 0 else None,
                        "t_converged": _settling_time(time[window], norm, CONVERGED),
                        "norm_at_5s": float(np.interp(5.0, time, true.norm))},
        "estimate": {"rms": float(np.sqrt(np.mean(estimate ** 2))),
                     "max": float(estimate.max())},
        "path": {"time": time[path_idx].tolist(),
                 "task_inertia": inertia},
    }


# -- the linear analysis ---------------------------------------------------------------------
def configuration_values(key: str) -> tuple[str, dict]:
    """(the law's registry key, its parameter values) of a configuration."""
    system = CONFIGURATIONS[key]
    return system.controller.key, dict(system.parameters)


def sampled_poles(key: str, controller_values: Mapping = {}, plant_values: Mapping = {}
                  ) -> np.ndarray:
    """The continuous-time equivalents of the eigenvalues of the sampled closed loop of the
    configuration `key`, with the plant's lags, at the rest-pose set point (no current,
    disturbance or noise), the rightmost first."""
    law, values = configuration_values(key)
    plant = factories.plant_model(dict(plant_values))
    controller = factories.controller(law, {**values, **controller_values})
    loop = linear_analysis.set_point_loop(plant, controller, STEP)
    return linear_analysis.loop_poles(linear_analysis.sampled_loop_jacobian(loop), STEP)


Variation = Callable[[float], tuple[dict, dict]]


def stability_limit(key: str, vary: Variation, low: float, high: float,
                    iterations: int = 9) -> float | None:
    """The value v in [low, high] at which the sampled loop of `key` at rest (controller and
    plant values vary(v)) becomes unstable, by bisection (in log for low > 0); None if it is
    still stable at `high`, `low` if it is unstable already there (no stable range)."""
    def stable(value: float) -> bool:
        return sampled_poles(key, *vary(value))[0].real < 0
    if not stable(low):
        return low
    if stable(high):
        return None
    for _ in range(iterations):
        middle = math.sqrt(low * high) if low > 0 else 0.5 * (low + high)
        low, high = (middle, high) if stable(middle) else (low, middle)
    return math.sqrt(low * high) if low > 0 else 0.5 * (low + high)


PAPER_MODEL = {"model_scale": 0.8}
# (Lambda, Gamma) at which the RSIFLC's Kc limit is computed: the paper's gains and the ends
# of its claimed ranges.
GAIN_COUPLING = ((2.0, 0.5), (5.0, 2.0), (5.0, 5.0), (8.0, 5.0))
NO_MOTOR_LAG = {"T_motor": 0.0}
NO_LAGS = {"T_motor": 0.0, "T_thruster": 0.0, "T_sensor": 0.0}


def rsiflc_limits(plant: Mapping) -> dict[str, float | None]:
    """The RSIFLC's linear stability limits at rest in Kc, Gamma, Lambda (the paper's other
    gains, 80 % model) and in the model error (%, uniform scale), with plant values `plant`."""
    def gain(name):
        return lambda v: ({**PAPER_MODEL, name: v}, dict(plant))
    error = stability_limit("rsiflc", lambda e: ({"model_scale": 1.0 - e / 100.0}, dict(plant)),
                            20.0, 98.0)
    return {"Kc": stability_limit("rsiflc", gain("Kc"), 5.0, 400.0),
            "Gamma": stability_limit("rsiflc", gain("Gamma"), 2.0, 400.0),
            "Lambda": stability_limit("rsiflc", gain("Lambda"), 5.0, 100.0),
            "model_error": error}


def _pid_analysis(key: str, gains: Mapping[str, float], inertia: np.ndarray) -> dict:
    KP, KI, KD = gains["KP"], gains["KI"], gains["KD"]
    eigen = np.linalg.eigvalsh(inertia)
    sampled = {scale: sampled_poles(key, {"model_scale": scale}) for scale in (1.0, 0.8)}
    return {"gains": dict(gains), "inertia_limit": linear_analysis.pid_inertia_limit(KP, KI, KD),
            "routh_stable": [linear_analysis.cubic_is_hurwitz(m, KD, KP, KI) for m in eigen],
            "axis_poles": [_complex_list(linear_analysis.pid_axis_poles(m, KP, KI, KD))
                           for m in eigen],
            "ideal_poles": _complex_list(linear_analysis.eigenvalues_by_real_part(
                linear_analysis.pid_task_loop_matrix(inertia, KP, KI, KD))),
            "sampled_rightmost": {str(s): _complex(p[0]) for s, p in sampled.items()},
            "sampled_damping": {str(s): linear_analysis.oscillatory_damping(p)
                                for s, p in sampled.items()},
            "sampled_poles": _complex_list(sampled[0.8][:16])}


def linear_study(truth: PlantParameters = PlantParameters()) -> dict:
    """The linear analysis the report shows (JSON-able; model only, no simulation): the task
    inertia at rest, the PID's Routh-Hurwitz condition and poles for the paper's and the
    tuned gains, the tuning's pole scan, the RSIFLC's linear limits with and without the
    joint-motor lag, and each linearizable controller's joint-motor-lag limit."""
    rest = tuning.rest_configuration(TaskControlSettings())
    inertia = linear_analysis.task_inertia_matrix(truth, rest)
    paper_gains = CONFIGURATIONS["pid"].controller.law.Settings()
    gains = {"pid": {"KP": paper_gains.KP, "KI": paper_gains.KI, "KD": paper_gains.KD},
             PID_TUNED: dict(CONFIGURATIONS[PID_TUNED].parameters)}
    scan = {}
    for pole in (1.0, 2.0, 3.0, 4.0, 5.0):
        values = tuning.tuned_pid_gains(truth, pole=pole)
        poles = {scale: sampled_poles("pid", {**values, "model_scale": scale})
                 for scale in (1.0, 0.8)}
        scan[str(pole)] = {"gains": values,
                           "rightmost": max((_complex(p[0]) for p in poles.values())),
                           "damping": min(linear_analysis.oscillatory_damping(p)
                                          for p in poles.values())}
    motor = {key: stability_limit(key, lambda t: (dict(PAPER_MODEL), {"T_motor": t}), 0.0, 1.0)
             for key in ("rsiflc", "cflc", "pid", PID_TUNED)}
    coupling = [{"Lambda": lam, "Gamma": gamma,
                 "Kc": stability_limit("rsiflc", lambda v, lam=lam, gamma=gamma: (
                     {**PAPER_MODEL, "Lambda": lam, "Gamma": gamma, "Kc": v}, {}), 0.5, 400.0)}
                for lam, gamma in GAIN_COUPLING]
    return {"rest_pose_deg": [math.degrees(v) for v in rest[2:]],
            "task_inertia_rest": inertia.tolist(),
            "task_inertia_rest_eigenvalues": np.linalg.eigvalsh(inertia).tolist(),
            "geometric_mean_inertia": tuning.geometric_mean_inertia(inertia.tolist()),
            "tuned_pid_pole": tuning.TUNED_PID_POLE,
            "tuned_pid_min_damping": tuning.TUNED_PID_MIN_DAMPING,
            "pid": {key: _pid_analysis(key, g, inertia) for key, g in gains.items()},
            "tuning_scan": scan,
            "rsiflc_limits": {"default_lags": rsiflc_limits({}),
                              "no_motor_lag": rsiflc_limits(NO_MOTOR_LAG),
                              "no_lags": rsiflc_limits(NO_LAGS)},
            "motor_lag_limits": motor, "gain_coupling": coupling}


def _complex(value) -> list[float]:
    value = complex(value)
    return [value.real, value.imag]


def _complex_list(values) -> list[list[float]]:
    return [_complex(v) for v in values]


# -- the robustness studies the report draws on (sweeps) -------------------------------------
ALL_SYSTEMS = tuple(CONFIGURATIONS)
# Without the paper-gain PID where its instability at every value adds nothing (linear_study).
STABLE_SYSTEMS = tuple(s for s in CONFIGURATIONS if s != "pid")


@dataclass(frozen=True)
class Study:
    """A sweep the claims draw on: results/sweeps/<name>/ of the command `command()`. The
    scenarios have no sensor noise, so that the bias floor does not flatten the curves by
    construction: one seed per point."""

    name: str
    preset: str
    scenario: str
    systems: tuple[str, ...]
    claims: str

    def command(self) -> str:
        systems = " ".join(f"-c {s}" for s in self.systems)
        return (f"python3 orchestration/run.py sweep --preset {self.preset} -s {self.scenario} "
                f"{systems} --seeds 1 --metric {STUDY_METRIC} -n {self.name}")


STUDY_METRIC = "true_norm_rms"
STUDIES: dict[str, Study] = {s.name: s for s in (
    Study("report-montecarlo", "montecarlo", RANDOM_MODEL, ALL_SYSTEMS, "Conclusion 4"),
    Study("report-montecarlo-hard", "montecarlo-hard", RANDOM_MODEL, STABLE_SYSTEMS,
          "Conclusion 4"),
    Study("report-t-motor", "t-motor", PAPER_NO_NOISE, ALL_SYSTEMS, "lag-limited ranges"),
    Study("report-t-thruster", "t-thruster", PAPER_NO_NOISE, STABLE_SYSTEMS,
          "lag-limited ranges"),
    Study("report-kc", "kc", PAPER_NO_NOISE, ALL_SYSTEMS, "Fig. 15(a)"),
    Study("report-gamma", "gamma", PAPER_NO_NOISE, ("rsiflc", PID_TUNED), "Fig. 15(b)"),
    Study("report-lambda", "lambda", PAPER_NO_NOISE, ("rsiflc", "smc", PID_TUNED),
          "Fig. 16(a)"),
    Study("report-inertia", "inertia", PAPER_NO_NOISE, STABLE_SYSTEMS, "Fig. 16(b)"),
)}


@dataclass(frozen=True)
class StudyResults:
    """The successful runs of a study: per system, the swept value -> the metric (the mean
    over the runs of that point), and how many runs there were and how long they took."""

    values: dict[str, dict[float, float]]
    runs: int
    failed: int
    wall_time: float
    axis: str

    def curve(self, system: str) -> tuple[list[float], list[float]]:
        points = sorted(self.values.get(system, {}).items())
        return [x for x, _ in points], [y for _, y in points]


# -- the claims ------------------------------------------------------------------------------
REPRODUCED, PARTLY, NOT, NOT_TESTED = "reproduced", "partly", "not", "not tested"
PAPER_FOUR = TABLE_IV_CONTROLLERS     # the paper's four controllers, as in its Table IV
RANGE_END_RATIO = 2.0   # a lag's range ends where the path error doubles (or at rest it is unstable)
FLAT_RATIO = 1.5        # "similar performance": within this factor of the nominal point's
ORDER_OF_1E3 = (5e-4, 5e-3)  # m: "in the range of 10^-3" (Fig. 13's text)


@dataclass(frozen=True)
class Claim:
    number: int
    claim: str
    where: str
    ours: str
    verdict: str
    reason: str


class Evidence:
    """What the claims are judged on: run_statistics per condition and system, the
    linear_study, StudyResults by study name (absent when not run), the plant's noise."""

    def __init__(self, statistics: Mapping, analysis: Mapping | None,
                 studies: Mapping[str, StudyResults], noise_std: float, noise_mean: float):
        self.statistics, self.analysis, self.studies = statistics, analysis, studies
        self.noise_std, self.noise_mean = noise_std, noise_mean

    def has(self, condition: str, *systems: str) -> bool:
        return condition in self.statistics and all(
            s in self.statistics[condition] for s in systems)

    def stat(self, condition: str, system: str, kind: str = "true", axis: str = "x",
             statistic: str = "rms") -> float:
        return paper_sampled(self.statistics[condition][system]["metrics"], kind, axis,
                             statistic)

    def systems(self, condition: str, among=PAPER_FOUR) -> list[str]:
        return [s for s in among if s in self.statistics.get(condition, {})]

    def ranking(self, condition: str, axis: str = "x", kind: str = "true",
                among=PAPER_FOUR) -> list[str]:
        return sorted(self.systems(condition, among),
                      key=lambda s: self.stat(condition, s, kind, axis))

    def ranking_text(self, condition: str, axis: str = "x", among=PAPER_FOUR) -> str:
        return " < ".join(f"{label(s)} {_m(self.stat(condition, s, 'true', axis))}"
                          for s in self.ranking(condition, axis, among=among))

    def extra(self, condition: str, system: str, group: str, name: str) -> float:
        return self.statistics[condition][system][group][name]


def _m(value: float | None) -> str:
    """A length in m with 2 significant digits, e.g. 0.0086 or 0.00073."""
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.2g}"


def fmt(value: float | None, digits: int = 3) -> str:
    """`digits` significant digits; "-" for a missing or non-finite value."""
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def _missing(what: str) -> tuple[str, str, str]:
    return ("-", NOT_TESTED, f"needs {what}")


def _study_missing(name: str) -> tuple[str, str, str]:
    return ("-", NOT_TESTED, f"the study {name} has not been run (`{STUDIES[name].command()}`)")


def range_end(x: list[float], y: list[float], ratio: float = RANGE_END_RATIO) -> float | None:
    """The first swept value at which y exceeds `ratio` times its value at the first x (None
    if it never does)."""
    for value, metric in zip(x, y):
        if metric > ratio * y[0]:
            return value
    return None


def flat_up_to(x: list[float], y: list[float], nominal: float,
               ratio: float = FLAT_RATIO) -> tuple[float, float]:
    """The range of swept values around `nominal` (one of x) over which y stays within
    `ratio` times its value at `nominal`."""
    points = sorted(zip(x, y))
    k = min(range(len(points)), key=lambda i: abs(points[i][0] - nominal))
    limit = ratio * points[k][1]
    low = high = k
    while low > 0 and points[low - 1][1] <= limit:
        low -= 1
    while high < len(points) - 1 and points[high + 1][1] <= limit:
        high += 1
    return points[low][0], points[high][0]


def _paper_rms() -> list[float]:
    return [PAPER_TABLE_IV[c][a]["rms"] for c in PAPER_TABLE_IV for a in ("x", "y")]


ClaimRule = Callable[[Evidence], tuple[str, str, str]]


def _table_iv_ranking(ev: Evidence):
    conditions = [c for c in (PAPER_SCENARIO, PAPER_NO_NOISE, PAPER_ZERO_MEAN_NOISE,
                              NOMINAL_SCENARIO) if ev.has(c, *PAPER_FOUR)]
    if not conditions:
        return _missing("the conditions (a)-(d) with the four controllers")
    best = {c: all(ev.ranking(c, a)[0] == "rsiflc" for a in ("x", "y")) for c in conditions}
    ours = "; ".join(f"{short_name(c)} x: {ev.ranking_text(c)}" for c in conditions)
    held = [short_name(c) for c in conditions if best[c]]
    failed = [short_name(c) for c in conditions if not best[c]]
    verdict = REPRODUCED if not failed else PARTLY if held else NOT
    reason = (f"RSIFLC has the smallest true error in x and y in {', '.join(held) or 'no condition'}"
              + (f", not in {', '.join(failed)}" if failed else ""))
    if ev.has(PAPER_ZERO_MEAN_NOISE, "rsiflc", PID_TUNED) and \
            ev.stat(PAPER_ZERO_MEAN_NOISE, PID_TUNED) < ev.stat(PAPER_ZERO_MEAN_NOISE, "rsiflc"):
        reason += (f"; with zero-mean noise (c) the tuned PID beats it "
                   f"({_m(ev.stat(PAPER_ZERO_MEAN_NOISE, PID_TUNED))} vs "
                   f"{_m(ev.stat(PAPER_ZERO_MEAN_NOISE, 'rsiflc'))} m)")
    return ours, verdict, reason + "."


def _table_iv_values(ev: Evidence):
    if not ev.has(PAPER_SCENARIO, *PAPER_FOUR):
        return _missing("condition (a)")
    sigma = ev.noise_std
    paper = _paper_rms()
    measured = [ev.stat(PAPER_SCENARIO, s, "measured", a) for s in PAPER_FOUR if s != "pid"
                for a in ("x", "y")]
    delta = [ev.extra(PAPER_SCENARIO, s, "true_minus_measured", f"{a}_rms")
             for s in ev.systems(PAPER_SCENARIO, ALL_SYSTEMS) for a in ("x", "y")]
    ours = (f"(a): measured-error RMS {_m(min(measured))}-{_m(max(measured))} m (bound: the "
            f"noise std {_m(sigma)} m); true minus measured {_m(min(delta))}-{_m(max(delta))} m "
            f"RMS; paper's RMS {_m(min(paper))}-{_m(max(paper))} m")
    verdict = NOT if max(paper) < sigma else PARTLY
    reason = (f"The printed RMS values are {sigma / max(paper):.2g}-{sigma / min(paper):.2g} x "
              "below the noise std that any causal controller's measured error carries, and "
              "below the bias that a true error with integral action carries")
    if ev.has(PAPER_NO_NOISE, "rsiflc", "cflc", "smc"):
        reason += ("; they resemble our noise-free true errors (b): " + ", ".join(
            f"{label(s)} {_m(ev.stat(PAPER_NO_NOISE, s))} vs {_m(PAPER_TABLE_IV[s]['x']['rms'])}"
            for s in ("rsiflc", "cflc", "smc")) + " m (x RMS)")
    return ours, verdict, reason + "."


def _bias_floor(ev: Evidence):
    if not ev.has(PAPER_SCENARIO, "rsiflc"):
        return _missing("condition (a)")
    floor = math.sqrt(2.0) * ev.noise_mean
    norm = ev.stat(PAPER_SCENARIO, "rsiflc", "true", "norm")
    others = {s: ev.stat(PAPER_SCENARIO, s, "true", "norm")
              for s in ev.systems(PAPER_SCENARIO, ALL_SYSTEMS) if s != "pid"}
    ours = (f"(a) true-error norm RMS: " + ", ".join(f"{label(s)} {_m(v)}" for s, v in
                                                     others.items())
            + f" m; bias floor {ev.noise_mean:g} sqrt(2) = {_m(floor)} m")
    verdict = NOT if norm >= 0.9 * floor else PARTLY
    return ours, verdict, ("A biased position sensor cannot be corrected by feedback: a "
                           "controller that follows its measurement sits on the floor "
                           f"(RSIFLC {norm / floor:.2f} x the floor).")


def _pid_max_error(ev: Evidence):
    if not (ev.has(PAPER_SCENARIO, *PAPER_FOUR) and ev.analysis):
        return _missing("condition (a) and the linear analysis")
    me = {s: max(ev.stat(PAPER_SCENARIO, s, "true", a, "me") for a in ("x", "y"))
          for s in PAPER_FOUR}
    pid = ev.analysis["pid"]["pid"]
    worst = max(me, key=me.get) == "pid"
    ours = (f"(a) PID ME {_m(ev.stat(PAPER_SCENARIO, 'pid', 'true', 'x', 'me'))} / "
            f"{_m(ev.stat(PAPER_SCENARIO, 'pid', 'true', 'y', 'me'))} m (x / y); Routh limit "
            f"KP KD / KI = {fmt(pid['inertia_limit'])} kg vs task inertia "
            + " / ".join(fmt(v) for v in ev.analysis["task_inertia_rest_eigenvalues"])
            + f" kg; sampled loop grows at {fmt(pid['sampled_rightmost']['0.8'][0])} 1/s")
    verdict = PARTLY if worst else NOT
    paper_me = PAPER_TABLE_IV["pid"]["x"]["me"]
    return ours, verdict, (f"PID is {'the worst' if worst else 'not the worst'}, but with the "
                           "paper's gains it is linearly unstable on this plant and ends in a "
                           f"drag-limited oscillation {me['pid'] / paper_me:.0f} x larger than "
                           f"{paper_me:g} m.")


def _pid_gains(ev: Evidence):
    if not ev.analysis:
        return _missing("the linear analysis")
    paper, tuned = ev.analysis["pid"]["pid"], ev.analysis["pid"][PID_TUNED]
    unstable = not any(paper["routh_stable"])
    stable = all(tuned["routh_stable"]) and tuned["sampled_rightmost"]["0.8"][0] < 0
    g = tuned["gains"]
    ours = (f"paper's gains: Routh limit {fmt(paper['inertia_limit'])} kg, both directions "
            f"unstable; tuned (KP {fmt(g['KP'])}, KI {fmt(g['KI'])}, KD {fmt(g['KD'])}): limit "
            f"{fmt(tuned['inertia_limit'])} kg, damping {fmt(tuned['sampled_damping']['0.8'], 2)}")
    if ev.has(PAPER_NO_NOISE, PID_TUNED):
        ours += f", (b) x RMS {_m(ev.stat(PAPER_NO_NOISE, PID_TUNED))} m"
    verdict = REPRODUCED if unstable and stable else PARTLY
    return ours, verdict, ("The PID's stability hinges on KP KD / KI against the task inertia; "
                           "a stated tuning for this plant makes it stable and accurate.")


def _convergence(ev: Evidence):
    if not ev.has(INITIAL_ERROR, *[s for s in PAPER_FOUR if s != "pid"]):
        return _missing("condition (e)")
    systems = ev.systems(INITIAL_ERROR, ALL_SYSTEMS)
    t10 = {s: ev.extra(INITIAL_ERROR, s, "convergence", "t_10pct") for s in systems}
    tc = {s: ev.extra(INITIAL_ERROR, s, "convergence", "t_converged") for s in systems}
    e0 = ev.extra(INITIAL_ERROR, "rsiflc", "convergence", "e0")
    ours = (f"(e) from ||e(0)|| = {_m(e0)} m, within 10 % / below {CONVERGED * 1000:g} mm at: "
            + ", ".join(f"{label(s)} {_seconds(t10[s])} / {_seconds(tc[s])}" for s in systems))
    finite = {s: t for s, t in t10.items() if t is not None and s in PAPER_FOUR}
    fastest = bool(finite) and min(finite, key=finite.get) == "rsiflc"
    floor = ev.has(PAPER_SCENARIO, "rsiflc") and \
        ev.stat(PAPER_SCENARIO, "rsiflc", "true", "norm") > CONVERGED
    verdict = (PARTLY if floor else REPRODUCED) if fastest else NOT
    reason = ("The RSIFLC converges fastest of the paper's four without noise" if fastest else
              "The RSIFLC is not the fastest to converge")
    if floor:
        reason += (", but under the stated noise its true error never falls below the "
                   f"bias floor ({_m(ev.stat(PAPER_SCENARIO, 'rsiflc', 'true', 'norm'))} m RMS)")
    return ours, verdict, reason + "."


def _seconds(value: float | None) -> str:
    """A settling time: '1.7 s', or 'never' (within the window)."""
    return "never" if value is None else f"{fmt(value, 2)} s"


def _effort(ev: Evidence):
    conditions = [c for c in (PAPER_SCENARIO, PAPER_NO_NOISE) if ev.has(c, *PAPER_FOUR)]
    if not conditions:
        return _missing("condition (a) or (b)")
    parts, smoothest = [], {}
    for c in conditions:
        variation = {s: ev.extra(c, s, "effort", "thrust_variation")
                     for s in ev.systems(c, ALL_SYSTEMS)}
        smoothest[c] = min((s for s in variation if s in PAPER_FOUR), key=variation.get)
        parts.append(f"{short_name(c)} thrust-command variation " + ", ".join(
            f"{label(s)} {fmt(v, 3)}" for s, v in variation.items()) + " N/s")
    wins = [c for c in conditions if smoothest[c] == "rsiflc"]
    below_smc = all(ev.extra(c, "rsiflc", "effort", "thrust_variation")
                    < ev.extra(c, "smc", "effort", "thrust_variation") for c in conditions)
    verdict = REPRODUCED if len(wins) == len(conditions) else PARTLY if wins or below_smc \
        else NOT
    reason = ("Smoother than the SMC in every condition" if below_smc else
              "Not smoother than the SMC everywhere")
    noisy = [c for c in conditions if c not in wins]
    if noisy:
        reason += (f", but in {', '.join(short_name(c) for c in noisy)} its high-gain feedback "
                   f"passes more of the noise to the actuators than "
                   f"{label(smoothest[noisy[0]])}")
    return "; ".join(parts), verdict, reason + "."


def _vehicle(ev: Evidence):
    c = PAPER_NO_NOISE if ev.has(PAPER_NO_NOISE, *PAPER_FOUR) else PAPER_SCENARIO
    if not ev.has(c, *PAPER_FOUR):
        return _missing("condition (a) or (b)")
    du = {s: ev.extra(c, s, "vehicle", "du_rms") for s in ev.systems(c, ALL_SYSTEMS)}
    dv = {s: ev.extra(c, s, "vehicle", "dv_rms") for s in ev.systems(c, ALL_SYSTEMS)}
    ours = (f"{short_name(c)} RMS du/dt, dv/dt (m/s2): " + ", ".join(
        f"{label(s)} {fmt(du[s], 2)}, {fmt(dv[s], 2)}" for s in du) + "; u "
        f"{fmt(ev.extra(c, 'rsiflc', 'vehicle', 'u_min'), 2)}..{fmt(ev.extra(c, 'rsiflc', 'vehicle', 'u_max'), 2)}, v "
        f"{fmt(ev.extra(c, 'rsiflc', 'vehicle', 'v_min'), 2)}..{fmt(ev.extra(c, 'rsiflc', 'vehicle', 'v_max'), 2)} m/s (RSIFLC, Fig. 11)")
    others = [du[s] for s in PAPER_FOUR if s not in ("rsiflc", "pid")]
    distinct = du["rsiflc"] < 0.9 * min(others)
    smooth = du["rsiflc"] <= 1.1 * min(others)
    verdict = REPRODUCED if distinct else PARTLY if smooth else NOT
    return ours, verdict, ("Smooth, but not distinctive: the shared null-space term moves the "
                           "vehicle nearly alike for every controller that does not chatter."
                           if not distinct else "Its vehicle motion is the smoothest.")


def _joints(ev: Evidence):
    c = PAPER_SCENARIO
    if not ev.has(c, *PAPER_FOUR):
        return _missing("condition (a)")
    text = ", ".join(f"{label(s)} q1 {ev.extra(c, s, 'joints', 'q1_min_deg'):.0f}..{ev.extra(c, s, 'joints', 'q1_max_deg'):.0f}, "
                     f"q2 {ev.extra(c, s, 'joints', 'q2_min_deg'):.0f}..{ev.extra(c, s, 'joints', 'q2_max_deg'):.0f} deg"
                     for s in ev.systems(c, ALL_SYSTEMS))
    spans = {s: ev.extra(c, s, "joints", "q2_max_deg") - ev.extra(c, s, "joints", "q2_min_deg")
             for s in PAPER_FOUR}
    verdict = PARTLY if spans["pid"] > 180 else REPRODUCED
    return f"(a): {text}", verdict, (
        "The joint motion of the stable controllers stays near the rest pose; the paper-gain "
        f"PID's q2 sweeps {spans['pid']:.0f} deg." if verdict == PARTLY else
        "Every controller keeps the arm near its rest pose.")


def _steady_state(ev: Evidence):
    conditions = [c for c in (PAPER_NO_NOISE, PAPER_SCENARIO) if ev.has(c, "cflc", "smc")]
    if not conditions:
        return _missing("condition (a) or (b)")
    def order(c):
        values = [ev.stat(c, s, "true", a) for s in ("cflc", "smc") for a in ("x", "y")]
        return min(values), max(values)
    ranges = {c: order(c) for c in conditions}
    ours = "; ".join(f"{short_name(c)} CFLC, SMC true RMS {_m(lo)}-{_m(hi)} m"
                     for c, (lo, hi) in ranges.items())
    low, high = ORDER_OF_1E3
    inside = [c for c, (lo, hi) in ranges.items() if low <= lo and hi < high]
    verdict = REPRODUCED if len(inside) == len(conditions) else PARTLY if inside else NOT
    return ours, verdict, (f"Of the order of 1e-3 ({low:g} to {high:g} m) in "
                           f"{', '.join(short_name(c) for c in inside) or 'no condition'}"
                           + ("" if len(inside) == len(conditions) else
                              "; under the stated noise the bias lifts them to about 1e-2")
                           + ".")


def _similar_cflc(ev: Evidence):
    c = PAPER_NO_NOISE
    if not ev.has(c, *PAPER_FOUR):
        return _missing("condition (b)")
    ranking = ev.ranking(c)
    ratio = ev.stat(c, "cflc") / ev.stat(c, "rsiflc")
    ours = f"(b) x: {ev.ranking_text(c)}"
    if ev.has(PAPER_SCENARIO, "cflc", "rsiflc"):
        ours += (f"; (a) CFLC / RSIFLC = {ev.stat(PAPER_SCENARIO, 'cflc') / ev.stat(PAPER_SCENARIO, 'rsiflc'):.2f}")
    paper_order_holds = ranking == ["rsiflc", "cflc", "smc", "pid"]
    verdict = PARTLY if paper_order_holds else NOT
    return ours, verdict, ("The ranking RSIFLC < CFLC < SMC < PID " +
                           ("reproduces" if paper_order_holds else "does not reproduce") +
                           f" without noise, but there the CFLC's error is {ratio:.1f} x the "
                           "RSIFLC's: 'quite similar' holds only on the bias floor of (a).")


def _lag_limited(ev: Evidence, key: str, claimed: float, name: str, unit: str = ""):
    """(ours, verdict, why) of a range the paper claims up to `claimed`, from the RSIFLC's
    linear limits with the default lags, without the motor lag and without any lag."""
    limits = ev.analysis["rsiflc_limits"]
    lag, motor, free = (limits[k][key] for k in ("default_lags", "no_motor_lag", "no_lags"))
    ours = (f"linear limit at rest {name} < {fmt(lag)}{unit} (default lags), < {fmt(motor)}{unit} "
            f"with T_motor = 0, < {fmt(free)}{unit} without lags")
    def reaches(limit):
        return limit is None or limit >= claimed
    if reaches(lag):
        return ours, REPRODUCED, "within the range"
    verdict = PARTLY if reaches(free) else NOT
    where = ("the joint-motor lag alone" if reaches(motor) else
             "the lags together (joint motors, sensors, thrusters)" if reaches(free) else
             "not the lags alone")
    return ours, verdict, (f"the range ends at about {fmt(lag, 2)}{unit} instead of "
                           f"{claimed:g}{unit}; what ends it early is {where}, which the "
                           "paper does not state (our chosen values)")


def _gain_claim(name: str, study: str, nominal: float, claimed: float, mechanism: str):
    def rule(ev: Evidence):
        if not ev.analysis:
            return _missing("the linear analysis")
        ours, verdict, why = _lag_limited(ev, name, claimed, name)
        if study in ev.studies:
            x, y = ev.studies[study].curve("rsiflc")
            low, high = flat_up_to(x, y, nominal)
            ours += (f"; sweep (b): within {FLAT_RATIO} x of {name} = {nominal:g} for "
                     f"{low:g}-{high:g}, at {x[-1]:g}: {_m(y[-1])} m RMS")
        return ours, verdict, f"{why[0].upper()}{why[1:]}: {mechanism}."
    return rule


def _lambda_claim(ev: Evidence):
    if not ev.analysis:
        return _missing("the linear analysis")
    ours, verdict, why = _lag_limited(ev, "Lambda", 10.0, "Lambda")
    if "report-lambda" in ev.studies:
        x, y = ev.studies["report-lambda"].curve("rsiflc")
        ours += "; sweep (b): " + ", ".join(f"{v:g}: {_m(m)}" for v, m in zip(x, y)
                                            if v in (2.0, 5.0, 10.0, 15.0)) + " m RMS"
    lag = ev.analysis["rsiflc_limits"]["default_lags"]["Lambda"]
    return ours, PARTLY if verdict != REPRODUCED else verdict, (
        f"A knee exists, but it falls at {fmt(lag, 2)}, where the chosen lags put it, not at a "
        "property of the law: " + why + ".")


def _inertia_claim(ev: Evidence):
    if not ev.analysis:
        return _missing("the linear analysis")
    ours, verdict, why = _lag_limited(ev, "model_error", 70.0, "model error", " %")
    if "report-inertia" in ev.studies:
        res = ev.studies["report-inertia"]
        at70 = {s: res.values.get(s, {}).get(70.0) for s in ("rsiflc", "cflc", "smc", PID_TUNED)}
        ours += "; sweep (b) at 70 %: " + ", ".join(f"{label(s)} {_m(v)}" for s, v in
                                                     at70.items() if v is not None) + " m RMS"
    return ours, verdict, (f"{why[0].upper()}{why[1:]}; and the uniform scale is a pure gain "
                           "error that leaves the null-space mapping exact.")


def _monte_carlo(ev: Evidence):
    name = "report-montecarlo"
    if name not in ev.studies:
        return _study_missing(name)
    parts, spread = [], {}
    for study in (name, "report-montecarlo-hard"):
        if study not in ev.studies:
            continue
        res = ev.studies[study]
        level = "x/ 1.3" if study == name else "x/ 2"
        cells = []
        for s in ALL_SYSTEMS:
            values = list(res.values.get(s, {}).values())
            if values:
                cells.append(f"{label(s)} {_m(float(np.median(values)))} / {_m(max(values))}")
                spread[study, s] = max(values) / float(np.median(values))
        parts.append(f"{level}, {len(next(iter(res.values.values())))} seeds, median / worst "
                     "norm RMS: " + ", ".join(cells) + " m")
    rs = spread.get((name, "rsiflc"), math.inf)
    smc = spread.get((name, "smc"), 1.0)
    verdict = REPRODUCED if rs <= 1.1 else PARTLY
    return "; ".join(parts), verdict, (
        f"Random coefficient errors hardly move the RSIFLC (worst/median {rs:.2f}) while the "
        f"SMC degrades (worst/median {smc:.2f}); a systematic under-estimate beyond the "
        "lag-limited range still breaks it (row 15).")


def _immunity(ev: Evidence):
    if not ev.has(PAPER_NO_NOISE, "rsiflc") or not ev.has(NOMINAL_SCENARIO, "rsiflc"):
        return _missing("conditions (b) and (d)")
    b, d = ev.stat(PAPER_NO_NOISE, "rsiflc"), ev.stat(NOMINAL_SCENARIO, "rsiflc")
    ours = f"RSIFLC x RMS (b) {_m(b)} vs (d) {_m(d)} m"
    if ev.has(PAPER_SCENARIO, "rsiflc"):
        ours += f", (a) {_m(ev.stat(PAPER_SCENARIO, 'rsiflc'))} m"
    verdict = PARTLY if b <= 1.2 * d else NOT
    return ours, verdict, ("Immune to the disturbance and the 80 % model, not to the sensor "
                           "bias, nor to gains outside the lag-limited range.")


def _stability(ev: Evidence):
    if not ev.analysis:
        return _missing("the linear analysis")
    motor = ev.analysis["motor_lag_limits"]
    ours = "joint-motor-lag limit at rest: " + ", ".join(
        f"{label(s)} {lag_text(v)}" for s, v in motor.items())
    smallest = min((s for s in motor if motor[s]), key=lambda s: motor[s])
    verdict = NOT if smallest == "rsiflc" else PARTLY
    return ours, verdict, ("The Lyapunov argument leaves out the actuator and sensor dynamics; "
                           "with them the RSIFLC has the smallest lag margin of the stable "
                           "linearizable controllers." if verdict == NOT else
                           "With the actuator lags, the RSIFLC's margin is not the smallest.")


def lag_text(limit: float | None) -> str:
    """A joint-motor-lag limit: '0.086 s', 'unstable at any lag' (0), '> 1 s' (None)."""
    return "> 1 s" if limit is None else "unstable at any lag" if limit == 0 else \
        f"{fmt(limit, 2)} s"


def _coupling(ev: Evidence):
    if not ev.analysis:
        return _missing("the linear analysis")
    rows = ev.analysis["gain_coupling"]
    values = [r["Kc"] for r in rows if r["Kc"] is not None]
    ours = "Kc limit at rest: " + ", ".join(
        f"{fmt(r['Kc'], 2)} (Lambda {r['Lambda']:g}, Gamma {r['Gamma']:g})" for r in rows)
    ratio = max(values) / min(values)
    verdict = NOT if ratio > 3 else REPRODUCED
    return ours, verdict, (f"The admissible Kc shrinks {ratio:.0f}-fold across the paper's own "
                           "Lambda and Gamma ranges: the gains share one velocity-loop bound.")


def _best_tuned(ev: Evidence):
    if not ev.analysis:
        return _missing("the linear analysis")
    ours = (f"paper-gain PID unstable (limit {fmt(ev.analysis['pid']['pid']['inertia_limit'])} kg)")
    if ev.has(PAPER_NO_NOISE, "cflc", "smc", PID_TUNED):
        ours += (f"; (b) x RMS CFLC {_m(ev.stat(PAPER_NO_NOISE, 'cflc'))}, SMC "
                 f"{_m(ev.stat(PAPER_NO_NOISE, 'smc'))}, tuned PID "
                 f"{_m(ev.stat(PAPER_NO_NOISE, PID_TUNED))} m")
    return ours, NOT, ("Gains tuned on the authors' vehicle do not carry over: at least the "
                       "PID needs a tuning for this plant.")


def _qualitative(ev: Evidence):
    return "-", NOT_TESTED, ("Design effort and simplicity are qualitative; a simulation "
                             "cannot refute them.")


CLAIMS: tuple[tuple[str, str, ClaimRule], ...] = (
    ("the proposed scheme gives minimum tracking errors in x and y compared to the other "
     "controllers", "Table IV, Sec. V-C", _table_iv_ranking),
    ("Table IV's values (RMS 4.7e-4 to 2.9e-3 m) under noise of mean 0.01 m, std 0.01 m",
     "Table IV", _table_iv_values),
    ("tracking \"despite ... internal noises\" (mean 0.01 m on the position)",
     "Abstract, Sec. V-C", _bias_floor),
    ("the PID gives the maximum error, 0.0385 m", "Sec. V-C, Table IV", _pid_max_error),
    ("conventional controllers (PID) provide limited stability and depend on their gains; "
     "the PID shows poor performance", "Conclusion 2, Figs. 9-10", _pid_gains),
    ("the proposed controller's error norm immediately falls to zero", "Figs. 9-10, 13",
     _convergence),
    ("smooth control efforts compared to CFLC, SMC and PID", "Fig. 9", _effort),
    ("smooth change in forward (surge) and sway velocity", "Fig. 11", _vehicle),
    ("joint-space positions", "Fig. 12", _joints),
    ("CFLC and SMC keep steady-state errors in the range of 1e-3", "Fig. 13", _steady_state),
    ("RSIFLC tight, PID adequate, then CFLC, then SMC; CFLC and RSIFLC quite similar",
     "Fig. 14", _similar_cflc),
    ("similar performance for Kc from 0.05 to 80", "Fig. 15(a)",
     _gain_claim("Kc", "report-kc", 5.0, 80.0, "beyond it the velocity loop's bandwidth "
                 "outruns the lagged actuators and the loop becomes a limit cycle")),
    ("similar performance for Gamma from 0.05 to 50", "Fig. 15(b)",
     _gain_claim("Gamma", "report-gamma", 2.0, 50.0, "the estimator acts as a direct velocity "
                 "feedback whose gain the lagged actuators cannot follow")),
    ("satisfactory for Lambda from 2 to 10, degrading beyond 10", "Fig. 16(a)", _lambda_claim),
    ("good performance even with a 70 % error in the inertia matrix", "Fig. 16(b)",
     _inertia_claim),
    ("poor knowledge of the model matrices suffices; SMC needs an exact model",
     "Conclusion 4", _monte_carlo),
    ("great immunity to external disturbances and parameter uncertainties", "Conclusion 5",
     _immunity),
    ("the proposed controller increases the closed loop's stability (global asymptotic "
     "stability, Lemma 1)", "Conclusion 1, Sec. IV", _stability),
    ("no strong relations between the control gains: they can be tuned one by one",
     "Sec. V-C", _coupling),
    ("all the controllers are tuned to their best parameter settings", "Sec. V-C",
     _best_tuned),
    ("the CFLC needs trial-and-error tuning; the RSIFLC is simple, with fewer parameters",
     "Conclusions 3, 6", _qualitative),
)


def claims(evidence: Evidence) -> list[Claim]:
    """Every claim of CLAIMS judged on `evidence`."""
    out = []
    for number, (claim, where, rule) in enumerate(CLAIMS, start=1):
        ours, verdict, reason = rule(evidence)
        out.append(Claim(number, claim, where, ours, verdict, reason))
    return out
