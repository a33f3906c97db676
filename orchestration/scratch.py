"""Folders of work in progress, which the tool must not leave behind: the temporary folders of
unpacked SSP systems (`auvms-ssp-<pid>-*` in the temp folder, $TMPDIR) and the staging
folders of results (`.NAME.partial-<id>` beside the results folder NAME).

The process that creates such a folder locks it (fcntl.flock on the folder itself) for as
long as the folder exists, and removes it on every exit it can see (the `with` blocks and
finalizers of its users). The kernel drops the lock when the process ends, however it ends:
so a folder whose lock can be taken belongs to nobody alive, and `reclaim_temp_folders` and
`reclaim_staging` remove what a killed process (SIGKILL, a crash, a power cut) left, when a
command starts next, without touching the folders of running processes.

Temporary folders of versions that did not lock them (`auvms-ssp-XXXXXXXX`) are removed once
they are a day old. Standard library only (a ground-floor module).
"""
from __future__ import annotations

import fcntl
import os
import re
import shutil
import tempfile
import time
import uuid
from collections.abc import Callable
from pathlib import Path

TEMP_PREFIX = "auvms-ssp"
_LOCKED_TEMP = re.compile(rf"{TEMP_PREFIX}-\d+-[a-z0-9_]+")
_UNLOCKED_TEMP = re.compile(rf"{TEMP_PREFIX}-[a-z0-9_]{{8}}")
UNLOCKED_AGE_S = 24 * 3600


class OwnedFolder:
    """A folder this process created and holds locked until `remove()` (or `release()`, when
    the folder has become a result that stays)."""

    def __init__(self, path: Path, descriptor: int):
        self.path, self._descriptor = path, descriptor

    def release(self) -> None:
        if self._descriptor is not None:
            os.close(self._descriptor)
            self._descriptor = None

    def remove(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)
        self.release()


def owned_folder(make: Callable[[], Path]) -> OwnedFolder:
    """make() a new folder and lock it. A reclaimer that saw the folder before the lock was
    taken may remove it: then make another."""
    for _ in range(10):
        path = Path(make())
        try:
            descriptor = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
        except FileNotFoundError:
            continue
        fcntl.flock(descriptor, fcntl.LOCK_EX)
        try:
            still_there = os.path.samestat(os.fstat(descriptor), os.stat(path))
        except FileNotFoundError:
            still_there = False
        if still_there:
            return OwnedFolder(path, descriptor)
        os.close(descriptor)
    raise OSError(f"cannot create a folder that stays (last tried: {path})")


def temp_folder() -> OwnedFolder:
    """A new locked folder auvms-ssp-<pid>-* in the temp folder."""
    return owned_folder(lambda: Path(tempfile.mkdtemp(prefix=f"{TEMP_PREFIX}-{os.getpid()}-")))


def staging_name(path: Path, role: str) -> Path:
    """A new hidden name next to `path`: .NAME.<role>-<12 hex digits>."""
    path = Path(path)
    return path.parent / f".{path.name}.{role}-{uuid.uuid4().hex[:12]}"


def staging_folder(final: Path) -> OwnedFolder:
    """A new locked folder .NAME.partial-<id> beside `final` (created with the umask's
    permissions, unlike tempfile's private 0700)."""
    def make() -> Path:
        path = staging_name(final, "partial")
        path.mkdir()
        return path
    return owned_folder(make)


def _abandoned(path: Path) -> bool:
    """Whether nobody holds `path` locked; if so it is removed (while locked by this
    process, so that two reclaimers never both act)."""
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    except OSError:
        return False
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(descriptor)
        return False
    try:
        shutil.rmtree(path, ignore_errors=True)
    finally:
        os.close(descriptor)
    return True


def reclaim_temp_folders(folder: Path | None = None) -> int:
    """Remove the temporary folders of this user in `folder` (default: the temp folder) whose
    creator has ended. Returns how many."""
    folder = Path(folder or tempfile.gettempdir())
    removed = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for entry in entries:
        try:
            if not entry.is_dir(follow_symlinks=False) or \
                    entry.stat(follow_symlinks=False).st_uid != os.getuid():
                continue
            if _LOCKED_TEMP.fullmatch(entry.name):
                removed += _abandoned(Path(entry.path))
            elif _UNLOCKED_TEMP.fullmatch(entry.name) and \
                    time.time() - entry.stat(follow_symlinks=False).st_mtime > UNLOCKED_AGE_S:
                removed += _abandoned(Path(entry.path))
        except OSError:
            continue
    return removed


def reclaim_staging(final: Path) -> int:
    """Remove the staging folders beside `final` whose creator has ended; a previous results
    folder that such a creator had moved aside (`.NAME.partial-<id>.previous`, where the
    folders cannot be exchanged in one step) goes back to `final` if `final` is missing, and
    is removed otherwise. Returns how many folders were removed or restored."""
    final = Path(final)
    pattern = re.compile(rf"\.{re.escape(final.name)}\.partial-[0-9a-f]{{12}}")
    done = 0
    try:
        names = sorted(os.listdir(final.parent))
    except OSError:
        return 0
    for name in names:
        path = final.parent / name
        if pattern.fullmatch(name) and path.is_dir() and not path.is_symlink():
            done += _abandoned(path)
    for name in names:
        path = final.parent / name
        if not (name.endswith(".previous") and pattern.fullmatch(name[:-len(".previous")])):
            continue
        if (final.parent / name[:-len(".previous")]).exists():
            continue            # its creator is still at work (its staging folder is locked)
        if not os.path.lexists(final):
            os.rename(path, final)
        else:
            shutil.rmtree(path, ignore_errors=True)
        done += 1
    return done


def reclaim_partial_files(folder: Path) -> int:
    """Remove the temporary files of atomic writes (`.NAME.partial-<id>`) in `folder`; only
    for a folder whose writers are known to have ended (the caller holds its lock)."""
    pattern = re.compile(r"\..+\.partial-[0-9a-f]{12}")
    removed = 0
    for path in Path(folder).iterdir():
        if pattern.fullmatch(path.name) and path.is_file() and not path.is_symlink():
            path.unlink(missing_ok=True)
            removed += 1
    return removed
