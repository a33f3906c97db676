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

from auvmslib.interface import CONTROLLERS, PLANT_COMPONENT, column

from orchestration.atomic import atomic_output_dir
from orchestration.figures import write_figures
from orchestration.metrics import controller_metrics
from orchestration.paths import ssp_path
from orchestration.regression import (SENSITIVITY_PERTURBATION, compare_to_reference,
                                      format_differences, rounding_sensitivity, write_reference)
from orchestration.report import write_report
from orchestration.ssp.format import ssd_for_parameter_set
from orchestration.ssp.master import simulate
from orchestration.ssp.reader import SspSystem
from orchestration.ssp.results import write_csv

REGRESSION_STOP_TIME = 20.0
SAMPLING_NOTE = ("every 0.9 s (about 200 points, as the paper's L2/RMS suggests) and every "
                 "communication step")


def named_systems(controllers=None, ssp_files=None) -> dict[str, Path]:
    """System name -> archive: the given .ssp files (named after the file), else the
    registry's `controllers` (default: all)."""
    if ssp_files:
        return {Path(path).stem: Path(path) for path in ssp_files}
    return {name: ssp_path(name) for name in (controllers or CONTROLLERS)}


def simulate_system(ssp: Path, scenario: str, parameters: dict, stop_time=None, step=None,
                    progress: bool = False) -> np.ndarray:
    """One run of the system in `ssp` with parameter set `scenario` and the overrides, from
    the archive's <scenario>.ssd if it has one (ours do: their SystemStructure.ssd binds only
    the paper set)."""
    with SspSystem(ssp, ssd_for_parameter_set(ssp, scenario)) as system:
        return simulate(system, parameter_set=scenario, parameters=parameters,
                        stop_time=stop_time, step_size=step, progress=progress)


def _simulate_to_csv(ssp: Path, scenario: str, parameters: dict, stop_time, step,
                     csv_path: Path, progress: bool = False) -> np.ndarray:
    """Run one system and write its CSV (in a worker process, or in this one)."""
    result = simulate_system(ssp, scenario, parameters, stop_time, step, progress)
    write_csv(result, csv_path)
    return result


def simulate_all(systems: dict[str, Path], scenario: str, parameters: dict, stop_time, step,
                 jobs: int, folder: Path, quiet: bool) -> dict[str, np.ndarray]:
    """Every system's run, written to folder/<name>.csv, in `jobs` worker processes at once
    (runs are deterministic, so the results equal those of one process)."""
    jobs = min(jobs, len(systems))
    if jobs == 1:
        results = {}
        for name, path in systems.items():
            _say(quiet, f"{path.name}: scenario '{scenario}'")
            results[name] = _simulate_to_csv(path, scenario, parameters, stop_time, step,
                                             folder / f"{name}.csv", progress=not quiet)
        return results
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
        futures = {name: pool.submit(_simulate_to_csv, path, scenario, parameters, stop_time,
                                     step, folder / f"{name}.csv")
                   for name, path in systems.items()}
        _say(quiet, f"{', '.join(systems)}: scenario '{scenario}', {jobs} processes")
        results = {}
        for name, future in futures.items():
            results[name] = future.result()
            _say(quiet, f"{name} done after {time.perf_counter() - started:.1f} s")
    return results


def compare_scenario(systems: dict[str, Path], scenario: str, parameters: dict, stop_time,
                     step, jobs: int, output: Path, quiet: bool) -> Path:
    """Run every system and write into `output` (replaced atomically): <name>.csv per
    system, metrics.json, table_iv.md, table_iv.csv, the figures and report.md; returns the
    path of report.md."""
    started = time.perf_counter()
    with atomic_output_dir(output) as folder:
        results = simulate_all(systems, scenario, parameters, stop_time, step, jobs, folder,
                               quiet)
        metrics = {name: controller_metrics(result) for name, result in results.items()}
        figures = write_figures(results, folder)
        write_report(metrics, folder, scenario, SAMPLING_NOTE, figure_paths=figures)
    _say(quiet, f"wrote {output} in {time.perf_counter() - started:.1f} s")
    return output / "report.md"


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
