"""Runs of SSP systems for the commands `run` and `regress`: one system's run, several at once
in worker processes, the comparison of a scenario (CSV per system, metrics, figures, report
into one results folder, atomically), the conditions of the paper's claims side by side (one
folder per condition and the claims report) and the regression check against regression/.

Systems are named: the controllers of the registry (their archives in build/ssp/) or a user's
.ssp files (named after the file). Progress lines go to stderr unless quiet.

Every run is checked before the first one starts (scenario_runs: each system read, its times,
the size of its results and every override, the metrics' sampling), and so is the results
folder (atomic.check_output_dir): a request that cannot succeed ends in seconds with one line.
Runs at once go to worker processes (orchestration/workers.py), stopped with the command.
"""
from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import closing
from pathlib import Path

import numpy as np

from auvmslib.interface import CONFIGURATIONS, PAPER_SCENARIO, PLANT_COMPONENT, column

from orchestration import interrupt
from orchestration.atomic import atomic_output_dir, prepare_output_dir
from orchestration.claims import linear_study, run_statistics
from orchestration.conditions import ScenarioOptions, condition, read_parameter_set
from orchestration.errors import SspError, UsageError
from orchestration.figures import write_figures
from orchestration.metrics import check_sampling, controller_metrics
from orchestration.paths import PARAMETER_SET_DIR, SWEEPS_DIR, ssp_path
from orchestration.regression import (SENSITIVITY_PERTURBATION, compare_to_reference,
                                      format_differences, rounding_sensitivity, write_reference)
from orchestration.report import (FIGURE_CONDITIONS, KEPT_CONDITIONS, write_conditions_report,
                                  write_report)
from orchestration.ssp.format import ssd_for_parameter_set
from orchestration.ssp.master import plan_run, simulate
from orchestration.ssp.reader import SspSystem
from orchestration.ssp.results import write_csv
from orchestration.workers import Task, WorkerError, WorkerPool

REGRESSION_STOP_TIME = 20.0
SAMPLING_NOTE = ("every 0.9 s (about 200 points, as the paper's L2/RMS suggests) and every "
                 "communication step")


def named_systems(controllers=None, ssp_files=None, default=CONFIGURATIONS) -> dict[str, Path]:
    """System name -> archive: the given .ssp files (named after the file), else the
    configurations `controllers` (default: `default`). UsageError for both at once, and for two
    files of one name (results are named after it)."""
    if controllers and ssp_files:
        raise UsageError("give either -c controllers or --ssp systems, not both")
    if not ssp_files:
        return {name: ssp_path(name) for name in dict.fromkeys(controllers or default)}
    systems: dict[str, Path] = {}
    for path in map(Path, ssp_files):
        other = systems.get(path.stem)
        if other is not None and other.resolve() == path.resolve():
            raise UsageError(f"--ssp {path} is given twice")
        if other is not None:
            raise UsageError(f"two systems are named {path.stem} ({other}, {path}): results "
                             "are named after the file; rename one")
        systems[path.stem] = path
    return systems


def open_system(ssp: Path, scenario: str, allow_external_sources: bool = False) -> SspSystem:
    """The system in `ssp`, read for a run of parameter set `scenario`: from the archive's
    <scenario>.ssd if it has one (ours do: their SystemStructure.ssd binds only the paper set)."""
    return SspSystem(ssp, ssd_for_parameter_set(ssp, scenario),
                     allow_external_sources=allow_external_sources)


def simulate_system(ssp: Path, scenario: str, parameters: dict, stop_time=None, step=None,
                    progress: bool = False, allow_external_sources: bool = False) -> np.ndarray:
    """One run of the system in `ssp` with parameter set `scenario` and the overrides."""
    with open_system(ssp, scenario, allow_external_sources) as system:
        return simulate(system, parameter_set=scenario, parameters=parameters,
                        stop_time=stop_time, step_size=step, progress=progress)


def _simulate_to_csv(ssp: Path, scenario: str, parameters: dict, stop_time, step,
                     csv_path: Path | None, progress: bool = False,
                     allow_external_sources: bool = False) -> np.ndarray:
    """Run one system and write its CSV unless csv_path is None (in a worker process, or in
    this one)."""
    result = simulate_system(ssp, scenario, parameters, stop_time, step, progress,
                             allow_external_sources)
    interrupt.check()
    if csv_path is not None:
        write_csv(result, csv_path)
    return result


def simulate_all(systems: dict[str, Path], scenario: str, parameters: dict[str, dict],
                 stop_time, step, jobs: int, folder: Path, quiet: bool,
                 allow_external_sources: bool = False) -> dict[str, np.ndarray]:
    """Every system's run (with its overrides parameters[name]), written to
    folder/<name>.csv, in `jobs` worker processes at once (runs are deterministic, so the
    results equal those of one process)."""
    jobs = min(jobs, len(systems))
    if jobs == 1:
        results = {}
        for name, path in systems.items():
            _say(quiet, f"{path.name}: scenario '{scenario}'")
            results[name] = _simulate_to_csv(path, scenario, parameters[name], stop_time, step,
                                             folder / f"{name}.csv", not quiet,
                                             allow_external_sources)
        return results
    started = time.perf_counter()
    tasks = [Task(name, _simulate_to_csv, (path, scenario, parameters[name], stop_time, step,
                                           folder / f"{name}.csv", False,
                                           allow_external_sources))
             for name, path in systems.items()]
    _say(quiet, f"{', '.join(systems)}: scenario '{scenario}', {jobs} processes")
    results = {}
    with closing(_pool_results(tasks, jobs, lambda key: str(systems[key]))) as finished:
        for key, value in finished:
            results[key] = value
            _say(quiet, f"{key} done after {time.perf_counter() - started:.1f} s")
    return {name: results[name] for name in systems}


def _pool_results(tasks: list[Task], jobs: int, describe) -> Iterator[tuple[object, object]]:
    """(task key, value) of each task as it finishes in `jobs` worker processes; the first
    failure ends them all: a worker's failure as SspError naming describe(key), a task's own
    error as it is. Close it (contextlib.closing) to end the workers when its caller stops
    early."""
    with closing(WorkerPool(jobs).run(tasks)) as events:
        for kind, task, outcome in events:
            if kind != "done":
                continue
            if isinstance(outcome.error, WorkerError):
                raise SspError(f"{describe(task.key)}: {outcome.error}")
            if outcome.error is not None:
                raise outcome.error
            yield task.key, outcome.value


def compare_scenario(systems: dict[str, Path], scenario: str, parameters: dict, stop_time,
                     step, jobs: int, output: Path, quiet: bool,
                     allow_external_sources: bool = False,
                     options: ScenarioOptions = ScenarioOptions(),
                     provenance: dict | None = None) -> Path:
    """Run every system and write into `output` (replaced atomically, if it may be:
    atomic.check_output_dir): <name>.csv per system, metrics.json, table_iv.md,
    table_iv.csv, the figures, report.md and report.html (with `provenance`, the FMUs the
    systems are made of: orchestration.systems); returns the path of report.md. Everything
    is checked before the first run."""
    started = time.perf_counter()
    prepare_output_dir(output, systems.values())
    runs = scenario_runs(systems, {scenario: stop_time}, parameters, options, step,
                         allow_external_sources)
    typed = {name: runs[scenario, name] for name in systems}
    with atomic_output_dir(output, systems.values()) as folder:
        results = simulate_all(systems, scenario, typed, stop_time, step, jobs, folder,
                               quiet, allow_external_sources)
        metrics = {name: controller_metrics(result) for name, result in results.items()}
        interrupt.check()
        figures = write_figures(results, folder)
        interrupt.check()
        write_report(metrics, folder, scenario, SAMPLING_NOTE, figure_paths=figures,
                     provenance=provenance)
        interrupt.check()
    _say(quiet, f"wrote {output} in {time.perf_counter() - started:.1f} s")
    return output / "report.md"


def scenario_runs(systems: dict[str, Path], stop_times: dict[str, float | None],
                  parameters: dict, options: ScenarioOptions, step=None,
                  allow_external_sources: bool = False) -> dict[tuple[str, str], dict]:
    """(scenario, system) -> the typed overrides of that run, for every scenario of
    `stop_times` (scenario -> its run's stop time, None for the SSP's): the scenario options'
    values (ScenarioOptions, from the set's values with the user's) under the user's
    `parameters`. Every run is checked before any starts."""
    runs = {}
    for scenario, stop_time in stop_times.items():
        for name, path in systems.items():
            interrupt.check()
            with open_system(path, scenario, allow_external_sources) as system:
                plan = plan_run(system, parameter_set=scenario, parameters=parameters,
                                stop_time=stop_time, step_size=step)
                overrides = {key: plan.values[key] for key in parameters}
                if options != ScenarioOptions():
                    variables = {f"{c.name}.{v}" for c in system.components.values()
                                 for v in c.variables}
                    overrides = {**options.overrides(plan.values, variables), **overrides}
                    plan = plan_run(system, parameter_set=scenario, parameters=overrides,
                                    stop_time=stop_time, step_size=step)
                check_sampling(plan.start, plan.stop, plan.step)
            runs[scenario, name] = {key: plan.values[key] for key in overrides}
    return runs


def compare_conditions(systems: dict[str, Path], scenarios, parameters: dict, stop_time, step,
                       jobs: int, output: Path, quiet: bool,
                       allow_external_sources: bool = False,
                       options: ScenarioOptions = ScenarioOptions(),
                       provenance: dict | None = None) -> Path:
    """Run every system in every scenario (parameter set; for its condition's run length
    unless `stop_time` is given) and write into `output` (replaced atomically) one folder per
    scenario (metrics.json, table_iv.md and .csv, report.md and .html; the CSV of every run
    for report.KEPT_CONDITIONS, Figs. 9-14 for FIGURE_CONDITIONS) and the report of the
    conditions side by side (report.md, report.html, conditions.json, its figures); returns
    the path of report.md; `provenance` (the FMUs the systems are made of) goes into every
    report. Everything is checked before the first run; the runs and the linear analysis go
    to `jobs` worker processes."""
    started = time.perf_counter()
    prepare_output_dir(output, systems.values())
    stop_times = {s: stop_time or condition(s).stop_time for s in scenarios}
    overrides = scenario_runs(systems, stop_times, parameters, options, step,
                              allow_external_sources)
    with atomic_output_dir(output, systems.values()) as folder:
        for scenario in scenarios:
            (folder / scenario).mkdir()
        tasks = [Task("linear analysis", linear_study, ())] + [
            Task((scenario, name), _simulate_to_csv, (
                systems[name], scenario, overrides[scenario, name], stop_times[scenario], step,
                folder / scenario / f"{name}.csv" if scenario in KEPT_CONDITIONS else None,
                False, allow_external_sources))
            for scenario in scenarios for name in systems]
        jobs = max(1, min(jobs, len(tasks)))
        _say(quiet, f"{len(systems)} systems x {len(scenarios)} conditions "
                    f"({', '.join(scenarios)}), {jobs} processes")
        statistics, kept, analysis = {}, {}, None

        def describe(key) -> str:
            return "the linear analysis" if key == "linear analysis" else \
                f"{systems[key[1]]}, scenario '{key[0]}'"
        with closing(_pool_results(tasks, jobs, describe)) as finished:
            for key, value in finished:
                if key == "linear analysis":
                    analysis = value
                    continue
                scenario, name = key
                statistics.setdefault(scenario, {})[name] = run_statistics(value)
                if scenario in KEPT_CONDITIONS:
                    kept.setdefault(scenario, {})[name] = value
                _say(quiet, f"{scenario}/{name} done after "
                            f"{time.perf_counter() - started:.1f} s")
        statistics = {s: {n: statistics[s][n] for n in systems} for s in scenarios}
        for scenario in scenarios:
            interrupt.check()
            metrics = {n: s["metrics"] for n, s in statistics[scenario].items()}
            figures = write_figures({n: kept[scenario][n] for n in systems},
                                    folder / scenario) if scenario in FIGURE_CONDITIONS else []
            write_report(metrics, folder / scenario, scenario, SAMPLING_NOTE,
                         figure_paths=figures, provenance=provenance)
        lengths = " or ".join(dict.fromkeys(f"{t:g} s" if t else "180 s (the SSP's default)"
                                             for t in stop_times.values()))
        # No wall times or process counts: the same command writes the same files.
        note = (f"{len(systems)} systems x {len(scenarios)} conditions, {lengths}"
                + (f" at a step of {step:g} s" if step else "") + "." + "".join(
                    f" Options: {line}." for line in options.describe()))
        interrupt.check()
        write_conditions_report(statistics, kept, folder, analysis=analysis,
                                overrides=overrides, sweeps_dir=SWEEPS_DIR,
                                noise=_paper_noise(), run_note=note, provenance=provenance)
        interrupt.check()
    _say(quiet, f"wrote {output} in {time.perf_counter() - started:.1f} s")
    return output / "report.md"


def _paper_noise() -> tuple[float, float]:
    """(mean, std) of the position noise of the project's paper set."""
    values = {n: float(v) for n, _, v in read_parameter_set(
        PARAMETER_SET_DIR / f"{PLANT_COMPONENT}.{PAPER_SCENARIO}.ssv")
        if n in ("noise_pos_mean", "noise_pos_std")}
    return values["noise_pos_mean"], values["noise_pos_std"]


def regress(systems: dict[str, Path], scenarios, parameters: dict, stop_time, step,
            references: Path, update: bool, quiet: bool) -> int:
    """Rerun every system in every scenario and compare with its reference in `references`
    (update: write the references instead, classifying rounding-sensitive runs); prints one
    line per case and the differences. Returns 1 if any case differs, else 0."""
    stop_time = stop_time or REGRESSION_STOP_TIME
    runs = scenario_runs(systems, dict.fromkeys(scenarios, stop_time), parameters,
                         ScenarioOptions(), step)
    failures = 0
    for scenario in scenarios:
        for name, path in systems.items():
            overrides = runs[scenario, name]
            _say(quiet, f"{path.name}: scenario '{scenario}'")
            result = simulate_system(path, scenario, overrides, stop_time, step, not quiet)
            if update:
                initial_x = float(result[column(PLANT_COMPONENT, "x")][0])
                perturbed = {**overrides, f"{PLANT_COMPONENT}.x0":
                             initial_x * (1 + SENSITIVITY_PERTURBATION)}
                _say(quiet, f"{path.name}: scenario '{scenario}', perturbed twin")
                twin = simulate_system(path, scenario, perturbed, stop_time, step, not quiet)
                sensitivity = rounding_sensitivity(result, twin)
                if sensitivity:
                    print(f"{scenario}/{name}: compared statistically: {sensitivity}")
                for written in write_reference(result, scenario, name, references,
                                               sensitivity=sensitivity):
                    print(f"wrote {written}")
                continue
            differences = compare_to_reference(result, scenario, name, references)
            print(f"{scenario}/{name}: " + ("ok" if not differences
                                            else f"{len(differences)} differences"))
            if differences:
                print(format_differences(differences))
                failures += 1
    return 1 if failures else 0


def _say(quiet: bool, text: str) -> None:
    if not quiet:
        print(f"[run] {text}", file=sys.stderr, flush=True)
