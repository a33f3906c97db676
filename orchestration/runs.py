"""Runs of SSP systems for the commands `run` and `regress`: one system's run, several at once
in worker processes, the comparison of a scenario (CSV per system, metrics, figures, report
into one results folder, atomically) and the regression check against regression/.

Systems are named: the controllers of the registry (their archives in build/ssp/) or a user's
.ssp files (named after the file). Progress lines go to stderr unless quiet.

Every run is checked before the first one starts (check_runs: each system read, its times,
the size of its results and every override, the metrics' sampling), and so is the results
folder (atomic.check_output_dir): a request that cannot succeed ends in seconds with one line.
Runs at once go to worker processes (orchestration/workers.py), stopped with the command.
"""
from __future__ import annotations

import sys
import time
from contextlib import closing
from pathlib import Path

import numpy as np

from auvmslib.interface import CONTROLLERS, PLANT_COMPONENT, column

from orchestration import interrupt
from orchestration.atomic import atomic_output_dir, prepare_output_dir
from orchestration.errors import SspError, UsageError
from orchestration.figures import write_figures
from orchestration.metrics import check_sampling, controller_metrics
from orchestration.paths import ssp_path
from orchestration.regression import (SENSITIVITY_PERTURBATION, compare_to_reference,
                                      format_differences, rounding_sensitivity, write_reference)
from orchestration.report import write_report
from orchestration.ssp.format import ssd_for_parameter_set
from orchestration.ssp.master import plan_run, simulate
from orchestration.ssp.reader import SspSystem
from orchestration.ssp.results import write_csv
from orchestration.workers import Task, WorkerError, WorkerPool

REGRESSION_STOP_TIME = 20.0
SAMPLING_NOTE = ("every 0.9 s (about 200 points, as the paper's L2/RMS suggests) and every "
                 "communication step")


def named_systems(controllers=None, ssp_files=None, default=CONTROLLERS) -> dict[str, Path]:
    """System name -> archive: the given .ssp files (named after the file), else the
    registry's `controllers` (default: `default`). UsageError for both at once, and for two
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


def check_runs(systems: dict[str, Path], scenario: str, parameters: dict, stop_time=None,
               step=None, allow_external_sources: bool = False) -> dict[str, dict]:
    """Check the run of every system before any runs: SspError, UsageError or ValueError
    names the first problem. Returns the overrides of each system, typed."""
    typed = {}
    for name, path in systems.items():
        interrupt.check()
        with open_system(path, scenario, allow_external_sources) as system:
            plan = plan_run(system, parameter_set=scenario, parameters=parameters,
                            stop_time=stop_time, step_size=step)
            check_sampling(plan.start, plan.stop, plan.step)
            typed[name] = {key: plan.values[key] for key in parameters}
    return typed


def simulate_system(ssp: Path, scenario: str, parameters: dict, stop_time=None, step=None,
                    progress: bool = False, allow_external_sources: bool = False) -> np.ndarray:
    """One run of the system in `ssp` with parameter set `scenario` and the overrides."""
    with open_system(ssp, scenario, allow_external_sources) as system:
        return simulate(system, parameter_set=scenario, parameters=parameters,
                        stop_time=stop_time, step_size=step, progress=progress)


def _simulate_to_csv(ssp: Path, scenario: str, parameters: dict, stop_time, step,
                     csv_path: Path, progress: bool = False,
                     allow_external_sources: bool = False) -> np.ndarray:
    """Run one system and write its CSV (in a worker process, or in this one)."""
    result = simulate_system(ssp, scenario, parameters, stop_time, step, progress,
                             allow_external_sources)
    interrupt.check()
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
    with closing(WorkerPool(jobs).run(tasks)) as events:
        for kind, task, outcome in events:
            if kind != "done":
                continue
            if isinstance(outcome.error, WorkerError):
                raise SspError(f"{systems[task.key]}: {outcome.error}")
            if outcome.error is not None:
                raise outcome.error
            results[task.key] = outcome.value
            _say(quiet, f"{task.key} done after {time.perf_counter() - started:.1f} s")
    return {name: results[name] for name in systems}


def compare_scenario(systems: dict[str, Path], scenario: str, parameters: dict, stop_time,
                     step, jobs: int, output: Path, quiet: bool,
                     allow_external_sources: bool = False) -> Path:
    """Run every system and write into `output` (replaced atomically, if it may be:
    atomic.check_output_dir): <name>.csv per system, metrics.json, table_iv.md,
    table_iv.csv, the figures and report.md; returns the path of report.md. Everything is
    checked before the first run."""
    started = time.perf_counter()
    prepare_output_dir(output, systems.values())
    typed = check_runs(systems, scenario, parameters, stop_time, step, allow_external_sources)
    with atomic_output_dir(output, systems.values()) as folder:
        results = simulate_all(systems, scenario, typed, stop_time, step, jobs, folder,
                               quiet, allow_external_sources)
        metrics = {name: controller_metrics(result) for name, result in results.items()}
        interrupt.check()
        figures = write_figures(results, folder)
        interrupt.check()
        write_report(metrics, folder, scenario, SAMPLING_NOTE, figure_paths=figures)
        interrupt.check()
    _say(quiet, f"wrote {output} in {time.perf_counter() - started:.1f} s")
    return output / "report.md"


def regress(systems: dict[str, Path], scenarios, parameters: dict, stop_time, step,
            references: Path, update: bool, quiet: bool) -> int:
    """Rerun every system in every scenario and compare with its reference in `references`
    (update: write the references instead, classifying rounding-sensitive runs); prints one
    line per case and the differences. Returns 1 if any case differs, else 0."""
    stop_time = stop_time or REGRESSION_STOP_TIME
    typed = {scenario: check_runs(systems, scenario, parameters, stop_time, step)
             for scenario in scenarios}
    failures = 0
    for scenario in scenarios:
        for name, path in systems.items():
            overrides = typed[scenario][name]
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
