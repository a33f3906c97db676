"""Worker processes for runs at once (`run -j N`, orchestration/runs.py) and local sweeps
(orchestration/sweep_exec.py): one home for starting, feeding and stopping them.

A worker is `python -m orchestration.workers` in its own session (a terminal's Ctrl-C reaches
only the command, which then stops its workers in order). It reads calls (a module-level
function and its arguments, pickled) from its stdin one at a time and writes back the value or
the exception the function raised. It never outlives the command: it asks the kernel for a
SIGTERM when the command's thread that started it ends (interrupt.die_with_parent, which a
SIGKILL of the command triggers too), and a SIGTERM, SIGINT or SIGHUP stops it at the next
communication step of its run (interrupt.py), which unwinds through the run's clean-up before
the process exits (its temporary folders go), within STOP_DEADLINE_S in any case.

`WorkerPool.run(tasks)` feeds `jobs` workers, one thread each, and yields events as tasks
start and finish; closing it (or an Interrupted, which it raises when a stop is requested)
stops the workers: SIGTERM, then SIGKILL after STOP_GRACE_S. A worker that dies (a crashing
FMU, a signal) or exceeds the timeout fails only its task and is replaced.
"""
from __future__ import annotations

import os
import pickle
import queue
import select
import signal
import struct
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from orchestration import interrupt
from orchestration.paths import PROJECT_ROOT

PARENT_ENV = "AUVMS_WORKER_PARENT"
STOP_GRACE_S = 5.0          # how long a stopped worker may take to clean up
STOP_DEADLINE_S = 10.0      # a worker asked to stop ends after this in any case
TICK_S = 0.5


class WorkerError(Exception):
    """The worker process did not return a result: it died, or it took too long."""


# -- the wire ----------------------------------------------------------------------------------
def _frame(obj) -> bytes:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    return struct.pack(">Q", len(data)) + data


def _read_exact(stream, n: int) -> bytes | None:
    chunks, left = [], n
    while left:
        chunk = stream.read(left)
        if not chunk:
            return None
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _read_frame(stream):
    header = _read_exact(stream, 8)
    if header is None:
        return None
    data = _read_exact(stream, struct.unpack(">Q", header)[0])
    return None if data is None else pickle.loads(data)


def _sendable(error: Exception) -> Exception:
    """`error` if it survives pickling, else a RuntimeError with its text."""
    try:
        pickle.loads(pickle.dumps(error))
        return error
    except Exception:
        return RuntimeError(f"{type(error).__name__}: {error}")


# -- inside the worker -------------------------------------------------------------------------
def worker_main() -> int:
    """Serve calls from stdin until it closes; what the functions print goes to stderr.
    Returns the exit code: 0, or 128 + the signal that stopped it."""
    try:
        with interrupt.stop_on_signals(deadline=STOP_DEADLINE_S):
            interrupt.die_with_parent(int(os.environ[PARENT_ENV]))
            return _serve()
    except interrupt.Interrupted as stopped:
        return stopped.exit_code


def _serve() -> int:
    protocol = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    source = sys.stdin.buffer
    try:
        while True:
            task = _read_frame(source)
            if task is None:
                return 0
            function, args = task
            try:
                outcome = ("value", function(*args))
            except Exception as error:  # the task's failure is its result
                outcome = ("error", _sendable(error))
            interrupt.check()           # stopped during the call: send nothing
            protocol.write(_frame(outcome))
            protocol.flush()
    except BrokenPipeError:
        return 0                        # the command went away


# -- in the command ----------------------------------------------------------------------------
def exit_description(code: int | None) -> str:
    if code is None:
        return "an unknown status"
    if code < 0:
        try:
            return f"signal {signal.Signals(-code).name}"
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


class Worker:
    """One worker process, started on the first call and again after it died."""

    def __init__(self, timeout: float | None = None):
        self.timeout, self.process = timeout, None
        self._lock = threading.Lock()
        self._stopping = False

    def _start(self) -> subprocess.Popen:
        env = dict(os.environ, **{PARENT_ENV: str(os.getpid())})
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(PROJECT_ROOT),
                                                        env.get("PYTHONPATH")) if p)
        with self._lock:
            if self._stopping:
                raise WorkerError("the worker was stopped")
            self.process = subprocess.Popen(
                [sys.executable, "-m", "orchestration.workers"], stdin=subprocess.PIPE,
                stdout=subprocess.PIPE, cwd=PROJECT_ROOT, env=env, start_new_session=True)
            return self.process

    def call(self, function: Callable, *args):
        """function(*args) in the worker: its value, or the exception it raised; WorkerError
        if the process died or exceeded the timeout."""
        process = self.process
        if process is None or process.poll() is not None:
            process = self._start()
        started = time.perf_counter()
        try:
            process.stdin.write(_frame((function, args)))
            process.stdin.flush()
            if self.timeout is not None:
                readable, _, _ = select.select([process.stdout], [], [], self.timeout)
                if not readable:
                    self.stop()
                    raise WorkerError(f"timed out after {self.timeout:g} s (the worker process "
                                      "was stopped)")
            outcome = _read_frame(process.stdout)
        except (OSError, pickle.UnpicklingError, EOFError):
            outcome = None
        if outcome is None:
            code = process.wait()
            with self._lock:
                if self.process is process:
                    self.process = None
            if self._stopping:
                raise WorkerError("the worker process was stopped")
            raise WorkerError(f"the worker process died after {time.perf_counter() - started:.1f}"
                              f" s ({exit_description(code)})")
        kind, value = outcome
        if kind == "error":
            raise value
        return value

    def terminate(self) -> None:
        """Ask the worker to stop (it cleans up and exits); no new process starts."""
        with self._lock:
            self._stopping = True
            process = self.process
        if process is not None and process.poll() is None:
            try:
                process.stdin.close()
            except OSError:
                pass
            process.send_signal(signal.SIGTERM)

    def stop(self, grace: float = STOP_GRACE_S) -> None:
        """terminate(), wait up to `grace` s, then SIGKILL; reap it. A later call starts a
        new process unless terminate() was called before."""
        with self._lock:
            restart = not self._stopping
        self.terminate()
        with self._lock:
            process, self.process = self.process, None
            self._stopping = not restart
        if process is None:
            return
        try:
            process.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        _close_pipes(process)

    def close(self) -> None:
        """End the worker after its last call (end of input), stop it if it does not end."""
        process = self.process
        if process is None:
            return
        try:
            process.stdin.close()
            process.wait(timeout=STOP_GRACE_S)
        except (OSError, subprocess.TimeoutExpired):
            pass
        self.stop()


def _close_pipes(process: subprocess.Popen) -> None:
    for stream in (process.stdin, process.stdout):
        try:
            stream.close()
        except OSError:
            pass


@dataclass(frozen=True)
class Task:
    key: object
    function: Callable
    args: tuple


@dataclass(frozen=True)
class Outcome:
    """What a task gave: its value, or the exception it raised (error), or why the worker
    gave nothing (a WorkerError)."""

    value: object = None
    error: BaseException | None = None
    wall_time_s: float = 0.0


class WorkerPool:
    """`jobs` worker processes fed from one queue of tasks."""

    def __init__(self, jobs: int, timeout: float | None = None):
        self.jobs, self.timeout = max(1, jobs), timeout

    def run(self, tasks: Sequence[Task]) -> Iterator[tuple[str, Task | None, Outcome | None]]:
        """Yields ("start", task, None), ("done", task, outcome) and ("tick", None, None) at
        least every TICK_S; raises Interrupted when a stop is requested. Closing it (or an
        exception) stops the workers and waits for them; tasks in flight are not reported."""
        pending: queue.Queue = queue.Queue()
        for task in tasks:
            pending.put(task)
        events: queue.Queue = queue.Queue()
        stopping = threading.Event()
        workers = [Worker(self.timeout) for _ in range(min(self.jobs, len(tasks)))]

        def serve(worker: Worker) -> None:
            try:
                while not stopping.is_set():
                    try:
                        task = pending.get_nowait()
                    except queue.Empty:
                        return
                    events.put(("start", task, None))
                    started = time.perf_counter()
                    try:
                        outcome = Outcome(value=worker.call(task.function, *task.args))
                    except Exception as error:
                        outcome = Outcome(error=error)
                    if stopping.is_set():
                        return
                    events.put(("done", task, Outcome(outcome.value, outcome.error,
                                                      time.perf_counter() - started)))
            except BaseException:  # a bug here must not hang the command: report, end
                events.put(("bug", None, traceback.format_exc()))
            finally:
                worker.close()      # from this thread: the worker's parent in the kernel's eyes
                events.put(("exit", None, None))

        threads = [threading.Thread(target=serve, args=(w,), daemon=True) for w in workers]
        for thread in threads:
            thread.start()
        alive = len(threads)
        try:
            while alive:
                interrupt.check()
                try:
                    event = events.get(timeout=TICK_S)
                except queue.Empty:
                    yield ("tick", None, None)
                    continue
                if event[0] == "exit":
                    alive -= 1
                elif event[0] == "bug":
                    raise RuntimeError(f"the worker pool failed: {event[2]}")
                else:
                    yield event
        finally:
            stopping.set()
            for worker in workers:
                worker.terminate()
            deadline = time.monotonic() + STOP_GRACE_S
            for thread in threads:
                thread.join(max(0.0, deadline - time.monotonic()))
            for worker in workers:
                worker.stop(grace=0.0)
            for thread in threads:
                thread.join()


if __name__ == "__main__":
    sys.exit(worker_main())
