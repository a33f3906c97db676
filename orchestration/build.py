"""Build step: each FMU source becomes build/fmus/<ModelName>.fmu, rebuilt only when stale.

An FMU is stale when the digest of everything that goes into it (its adapter script, the
bundled packages auvmslib and auvmsfmi, and this file) differs from the digest recorded
beside it at its last build. `python -m orchestration.build [--force]` builds by hand.
"""
from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
FMU_DIR = PROJECT_ROOT / "build" / "fmus"
# Bundled into every FMU, identical for all of them (one module cache per process).
BUNDLED_PACKAGES = (PROJECT_ROOT / "fmus" / "common" / "auvmslib",
                    PROJECT_ROOT / "fmus" / "common" / "auvmsfmi")

# Model name -> adapter script. The model name is the adapter's class name.
FMU_SOURCES: dict[str, Path] = {
    "AuvmsPlant": PROJECT_ROOT / "fmus" / "plant" / "AuvmsPlant.py",
}


def fmu_path(model_name: str) -> Path:
    return FMU_DIR / f"{model_name}.fmu"


def _source_files(script: Path) -> list[Path]:
    files = [script, Path(__file__).resolve()]
    for package in BUNDLED_PACKAGES:
        files.extend(sorted(p for p in package.rglob("*.py")))
    return files


def source_digest(script: Path) -> str:
    digest = hashlib.sha256()
    for path in _source_files(script):
        digest.update(path.relative_to(PROJECT_ROOT).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _digest_file(model_name: str) -> Path:
    return FMU_DIR / f"{model_name}.fmu.sha256"


def is_stale(model_name: str) -> bool:
    stamp = _digest_file(model_name)
    return not (fmu_path(model_name).exists() and stamp.exists()
                and stamp.read_text() == source_digest(FMU_SOURCES[model_name]))


def build_fmu(model_name: str) -> Path:
    """Build one FMU with pythonfmu in a separate process (keeps this process's module cache
    clean) and record its source digest."""
    script = FMU_SOURCES[model_name]
    FMU_DIR.mkdir(parents=True, exist_ok=True)
    target = fmu_path(model_name)
    target.unlink(missing_ok=True)
    command = [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(FMU_DIR),
               *[str(p) for p in BUNDLED_PACKAGES]]
    result = subprocess.run(command, capture_output=True, text=True,
                            env={"PYTHONPATH": str(PROJECT_ROOT / "fmus" / "common"),
                                 "PATH": "/usr/bin:/bin"})
    if result.returncode != 0 or not target.exists():
        raise RuntimeError(f"building {model_name} failed:\n{result.stdout}{result.stderr}")
    _digest_file(model_name).write_text(source_digest(script))
    return target


def build_all(force: bool = False, quiet: bool = False) -> list[Path]:
    """Build every stale FMU (all with force); returns the paths of all FMUs."""
    for model_name in FMU_SOURCES:
        if force or is_stale(model_name):
            if not quiet:
                print(f"[build] {model_name}.fmu", file=sys.stderr, flush=True)
            build_fmu(model_name)
    return [fmu_path(name) for name in FMU_SOURCES]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help="rebuild every FMU")
    args = parser.parse_args(argv)
    for path in build_all(force=args.force):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
