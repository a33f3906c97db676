"""Make sure the project's pinned environment exists, then run inside it.

Standard library only: this runs before any dependency is installed. The project's two entry
points (`python orchestration/run.py` and `python tests/run.py`) call `ensure_environment()`
first; on a fresh machine it creates `.venv/` beside pyproject.toml, installs the pinned
dependencies listed there, and re-executes the same command with that interpreter. Set
AUVMS_USE_CURRENT_PYTHON=1 to skip all this and use the interpreter you started with.
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import tomllib
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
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


def _install(requirements: list[str]) -> None:
    if not venv_python().exists():
        print(f"[setup] creating {VENV_DIR}", file=sys.stderr, flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(VENV_DIR)], check=True)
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
