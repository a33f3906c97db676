"""Running a study's runs (`run_study`): one run (`execute_run`, the task function of both
executors), the table of finished runs (`RunTable`, runs.csv, appended and flushed row by
row), local worker processes (`LocalExecutor`), a Dask distributed cluster (`DaskExecutor`),
and the progress line (`Progress`).

Local execution: one worker *process* per core (orchestration/workers.py: in its own session
so that Ctrl-C reaches only the command, and never outliving it), fed one run at a time
over a pipe by a thread of the command. A worker that dies (a crashing FMU, a signal) or
exceeds --timeout fails only the run it was running (recorded with the exit status) and is
replaced. Each worker keeps its SSP systems open between runs (their temporary folders go
when it ends); the pythonfmu FMUs of one process share its embedded interpreter, and
repeated instantiation is supported. A stop request (SIGINT, SIGTERM, SIGHUP) stops the
workers, records nothing of the runs in flight, and ends with one line; the next run of the
same command resumes.

Dask: `execute_run` is submitted once per run (pure=False, retries=0) to the scheduler's
workers, which must import this project (start them with PYTHONPATH=<project root>, from an
environment with the pinned dependencies; the scheduler needs neither) and see the .ssp
files at the same paths (a shared folder); both are checked before the first run. Runs are
deterministic (seeded), so both executors give the same metrics bit for bit.
"""
from __future__ import annotations

import csv
import fcntl
import io
import math
import os
import socket
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import closing
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from orchestration import interrupt, scratch
from orchestration.atomic import RESULTS_MARKER, named_entries, write_text_atomic
from orchestration.errors import SspError, UsageError
from orchestration.metrics import METRIC_COLUMNS, controller_metrics, metric_values
from orchestration.paths import PROJECT_ROOT
from orchestration.ssp.format import ssd_for_parameter_set
from orchestration.ssp.master import simulate
from orchestration.ssp.reader import SspSystem
from orchestration.workers import Task, WorkerError, WorkerPool

STATUS_OK, STATUS_FAILED = "ok", "failed"
TAIL_COLUMNS = ("status", "error", "wall_time_s", "finished_utc", "host")
NON_TTY_PROGRESS_INTERVAL_S = 10.0
TTY_PROGRESS_INTERVAL_S = 0.25


# -- one run ---------------------------------------------------------------------------------
ERROR_LENGTH = 1000         # characters of a run's error kept in runs.csv

# per thread (Dask threads share a process):
# (path, .ssd, external sources allowed) -> (archive mtime, SspSystem)
_systems = threading.local()


def _system(path: str, scenario: str, allow_external_sources: bool = False) -> SspSystem:
    """The system of `path` for `scenario` (its <scenario>.ssd if it has one)."""
    cache = getattr(_systems, "open", None)
    if cache is None:
        cache = _systems.open = {}
    stamp = os.stat(path).st_mtime_ns if os.path.isfile(path) else None
    key = (path, ssd_for_parameter_set(path, scenario), allow_external_sources)
    cached = cache.get(key)
    if cached is None or cached[0] != stamp:
        if cached is not None:
            cached[1].close()
        cache[key] = (stamp, SspSystem(key[0], key[1], allow_external_sources=key[2]))
    return cache[key][1]


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split()) or type(error).__name__
    return text if len(text) < ERROR_LENGTH else text[:ERROR_LENGTH - 3] + "..."


def _described(error: Exception) -> str:
    """A run's error for runs.csv: the project's errors say what went wrong in their
    message; others need their type."""
    if isinstance(error, (SspError, UsageError, WorkerError)):
        return _one_line(error)
    return f"{type(error).__name__}: {_one_line(error)}"


def failed_record(spec: dict, error: str, wall_time: float = 0.0) -> dict:
    return {"key": spec["key"], "status": STATUS_FAILED, "error": error,
            "wall_time_s": wall_time, "host": socket.gethostname(), "metrics": {},
            "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")}


def execute_run(spec: dict) -> dict:
    """Run one study point through the SSP master and compute its metrics. Never raises for
    a failing run: returns {"key", "status": "ok"|"failed", "error", "wall_time_s", "host",
    "finished_utc", "metrics": {name: value}}."""
    started = time.perf_counter()
    try:
        system = _system(spec["ssp"], spec["scenario"], spec.get("allow_external_sources", False))
        result = simulate(system, parameter_set=spec["scenario"],
                          parameters=dict(spec["overrides"]), stop_time=spec["stop_time"],
                          step_size=spec["step"], progress=False)
        values = metric_values(controller_metrics(result))
        bad = [name for name, value in values.items() if not math.isfinite(value)]
        if bad:
            raise SspError(f"metric {bad[0]} is not finite: the run diverged")
    except Exception as error:  # a failing run is a result, not the end of the study
        return failed_record(spec, _described(error), time.perf_counter() - started)
    return {"key": spec["key"], "status": STATUS_OK, "error": "",
            "wall_time_s": time.perf_counter() - started, "host": socket.gethostname(),
            "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "metrics": values}


# -- runs.csv --------------------------------------------------------------------------------
def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def row_of(spec: dict, record: dict, axis_names: Sequence[str]) -> dict[str, str]:
    row = {"key": spec["key"], "study": spec["study"], "system": spec["system"],
           "scenario": spec["scenario"], "stop_time": spec["stop_time"],
           "step": spec["step"], "seed": spec["seed"],
           "ssp_digest": spec.get("ssp_digest", "")[:16]}
    row.update({f"axis:{name}": value for name, value in spec["axes"]})
    row.update({path: value for path, value in spec["overrides"]})
    row.update({name: record.get(name) for name in TAIL_COLUMNS})
    row.update(record.get("metrics", {}))
    return {k: _cell(v) for k, v in row.items()}


class RunTable:
    """runs.csv: one row per finished run, the latest row of a key counts. Opening it drops
    a torn last line (an interrupted write) and keeps every complete row."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.header: list[str] = []
        self.rows: dict[str, dict[str, str]] = {}
        self.ignored = 0
        if self.path.exists():
            self._read()

    def _read(self) -> None:
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            cut = data.rfind(b"\n") + 1
            self.ignored += 1
            with open(self.path, "r+b") as stream:
                stream.truncate(cut)
            data = data[:cut]
        lines = list(csv.reader(io.StringIO(data.decode("utf-8", errors="replace"))))
        if not lines:
            return
        self.header = lines[0]
        for line in lines[1:]:
            if len(line) != len(self.header) or not line[0]:
                self.ignored += 1
                continue
            row = dict(zip(self.header, line))
            self.rows[row["key"]] = row

    def finished_keys(self, include_failed: bool = True) -> set[str]:
        return {k for k, r in self.rows.items()
                if r.get("status") == STATUS_OK or include_failed and r.get("status") == STATUS_FAILED}

    def ensure_columns(self, columns: Sequence[str]) -> None:
        """Make the file's header hold `columns` (rewriting the file once if it lacks some)."""
        missing = [c for c in columns if c not in self.header]
        if not missing and self.path.exists():
            return
        self.header = self.header + missing
        stream = io.StringIO()
        writer = csv.DictWriter(stream, self.header, restval="", lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.rows.values())
        write_text_atomic(self.path, stream.getvalue())

    def append(self, row: dict[str, str]) -> None:
        """Write one row and push it to the disk before returning."""
        self.ensure_columns(list(row))
        stream = io.StringIO()
        csv.DictWriter(stream, self.header, restval="", lineterminator="\n").writerow(row)
        with open(self.path, "a", encoding="utf-8", newline="") as out:
            out.write(stream.getvalue())
            out.flush()
            os.fsync(out.fileno())
        self.rows[row["key"]] = row


# -- progress --------------------------------------------------------------------------------
class Progress:
    """done/running/failed/total and the time left, on stderr: one line redrawn with \\r on a
    terminal, a line every NON_TTY_PROGRESS_INTERVAL_S otherwise; nothing when quiet."""

    def __init__(self, total: int, quiet: bool, stream=None):
        self.total, self.quiet = total, quiet
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.done = self.failed = self.running = 0
        self.started = time.monotonic()
        self.shown = 0.0

    def update(self, done: int, running: int, failed: int, force: bool = False) -> None:
        self.done, self.running, self.failed = done, running, failed
        if self.quiet:
            return
        now = time.monotonic()
        interval = TTY_PROGRESS_INTERVAL_S if self.tty else NON_TTY_PROGRESS_INTERVAL_S
        if not force and now - self.shown < interval:
            return
        self.shown = now
        line = self.line(now)
        if self.tty:
            print(f"\r{line}\x1b[K", end="", file=self.stream, flush=True)
        else:
            print(line, file=self.stream, flush=True)

    def line(self, now: float | None = None) -> str:
        elapsed = (now or time.monotonic()) - self.started
        width = 24
        filled = int(width * self.done / self.total) if self.total else width
        bar = "#" * filled + "-" * (width - filled)
        left = self.total - self.done
        if self.done and left:
            eta = f"{_duration(elapsed / self.done * left)} left"
        elif not left:
            eta = f"finished in {_duration(elapsed)}"
        else:
            eta = "time left: after the first run"
        return (f"[sweep] [{bar}] {self.done}/{self.total} done, {self.running} running, "
                f"{self.failed} failed, {eta}")

    def close(self) -> None:
        if not self.quiet:
            if self.tty:
                print(f"\r{self.line()}\x1b[K", file=self.stream, flush=True)
            else:
                print(self.line(), file=self.stream, flush=True)

    def end_line(self) -> None:
        """End a line redrawn in place, so that what follows starts on a line of its own."""
        if not self.quiet and self.tty and self.shown:
            print(file=self.stream, flush=True)


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


# -- local worker processes ------------------------------------------------------------------
class LocalExecutor:
    """`jobs` worker processes on this machine (default: every core)."""

    def __init__(self, jobs: int | None = None, timeout: float | None = None):
        self.jobs = jobs or os.cpu_count() or 1
        self.timeout = timeout
        self.description = f"{self.jobs} local worker process{'es' if self.jobs > 1 else ''}"

    def run(self, specs: Sequence[dict]) -> Iterator[tuple[str, dict | None, dict | None]]:
        """Yields ("start", spec, None), ("done", spec, record) and ("tick", None, None) at
        least twice a second; raises Interrupted on a stop request. Closing the generator (or
        an exception in the consumer) stops the workers; runs in flight are not reported."""
        tasks = [Task(index, execute_run, (spec,)) for index, spec in enumerate(specs)]
        with closing(WorkerPool(self.jobs, self.timeout).run(tasks)) as events:
            for kind, task, outcome in events:
                if kind == "tick":
                    yield ("tick", None, None)
                    continue
                spec = specs[task.key]
                if kind == "start":
                    yield ("start", spec, None)
                elif outcome.error is None:
                    yield ("done", spec, outcome.value)
                else:
                    yield ("done", spec, failed_record(spec, _described(outcome.error),
                                                       outcome.wall_time_s))


# -- Dask ------------------------------------------------------------------------------------
REMOTE_CALL = "__import__('orchestration.sweep_exec', fromlist=['_']).execute_run(spec)"


class DaskExecutor:
    """Runs on the Dask distributed scheduler at `address` (tcp://host:port)."""

    def __init__(self, address: str, ssp_paths: Sequence[str]):
        # Imported here: 2 s and 30 MB that only a sweep on a cluster needs.
        from distributed import Client, wait
        self._wait = wait
        try:
            self.client = Client(address, timeout="15s")
        except (OSError, TimeoutError, ValueError) as error:
            raise UsageError(f"cannot connect to the Dask scheduler at {address}: "
                             f"{_one_line(error)}") from None
        try:
            self.client.run(exec, "import orchestration.sweep_exec, fmpy")
        except Exception as error:
            self.client.close()
            raise UsageError(f"the Dask workers of {address} cannot import this project "
                             f"({_one_line(error)}): start them with PYTHONPATH={PROJECT_ROOT} "
                             "in an environment with the pinned dependencies") from None
        for path in dict.fromkeys(ssp_paths):
            seen = self.client.run(os.path.exists, path)
            if not seen or not all(seen.values()):
                self.client.close()
                raise UsageError(f"{path} is not visible to every Dask worker of {address} "
                                 "(use a folder all workers share, at the same path)")
        threads = sum(self.client.nthreads().values())
        self.threads = max(1, threads)
        self.description = f"Dask scheduler {address} ({threads} worker threads)"

    def run(self, specs: Sequence[dict]) -> Iterator[tuple[str, dict | None, dict | None]]:
        # The task is eval of REMOTE_CALL: the scheduler deserializes every task, and a
        # reference to execute_run would make it import this project too; builtins.eval and
        # a string need nothing there. Only the workers import orchestration.sweep_exec.
        futures = {self.client.submit(eval, REMOTE_CALL, {"spec": spec},
                                      key=f"auvms-run-{spec['key']}", pure=False,
                                      retries=0): spec for spec in specs}
        pending = set(futures)
        try:
            while pending:
                interrupt.check()
                try:
                    done, _ = self._wait(list(pending), timeout=0.5,
                                         return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                for future in done:
                    pending.discard(future)
                    spec = futures[future]
                    try:
                        record = future.result()
                    except Exception as error:  # a worker died (KilledWorker) or similar
                        record = failed_record(spec, f"the Dask task failed: "
                                                     f"{type(error).__name__}: "
                                                     f"{_one_line(error)}")
                    yield ("done", spec, record)
                yield ("running", None, {"running": min(self.threads, len(pending))})
        finally:
            if pending:
                self.client.cancel(list(pending))

    def close(self) -> None:
        self.client.close()


# -- a study ---------------------------------------------------------------------------------
@dataclass
class StudyRun:
    """What run_study did: the table of finished runs, the runs executed now (and how many
    of them failed), the runs skipped as already finished (a stop raises Interrupted)."""

    table: RunTable
    executed: int
    failed: int
    skipped: int

    def succeeded(self, specs) -> int:
        """How many runs of `specs` the table holds as successful."""
        return sum(1 for s in specs if self.table.rows.get(s.key, {}).get("status") == STATUS_OK)


def run_study(study, specs, *, jobs=None, scheduler=None, retry_failed=False, timeout=None,
              quiet=False) -> StudyRun:
    """Run the runs of `specs` not yet in the study's runs.csv (retry_failed: also those
    that failed), recording each as it finishes, locally in `jobs` worker processes or on the
    Dask scheduler at `scheduler`. An interruption (Ctrl-C) ends it with what is recorded."""
    folder = study.folder
    check_study_folder(folder)
    # Connecting to a cluster is checked before anything is written.
    executor = DaskExecutor(scheduler, [s.ssp for s in specs]) if scheduler else None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        lock = _lock(folder)
        scratch.reclaim_partial_files(folder)   # of a sweep that was killed while writing
        try:
            if executor is None:
                executor = LocalExecutor(jobs, timeout)
            return _run(study, specs, executor, retry_failed, quiet)
        finally:
            lock.close()
    finally:
        if isinstance(executor, DaskExecutor):
            executor.close()


def check_study_folder(folder: Path) -> None:
    """UsageError unless `folder` is absent, empty or a study folder (runs.csv, .lock): a
    sweep writes its files into it and must not replace a user's."""
    folder = Path(folder)
    if folder.is_symlink() or folder.exists() and not folder.is_dir():
        raise UsageError(f"the study folder {folder} is a file or a symbolic link: choose "
                         "another --output")
    if not folder.is_dir():
        return
    names = sorted(os.listdir(folder))
    if names and not {"runs.csv", ".lock"} & set(names):
        kind = "a results folder of run" if RESULTS_MARKER in names else "not a study folder"
        raise UsageError(f"{folder} exists and is {kind} (it holds {named_entries(names)}): "
                         "choose another --output or remove it")


def _lock(folder: Path):
    """An exclusive lock on the study folder, held while the sweep runs (and released if the
    process dies): two sweeps appending to one runs.csv would repeat runs."""
    stream = open(folder / ".lock", "a+")
    try:
        fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        stream.close()
        raise UsageError(f"{folder} is in use by another sweep (let it finish or stop it, "
                         "then rerun to resume)") from None
    return stream


def _say(quiet: bool, text: str) -> None:
    if not quiet:
        print(f"[sweep] {text}", file=sys.stderr, flush=True)


def _run(study, specs, executor, retry_failed, quiet) -> StudyRun:
    table = RunTable(study.folder / "runs.csv")
    finished = table.finished_keys(include_failed=not retry_failed)
    todo = [s.as_dict() for s in specs if s.key not in finished]
    skipped = len(specs) - len(todo)
    failed_before = sum(1 for s in specs if s.key in finished
                        and table.rows[s.key].get("status") == STATUS_FAILED)
    _say(quiet, f"study '{study.name}': {len(specs)} runs; {skipped} already in {table.path} "
         f"(skipped" + (f"; {failed_before} of them failed, --retry-failed reruns those"
                        if failed_before else "") + f"); {len(todo)} to run"
         + (f" on {executor.description}" if todo else ""))
    if table.ignored:
        _say(quiet, f"ignored {table.ignored} incomplete line(s) of runs.csv (an interrupted "
                    "write)")
    if study.scenario == "nominal" and study.seeds and len(study.seeds) > 1:
        _say(quiet, "note: the nominal scenario has no sensor noise: every seed gives the "
                    "same run")
    axis_names = [a.name for a in study.axes]
    progress = Progress(len(todo), quiet)
    done = failed = running = 0
    try:
        interrupt.check()
        if todo:
            table.ensure_columns(list(row_of(todo[0], {"metrics": dict.fromkeys(
                METRIC_COLUMNS)}, axis_names)))
            events = executor.run(todo)
            try:
                for kind, spec, record in events:
                    if kind == "start":
                        running += 1
                    elif kind == "running":
                        running = record["running"]
                    elif kind == "done":
                        table.append(row_of(spec, record, axis_names))
                        done += 1
                        if isinstance(executor, LocalExecutor):
                            running = max(0, running - 1)
                        failed += record["status"] != STATUS_OK
                        progress.update(done, running, failed, force=progress.tty)
                        continue
                    progress.update(done, running, failed)
            finally:
                events.close()
            progress.close()
        interrupt.check()       # a stop during the last run: every run is recorded
    except (interrupt.Interrupted, KeyboardInterrupt) as stopped:
        progress.end_line()
        signum = stopped.signal if isinstance(stopped, interrupt.Interrupted) else 2
        raise interrupt.Interrupted(signum, f"{done} runs of this session are recorded in "
                                    f"{table.path}; run the same command again to resume "
                                    "(and write the summary)") from None
    except BaseException:
        progress.end_line()
        raise
    return StudyRun(table, done, failed, skipped)
