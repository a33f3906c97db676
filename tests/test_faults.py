"""Faults (issue 13 item 5): SIGKILL and SIGTERM at random moments of `run -j 2` and
`sweep -j 2`, then a rerun; and the pieces that make it hold: folders locked by their owner
and reclaimed once it is dead, the exchange of a results folder in one step, workers that
end with their command.

The fault-injection test measures a complete run first (when its workers appear, when it
writes its results, when it ends), then, for each signal, draws (seeded) one moment in each
phase: set-up, simulating, writing. After every signal: no process of the command is left,
a SIGTERM gave exit code 143 and one line `error: interrupted (SIGTERM) ...` and left nothing
behind, and the previous results are byte for byte as they were. A final rerun completes and
leaves nothing in the temp folder (TMPDIR is the test's), beside the results or inside a
study folder.
"""
from __future__ import annotations

import csv
import os
import random
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cli_helpers import error_lines, marked_processes, start_cli, tree, wait_for_no_processes
from orchestration import atomic, scratch, workers
from orchestration.paths import PROJECT_ROOT

SEED = 13
RUN = ["-c", "rsiflc", "-c", "pid", "-s", "paper", "--stop-time", "10", "-j", "2", "-q"]
SWEEP = ["sweep", "--param", "controller.Kc=1,2,3,4", "--stop-time", "4", "-j", "2", "-q"]
PRIOR = ["sweep", "--param", "controller.Kc=1,2", "--stop-time", "4", "-j", "2", "-q"]
POLL_S = 0.02


def _ours(temp: Path) -> list[str]:
    return sorted(p.name for p in temp.iterdir() if p.name.startswith("auvms-"))


def _beside(output: Path) -> list[str]:
    return sorted(p.name for p in output.parent.iterdir() if p.name.startswith(f".{output.name}."))


def _partial_files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".partial-" in p.name) \
        if folder.is_dir() else []


class Command:
    """One run of the command under observation: which phase it is in, by what it leaves in
    the file system and which processes it has."""

    def __init__(self, args, output: Path, temp: Path, marker: str, study: bool):
        self.args, self.output, self.temp, self.marker = args, output, temp, marker
        self.study = study

    def phase(self, rows_before: int) -> str:
        if self.study:
            if len(_rows(self.output)) > rows_before:
                return "writing"
        else:
            staging = [self.output.parent / n for n in _beside(self.output)]
            if any(any(p.suffix == ".csv" for p in s.iterdir()) for s in staging if s.is_dir()):
                return "writing"
        return "simulating" if len(marked_processes(self.marker)) > 1 else "set-up"

    def start(self) -> subprocess.Popen:
        return start_cli(*self.args, "-o", self.output, temp=self.temp, marker=self.marker)

    def timeline(self) -> dict[str, float]:
        """A complete run, observed: seconds from its start to its workers, to its first
        results, to its end."""
        started = time.monotonic()
        process = self.start()
        seen, rows = {}, len(_rows(self.output)) if self.study else 0
        while process.poll() is None:
            phase = self.phase(rows)
            seen.setdefault(phase, time.monotonic() - started)
            time.sleep(POLL_S)
        _, stderr = process.communicate()
        assert process.returncode == 0, stderr
        seen["end"] = time.monotonic() - started
        return seen


def _rows(folder: Path) -> list[dict]:
    path = folder / "runs.csv"
    if not path.exists():
        return []
    with open(path, newline="") as stream:
        return list(csv.DictReader(stream))


def _moments(timeline: dict[str, float], generator: random.Random) -> list[tuple[str, float]]:
    """One moment in each phase of the timeline, drawn with `generator`."""
    workers_at = timeline.get("simulating", timeline.get("writing", timeline["end"]) / 2)
    writing_at = timeline.get("writing", timeline["end"] * 0.8)
    spans = {"set-up": (0.3, max(0.4, workers_at - 0.1)),
             "simulating": (workers_at + 0.2, max(workers_at + 0.3, writing_at - 0.1)),
             "writing": (writing_at, max(writing_at + 0.1, timeline["end"] - 0.3))}
    return [(phase, generator.uniform(*span)) for phase, span in spans.items()]


def _inject(command: Command, signum: int, moment: float, reset=None) -> dict:
    """Start the command, send `signum` at `moment` s (SIGTERM to the command, SIGKILL to its
    process group, as a terminal or a CI runner would), wait for it and its workers, check
    what it left."""
    if reset is not None:
        reset()
    before = tree(command.output)
    rows_before = len(_rows(command.output)) if command.study else 0
    started = time.monotonic()
    process = command.start()
    while time.monotonic() - started < moment and process.poll() is None:
        time.sleep(POLL_S)
    hit = command.phase(rows_before) if process.poll() is None else "finished"
    if process.poll() is None:
        if signum == signal.SIGKILL:
            os.killpg(process.pid, signal.SIGKILL)
        else:
            os.kill(process.pid, signum)
    _, stderr = process.communicate(timeout=120)
    case = f"{command.args[0]} {signal.Signals(signum).name} at {moment:.2f} s ({hit})"
    left = wait_for_no_processes(command.marker)
    assert left == [], f"{case}: processes left: {left}"
    code = process.returncode
    if hit == "finished":
        assert code == 0, stderr
    elif signum == signal.SIGTERM:
        assert code in (143, 0), (case, code, stderr)   # 0: it finished as the signal came
        lines = error_lines(stderr)
        if code == 143:
            assert len(lines) == 1 and lines[0].startswith("error: interrupted (SIGTERM)"), \
                stderr
            assert "Traceback" not in stderr
        assert _ours(command.temp) == [], f"{case}: temporary folders left"
        assert _beside(command.output) == [], f"{case}: staging left"
        assert _partial_files(command.output) == []
    else:
        assert code in (-signal.SIGKILL, 0), (case, code, stderr)
    if command.study:
        _check_study(command.output)
    else:
        assert tree(command.output) == before, "the previous results changed"
    return {"signal": signal.Signals(signum).name, "moment_s": round(moment, 2), "phase": hit,
            "exit": code}


def _check_study(folder: Path) -> None:
    """Every row of runs.csv once, and the rows that were there before unchanged."""
    keys = [r["key"] for r in _rows(folder)]
    assert len(keys) == len(set(keys)), "a run was recorded twice"
    lines = (folder / "runs.csv").read_text().splitlines()
    kept = _PRIOR_ROWS[folder]
    assert lines[:len(kept)] == kept, "the rows recorded before were changed"


_PRIOR_ROWS: dict[Path, list[str]] = {}


def _final_checks(command: Command) -> None:
    process = command.start()
    _, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr
    assert wait_for_no_processes(command.marker) == []
    assert _ours(command.temp) == [], "temporary folders left after the rerun"
    assert _beside(command.output) == [], "staging left beside the results after the rerun"
    assert _partial_files(command.output) == []


def test_signals_at_random_moments_of_run_and_sweep_leave_nothing_behind(tmp_path):
    generator = random.Random(SEED)
    report = []
    temp = tmp_path / "tmp"
    temp.mkdir()

    # run -j 2: the previous results are a complete run of the same command.
    run = Command(RUN, tmp_path / "results", temp, f"faults-run-{os.getpid()}", study=False)
    timeline = run.timeline()
    baseline = tree(run.output)
    for signum in (signal.SIGTERM, signal.SIGKILL):
        for _, moment in _moments(timeline, generator):
            report.append(("run",) + tuple(_inject(run, signum, moment).values()))
    _final_checks(run)
    assert tree(run.output) == baseline

    # sweep -j 2: a study that ran half before; each attempt starts from that state again.
    study = tmp_path / "study"
    sweep = Command(SWEEP, study, temp, f"faults-sweep-{os.getpid()}", study=True)
    prior = Command(PRIOR, study, temp, sweep.marker, study=True)
    prior.timeline()
    _PRIOR_ROWS[study] = (study / "runs.csv").read_text().splitlines()
    saved = tmp_path / "prior"
    shutil.copytree(study, saved)

    def reset():
        shutil.rmtree(study)
        shutil.copytree(saved, study)
    sweep_timeline = sweep.timeline()            # the two runs left, and the report
    metrics = ("true_norm_l2", "true_norm_rms", "tau_norm_max")
    expected = {r["key"]: [r[m] for m in metrics] for r in _rows(study)}
    for signum in (signal.SIGTERM, signal.SIGKILL):
        for _, moment in _moments(sweep_timeline, generator):
            report.append(("sweep",) + tuple(_inject(sweep, signum, moment, reset).values()))
    _final_checks(sweep)
    done = {r["key"]: [r[m] for m in metrics] for r in _rows(study)}
    assert done == expected and len(done) == 4

    print("\ncommand signal moment_s phase exit")
    for line in report:
        print(*line)
    assert {phase for _, _, _, phase, _ in report} >= {"set-up", "simulating"}


# -- the pieces ---------------------------------------------------------------------------------
HOLDER = textwrap.dedent("""
    import os, sys, time
    sys.path.insert(0, {root!r})
    from orchestration import scratch
    folder = scratch.temp_folder()
    print(folder.path, flush=True)
    if sys.argv[1] == "die":
        os._exit(0)                 # as a SIGKILL would: no clean-up ran
    time.sleep(60)
""")


def _holder(tmp_path, how: str) -> tuple[subprocess.Popen, Path]:
    env = dict(os.environ, TMPDIR=str(tmp_path))
    process = subprocess.Popen([sys.executable, "-c", HOLDER.format(root=str(PROJECT_ROOT)),
                                how], stdout=subprocess.PIPE, text=True, env=env)
    return process, Path(process.stdout.readline().strip())


def test_a_killed_owners_temporary_folder_is_reclaimed_a_live_ones_is_not(tmp_path):
    dead, dead_folder = _holder(tmp_path, "die")
    dead.wait()
    alive, live_folder = _holder(tmp_path, "live")
    try:
        legacy_young = tmp_path / "auvms-ssp-abcd1234"
        legacy_old = tmp_path / "auvms-ssp-old_1234"
        for folder in (legacy_young, legacy_old):
            folder.mkdir()
        os.utime(legacy_old, (time.time() - 2 * scratch.UNLOCKED_AGE_S,) * 2)
        foreign = tmp_path / "auvms-ssp-notours"          # another name: never touched
        foreign.mkdir()
        assert dead_folder.is_dir() and live_folder.is_dir()
        assert scratch.reclaim_temp_folders(tmp_path) == 2
        assert not dead_folder.exists() and not legacy_old.exists()
        assert live_folder.is_dir() and legacy_young.is_dir() and foreign.is_dir()
    finally:
        alive.kill()
        alive.wait()
    assert scratch.reclaim_temp_folders(tmp_path) == 1 and not live_folder.exists()


def test_a_staging_folder_of_a_killed_run_is_reclaimed_and_a_moved_result_restored(tmp_path):
    final = tmp_path / "results"
    stale = scratch.staging_folder(final)
    (stale.path / "half.csv").write_text("1,2")
    stale.release()                                      # its owner has ended
    previous = tmp_path / ".results.partial-0123456789ab.previous"
    previous.mkdir()
    (previous / "rsiflc.csv").write_text("old")          # killed between its two renames
    live = scratch.staging_folder(final)                 # another run, at work
    assert scratch.reclaim_staging(final) == 2
    assert not stale.path.exists() and live.path.is_dir()
    assert (final / "rsiflc.csv").read_text() == "old"   # restored
    live.remove()


def test_results_are_exchanged_in_one_step(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder in (a, b):
        folder.mkdir()
        (folder / "name").write_text(folder.name)
    assert atomic._exchange(a, b)
    assert (a / "name").read_text() == "b" and (b / "name").read_text() == "a"


def test_a_worker_ends_with_its_command_even_inside_a_native_call(tmp_path):
    """The command (here a small script) is killed while its worker sleeps in C
    (time.sleep, where no check runs): the kernel's SIGTERM reaches the worker, whose
    deadline ends it within workers.STOP_DEADLINE_S."""
    script = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(PROJECT_ROOT)!r})
        from orchestration import workers
        worker = workers.Worker()
        worker.call(time.sleep, 0)          # started
        print(worker.process.pid, flush=True)
        worker.call(time.sleep, 600)
    """)
    command = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                               text=True, start_new_session=True)
    worker = int(command.stdout.readline())
    os.killpg(command.pid, signal.SIGKILL)
    command.wait()
    deadline = time.monotonic() + workers.STOP_DEADLINE_S + 5
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.1)
    gone = not _alive(worker)
    if not gone:
        os.kill(worker, signal.SIGKILL)
    assert gone


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143),
                                          (signal.SIGHUP, 129)])
def test_a_single_run_stops_on_a_signal_with_one_line(tmp_path, signum, code):
    """9.1, 5.6: run -j 1 (the FMUs in the command's own process), the signal after the first
    progress line: 128 + the signal, `error: interrupted (...)` on a line of its own (not
    glued to the progress line), nothing left."""
    marker = f"faults-single-{os.getpid()}-{signum}"
    output, temp = tmp_path / "out", tmp_path / "tmp"
    process = start_cli("-c", "rsiflc", "-s", "paper", "--variant", "python", "--stop-time",
                        "120", "-j", "1", "-o", output, temp=temp,
                        marker=marker)                               # python: still running
    started = time.monotonic()
    while not _ours(temp) and time.monotonic() - started < 60:
        time.sleep(POLL_S)
    time.sleep(2.5)                                   # simulating, a progress line drawn
    os.killpg(process.pid, signum)                    # as a terminal's Ctrl-C does
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == code, stderr
    assert "[ssp] auvms_rsiflc_paper: t = " in stderr     # a progress line was drawn
    name = signal.Signals(signum).name
    assert error_lines(stderr) == [f"error: interrupted ({name}); no results were written"]
    assert wait_for_no_processes(marker) == []
    assert _ours(temp) == [] and not output.exists() and _beside(output) == []
