"""Benchmark: what the 180 s paper scenario costs, through the FMUs and without them.

    python3 orchestration/bench.py [-c CONTROLLER] [--repeat N] [--stop-time S]
                                   [--skip {libcosim,run-py,breakdown}] [--json FILE]
                                   [--compare EARLIER.json]

In one run on one machine it measures, per controller, several repetitions each in a fresh
process (so every figure starts cold and peak memory is the run's own):
- cosim:     the SSP system (build/ssp/<controller>.ssp, set 'paper') through the FMUs and our
             master (orchestration/ssp/master.py);
- inprocess: the same closed loop from the model and controller libraries directly
             (orchestration/in_process.py, auvmslib.closed_loop: same integrator, same step,
             same Jacobi exchange, no FMI), the floor that FMI overhead is measured from;
- libcosim:  the same .ssp in libcosim (libcosimpy);
- run.py:    `python orchestration/run.py` with no arguments but -q -o (the default run: every
             system in the conditions of the paper's claims, figures, reports), FMUs already
             built;
and one instrumented repetition of cosim and inprocess for a breakdown per communication step:
plant integration, controller, trajectory, FMI calls and data exchange, master loop.

It prints medians, the spread (min..max), real-time factors, the ratios cosim/inprocess and
libcosim/cosim, and peak memory, and writes all figures as JSON (default
results/bench/bench.json) so a later run can be compared with --compare. Timings are wall
times of the simulation alone, measured inside each child process.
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
from auvmslib.interface import CONTROLLERS, PAPER_SCENARIO, PLANT, PLANT_COMPONENT, column

from orchestration.build import build_all
from orchestration.in_process import closed_loop_objects
from orchestration.paths import PROJECT_ROOT, RESULTS_DIR, ssp_path
from orchestration.ssp.master import simulate
from orchestration.ssp.reader import SspSystem

SCENARIO = PAPER_SCENARIO
KINDS = ("cosim", "inprocess", "libcosim")
DEFAULT_JSON = RESULTS_DIR / "bench" / "bench.json"
FORMAT_VERSION = 1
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


def _measure_cosim(controller: str, stop_time: float, breakdown: bool) -> dict:
    timers = _Timers()
    with SspSystem(ssp_path(controller)) as system:
        started = time.perf_counter()
        result = simulate(system, parameter_set=SCENARIO, stop_time=stop_time, progress=False,
                          instrument=timers.fmi_call if breakdown else None)
        wall = time.perf_counter() - started
    return {"wall_s": wall, "steps": len(result) - 1, "timers": dict(timers.seconds),
            "final_ee": [float(result[column(PLANT_COMPONENT, name)][-1])
                         for name in ("ee_x", "ee_y")]}


def _measure_inprocess(controller: str, stop_time: float, breakdown: bool) -> dict:
    with SspSystem(ssp_path(controller)) as system:
        values, step = system.parameter_values(SCENARIO), system.step_size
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


def _measure_libcosim(controller: str, stop_time: float, breakdown: bool) -> dict:
    with SspSystem(ssp_path(controller)) as system:
        step = system.step_size
    n_steps = round(stop_time / step)
    log_output_level(CosimLogLevel.ERROR)
    with tempfile.TemporaryDirectory() as folder:
        with zipfile.ZipFile(ssp_path(controller)) as archive:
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


MEASURES = {"cosim": _measure_cosim, "inprocess": _measure_inprocess,
            "libcosim": _measure_libcosim}


def _child_main(argv: list[str]) -> int:
    kind, controller, stop_time, breakdown = argv[0], argv[1], float(argv[2]), argv[3] == "1"
    figures = MEASURES[kind](controller, stop_time, breakdown)
    figures["peak_rss_mb"] = _peak_rss_mb()
    print(json.dumps(figures), flush=True)
    return 0


def _in_child(kind: str, controller: str, stop_time: float, breakdown: bool = False) -> dict:
    command = [sys.executable, str(Path(__file__).resolve()), CHILD_FLAG, kind, controller,
               repr(stop_time), "1" if breakdown else "0"]
    run = subprocess.run(command, capture_output=True, text=True, cwd=PROJECT_ROOT)
    lines = [line for line in run.stdout.splitlines() if line.startswith("{")]
    if run.returncode != 0 or not lines:
        raise RuntimeError(f"{kind} run of {controller} failed (exit {run.returncode}): "
                           f"{run.stderr.strip()[-1500:]}")
    return json.loads(lines[-1])


def _time_run_py() -> dict:
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        run = subprocess.run([sys.executable, str(PROJECT_ROOT / "orchestration" / "run.py"),
                              "-q", "-o", str(Path(folder) / "out")],
                             capture_output=True, text=True, cwd=PROJECT_ROOT)
        wall = time.perf_counter() - started
    if run.returncode != 0:
        raise RuntimeError(f"run.py failed (exit {run.returncode}): {run.stderr[-1500:]}")
    return {"wall_s": wall}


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
    print(f"{'controller':<10} {'kind':<10} {'median s':>9} {'min..max s':>15} "
          f"{'x real time':>11} {'peak MB':>8}")
    for controller, kinds in report["runs"].items():
        for kind, figures in kinds.items():
            wall = figures["wall_s"]
            print(f"{controller:<10} {kind:<10} {wall['median']:9.2f} "
                  f"{wall['min']:7.2f}..{wall['max']:<7.2f} {stop / wall['median']:11.1f} "
                  f"{figures['peak_rss_mb']:8.0f}")
    print("\nratios of medians (paired: median of each repetition's cosim / inprocess; best: "
          "of the fastest repetitions):")
    for controller, ratios in report["ratios"].items():
        text = ", ".join(f"{name} {value:.2f}" for name, value in ratios.items())
        print(f"  {controller:<10} {text}")
    for controller, info in report.get("agreement", {}).items():
        print(f"  {controller:<10} final end-effector, cosim vs inprocess: "
              f"{info['max_abs_difference_m']:.1e} m apart")
    for controller, rows in report.get("breakdown", {}).items():
        print(f"\nper communication step, {controller} (µs; one instrumented repetition):")
        for item, cosim_us, inprocess_us in rows:
            co = f"{cosim_us:9.1f}" if cosim_us is not None else " " * 9
            ip = f"{inprocess_us:9.1f}" if inprocess_us is not None else " " * 9
            print(f"  {item:<50} cosim {co}   inprocess {ip}")
        total = next(r[1] for r in rows if r[0] == "total")
        fmi = rows[-1][1]
        print(f"  FMI and data exchange: {100 * fmi / total:.0f} % of the co-simulation")
    if "run_py" in report:
        wall = report["run_py"]["wall_s"]
        print(f"\nrun.py (the default run: the conditions report): median {wall['median']:.1f} s "
              f"({wall['min']:.1f}..{wall['max']:.1f})")


def _print_comparison(report: dict, earlier: dict) -> None:
    print(f"\ncompared with {earlier.get('date', 'an earlier run')} (median s, earlier -> now):")
    for controller, kinds in report["runs"].items():
        for kind, figures in kinds.items():
            before = earlier.get("runs", {}).get(controller, {}).get(kind)
            if before:
                old, new = before["wall_s"]["median"], figures["wall_s"]["median"]
                print(f"  {controller:<10} {kind:<10} {old:8.2f} -> {new:8.2f}  "
                      f"({old / new:.2f}x faster)")
    if "run_py" in report and "run_py" in earlier:
        old, new = earlier["run_py"]["wall_s"]["median"], report["run_py"]["wall_s"]["median"]
        print(f"  run.py                {old:8.2f} -> {new:8.2f}  ({old / new:.2f}x faster)")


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


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="bench.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("-c", "--controller", action="append", choices=tuple(CONTROLLERS),
                        help="controller to measure (repeatable; default: all four)")
    parser.add_argument("--repeat", type=_positive_int, default=3,
                        help="repetitions of each measurement (default 3)")
    parser.add_argument("--stop-time", type=_positive_float, default=180.0,
                        help="simulated seconds (default 180, the paper's scenario)")
    parser.add_argument("--skip", action="append", default=[],
                        choices=("libcosim", "run-py", "breakdown"), help="leave a part out")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help="write the figures "
                        f"here (default {DEFAULT_JSON.relative_to(PROJECT_ROOT)})")
    parser.add_argument("--compare", type=Path, help="an earlier --json file to compare with")
    return parser


def run_benchmark(args) -> dict:
    build_all(quiet=True)
    controllers = args.controller or list(CONTROLLERS)
    kinds = [k for k in KINDS if not (k == "libcosim" and "libcosim" in args.skip)]
    report = {"format_version": FORMAT_VERSION, "date": time.strftime("%Y-%m-%d %H:%M:%S"),
              "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                          "platform": platform.platform()},
              "settings": {"stop_time": args.stop_time, "repeat": args.repeat,
                           "scenario": SCENARIO},
              "runs": {}, "ratios": {}, "agreement": {}, "breakdown": {}}
    for controller in controllers:
        samples = {kind: [] for kind in kinds}
        for repetition in range(args.repeat):
            for kind in kinds:  # interleaved, so that drifting machine load hits all alike
                print(f"[bench] {controller} {kind} {repetition + 1}/{args.repeat}",
                      file=sys.stderr, flush=True)
                samples[kind].append(_in_child(kind, controller, args.stop_time))
        report["runs"][controller] = {
            kind: {"wall_s": summarize([s["wall_s"] for s in runs]),
                   "peak_rss_mb": max(s["peak_rss_mb"] for s in runs)}
            for kind, runs in samples.items()}
        median = {kind: report["runs"][controller][kind]["wall_s"]["median"] for kind in kinds}
        # Paired: each repetition's cosim over the inprocess run next to it, so that a drift
        # of the machine's speed between repetitions cancels.
        paired = [c["wall_s"] / i["wall_s"] for c, i in zip(samples["cosim"],
                                                            samples["inprocess"])]
        # Best: of the fastest repetitions, which a slowed machine cannot make faster (the
        # estimate of timeit); the medians and the paired ratio include the slowdowns.
        best = {kind: report["runs"][controller][kind]["wall_s"]["min"] for kind in kinds}
        ratios = {"cosim/inprocess": median["cosim"] / median["inprocess"],
                  "cosim/inprocess paired": statistics.median(paired),
                  "cosim/inprocess best": best["cosim"] / best["inprocess"],
                  "cosim x real time": args.stop_time / median["cosim"]}
        if "libcosim" in median:
            ratios["libcosim/cosim"] = median["libcosim"] / median["cosim"]
        report["ratios"][controller] = ratios
        report["agreement"][controller] = {"max_abs_difference_m": max(
            abs(a - b) for a, b in zip(samples["cosim"][0]["final_ee"],
                                       samples["inprocess"][0]["final_ee"]))}
        if "breakdown" not in args.skip:
            print(f"[bench] {controller} breakdown", file=sys.stderr, flush=True)
            report["breakdown"][controller] = _breakdown_rows(
                _in_child("cosim", controller, args.stop_time, breakdown=True),
                _in_child("inprocess", controller, args.stop_time, breakdown=True))
    if "run-py" not in args.skip:
        runs = []
        for repetition in range(args.repeat):
            print(f"[bench] run.py {repetition + 1}/{args.repeat}", file=sys.stderr, flush=True)
            runs.append(_time_run_py()["wall_s"])
        report["run_py"] = {"wall_s": summarize(runs)}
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
