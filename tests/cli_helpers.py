"""Running `python orchestration/run.py` as a user would, in tests: its own temp folder
($TMPDIR) and a marker in its environment (to find every process it started), the one-line
error check, a fingerprint of a folder tree, and crafted SSP archives (hostile inputs made
from the built ones)."""
from __future__ import annotations

import hashlib
import io
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

from orchestration.paths import PROJECT_ROOT, ssp_path

RUN = [sys.executable, str(PROJECT_ROOT / "orchestration" / "run.py")]
MARKER = "AUVMS_TEST_MARKER"


def cli_env(temp: Path | None = None, marker: str | None = None) -> dict:
    env = dict(os.environ, AUVMS_USE_CURRENT_PYTHON="1", PYTHONDONTWRITEBYTECODE="1")
    if temp is not None:
        Path(temp).mkdir(parents=True, exist_ok=True)
        env["TMPDIR"] = str(temp)
    if marker is not None:
        env[MARKER] = marker
    return env


def run_cli(*args, cwd=PROJECT_ROOT, temp: Path | None = None, timeout: float = 300):
    """run.py ARGS to its end: a CompletedProcess (text)."""
    return subprocess.run([*RUN, *map(str, args)], capture_output=True, text=True,
                          env=cli_env(temp), cwd=cwd, timeout=timeout)


def start_cli(*args, temp: Path, marker: str, cwd=PROJECT_ROOT) -> subprocess.Popen:
    """run.py ARGS in a session of its own (a terminal's process group), not waited for."""
    return subprocess.Popen([*RUN, *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=cli_env(temp, marker),
                            cwd=cwd, start_new_session=True)


def main_in_process(capsys, monkeypatch, temp: Path, *args):
    """cli.main(ARGS) in this process, as `run.py ARGS` runs it (its return value is the exit
    code), with `temp` as the temp folder: a CompletedProcess-like result. Much faster than a
    new process, for tables of cases; the process itself is tested by run_cli."""
    import tempfile
    from orchestration import cli
    Path(temp).mkdir(parents=True, exist_ok=True)
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    monkeypatch.setenv("TMPDIR", str(temp))
    capsys.readouterr()
    code = cli.main([str(a) for a in args])
    captured = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, captured.out, captured.err)


def error_lines(stderr: str) -> list[str]:
    """The lines of stderr that are not progress ([run], [ssp], [sweep], [build]); a line
    redrawn with \\r counts by what follows its last \\r."""
    return [line for line in stderr.split("\n") if line and not line.startswith(("[", "\r["))]


def assert_one_line_error(result, *fragments, code: int = 2) -> str:
    assert result.returncode == code, (result.returncode, result.stderr)
    lines = error_lines(result.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


def marked_processes(marker: str) -> list[int]:
    """Pids of the live processes whose environment holds MARKER=marker."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            environ = Path(f"/proc/{entry}/environ").read_bytes().split(b"\0")
            status = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if f"{MARKER}={marker}".encode() in environ and status != "Z":
            found.append(int(entry))
    return found


def wait_for_no_processes(marker: str, timeout: float = 20.0) -> list[int]:
    """Wait until no process carries the marker; returns those left (then killed)."""
    deadline = time.monotonic() + timeout
    while (left := marked_processes(marker)) and time.monotonic() < deadline:
        time.sleep(0.1)
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    return left


def tree(folder: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of each file (or 'folder', or 'link -> target')."""
    folder = Path(folder)
    found = {}
    for path in sorted(folder.rglob("*")):
        name = path.relative_to(folder).as_posix()
        if path.is_symlink():
            found[name] = f"link -> {os.readlink(path)}"
        elif path.is_dir():
            found[name] = "folder"
        else:
            found[name] = hashlib.sha256(path.read_bytes()).hexdigest()
    return found


# -- crafted archives ----------------------------------------------------------------------------
def rezip(data: bytes, edit=lambda name, payload: (name, payload), extra=()) -> bytes:
    """The zip `data` with each entry through edit(name, bytes) -> (name, bytes) or None
    (dropped), then the (name, bytes) of `extra` appended."""
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as source, \
            zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as target:
        for info in source.infolist():
            changed = edit(info.filename, source.read(info))
            if changed is not None:
                target.writestr(changed[0], changed[1])
        for name, payload in extra:
            target.writestr(name, payload)
    return out.getvalue()


def crafted_ssp(target: Path, plant=None, ssd=None, extra=(), controller: str = "rsiflc") -> Path:
    """A copy of build/ssp/auvms_<controller>.ssp with the plant FMU's bytes through
    plant(bytes), every .ssd's text through ssd(text), and `extra` entries added."""
    def edit(name, payload):
        if name == "resources/AuvmsPlant.fmu" and plant is not None:
            payload = plant(payload)
        if name.endswith(".ssd") and ssd is not None:
            payload = ssd(payload.decode()).encode()
        return name, payload
    target.write_bytes(rezip(ssp_path(controller).read_bytes(), edit, extra))
    return target


def fmu_entry(entry: str, change=None):
    """A plant edit: entry's bytes through change(bytes), or the entry dropped (None)."""
    def edit(name, payload):
        if name != entry:
            return name, payload
        return None if change is None else (name, change(payload))
    return lambda data: rezip(data, edit)


PLANT_SOURCE = 'source="resources/AuvmsPlant.fmu"'
