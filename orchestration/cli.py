"""The `python orchestration/run.py` command line (see `--help`).

Commands:
  run (default)  run a scenario for one or more controllers through the FMUs and the SSP
                 systems; write CSVs, metrics (Table IV layout), figures (Figs. 9-14), report
  regress        rerun stored regression references and report every difference
  build          build the FMUs and SSP archives that are stale
  sweep          robustness studies: parameter sweeps and Monte Carlo over noise seeds,
                 in local processes or on a Dask cluster (orchestration/sweep.py)
Every user error ends with one line `error: ...` and exit code 2; results are written
atomically (a run that fails leaves no half-written results folder).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

from orchestration.bootstrap import PROJECT_ROOT
from orchestration.ssp_master import SspError

CONTROLLERS = ("rsiflc", "cflc", "smc", "pid")
SCENARIOS = ("paper", "nominal")
REFERENCE_DIR = PROJECT_ROOT / "regression"
REGRESSION_STOP_TIME = 20.0


class UsageError(Exception):
    """A problem with what the user asked for: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, not argparse's usage block
        raise UsageError(f"{message} (see --help)")


def _assignment(text: str) -> tuple[str, float | int | bool]:
    name, sep, value = text.partition("=")
    if not sep or "." not in name:
        raise argparse.ArgumentTypeError(f"'{text}' is not of the form component.variable=value")
    lowered = value.strip().lower()
    if lowered in ("true", "false"):
        return name, lowered == "true"
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}': '{value}' is not a number or true/false")
    return name, int(number) if number.is_integer() and "." not in value and "e" not in lowered \
        else number


def _jobs(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number >= 1")
    return int(text)


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number")
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number > 0")
    return value


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="run.py", description=__doc__.split("\n\n")[0],
                     formatter_class=argparse.RawDescriptionHelpFormatter,
                     epilog="Without a command: `run` with its defaults (paper scenario, all "
                            "four controllers, results/paper/).")
    commands = parser.add_subparsers(dest="command", parser_class=_Parser)

    def common(p):
        p.add_argument("-c", "--controller", action="append", choices=CONTROLLERS,
                       help="controller to run (repeatable; default: all four)")
        p.add_argument("-s", "--scenario", default="paper", choices=SCENARIOS,
                       help="parameter set of the SSP systems: 'paper' (current, disturbance, "
                            "noise, 80%% model; Section V-C) or 'nominal' (default: paper)")
        p.add_argument("--stop-time", type=_positive, help="simulated seconds (default: the "
                       "SSP's DefaultExperiment, 180 s)")
        p.add_argument("--step", type=_positive, help="communication step in s (default: the "
                       "SSP's osp:FixedStepAlgorithm baseStepSize, 0.01 s)")
        p.add_argument("--set", action="append", type=_assignment, default=[],
                       metavar="COMPONENT.VARIABLE=VALUE",
                       help="override a parameter after the parameter set (repeatable), e.g. "
                            "--set controller.Kc=10 --set plant.noise_seed=3")
        p.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    run = commands.add_parser("run", help="run a scenario and write results (default command)")
    common(run)
    run.add_argument("--ssp", type=Path, action="append",
                     help="run this .ssp archive or unpacked folder instead of the project's "
                          "(repeatable; the result is named after the file)")
    run.add_argument("-o", "--output", type=Path,
                     help="results folder (default: results/<scenario>/)")
    run.add_argument("-j", "--jobs", type=_jobs, default=os.cpu_count() or 1,
                     help="runs at once, each in its own process (default: the number of "
                          "CPUs)")
    regress = commands.add_parser("regress", help="compare runs with the stored references")
    common(regress)
    regress.add_argument("--references", type=Path, default=REFERENCE_DIR,
                         help="reference folder (default: regression/)")
    regress.add_argument("--update", action="store_true",
                         help="write the references from this run instead of comparing")
    regress.set_defaults(scenario=None)  # all scenarios unless one is named
    commands.add_parser("build", help="build the stale FMUs and SSP archives")
    from orchestration.sweep import add_arguments as sweep_arguments
    sweep = commands.add_parser("sweep", help="parameter sweeps / Monte Carlo (presets of "
                                "Figs. 15, 16); results/sweeps/<study>/")
    common(sweep)
    sweep_arguments(sweep)
    return parser


def _simulate(ssp: Path, args, overrides: dict | None = None) -> "np.ndarray":
    from orchestration.ssp_master import SspSystem
    if not args.quiet:
        print(f"[run] {ssp.name}: scenario '{args.scenario}'", file=sys.stderr, flush=True)
    with SspSystem(ssp) as system:
        return system.simulate(parameter_set=args.scenario,
                               parameters={**dict(args.set), **(overrides or {})},
                               stop_time=args.stop_time, step_size=args.step,
                               progress=not args.quiet)


def _simulate_to_csv(ssp: Path, scenario: str, parameters: dict, stop_time, step,
                     csv_path: Path, progress: bool = False) -> "np.ndarray":
    """Run one system and write its CSV (in a worker process, or in this one)."""
    from orchestration.ssp_master import SspSystem, write_csv
    with SspSystem(ssp) as system:
        result = system.simulate(parameter_set=scenario, parameters=parameters,
                                 stop_time=stop_time, step_size=step, progress=progress)
    write_csv(result, csv_path)
    return result


def _simulate_all(systems: dict[str, Path], args, folder: Path) -> dict[str, "np.ndarray"]:
    """Every system's run, written to folder/<name>.csv, in `args.jobs` worker processes at
    once (runs are deterministic, so the results equal those of one process)."""
    jobs = min(args.jobs, len(systems))
    if jobs == 1:
        results = {}
        for name, path in systems.items():
            if not args.quiet:
                print(f"[run] {path.name}: scenario '{args.scenario}'", file=sys.stderr,
                      flush=True)
            results[name] = _simulate_to_csv(path, args.scenario, dict(args.set),
                                             args.stop_time, args.step, folder / f"{name}.csv",
                                             progress=not args.quiet)
        return results
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
        futures = {name: pool.submit(_simulate_to_csv, path, args.scenario, dict(args.set),
                                     args.stop_time, args.step, folder / f"{name}.csv")
                   for name, path in systems.items()}
        if not args.quiet:
            print(f"[run] {', '.join(systems)}: scenario '{args.scenario}', {jobs} processes",
                  file=sys.stderr, flush=True)
        results = {}
        for name, future in futures.items():
            results[name] = future.result()
            if not args.quiet:
                print(f"[run] {name} done after {time.perf_counter() - started:.1f} s",
                      file=sys.stderr, flush=True)
    return results


def _systems(args) -> dict[str, Path]:
    from orchestration.ssp_build import ssp_path
    if getattr(args, "ssp", None):
        return {path.stem: path for path in args.ssp}
    return {name: ssp_path(name) for name in (args.controller or CONTROLLERS)}


def command_run(args) -> int:
    from orchestration.figures import write_figures
    from orchestration.metrics import controller_metrics
    from orchestration.report import atomic_output_dir, write_report
    systems = _systems(args)
    output = args.output or PROJECT_ROOT / "results" / args.scenario
    started = time.perf_counter()
    with atomic_output_dir(output) as folder:
        results = _simulate_all(systems, args, folder)
        metrics = {name: controller_metrics(result) for name, result in results.items()}
        figures = write_figures(results, folder)
        write_report(metrics, folder, args.scenario, "every 0.9 s (about 200 points, as the "
                     "paper's L2/RMS suggests) and every communication step", figure_paths=figures)
    if not args.quiet:
        print(f"[run] wrote {output} in {time.perf_counter() - started:.1f} s", file=sys.stderr)
    print(output / "report.md")
    return 0


def command_regress(args) -> int:
    from orchestration.regression import SENSITIVITY_PERTURBATION, compare_to_reference, \
        format_differences, rounding_sensitivity, write_reference
    args.stop_time = args.stop_time or REGRESSION_STOP_TIME
    failures = 0
    for scenario in ([args.scenario] if args.scenario else SCENARIOS):
        args.scenario = scenario
        for name, path in _systems(args).items():
            result = _simulate(path, args)
            if args.update:
                twin = _simulate(path, args, {"plant.x0": float(result["plant.x"][0])
                                              * (1 + SENSITIVITY_PERTURBATION)})
                sensitivity = rounding_sensitivity(result, twin)
                if sensitivity:
                    print(f"{scenario}/{name}: compared statistically: {sensitivity}")
                for written in write_reference(result, scenario, name, args.references,
                                               sensitivity=sensitivity):
                    print(f"wrote {written}")
                continue
            differences = compare_to_reference(result, scenario, name, args.references)
            status = "ok" if not differences else f"{len(differences)} differences"
            print(f"{scenario}/{name}: {status}")
            if differences:
                print(format_differences(differences))
                failures += 1
    return 1 if failures else 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        argv.insert(0, "run")
    try:
        args = make_parser().parse_args(argv)
        from orchestration.build import build_all
        build_all(quiet=getattr(args, "quiet", False))
        if args.command == "build":
            return 0
        from orchestration.sweep import command_sweep
        return {"run": command_run, "regress": command_regress,
                "sweep": command_sweep}[args.command](args)
    except KeyboardInterrupt:
        print("error: interrupted; no results were written", file=sys.stderr)
        return 130
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except (SspError, OSError, KeyError, ValueError) as error:
        # SspError, ParameterError and the metrics' and references' errors all name the
        # problem; a user sees that line, not a traceback.
        message = error.args[0] if isinstance(error, KeyError) and error.args else error
        print(f"error: {message}", file=sys.stderr)
        return 2
