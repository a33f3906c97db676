"""Runs of SSP systems for the commands `run` and `regress`: one system's run, several at once
in worker processes, the comparison of a scenario (CSV per system, metrics, figures, report
into one results folder, atomically) and the regression check against regression/.

Systems are named: the controllers of the registry (their archives in build/ssp/) or a user's
.ssp files (named after the file). Progress lines go to stderr unless quiet.
"""
from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from auvmslib.interface import CONFIGURATIONS, PAPER_SCENARIO, PLANT_COMPONENT, column

from orchestration.atomic import atomic_output_dir
from orchestration.claims import linear_study, run_statistics
from orchestration.conditions import ScenarioOptions, condition, read_parameter_set
from orchestration.figures import write_figures
from orchestration.metrics import controller_metrics
from orchestration.paths import PARAMETER_SET_DIR, SWEEPS_DIR, ssp_path
from orchestration.regression import (SENSITIVITY_PERTURBATION, compare_to_reference,
                                      format_differences, rounding_sensitivity, write_reference)
from orchestration.report import (FIGURE_CONDITIONS, KEPT_CONDITIONS, write_conditions_report,
                                  write_report)
from orchestration.ssp.format import ssd_for_parameter_set
from orchestration.ssp.master import simulate
from orchestration.ssp.reader import SspSystem
from orchestration.ssp.results import write_csv

REGRESSION_STOP_TIME = 20.0
SAMPLING_NOTE = ("every 0.9 s (about 200 points, as the paper's L2/RMS suggests) and every "
                 "communication step")


def named_systems(controllers=None, ssp_files=None) -> dict[str, Path]:
    """System name -> archive: the given .ssp files (named after the file), else the
    configurations `controllers` (default: all)."""
    if ssp_files:
        return {Path(path).stem: Path(path) for path in ssp_files}
    return {name: ssp_path(name) for name in (controllers or CONFIGURATIONS)}


def simulate_system(ssp: Path, scenario: str, parameters: dict, stop_time=None, step=None,
                    progress: bool = False) -> np.ndarray:
    """One run of the system in `ssp` with parameter set `scenario` and the overrides, from
    the archive's <scenario>.ssd if it has one (ours do: their SystemStructure.ssd binds only
    the paper set)."""
    with SspSystem(ssp, ssd_for_parameter_set(ssp, scenario)) as system:
        return simulate(system, parameter_set=scenario, parameters=parameters,
                        stop_time=stop_time, step_size=step, progress=progress)


def _simulate_to_csv(ssp: Path, scenario: str, parameters: dict, stop_time, step,
                     csv_path: Path | None, progress: bool = False) -> np.ndarray:
    """Run one system and write its CSV unless csv_path is None (in a worker process, or in
    this one)."""
    result = simulate_system(ssp, scenario, parameters, stop_time, step, progress)
    if csv_path is not None:
        write_csv(result, csv_path)
    return result


def simulate_all(systems: dict[str, Path], scenario: str, parameters: dict, stop_time, step,
                 jobs: int, folder: Path, quiet: bool,
                 per_system: dict[str, dict] | None = None) -> dict[str, np.ndarray]:
    """Every system's run, written to folder/<name>.csv, in `jobs` worker processes at once
    (runs are deterministic, so the results equal those of one process); `per_system`
    replaces `parameters` for the systems it names."""
    per_system = per_system or {}
    jobs = min(jobs, len(systems))
    if jobs == 1:
        results = {}
        for name, path in systems.items():
            _say(quiet, f"{path.name}: scenario '{scenario}'")
            results[name] = _simulate_to_csv(path, scenario, per_system.get(name, parameters),
                                             stop_time, step, folder / f"{name}.csv",
                                             progress=not quiet)
        return results
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
        futures = {name: pool.submit(_simulate_to_csv, path, scenario,
                                     per_system.get(name, parameters), stop_time, step,
                                     folder / f"{name}.csv")
                   for name, path in systems.items()}
        _say(quiet, f"{', '.join(systems)}: scenario '{scenario}', {jobs} processes")
        results = {}
        for name, future in futures.items():
            results[name] = future.result()
            _say(quiet, f"{name} done after {time.perf_counter() - started:.1f} s")
    return results


def compare_scenario(systems: dict[str, Path], scenario: str, parameters: dict, stop_time,
                     step, jobs: int, output: Path, quiet: bool,
                     options: ScenarioOptions = ScenarioOptions()) -> Path:
    """Run every system and write into `output` (replaced atomically): <name>.csv per
    system, metrics.json, table_iv.md, table_iv.csv, the figures, report.md and report.html;
    returns the path of report.md."""
    started = time.perf_counter()
    overrides = _scenario_overrides(systems, [scenario], parameters, options)
    with atomic_output_dir(output) as folder:
        results = simulate_all(systems, scenario, parameters, stop_time, step, jobs, folder,
                               quiet, {n: overrides[scenario, n] for n in systems})
        metrics = {name: controller_metrics(result) for name, result in results.items()}
        figures = write_figures(results, folder)
        write_report(metrics, folder, scenario, SAMPLING_NOTE, figure_paths=figures)
    _say(quiet, f"wrote {output} in {time.perf_counter() - started:.1f} s")
    return output / "report.md"


def _scenario_overrides(systems: dict[str, Path], scenarios, parameters: dict,
                        options: ScenarioOptions) -> dict[tuple[str, str], dict]:
    """(scenario, system) -> the parameter overrides of that run: the scenario options'
    values (from each set's values) under the user's `parameters`."""
    overrides = {(scenario, name): dict(parameters) for scenario in scenarios for name in systems}
    if options == ScenarioOptions():
        return overrides
    for scenario in scenarios:
        for name, path in systems.items():
            with SspSystem(path, ssd_for_parameter_set(path, scenario)) as system:
                variables = {f"{c.name}.{v}" for c in system.components.values()
                             for v in c.variables}
                values = {**system.parameter_values(scenario), **parameters}
            overrides[scenario, name] = {**options.overrides(values, variables), **parameters}
    return overrides


def compare_conditions(systems: dict[str, Path], scenarios, parameters: dict, stop_time, step,
                       jobs: int, output: Path, quiet: bool,
                       options: ScenarioOptions = ScenarioOptions()) -> Path:
    """Run every system in every scenario (parameter set; for its condition's run length
    unless `stop_time` is given) and write into `output` (replaced atomically) one folder per
    scenario (metrics.json, table_iv.md and .csv, report.md and .html; the CSV of every run
    for report.KEPT_CONDITIONS, Figs. 9-14 for FIGURE_CONDITIONS) and the report of the
    conditions side by
    side (report.md, report.html, conditions.json, its figures); returns the path of
    report.md."""
    started = time.perf_counter()
    overrides = _scenario_overrides(systems, scenarios, parameters, options)
    pairs = [(scenario, name) for scenario in scenarios for name in systems]
    with atomic_output_dir(output) as folder:
        for scenario in scenarios:
            (folder / scenario).mkdir()
        jobs = max(1, min(jobs, len(pairs)))
        _say(quiet, f"{len(systems)} systems x {len(scenarios)} conditions "
                    f"({', '.join(scenarios)}), {jobs} processes")
        statistics, kept = {}, {}
        with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
            analysis = pool.submit(linear_study)
            futures = {(scenario, name): pool.submit(
                _simulate_to_csv, systems[name], scenario, overrides[scenario, name],
                stop_time or condition(scenario).stop_time, step,
                folder / scenario / f"{name}.csv" if scenario in KEPT_CONDITIONS else None)
                for scenario, name in pairs}
            for (scenario, name), future in futures.items():
                result = future.result()
                statistics.setdefault(scenario, {})[name] = run_statistics(result)
                if scenario in KEPT_CONDITIONS:
                    kept.setdefault(scenario, {})[name] = result
                _say(quiet, f"{scenario}/{name} done after {time.perf_counter() - started:.1f} s")
            analysis = analysis.result()
        for scenario in scenarios:
            metrics = {n: s["metrics"] for n, s in statistics[scenario].items()}
            figures = write_figures(kept[scenario], folder / scenario) \
                if scenario in FIGURE_CONDITIONS else []
            write_report(metrics, folder / scenario, scenario, SAMPLING_NOTE,
                         figure_paths=figures)
        note = (f"{len(systems)} systems x {len(scenarios)} conditions, "
                f"{_run_length(stop_time, step)}, {jobs} processes: the runs took "
                f"{time.perf_counter() - started:.0f} s." + "".join(
                    f" Options: {line}." for line in options.describe()))
        write_conditions_report(statistics, kept, folder, analysis=analysis,
                                overrides=overrides, sweeps_dir=SWEEPS_DIR,
                                noise=_paper_noise(), run_note=note)
    _say(quiet, f"wrote {output} in {time.perf_counter() - started:.1f} s")
    return output / "report.md"


def _run_length(stop_time, step) -> str:
    return (f"{stop_time:g} s" if stop_time else "180 s (the SSP's default)") + \
        (f" at a step of {step:g} s" if step else "")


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
    failures = 0
    for scenario in scenarios:
        for name, path in systems.items():
            _say(quiet, f"{path.name}: scenario '{scenario}'")
            result = simulate_system(path, scenario, parameters, stop_time, step, not quiet)
            if update:
                initial_x = float(result[column(PLANT_COMPONENT, "x")][0])
                perturbed = {**parameters, f"{PLANT_COMPONENT}.x0":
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
