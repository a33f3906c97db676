"""Benchmark: what the 180 s paper scenario costs, in each form of the FMUs and without FMI.

    python3 orchestration/bench.py [-c CONTROLLER] [--repeat N] [--stop-time S]
                                   [--skip {inprocess,libcosim,floor,run-py,sweep,breakdown}]
                                   [--sweep-stop-time S] [--json FILE] [--compare EARLIER.json]

In one run on one machine it measures, per controller, several repetitions each in a fresh
process (so every figure starts cold and peak memory is the run's own), interleaved (each
repetition runs every kind once, so that a drift of the machine's speed hits all alike):
- python:           the SSP system on the pythonfmu FMUs (build/ssp/auvms_<c>.ssp, set
                    'paper') through our master (orchestration/ssp/master.py);
- python-inprocess: the same closed loop from the Python model library directly
                    (orchestration/in_process.py, auvmslib.closed_loop: same integrator, step
                    and Jacobi exchange, no FMI), the floor of the pythonfmu FMUs;
- native:           the SSP system on the native C FMUs (auvms_<c>_native.ssp) through our
                    master;
- native-libcosim:  the same native .ssp in libcosim (libcosimpy);
- native-floor:     the native FMUs' own work: the time of their fmi2DoStep calls alone,
                    summed, in the project's C host (tests/native/fmi2_host.c, compiled here
                    with gcc; one C process, no Python), the floor of any master (the host's
                    own exchange, one value per call, and CSV rows are not counted);
then, whole processes, `python orchestration/run.py -q -o DIR` (the default run: every
system in the conditions of the paper's claims, figures, reports; FMUs already built) and
the Fig. 15(a) study for the four controllers (`run.py sweep --preset kc
-c rsiflc -c cflc -c smc -c pid`, 132 runs on all cores), each with --variant python and
--variant native, interleaved; and one instrumented repetition of python and
python-inprocess for a breakdown per communication step (plant integration, controller,
trajectory, FMI calls and data exchange, master loop; an instrumented run steps in the
master's Python loop, the others in its C loop, orchestration/ssp/stepper.c).

It prints medians, the spread (min..max), real-time factors, the ratios (of the medians;
paired per repetition, which cancels a drift of the machine's speed; of the fastest
repetitions, which a slowed machine cannot make faster), how far the final end effector of
each kind is from the native run's, and peak memory, and writes all figures as JSON (default
results/bench/bench.json) so a later run can be compared with --compare. Timings of the
kinds are wall times of the simulation alone, measured inside each child process.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from collections import defaultdict
from pathlib import Path

if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from orchestration.bootstrap import ensure_environment
    ensure_environment()

from fmpy import read_model_description
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

from auvmslib.closed_loop import simulate as simulate_in_process
from auvmslib.interface import (CONTROLLER_COMPONENT, CONTROLLERS, PAPER_SCENARIO, PLANT,
                                PLANT_COMPONENT, column, controller_of_model)

from orchestration.build import build_all, compile_library
from orchestration.in_process import closed_loop_objects
from orchestration.native_build import fmi2_headers
from orchestration.paths import PROJECT_ROOT, RESULTS_DIR, ssp_path
from orchestration.ssp.master import simulate
from orchestration.ssp.reader import SspSystem
from orchestration.sweep import PRESETS

SCENARIO = PAPER_SCENARIO
# kind -> (variant of the FMUs: None for the pythonfmu FMUs, what measures it, --skip name)
KINDS = {"python": (None, "master", None),
         "python-inprocess": (None, "inprocess", "inprocess"),
         "native": ("native", "master", None),
         "native-libcosim": ("native", "libcosim", "libcosim"),
         "native-floor": ("native", "floor", "floor")}
REFERENCE_KIND = "native"
# (numerator, denominator) of each ratio printed; each only when both kinds ran.
RATIOS = (("python", "native"), ("python", "python-inprocess"), ("native-libcosim", "native"),
          ("native", "native-floor"))
VARIANTS = ("python", "native")         # run.py's and the sweep's --variant, before and after
C_HOST_SOURCE = PROJECT_ROOT / "tests" / "native" / "fmi2_host.c"
SWEEP_PRESET = ("--preset", "kc", "-c", "rsiflc", "-c", "cflc", "-c", "smc", "-c", "pid")
DEFAULT_JSON = RESULTS_DIR / "bench" / "bench.json"
FORMAT_VERSION = 2
CHILD_FLAG = "--child"


# -- measurements, each in its own child process --------------------------------------------
def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class _Timers:
    """Accumulated wall time per label."""

    def __init__(self):
        self.seconds: dict[str, float] = defaultdict(float)

    def wrap(self, label: str, function):
        seconds, clock = self.seconds, time.perf_counter

        def timed(*args):
            started = clock()
            try:
                return function(*args)
            finally:
                seconds[label] += clock() - started
        return timed

    def fmi_call(self, component: str, name: str, function):
        """The master's instrument: every FMI call of the stepping loop timed, doStep per
        component, get/set per function."""
        return self.wrap(f"doStep {component}" if name == "fmi2DoStep" else name[4:], function)


def _final_ee(result) -> list[float]:
    return [float(result[column(PLANT_COMPONENT, name)][-1]) for name in ("ee_x", "ee_y")]


def _measure_master(ssp: Path, stop_time: float, breakdown: bool, host: str) -> dict:
    timers = _Timers()
    with SspSystem(ssp) as system:
        started = time.perf_counter()
        result = simulate(system, parameter_set=SCENARIO, stop_time=stop_time, progress=False,
                          instrument=timers.fmi_call if breakdown else None)
        wall = time.perf_counter() - started
    return {"wall_s": wall, "steps": len(result) - 1, "timers": dict(timers.seconds),
            "final_ee": _final_ee(result)}


def _measure_inprocess(ssp: Path, stop_time: float, breakdown: bool, host: str) -> dict:
    with SspSystem(ssp) as system:
        values, step = system.parameter_values(SCENARIO), system.step_size
        controller = controller_of_model(system.components[CONTROLLER_COMPONENT].model_name).key
    plant, trajectory, law = closed_loop_objects(controller, values)
    timers = _Timers()
    if breakdown:
        plant.step = timers.wrap("plant", plant.step)
        law.step = timers.wrap("controller", law.step)
        trajectory.desired_values = timers.wrap("trajectory", trajectory.desired_values)
    started = time.perf_counter()
    rows = simulate_in_process(plant, trajectory, law, stop_time, step)
    wall = time.perf_counter() - started
    return {"wall_s": wall, "steps": len(rows["time"]) - 1, "timers": dict(timers.seconds),
            "final_ee": [float(v) for v in rows["ee"][-1]]}


def _measure_libcosim(ssp: Path, stop_time: float, breakdown: bool, host: str) -> dict:
    with SspSystem(ssp) as system:
        step = system.step_size
    n_steps = round(stop_time / step)
    log_output_level(CosimLogLevel.ERROR)
    with tempfile.TemporaryDirectory() as folder:
        with zipfile.ZipFile(ssp) as archive:
            archive.extractall(folder)
        execution = CosimExecution.from_ssp_file(f"{folder}/{SCENARIO}.ssd")
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        started = time.perf_counter()
        execution.step(n_steps)
        wall = time.perf_counter() - started
        plant = execution.slave_index_from_instance_name(PLANT_COMPONENT)
        references = {v.name: v.valueReference for v in read_model_description(
            f"{folder}/resources/{PLANT.name}.fmu").modelVariables}
        final = [observer.last_real_values(plant, [references[name]])[0]
                 for name in ("ee_x", "ee_y")]
    return {"wall_s": wall, "steps": n_steps, "timers": {}, "final_ee": final}


def compile_c_host(folder: Path, source: Path = C_HOST_SOURCE) -> Path:
    """A C host of tests/native/ (by default the project's, C_HOST_SOURCE) compiled with gcc
    into `folder`."""
    host = Path(folder) / source.stem
    compile_library(["gcc", "-O2", "-std=gnu11", "-Wall", "-Wextra", "-Werror",
                     f"-I{fmi2_headers()}", "-o", str(host), str(source), "-ldl"], source, host)
    return host


def c_host_description(system: SspSystem, stop_time: float) -> str:
    """The C host's description of `system` (its format: C_HOST_SOURCE): every component,
    the parameter set's values, the connections, the end effector recorded."""
    lines = []
    for component in system.components.values():
        description = component.model_description
        lines.append(f"instance {component.name} {component.unzip_dir} "
                     f"{description.coSimulation.modelIdentifier} {description.guid}")
    for key, value in system.parameter_values(SCENARIO).items():
        component, variable = system.resolve(key, "parameter")
        text = repr(float(value)) if variable.type == "Real" else str(int(value))
        lines.append(f"{variable.type.lower()} {component.name} {variable.value_reference} {text}")
    for c in system.connections:
        start = system.components[c.start_component].variables[c.start_connector]
        end = system.components[c.end_component].variables[c.end_connector]
        lines.append(f"connect {c.start_component} {start.value_reference} {c.end_component} "
                     f"{end.value_reference}")
    plant = system.components[PLANT_COMPONENT]
    lines += [f"record {PLANT_COMPONENT} {plant.variables[name].value_reference} {name}"
              for name in ("ee_x", "ee_y")]
    lines += [f"step {system.step_size!r}", f"steps {round(stop_time / system.step_size)}"]
    return "\n".join(lines) + "\n"


def _measure_floor(ssp: Path, stop_time: float, breakdown: bool, host: str) -> dict:
    with SspSystem(ssp) as system, tempfile.TemporaryDirectory() as folder:
        description, results = Path(folder) / "system.txt", Path(folder) / "results.csv"
        description.write_text(c_host_description(system, stop_time))
        run = subprocess.run([host, str(description), str(results)], capture_output=True,
                             text=True)
        if run.returncode != 0:
            raise RuntimeError(f"the C host failed: {run.stderr.strip()[-1500:]}")
        # "timing <instance> <µs per step in its fmi2DoStep>", then "timing step <µs>"
        step_us = sum(float(line.split()[2]) for line in run.stdout.splitlines()
                      if line.startswith("timing ") and not line.startswith("timing step "))
        steps = round(stop_time / system.step_size)
        last = results.read_text().strip().splitlines()[-1].split(",")
    return {"wall_s": step_us * steps * 1e-6, "steps": steps, "timers": {},
            "final_ee": [float(v) for v in last[1:3]]}


MEASURES = {"master": _measure_master, "inprocess": _measure_inprocess,
            "libcosim": _measure_libcosim, "floor": _measure_floor}


def _child_main(argv: list[str]) -> int:
    kind, controller, stop_time, breakdown, host = argv[0], argv[1], float(argv[2]), \
        argv[3] == "1", argv[4]
    variant, measure, _ = KINDS[kind]
    figures = MEASURES[measure](ssp_path(controller, variant), stop_time, breakdown, host)
    figures["peak_rss_mb"] = _peak_rss_mb()
    print(json.dumps(figures), flush=True)
    return 0


def _in_child(kind: str, controller: str, stop_time: float, host: str = "",
              breakdown: bool = False) -> dict:
    command = [sys.executable, str(Path(__file__).resolve()), CHILD_FLAG, kind, controller,
               repr(stop_time), "1" if breakdown else "0", host]
    run = subprocess.run(command, capture_output=True, text=True, cwd=PROJECT_ROOT)
    lines = [line for line in run.stdout.splitlines() if line.startswith("{")]
    if run.returncode != 0 or not lines:
        raise RuntimeError(f"{kind} run of {controller} failed (exit {run.returncode}): "
                           f"{run.stderr.strip()[-1500:]}")
    return json.loads(lines[-1])


def _time_command(*args: str) -> float:
    """Wall time of `python orchestration/run.py ARGS` as a whole process."""
    started = time.perf_counter()
    run = subprocess.run([sys.executable, str(PROJECT_ROOT / "orchestration" / "run.py"),
                          *args], capture_output=True, text=True, cwd=PROJECT_ROOT)
    wall = time.perf_counter() - started
    if run.returncode != 0:
        raise RuntimeError(f"run.py {' '.join(args)} failed (exit {run.returncode}): "
                           f"{run.stderr[-1500:]}")
    return wall


def _time_run_py(variant: str) -> float:
    with tempfile.TemporaryDirectory() as folder:
        return _time_command("-q", "-o", str(Path(folder) / "out"), "--variant", variant)


def _time_sweep(variant: str, stop_time: float, seeds: int) -> float:
    with tempfile.TemporaryDirectory() as folder:
        return _time_command("sweep", *SWEEP_PRESET, "--variant", variant, "--stop-time",
                             repr(stop_time), "--seeds", str(seeds), "-q", "-o",
                             str(Path(folder) / "study"))


# -- statistics and printing ------------------------------------------------------------------
def summarize(samples: list[float]) -> dict:
    return {"median": statistics.median(samples), "min": min(samples), "max": max(samples),
            "samples": samples}


def _breakdown_rows(cosim: dict, inprocess: dict) -> list[tuple[str, float, float]]:
    """(item, microseconds per step in the co-simulation, in-process) of one instrumented
    repetition each; 'FMI calls and data exchange' is what the co-simulation spends beyond
    the model work that the in-process run measures."""
    steps = cosim["steps"]
    per_step = 1e6 / steps
    co, ip = cosim["timers"], inprocess["timers"]
    model = sum(ip.get(name, 0.0) for name in ("plant", "controller", "trajectory"))
    do_steps = {name: value for name, value in co.items() if name.startswith("doStep ")}
    exchange = sum(value for name, value in co.items() if not name.startswith("doStep "))
    rows = [("plant integration (model)", None, ip.get("plant", 0.0) * per_step),
            ("controller (model)", None, ip.get("controller", 0.0) * per_step),
            ("trajectory (model)", None, ip.get("trajectory", 0.0) * per_step)]
    rows += [(f"FMI {name}", value * per_step, None) for name, value in sorted(do_steps.items())]
    rows += [("FMI get/set of all connected variables", exchange * per_step, None),
             ("master loop: routing, recording", (cosim["wall_s"] - sum(co.values())) * per_step,
              (inprocess["wall_s"] - model) * per_step),
             ("total", cosim["wall_s"] * per_step, inprocess["wall_s"] * per_step),
             ("FMI calls and data exchange (total - model work)",
              (cosim["wall_s"] - model) * per_step, None)]
    return rows


def _print_report(report: dict) -> None:
    stop = report["settings"]["stop_time"]
    print(f"\nbenchmark: {stop:g} s of the '{SCENARIO}' scenario, "
          f"{report['settings']['repeat']} repetitions, {report['machine']['cpus']} CPUs, "
          f"{report['machine']['python']}")
    print(f"{'controller':<10} {'kind':<17} {'median s':>9} {'min..max s':>15} "
          f"{'x real time':>11} {'peak MB':>8} {'final ee vs native':>19}")
    for controller, kinds in report["runs"].items():
        apart = report["agreement"].get(controller, {})
        for kind, figures in kinds.items():
            wall = figures["wall_s"]
            away = f"{apart[kind]:.1e} m" if kind in apart else ""
            print(f"{controller:<10} {kind:<17} {wall['median']:9.3f} "
                  f"{wall['min']:7.3f}..{wall['max']:<7.3f} {stop / wall['median']:11.1f} "
                  f"{figures['peak_rss_mb']:8.0f} {away:>19}")
    print("\nratios (of the medians; paired: median of the per-repetition ratios; best: of the "
          "fastest repetitions):")
    for controller, ratios in report["ratios"].items():
        for name, values in ratios.items():
            print(f"  {controller:<10} {name:<34} {values['median']:7.2f}  paired "
                  f"{values['paired']:7.2f}  best {values['best']:7.2f}")
    for controller, rows in report.get("breakdown", {}).items():
        print(f"\nper communication step, {controller}, pythonfmu FMUs (µs; one instrumented "
              "repetition, in the master's Python loop):")
        for item, cosim_us, inprocess_us in rows:
            co = f"{cosim_us:9.1f}" if cosim_us is not None else " " * 9
            ip = f"{inprocess_us:9.1f}" if inprocess_us is not None else " " * 9
            print(f"  {item:<50} cosim {co}   inprocess {ip}")
        total = next(r[1] for r in rows if r[0] == "total")
        fmi = rows[-1][1]
        print(f"  FMI and data exchange: {100 * fmi / total:.0f} % of the co-simulation")
    for key, title in (("run_py", "run.py (the default run: the conditions report)"),
                       ("sweep", "sweep --preset kc, four controllers, "
                                 f"{report['settings'].get('sweep_seeds', 3)} seeds "
                                 f"({report['settings'].get('sweep_stop_time', stop):g} s "
                                 "runs, all cores)")):
        if key not in report:
            continue
        walls = {v: report[key][v]["wall_s"] for v in VARIANTS}
        print(f"\n{title}, whole process:")
        for variant, wall in walls.items():
            print(f"  --variant {variant:<7} median {wall['median']:7.1f} s "
                  f"({wall['min']:.1f}..{wall['max']:.1f})")
        ratio = report[key]["python/native"]
        print(f"  python/native: {ratio['median']:.2f} (paired {ratio['paired']:.2f}, best "
              f"{ratio['best']:.2f})")


def _print_comparison(report: dict, earlier: dict) -> None:
    print(f"\ncompared with {earlier.get('date', 'an earlier run')} (median s, earlier -> now):")
    for controller, kinds in report["runs"].items():
        for kind, figures in kinds.items():
            before = earlier.get("runs", {}).get(controller, {}).get(kind)
            if before:
                old, new = before["wall_s"]["median"], figures["wall_s"]["median"]
                print(f"  {controller:<10} {kind:<17} {old:8.3f} -> {new:8.3f}  "
                      f"({old / new:.2f}x faster)")
    for key in ("run_py", "sweep"):
        for variant in VARIANTS:
            before = earlier.get(key, {}).get(variant)
            now = report.get(key, {}).get(variant)
            if before and now:
                old, new = before["wall_s"]["median"], now["wall_s"]["median"]
                print(f"  {key:<10} {variant:<17} {old:8.2f} -> {new:8.2f}  "
                      f"({old / new:.2f}x faster)")


def ratio(numerator: list[float], denominator: list[float]) -> dict:
    """Ratios of two interleaved series of wall times: of the medians, paired (median of
    each repetition's ratio: a drift of the machine's speed between repetitions cancels) and
    best (of the minima: a slowed machine cannot make a run faster)."""
    return {"median": statistics.median(numerator) / statistics.median(denominator),
            "paired": statistics.median(a / b for a, b in zip(numerator, denominator)),
            "best": min(numerator) / min(denominator)}


# -- the command ------------------------------------------------------------------------------
def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} must be an integer >= 1")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number > 0")
    return value


SKIPPABLE = (*(skip for _, _, skip in KINDS.values() if skip), "run-py", "sweep", "breakdown")


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="bench.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("-c", "--controller", action="append", choices=tuple(CONTROLLERS),
                        help="controller to measure (repeatable; default: all four)")
    parser.add_argument("--repeat", type=_positive_int, default=3,
                        help="repetitions of each measurement (default 3; the sweep: once "
                             "per variant)")
    parser.add_argument("--stop-time", type=_positive_float, default=180.0,
                        help="simulated seconds (default 180, the paper's scenario)")
    parser.add_argument("--sweep-stop-time", type=_positive_float, default=180.0,
                        help="simulated seconds of each run of the sweep (default 180)")
    parser.add_argument("--sweep-seeds", type=_positive_int, default=PRESETS["kc"].seeds,
                        help="noise seeds of the sweep (default "
                             f"{PRESETS['kc'].seeds}, the preset's)")
    parser.add_argument("--skip", action="append", default=[], choices=SKIPPABLE,
                        help="leave a part out")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help="write the figures "
                        f"here (default {DEFAULT_JSON.relative_to(PROJECT_ROOT)})")
    parser.add_argument("--compare", type=Path, help="an earlier --json file to compare with")
    return parser


def _say(text: str) -> None:
    print(f"[bench] {text}", file=sys.stderr, flush=True)


def _before_after(report: dict, key: str, repeat: int, measure) -> None:
    """Each variant `repeat` times, interleaved; their figures and ratio into report[key]."""
    samples = {variant: [] for variant in VARIANTS}
    for repetition in range(repeat):
        for variant in VARIANTS:
            _say(f"{key} --variant {variant} {repetition + 1}/{repeat}")
            samples[variant].append(measure(variant))
    report[key] = {variant: {"wall_s": summarize(walls)} for variant, walls in samples.items()}
    report[key]["python/native"] = ratio(samples["python"], samples["native"])


def run_benchmark(args) -> dict:
    build_all(quiet=True)
    controllers = args.controller or list(CONTROLLERS)
    kinds = [k for k, (_, _, skip) in KINDS.items() if skip not in args.skip]
    report = {"format_version": FORMAT_VERSION, "date": time.strftime("%Y-%m-%d %H:%M:%S"),
              "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                          "platform": platform.platform()},
              "settings": {"stop_time": args.stop_time, "repeat": args.repeat,
                           "scenario": SCENARIO, "sweep_stop_time": args.sweep_stop_time,
                           "sweep_seeds": args.sweep_seeds},
              "runs": {}, "ratios": {}, "agreement": {}, "breakdown": {}}
    with tempfile.TemporaryDirectory() as folder:
        host = str(compile_c_host(Path(folder))) if "native-floor" in kinds else ""
        for controller in controllers:
            samples = {kind: [] for kind in kinds}
            for repetition in range(args.repeat):
                for kind in kinds:  # interleaved: drifting machine load hits all alike
                    _say(f"{controller} {kind} {repetition + 1}/{args.repeat}")
                    samples[kind].append(_in_child(kind, controller, args.stop_time, host))
            walls = {kind: [s["wall_s"] for s in runs] for kind, runs in samples.items()}
            report["runs"][controller] = {
                kind: {"wall_s": summarize(walls[kind]),
                       "peak_rss_mb": max(s["peak_rss_mb"] for s in runs)}
                for kind, runs in samples.items()}
            report["ratios"][controller] = {
                f"{a} / {b}": ratio(walls[a], walls[b]) for a, b in RATIOS
                if a in walls and b in walls}
            reference = samples[REFERENCE_KIND][0]["final_ee"]
            report["agreement"][controller] = {
                kind: max(abs(a - b) for a, b in zip(runs[0]["final_ee"], reference))
                for kind, runs in samples.items()}
            if "breakdown" not in args.skip and "python-inprocess" in kinds:
                _say(f"{controller} breakdown")
                report["breakdown"][controller] = _breakdown_rows(
                    _in_child("python", controller, args.stop_time, breakdown=True),
                    _in_child("python-inprocess", controller, args.stop_time, breakdown=True))
    if "run-py" not in args.skip:
        _before_after(report, "run_py", args.repeat, _time_run_py)
    if "sweep" not in args.skip:
        _before_after(report, "sweep", 1,
                      lambda v: _time_sweep(v, args.sweep_stop_time, args.sweep_seeds))
    return report


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == [CHILD_FLAG]:
        return _child_main(argv[1:])
    args = make_parser().parse_args(argv)
    earlier = None
    if args.compare:
        try:
            earlier = json.loads(args.compare.read_text())
        except (OSError, ValueError) as error:
            print(f"error: cannot read --compare file {args.compare}: {error}", file=sys.stderr)
            return 2
    try:
        report = run_benchmark(args)
    except RuntimeError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    _print_report(report)
    if earlier:
        _print_comparison(report, earlier)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    partial = args.json.with_name(args.json.name + ".partial")
    partial.write_text(json.dumps(report, indent=1))
    os.replace(partial, args.json)
    print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
