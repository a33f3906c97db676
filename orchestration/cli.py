"""The `python orchestration/run.py` command line (see `--help`).

Commands:
  run (default)  run one or more scenarios for one or more controllers through the FMUs and
                 the SSP systems; write CSVs, metrics (Table IV layout), figures (Figs.
                 9-14), reports; without -s the conditions of the paper's claims side by
                 side with the claims report (results/report/)
  regress        rerun stored regression references and report every difference
  build          build the FMUs and SSP archives that are stale
  sweep          robustness studies: parameter sweeps and Monte Carlo over noise seeds,
                 in local processes or on a Dask cluster (orchestration/sweep.py)
Every user error ends with one line `error: ...` and exit code 2; results are written
atomically (a run that fails leaves no half-written results folder). SIGINT, SIGTERM and
SIGHUP stop a command cleanly (orchestration/interrupt.py): one line `error: interrupted
(...)`, exit code 130, 143 or 129, nothing left behind. Any other failure is a bug: one line
`error: internal error: ...`, exit code 70 (AUVMS_DEBUG=1 shows the traceback).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from contextlib import contextmanager
from pathlib import Path

from auvmslib.interface import (CONFIGURATIONS, PAPER_PARAMETER_SETS, PAPER_SCENARIO,
                                PARAMETER_SETS)

from orchestration import interrupt, runs, sweep, sweep_exec, sweep_report, systems
from orchestration.build import build_all
from orchestration.conditions import DEFAULT_CONDITIONS, ScenarioOptions
from orchestration.errors import SspError, UsageError
from orchestration.paths import REFERENCE_DIR, RESULTS_DIR
from orchestration.systems import DEFAULT_VARIANT, VARIANTS

# The systems' parameter sets, the default (the paper's scenario) first.
SCENARIOS = (PAPER_SCENARIO, *(s for s in PARAMETER_SETS if s != PAPER_SCENARIO))
# The sets regress checks by default (the references of regression/).
REGRESSION_SCENARIOS = (PAPER_SCENARIO,
                        *(s for s in PAPER_PARAMETER_SETS if s != PAPER_SCENARIO))
# Where `run` writes the conditions side by side (several -s, or none).
CONDITIONS_RESULTS = "report"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, not argparse's usage block
        raise UsageError(f"{message} (see --help)")


EXIT_USAGE, EXIT_INTERNAL = 2, 70


def _assignment(text: str) -> tuple[str, str]:
    """'component.variable=value' -> (path, value text); the value is typed later by the FMU
    variable it sets (orchestration/ssp/reader.py typed_value), the same for every command."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or "." not in name or not value.strip():
        raise argparse.ArgumentTypeError(f"'{text}' is not of the form component.variable=value")
    return name, value.strip()


def assignments(pairs: list[tuple[str, str]]) -> dict[str, str]:
    """The --set overrides as a dict; UsageError for a path given twice."""
    found: dict[str, str] = {}
    for name, value in pairs:
        if name in found:
            raise UsageError(f"--set {name} is given twice ({found[name]} and {value})")
        found[name] = value
    return found


def _jobs(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number >= 1")
    return int(text)


def _error_pair(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"'{text}' is not EX,EY (two numbers, m)")
    return values


def _seed(text: str) -> int:
    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number >= 0")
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
                     epilog="Without a command: `run` with its defaults (the conditions of "
                            "the paper's claims side by side, every controller, "
                            f"results/{CONDITIONS_RESULTS}/).")
    commands = parser.add_subparsers(dest="command", parser_class=_Parser)

    def common(p, default_controllers: str, several_scenarios: bool = False):
        p.add_argument("-c", "--controller", action="append", choices=tuple(CONFIGURATIONS),
                       help=f"controller to run (repeatable; default: {default_controllers}; "
                            "pid_tuned is the PID tuned for this plant)")
        p.add_argument("-s", "--scenario", choices=SCENARIOS,
                       action="append" if several_scenarios else "store",
                       default=None if several_scenarios else PAPER_SCENARIO,
                       help="parameter set of the SSP systems: 'paper' (current, disturbance, "
                            "noise, 80%% model; Section V-C), 'nominal' or a condition of "
                            "orchestration/conditions.py" + (
                                " (repeatable; default: the conditions of the paper's claims, "
                                f"{', '.join(DEFAULT_CONDITIONS)}; with --ssp: paper)"
                                if several_scenarios
                                else " (default: paper)"))
        p.add_argument("--stop-time", type=_positive, help="simulated seconds (default: the "
                       "SSP's DefaultExperiment, 180 s)")
        p.add_argument("--step", type=_positive, help="communication step in s (default: the "
                       "SSP's osp:FixedStepAlgorithm baseStepSize, 0.01 s)")
        p.add_argument("--set", action="append", type=_assignment, default=[],
                       metavar="COMPONENT.VARIABLE=VALUE",
                       help="override a parameter after the parameter set (repeatable), e.g. "
                            "--set controller.Kc=10 --set plant.noise_seed=3")
        p.add_argument("--variant", choices=tuple(VARIANTS),
                       help=f"the FMUs of the project's systems: 'native' (C, "
                            f"build/fmus/native/) or 'python' (pythonfmu, the model library "
                            f"as it is; build/fmus/); default: {DEFAULT_VARIANT}")
        p.add_argument("--fmu", action="append", type=systems.parse_swap, default=[],
                       metavar="COMPONENT=FILE",
                       help="swap a component (trajectory, controller, plant) for this FMU, "
                            "checked against the component's contract first (repeatable; a "
                            "controller runs as a system of its own beside those of -c)")
        p.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    run = commands.add_parser("run", help="run a scenario and write results (default command)")
    common(run, "all five", several_scenarios=True)
    run.add_argument("--initial-error", type=_error_pair, metavar="EX,EY",
                     help="start the end effector EX, EY metres from the path (the vehicle "
                          "moved, the arm in its pose)")
    run.add_argument("--model-seed", type=_seed, metavar="N",
                     help="the controllers' model with every coefficient off by its own "
                          "random factor drawn from seed N (docs/parameters.md)")
    run.add_argument("--random-estimates", type=_seed, metavar="SEED",
                     help="random initial estimates of the RSIFLC's disturbance estimator "
                          "(within +-1 N, drawn from SEED)")
    run.add_argument("--ssp", type=Path, action="append",
                     help="run this .ssp archive or unpacked folder instead of the project's "
                          "(repeatable; the result is named after the file; not with -c)")
    external_sources(run)
    run.add_argument("-o", "--output", type=Path,
                     help="results folder (default: results/<scenario>/, or "
                          f"results/{CONDITIONS_RESULTS}/ for several)")
    run.add_argument("-j", "--jobs", type=_jobs, default=os.cpu_count() or 1,
                     help="runs at once, each in its own process (default: the number of "
                          "CPUs)")
    regress = commands.add_parser("regress", help="compare runs with the stored references")
    common(regress, "all five")
    regress.add_argument("--references", type=Path, default=REFERENCE_DIR,
                         help="reference folder (default: regression/)")
    regress.add_argument("--update", action="store_true",
                         help="write the references from this run instead of comparing")
    regress.set_defaults(scenario=None)  # all scenarios unless one is named
    commands.add_parser("build", help="build the stale FMUs and SSP archives")
    study = commands.add_parser("sweep", help="parameter sweeps / Monte Carlo (presets of "
                                "Figs. 15, 16); results/sweeps/<study>/")
    common(study, "rsiflc")
    sweep.add_arguments(study)
    external_sources(study)
    return parser


def external_sources(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--allow-external-sources", action="store_true",
                        help="let an --ssp system load FMUs and parameter sets from outside its "
                             "archive or folder (refused otherwise)")


@contextmanager
def selected_systems(args, default):
    """The systems the command runs (orchestration/systems.py): the user's --ssp files, or
    the project's on the chosen variant with the --fmu swaps."""
    ssp_files = getattr(args, "ssp", None)
    systems.check_variant_option(args.variant, ssp_files, args.fmu)
    if ssp_files:
        yield systems.Selection(runs.named_systems(args.controller, ssp_files), None)
        return
    with systems.selected(args.controller, default, args.variant, args.fmu,
                          args.quiet) as selection:
        yield selection


def command_run(args) -> int:
    # The conditions are the project's parameter sets; a user's system runs 'paper' unless
    # told otherwise.
    default = [PAPER_SCENARIO] if args.ssp else DEFAULT_CONDITIONS
    scenarios = list(dict.fromkeys(args.scenario or default))
    options = ScenarioOptions(args.initial_error, args.model_seed, args.random_estimates)
    with selected_systems(args, CONFIGURATIONS) as selection:
        if len(scenarios) == 1:
            output = args.output or RESULTS_DIR / scenarios[0]
            print(runs.compare_scenario(selection.systems, scenarios[0], assignments(args.set),
                                        args.stop_time, args.step, args.jobs, output,
                                        args.quiet, args.allow_external_sources, options,
                                        selection.provenance()))
        else:
            output = args.output or RESULTS_DIR / CONDITIONS_RESULTS
            print(runs.compare_conditions(selection.systems, scenarios, assignments(args.set),
                                          args.stop_time, args.step, args.jobs, output,
                                          args.quiet, args.allow_external_sources, options,
                                          selection.provenance()))
    return 0


def command_regress(args) -> int:
    scenarios = [args.scenario] if args.scenario else REGRESSION_SCENARIOS
    with selected_systems(args, CONFIGURATIONS) as selection:
        print(f"regress: {systems.VARIANT_DESCRIPTIONS[selection.variant]} "
              f"({selection.provenance()['fmus']}/)"
              + "".join(f", {option}" for option in selection.swaps), flush=True)
        return runs.regress(selection.systems, scenarios, assignments(args.set),
                            args.stop_time, args.step, args.references, args.update,
                            args.quiet)


def command_sweep(args) -> int:
    with selected_systems(args, ("rsiflc",)) as selection:
        return _sweep(args, selection.systems)


def _sweep(args, chosen: dict[str, Path]) -> int:
    args.set = assignments(args.set)
    study = sweep.define_study(args, chosen)
    sweep.check_execution_options(args)
    specs = sweep.expand(study)
    if args.dry_run:
        for spec in specs:
            print(spec.key, spec.system, dict(spec.overrides))
        print(f"{len(specs)} runs", flush=True)
        return 0
    done = sweep_exec.run_study(study, specs, jobs=args.jobs, scheduler=args.scheduler,
                                retry_failed=args.retry_failed, timeout=args.timeout,
                                quiet=args.quiet)
    written = sweep_report.write_report(study, specs, done.table, study.folder, args.metric)
    summary = next(p for p in written if p.name == "summary.md")
    print(f"{summary}: {done.executed} runs executed ({done.failed} failed), {done.skipped} "
          f"skipped as already done; {done.succeeded(specs)}/{len(specs)} runs of the study "
          "succeeded")
    return 0


COMMANDS = {"run": command_run, "regress": command_regress, "sweep": command_sweep}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        argv.insert(0, "run")
    try:
        with interrupt.stop_on_signals():
            args = make_parser().parse_args(argv)
            with interrupt.raising():
                build_all(quiet=getattr(args, "quiet", False))
            if args.command == "build":
                return 0
            interrupt.check()
            return COMMANDS[args.command](args)
    except interrupt.Interrupted as stopped:
        return _error(stopped, stopped.exit_code)
    except KeyboardInterrupt:       # before the handlers were installed, or after
        return _error("interrupted (SIGINT); no results were written", 130)
    except UsageError as error:
        return _error(error, EXIT_USAGE)
    except (SspError, OSError, KeyError, ValueError) as error:
        if os.environ.get("AUVMS_DEBUG") == "1":
            raise
        # SspError, ParameterError and the metrics' and references' errors all name the
        # problem; a user sees that line, not a traceback.
        message = error.args[0] if isinstance(error, KeyError) and error.args else error
        return _error(message, EXIT_USAGE)
    except Exception as error:
        if os.environ.get("AUVMS_DEBUG") == "1":
            raise
        return _error(f"internal error: {type(error).__name__}: {' '.join(str(error).split())} "
                      "(AUVMS_DEBUG=1 shows the traceback; please report it)", EXIT_INTERNAL)


def _error(message, code: int) -> int:
    """Print `error: message` as one line of its own (one per line of a ContractError),
    return the exit code."""
    for line in getattr(message, "lines", None) or [message]:
        print(f"error: {' '.join(str(line).split())}", file=sys.stderr, flush=True)
    return code
