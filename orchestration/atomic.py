"""Atomic results: a file or a folder appears complete under its final name, or not at all,
and nothing the tool did not write is ever replaced.

`atomic_output_dir(final_dir)` gives a run a staging folder next to `final_dir` (locked,
orchestration/scratch.py) and, when the block succeeds, marks it as a results folder
(RESULTS_MARKER, listing its files) and exchanges it with `final_dir` in one step
(renameat2 RENAME_EXCHANGE; two renames where the file system cannot, which the next start
repairs if it was killed in between). A run that fails or is interrupted leaves neither a
half-written results folder nor a staging one, and the previous results intact.
`check_output_dir` says whether a folder may be replaced: absent, empty, or a results folder
holding only what its marker lists; never a file, a symbolic link, the current folder or one
of its parents, or a folder that is, holds or lies in one of the run's inputs.
`write_atomic` and `write_text_atomic` write a file through a temporary file in the same
folder and a rename.
"""
from __future__ import annotations

import ctypes
import errno
import json
import os
import shutil
import sys
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from orchestration import scratch
from orchestration.errors import UsageError

RESULTS_MARKER = ".auvms-results.json"
MARKER_FORMAT = 1
RENAME_EXCHANGE = 2
AT_FDCWD = -100
_SHOWN = 4      # foreign entries named in a refusal


def _entries(folder: Path) -> list[str]:
    """Every file and folder below `folder`, as relative POSIX paths (folders end in /)."""
    found = []
    for root, folders, files in os.walk(folder):
        base = Path(root).relative_to(folder)
        found += [(base / name).as_posix() + "/" for name in folders]
        found += [(base / name).as_posix() for name in files]
    return sorted(found)


def named_entries(entries: list[str]) -> str:
    """The first few of `entries` and how many more (for a message)."""
    shown = ", ".join(entries[:_SHOWN])
    return shown + (f" and {len(entries) - _SHOWN} more" if len(entries) > _SHOWN else "")


def check_output_dir(final: Path, inputs: Iterable[Path] = ()) -> None:
    """UsageError unless `final` may become (or be replaced by) a results folder."""
    final = Path(final)
    where = final.resolve()
    sources = [(given, Path(given).resolve()) for given in inputs]
    for given, source in sources:
        if where == source:
            raise UsageError(f"the output folder {final} is the input {given}: choose another "
                             "output folder")
    if final.is_symlink():
        raise UsageError(f"the output folder {final} is a symbolic link (to "
                         f"{os.readlink(final)}): give the folder itself or another name")
    if final.exists() and not final.is_dir():
        raise UsageError(f"the output folder {final} is a file, not a folder: choose another "
                         "output folder")
    if Path.cwd().resolve().is_relative_to(where):
        raise UsageError(f"the output folder {final} is the current folder or one of its "
                         "parents, which cannot be replaced: choose a folder below it")
    for given, source in sources:
        if source.is_relative_to(where):
            raise UsageError(f"the output folder {final} holds the input {given}, which "
                             "replacing it would delete: choose another output folder")
        if where.is_relative_to(source):
            raise UsageError(f"the output folder {final} is inside the input {given}: choose "
                             "another output folder")
    if not final.exists():
        return
    found = _entries(final)
    if not found:
        return
    if RESULTS_MARKER not in found:
        raise UsageError(f"{final} exists and is not a results folder of run.py (it holds "
                         f"{named_entries(found)}): choose another output folder or remove it")
    try:
        listed = set(json.loads((final / RESULTS_MARKER).read_text(encoding="utf-8"))["files"])
    except (OSError, ValueError, KeyError, TypeError):
        listed = set()
    foreign = [entry for entry in found if entry != RESULTS_MARKER and entry not in listed]
    if foreign:
        raise UsageError(f"{final} holds files that run.py did not write "
                         f"({named_entries(foreign)}): move them away or choose another output "
                         "folder")


def _write_marker(folder: Path) -> None:
    document = {"tool": "AUVMS co-simulation, orchestration/run.py", "format": MARKER_FORMAT,
                "files": _entries(folder)}
    write_text_atomic(folder / RESULTS_MARKER, json.dumps(document, indent=1) + "\n")


def _exchange(a: Path, b: Path) -> bool:
    """Swap the folders a and b in one step (Linux renameat2); False where not possible."""
    function = getattr(ctypes.CDLL(None, use_errno=True), "renameat2", None) \
        if sys.platform.startswith("linux") else None
    if function is None:
        return False
    if function(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(code, f"cannot exchange {a} and {b}: {os.strerror(code)}")


def _replace(staging: Path, final: Path) -> None:
    """Put the complete folder `staging` in the place of `final`; what was there (a results
    folder, checked) ends up at the staging name and is removed."""
    if not final.exists():
        os.rename(staging, final)
        return
    if _exchange(staging, final):
        shutil.rmtree(staging, ignore_errors=True)
        return
    previous = staging.parent / f"{staging.name}.previous"
    os.rename(final, previous)          # a kill here: the next start puts previous back
    try:
        os.rename(staging, final)
    except BaseException:
        os.rename(previous, final)
        raise
    shutil.rmtree(previous, ignore_errors=True)


def prepare_output_dir(final: Path, inputs: Iterable[Path] = ()) -> None:
    """Repair what a killed run left beside `final` (scratch.reclaim_staging), then
    check_output_dir."""
    final = Path(final)
    if final.parent.is_dir():
        scratch.reclaim_staging(final)
    check_output_dir(final, inputs)


@contextmanager
def atomic_output_dir(final_dir: Path, inputs: Iterable[Path] = ()) -> Iterator[Path]:
    """Yield an empty staging folder in final_dir's parent; on normal exit it replaces
    final_dir (checked by prepare_output_dir before the block and by check_output_dir again
    just before the exchange); on an exception it is deleted and final_dir is left as it
    was."""
    final_dir, inputs = Path(final_dir), list(inputs)
    prepare_output_dir(final_dir, inputs)
    final_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = scratch.staging_folder(final_dir)
    try:
        yield staging.path
        _write_marker(staging.path)
        check_output_dir(final_dir, inputs)     # it may have changed while the run ran
        _replace(staging.path, final_dir)
    except BaseException:
        staging.remove()
        raise
    staging.release()


def write_atomic(path: Path, write: Callable[[Path], None]) -> Path:
    """write(temporary) a new file next to `path`, then rename it to `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = scratch.staging_name(path, "partial")
    try:
        write(temporary)
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path


def write_text_atomic(path: Path, text: str) -> Path:
    """Write `text` (UTF-8, newlines as given) to `path` atomically."""
    def write(temporary: Path) -> None:
        with open(temporary, "x", encoding="utf-8", newline="") as stream:
            stream.write(text)
    return write_atomic(path, write)
