"""Atomic results: a file or a folder appears complete under its final name, or not at all.

`atomic_output_dir(final_dir)` gives a run a temporary folder next to `final_dir` and renames
it into place only when the block succeeds, so a run that fails halfway leaves neither a
half-written results folder nor a temporary one (and keeps the previous results intact).
`write_atomic` and `write_text_atomic` write a file through a temporary file in the same
folder and a rename.
"""
from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path


def sibling_path(path: Path, role: str) -> Path:
    """A new hidden name next to `path` (created with the umask's permissions, unlike
    tempfile's private 0600/0700 ones)."""
    path = Path(path)
    return path.parent / f".{path.name}.{role}-{uuid.uuid4().hex[:12]}"


@contextmanager
def atomic_output_dir(final_dir: Path) -> Iterator[Path]:
    """Yield an empty temporary folder in final_dir's parent; on normal exit it replaces
    final_dir (the previous one, if any, is removed only after the new one is complete); on
    an exception it is deleted and final_dir is left as it was."""
    final_dir = Path(final_dir)
    final_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = sibling_path(final_dir, "partial")
    staging.mkdir()
    previous = final_dir.parent / f"{staging.name}.previous"
    try:
        yield staging
        if final_dir.exists():
            os.replace(final_dir, previous)
        os.replace(staging, final_dir)
    except BaseException:
        if previous.exists() and not final_dir.exists():
            os.replace(previous, final_dir)
        shutil.rmtree(staging, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(previous, ignore_errors=True)


def write_atomic(path: Path, write: Callable[[Path], None]) -> Path:
    """write(temporary) a new file next to `path`, then rename it to `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = sibling_path(path, "partial")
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
