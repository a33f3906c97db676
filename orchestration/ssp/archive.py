"""Zip archives (.ssp and .fmu files) read safely: every entry name is checked in the central
directory before anything is written (relative, no `..`, no drive letter or backslash, no
symbolic link, no name twice, at most MAX_ENTRIES entries), and what is extracted is bounded
(MAX_EXTRACTED_BYTES per archive, each entry no longer than its declared size). An .ssp is
extracted member by member, only what its system references; an FMU as a whole (its
binaries and resources are the FMU's to use).

    with Archive(path, "build/ssp/auvms_rsiflc.ssp", "SSP archive") as archive:
        ssd = archive.extract("SystemStructure.ssd", folder)
"""
from __future__ import annotations

import posixpath
import shutil
import stat
import zipfile
import zlib
from pathlib import Path

from orchestration.errors import SspError

MAX_ENTRIES = 10_000
MAX_EXTRACTED_BYTES = 1 << 30
_COPY_BLOCK = 1 << 20


def _size(n: int) -> str:
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} bytes"


def safe_name(name: str) -> str | None:
    """The normalized relative name of a zip entry, or None if it is unsafe to write."""
    if not name or "\0" in name or "\\" in name or name.startswith("/") or \
            (len(name) > 1 and name[1] == ":"):
        return None
    normalized = posixpath.normpath(name)
    if normalized == ".." or normalized.startswith("../") or normalized.startswith("/"):
        return None
    return normalized


class Archive:
    """A zip archive opened and checked; `what` names it in messages, `kind` says what it
    should be (an SSP archive, an FMU)."""

    def __init__(self, path: Path, what: str, kind: str):
        self.path, self.what = Path(path), what
        self.extracted_bytes = 0
        try:
            self._zip = zipfile.ZipFile(self.path)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError) as error:
            raise SspError(f"{what}: not a readable {kind} (zip): {error}") from None
        try:
            self.members = self._check()
        except BaseException:
            self._zip.close()
            raise

    def _check(self) -> dict[str, zipfile.ZipInfo]:
        infos = self._zip.infolist()
        if len(infos) > MAX_ENTRIES:
            raise SspError(f"{self.what}: has {len(infos)} entries (limit {MAX_ENTRIES})")
        members = {}
        for info in infos:
            name = safe_name(info.filename)
            if name is None:
                raise SspError(f"{self.what}: entry '{info.filename}' is an absolute path or "
                               "leaves the archive (.. or a drive): refused")
            if stat.S_ISLNK(info.external_attr >> 16):
                raise SspError(f"{self.what}: entry '{info.filename}' is a symbolic link: "
                               "refused")
            if info.is_dir():
                continue
            if name in members:
                raise SspError(f"{self.what}: entry '{name}' appears twice")
            members[name] = info
        return members

    def close(self) -> None:
        self._zip.close()

    def __enter__(self) -> "Archive":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def extract(self, name: str, folder: Path) -> Path:
        """Write member `name` (a normalized name of `members`) to folder/name."""
        info = self.members[name]
        if self.extracted_bytes + info.file_size > MAX_EXTRACTED_BYTES:
            raise SspError(f"{self.what}: entry {name} is {_size(info.file_size)} uncompressed; "
                           f"with what is extracted already that is more than the "
                           f"{_size(MAX_EXTRACTED_BYTES)} an archive may unpack")
        target = Path(folder) / name
        target.parent.mkdir(parents=True, exist_ok=True)
        written = 0
        try:
            with self._zip.open(info) as source, open(target, "xb") as out:
                for block in iter(lambda: source.read(_COPY_BLOCK), b""):
                    written += len(block)
                    if written > info.file_size:
                        raise SspError(f"{self.what}: entry {name} holds more than its declared "
                                       f"{_size(info.file_size)}: a corrupt archive")
                    out.write(block)
        except (zipfile.BadZipFile, zlib.error, EOFError, RuntimeError,
                NotImplementedError) as error:
            raise SspError(f"{self.what}: entry {name} cannot be read: {error}") from None
        except OSError as error:
            raise SspError(f"{self.what}: cannot write entry {name} to {folder}: "
                           f"{error.strerror or error}") from None
        self.extracted_bytes += written
        return target

    def extract_all(self, folder: Path) -> Path:
        """Every member into `folder` (made empty first); returns folder."""
        folder = Path(folder)
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        for name in self.members:
            self.extract(name, folder)
        return folder
