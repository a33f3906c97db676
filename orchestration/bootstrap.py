"""Make sure the project's pinned environment exists, then run inside it.

Standard library only: this runs before any dependency is installed. The project's two entry
points (`python orchestration/run.py` and `python tests/run.py`) call `ensure_environment()`
first; on a fresh machine it creates `.venv/` beside pyproject.toml, installs the pinned
dependencies listed there, and re-executes the same command with that interpreter. Set
AUVMS_USE_CURRENT_PYTHON=1 to skip all this and use the interpreter you started with.

Which Python the environment is built on: AUVMS_PYTHON if set; otherwise the interpreter you
started with, unless it runs Python from a shared libpython (a `--enable-shared` build, as
pyenv's) and a python3.X of the same version on PATH links libpython statically and still
ships the shared library that FMU hosts without Python load (as distributions' builds do).
Then that one: the models are pure-Python arithmetic, which a shared-library build runs about
15 % slower (orchestration/bench.py measured it on the project's machine).
"""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

from orchestration.paths import PROJECT_ROOT

VENV_DIR = PROJECT_ROOT / ".venv"
STAMP_FILE = VENV_DIR / "auvms-requirements.sha256"


def pinned_requirements(pyproject: Path = PROJECT_ROOT / "pyproject.toml") -> list[str]:
    """Runtime and test dependencies, exactly as pinned in pyproject.toml."""
    project = tomllib.loads(pyproject.read_text())["project"]
    requirements = list(project["dependencies"])
    for extra in project.get("optional-dependencies", {}).values():
        requirements.extend(extra)
    return requirements


def _requirements_digest(requirements: list[str]) -> str:
    return hashlib.sha256("\n".join(sorted(requirements)).encode()).hexdigest()


def venv_python() -> Path:
    return VENV_DIR / "bin" / "python"


def _running_in_project_venv() -> bool:
    return Path(sys.prefix).resolve() == VENV_DIR.resolve()


# Run by a candidate interpreter: the facts choose_base_interpreter() needs.
_PROBE = """
import importlib.util, json, os, sys, sysconfig
libpython = os.path.join(sysconfig.get_config_var("LIBDIR") or "",
                         sysconfig.get_config_var("INSTSONAME") or "")
with open("/proc/self/maps") as maps:
    static = "libpython" not in maps.read()
print(json.dumps({"version": list(sys.version_info[:2]), "static": static,
                  "libpython": os.path.isfile(libpython),
                  "venv": importlib.util.find_spec("ensurepip") is not None}))
"""


def interpreter_facts(python: str) -> dict | None:
    """version, static (libpython linked into the executable), libpython (the shared library
    exists), venv (it can create a virtual environment with pip) of `python`; None if it does
    not run."""
    try:
        probe = subprocess.run([python, "-I", "-c", _PROBE], capture_output=True, text=True,
                               timeout=60, check=True)
        return json.loads(probe.stdout)
    except (OSError, subprocess.SubprocessError, ValueError):
        return None


def choose_base_interpreter(current: str, current_facts: dict | None,
                            candidates: dict[str, dict | None]) -> str:
    """The interpreter to build the environment on (module docstring): `current`, or the first
    of `candidates` (path -> interpreter_facts) of the same version that links libpython
    statically, has the shared library and can create a virtual environment."""
    if current_facts is None or current_facts["static"]:
        return current
    for path, facts in candidates.items():
        if facts and facts["version"] == current_facts["version"] and facts["static"] \
                and facts["libpython"] and facts["venv"]:
            return path
    return current


def _base_interpreter() -> str:
    chosen = os.environ.get("AUVMS_PYTHON")
    if chosen:
        if interpreter_facts(chosen) is None:
            sys.exit(f"error: AUVMS_PYTHON={chosen} does not run as a Python interpreter; set "
                     "it to a python3.X executable, or unset it")
        return chosen
    name = f"python{sys.version_info[0]}.{sys.version_info[1]}"
    paths = dict.fromkeys(str(Path(directory) / name)
                          for directory in os.environ.get("PATH", "").split(os.pathsep)
                          if directory and os.access(Path(directory) / name, os.X_OK))
    candidates = {path: interpreter_facts(path) for path in paths}
    base = choose_base_interpreter(sys.executable, interpreter_facts(sys.executable),
                                   candidates)
    if base != sys.executable:
        print(f"[setup] building {VENV_DIR} on {base}, which links libpython statically: it "
              f"runs the models about 15 % faster than {sys.executable} (a shared-libpython "
              "build); set AUVMS_PYTHON to choose the interpreter", file=sys.stderr, flush=True)
    return base


def _install(requirements: list[str]) -> None:
    if not venv_python().exists():
        base = _base_interpreter()
        print(f"[setup] creating {VENV_DIR} with {base}", file=sys.stderr, flush=True)
        subprocess.run([base, "-m", "venv", str(VENV_DIR)], check=True)
    print("[setup] installing pinned dependencies (once per change of pyproject.toml)",
          file=sys.stderr, flush=True)
    subprocess.run([str(venv_python()), "-m", "pip", "install", "--quiet",
                    "--disable-pip-version-check", *requirements], check=True)
    STAMP_FILE.write_text(_requirements_digest(requirements))


def ensure_environment() -> None:
    """Re-execute the running script inside the project's environment, creating it if needed."""
    if os.environ.get("AUVMS_USE_CURRENT_PYTHON") == "1":
        return
    requirements = pinned_requirements()
    up_to_date = STAMP_FILE.exists() and STAMP_FILE.read_text() == _requirements_digest(requirements)
    if not up_to_date:
        try:
            _install(requirements)
        except subprocess.CalledProcessError as error:
            sys.exit(f"error: setting up {VENV_DIR} failed ({error}); check the network to the "
                     "package index, or set AUVMS_USE_CURRENT_PYTHON=1 and install the "
                     "dependencies of pyproject.toml yourself")
    if not _running_in_project_venv():
        python = str(venv_python())
        os.execv(python, [python, *sys.argv])
