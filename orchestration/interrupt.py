"""Stopping on a signal: SIGINT, SIGTERM and SIGHUP become a request to stop, never an
exception raised inside an FMU's code (a pythonfmu FMU runs its Python in this interpreter,
where an exception would be fmi2Fatal).

`stop_on_signals()` (the command line and every worker process, for as long as they run;
`install()` for the rest of the process) installs handlers that only record the first signal
in STOP. The code that can take long tests it where stopping is safe: the SSP master once
per communication step (`if STOP.signal:`, one attribute test), the commands between their
phases and in their waiting loops (`check()`). Both raise `Interrupted`, which unwinds through every `with` and
`finally`, so staging and temporary folders are removed and worker processes stopped; the
command line prints one line and exits 128 + the signal's number (130 SIGINT, 143 SIGTERM,
129 SIGHUP). A second signal changes nothing (the clean-up runs to its end); a third ends the
process at once, for a user who insists. Work that runs no FMU and may be cut anywhere (the
build of stale FMUs) runs in `raising()`, where a signal raises at once.

`die_with_parent(pid)`: a worker process asks the kernel (Linux prctl PR_SET_PDEATHSIG) for
a SIGTERM when the thread that started it ends, so that no worker outlives a command that was
killed (SIGKILL cannot be caught, so only the kernel can tell).

Standard library only (a ground-floor module).
"""
from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
# After this many signals the process ends at once (the default action of the last one).
INSISTING = 3
PR_SET_PDEATHSIG = 1


class _Stop:
    """The stop request: `signal` is the number of the first signal received, or 0;
    `immediate`: raise at once (raising()); `raised`: an Interrupted was made for it."""

    __slots__ = ("signal", "count", "immediate", "raised")

    def __init__(self):
        self.signal = 0
        self.count = 0
        self.immediate = False
        self.raised = False


STOP = _Stop()


class Interrupted(BaseException):
    """A stop request (a signal) ended the work; a BaseException, like KeyboardInterrupt, so
    that no `except Exception` records it as a failure of a run. `detail` says what was kept."""

    def __init__(self, signum: int, detail: str = "no results were written"):
        super().__init__(signum, detail)
        self.signal, self.detail = signum, detail
        STOP.raised = True

    @property
    def exit_code(self) -> int:
        return 128 + self.signal

    def __str__(self) -> str:
        return f"interrupted ({signal.Signals(self.signal).name}); {self.detail}"


def check() -> None:
    """Raise Interrupted if a stop was requested."""
    if STOP.signal:
        raise Interrupted(STOP.signal)


def _handler(signum, frame) -> None:
    STOP.count += 1
    if not STOP.signal:
        STOP.signal = signum
        if STOP.immediate:
            raise Interrupted(signum)
    if STOP.count >= INSISTING:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)


@contextmanager
def raising() -> Iterator[None]:
    """Within the block a signal raises Interrupted at once, like Python's own SIGINT: for
    long work that runs no FMU and may be cut anywhere (the build of stale FMUs, whose files
    are replaced atomically)."""
    check()
    STOP.immediate = True
    try:
        yield
    finally:
        STOP.immediate = False


@contextmanager
def stop_on_signals(deadline: float | None = None) -> Iterator[None]:
    """Turn SIGINT, SIGTERM and SIGHUP into stop requests while the block runs; then restore
    the previous handlers, and raise Interrupted for a request that no check saw.
    deadline: end the process that many seconds after the first signal even if it never
    reaches a check (a worker process stuck in a native call). Outside the main thread, or
    when already active, it does nothing."""
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGTERM) is _handler:
        yield
        return
    STOP.signal, STOP.count, STOP.raised = 0, 0, False
    previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    wakeup = _start_deadline(deadline) if deadline is not None else None

    def restore() -> int:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if wakeup is not None:
            signal.set_wakeup_fd(wakeup)
        pending = STOP.signal if not STOP.raised else 0
        STOP.signal, STOP.count, STOP.immediate, STOP.raised = 0, 0, False, False
        return pending
    try:
        yield
    except BaseException:
        restore()
        raise
    pending = restore()
    if pending:             # a signal after the last check is not lost
        raise Interrupted(pending)


def install() -> None:
    """Stop requests for the rest of the process (an entry point: run.py; see finish())."""
    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGTERM) is not _handler:
        STOP.signal, STOP.count, STOP.raised = 0, 0, False
        for signum in SIGNALS:
            signal.signal(signum, _handler)


def finish(code: int) -> int:
    """The work is done and `code` is its exit code: ignore the signals, so that one that
    comes while the interpreter shuts down does not end the process with a signal's status.
    Ignored for the whole process: blocking them would hold only in this thread, and the
    interpreter's shutdown gives other threads' signals their default action (it restores
    SIG_DFL for every signal with a Python handler, but leaves SIG_IGN as it is). Returns
    code."""
    for signum in SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    return code


def _start_deadline(seconds: float) -> int:
    """A thread that wakes on the first signal (through the wake-up descriptor, written by
    the C-level handler even while the main thread is in a native call) and ends the process
    `seconds` later. Returns the previous wake-up descriptor."""
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)
    previous = signal.set_wakeup_fd(write_end, warn_on_full_buffer=False)

    def watch() -> None:
        received = os.read(read_end, 1)
        time.sleep(seconds)
        os._exit(128 + (received[0] if received else signal.SIGTERM))
    threading.Thread(target=watch, name="stop-deadline", daemon=True).start()
    return previous


def die_with_parent(parent_pid: int) -> None:
    """Ask for SIGTERM when the parent (the thread that started this process) ends; if it has
    ended already, stop now."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if os.getppid() != parent_pid:
        raise Interrupted(signal.SIGTERM, "the parent process had ended")
