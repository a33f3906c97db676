"""Build step: each FMU source becomes build/fmus/<ModelName>.fmu, rebuilt only when stale.

An FMU is stale when the digest of everything that goes into it (its adapter script, the
bundled packages auvmslib and auvmsfmi, the native shim's source, and this file) differs from
the digest recorded beside it at its last build. `python -m orchestration.build [--force]`
builds by hand.

After pythonfmu has built an FMU, its binary becomes binaries/linux64/<id>_pythonfmu.so and
the shim fmus/common/native/auvms_fmi2_shim.c (compiled into build/native/ when its source
changed; its header says what it is for) takes its place as binaries/linux64/<id>.so. The FMUs ship linux64 binaries only: the
other platforms' pythonfmu binaries are dropped, since they would bypass the shim.

The FMUs run on the Python that builds them: the shim records this interpreter and its
libpython (python_runtime()), loads them in hosts that are not Python processes, and each FMU
documents them in documentation/python-runtime.txt.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from auvmslib.interface import MODELS

from orchestration.native_build import build_native_fmus
from orchestration.paths import (FMU_DIR, LIBRARY_DIR, LIBRARY_PACKAGES, NATIVE_DIR,
                                 PROJECT_ROOT, fmu_path)
from orchestration.ssp.builder import build_ssps

# Bundled into every FMU, identical for all of them (one module cache per process).
BUNDLED_PACKAGES = tuple(LIBRARY_DIR / package for package in LIBRARY_PACKAGES)
SHIM_SOURCE = LIBRARY_DIR / "native" / "auvms_fmi2_shim.c"
SHIM_BINARY = NATIVE_DIR / "auvms_fmi2_shim.so"
SHIM_FLAGS = ("-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-std=gnu11", "-Wall",
              "-Wextra", "-Werror")
SHIM_LIBRARIES = ("-ldl", "-lpthread")
BINARY_DIR = "binaries/linux64/"
# The shim opens <id> + BACKEND_SUFFIX beside itself (BACKEND_SUFFIX in the shim's source).
BACKEND_SUFFIX = "_pythonfmu.so"
RUNTIME_NOTE = "documentation/python-runtime.txt"
# pythonfmu options: every FMU saves, restores and serializes its complete state
# (AuvmsSlave._get_fmu_state and the serialization hooks in auvmsfmi/slave.py).
PYTHONFMU_OPTIONS = ("--handle-state", "--serialize-state")

# Model name -> adapter script (auvmslib.interface.MODELS; the model name is the adapter's
# class name).
FMU_SOURCES: dict[str, Path] = {name: PROJECT_ROOT / model.adapter
                                for name, model in MODELS.items()}


def _source_files(script: Path) -> list[Path]:
    files = [script, Path(__file__).resolve(), SHIM_SOURCE]
    for package in BUNDLED_PACKAGES:
        files.extend(sorted(p for p in package.rglob("*.py")))
    return files


def python_runtime() -> dict[str, str]:
    """The Python the FMUs need: this interpreter (its site-packages hold numpy etc.) and the
    libpython it runs on."""
    library = Path(sysconfig.get_config_var("LIBDIR") or "") / (
        sysconfig.get_config_var("INSTSONAME") or f"libpython{sysconfig.get_python_version()}.so")
    return {"program": sys.executable, "libpython": str(library)}


def source_digest(script: Path) -> str:
    digest = hashlib.sha256(json.dumps(python_runtime(), sort_keys=True).encode())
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


def _fmi2_headers() -> Path:
    """The FMI 2.0 headers that FMPy ships (fmi2Functions.h and the two it includes)."""
    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("the FMI 2.0 headers come from FMPy, which is not installed: "
                           "install the pinned fmpy (pyproject.toml)")
    return Path(spec.submodule_search_locations[0]) / "c-code"


def _shim_command(output: Path, runtime: dict[str, str]) -> list[str]:
    # C string literals: JSON's escaping suits file paths.
    defines = [f"-DAUVMS_LIBPYTHON={json.dumps(runtime['libpython'])}",
               f"-DAUVMS_PYTHON_PROGRAM={json.dumps(runtime['program'])}"]
    return ["gcc", *SHIM_FLAGS, *defines, f"-I{_fmi2_headers()}", "-o", str(output),
            str(SHIM_SOURCE), *SHIM_LIBRARIES]


def _runtime_note() -> str:
    runtime = python_runtime()
    return (f"This FMU embeds Python through pythonfmu and runs on the Python that built it:\n"
            f"  interpreter (program name): {runtime['program']}\n"
            f"  libpython:                  {runtime['libpython']}\n"
            f"That interpreter must have numpy installed (the version pyproject.toml pins; "
            f"pythonfmu and the model code are bundled in resources/). In a Python host the "
            f"host's own interpreter is used instead and must have numpy. Other hosts need "
            f"nothing in their environment: the FMU's binary loads libpython and names the "
            f"interpreter itself.\n")


def compile_shim(output: Path, runtime: dict[str, str]) -> None:
    """Compile the shim into `output` for the Python `runtime` (as python_runtime())."""
    try:
        result = subprocess.run(_shim_command(output, runtime), capture_output=True, text=True)
    except FileNotFoundError:
        raise RuntimeError("compiling the FMI shim needs gcc, which is not on PATH: install "
                           "gcc (Debian: apt-get install gcc)") from None
    if result.returncode != 0:
        output.unlink(missing_ok=True)
        raise RuntimeError(f"compiling {SHIM_SOURCE} failed:\n{result.stdout}{result.stderr}")


def build_shim() -> Path:
    """Compile the shim into build/native/ unless its source and command are unchanged."""
    stamp = SHIM_BINARY.with_name(SHIM_BINARY.name + ".sha256")
    command = _shim_command(SHIM_BINARY, python_runtime())
    digest = hashlib.sha256(SHIM_SOURCE.read_bytes() + " ".join(command).encode()).hexdigest()
    if SHIM_BINARY.exists() and stamp.exists() and stamp.read_text() == digest:
        return SHIM_BINARY
    NATIVE_DIR.mkdir(parents=True, exist_ok=True)
    partial = SHIM_BINARY.with_name(f"{SHIM_BINARY.name}.{os.getpid()}.partial")
    compile_shim(partial, python_runtime())
    os.replace(partial, SHIM_BINARY)  # atomic: concurrent builds never see half a library
    stamp.write_text(digest)
    return SHIM_BINARY


def _install_shim(fmu: Path, shim: Path) -> None:
    """Rewrite the FMU: pythonfmu's linux64 binary renamed to <id>_pythonfmu.so, the shim as
    <id>.so, every other platform's binary dropped."""
    partial = fmu.with_name(f"{fmu.name}.{os.getpid()}.partial")
    with zipfile.ZipFile(fmu) as source:
        description = ElementTree.fromstring(source.read("modelDescription.xml"))
        identifier = description.find("CoSimulation").get("modelIdentifier")
        binary = f"{BINARY_DIR}{identifier}.so"
        if binary not in source.namelist():
            raise RuntimeError(f"{fmu} has no {binary}: pythonfmu's layout changed")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as target:
            for entry in source.infolist():
                if entry.filename.startswith("binaries/") and \
                        not entry.filename.startswith(BINARY_DIR):
                    continue
                name = entry.filename
                if name == binary:
                    name = f"{BINARY_DIR}{identifier}{BACKEND_SUFFIX}"
                target.writestr(_renamed(entry, name), source.read(entry))
            target.write(shim, binary)
            target.writestr(RUNTIME_NOTE, _runtime_note())
    os.replace(partial, fmu)


def _renamed(entry: zipfile.ZipInfo, name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, entry.date_time)
    info.compress_type, info.external_attr = entry.compress_type, entry.external_attr
    return info


def build_fmu(model_name: str) -> Path:
    """Build one FMU with pythonfmu in a separate process (keeps this process's module cache
    clean) and record its source digest."""
    script = FMU_SOURCES[model_name]
    FMU_DIR.mkdir(parents=True, exist_ok=True)
    target = fmu_path(model_name)
    target.unlink(missing_ok=True)
    command = [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(FMU_DIR),
               *PYTHONFMU_OPTIONS, *[str(p) for p in BUNDLED_PACKAGES]]
    result = subprocess.run(command, capture_output=True, text=True,
                            env={"PYTHONPATH": str(LIBRARY_DIR),
                                 "PATH": "/usr/bin:/bin"})
    if result.returncode != 0 or not target.exists():
        raise RuntimeError(f"building {model_name} failed:\n{result.stdout}{result.stderr}")
    _install_shim(target, build_shim())
    _digest_file(model_name).write_text(source_digest(script))
    return target


def build_all(force: bool = False, quiet: bool = False) -> list[Path]:
    """Build every stale FMU (all with force), the native FMUs (orchestration/native_build.py),
    then the SSP archives that contain them (build/ssp/, orchestration/ssp/builder.py);
    returns the paths of all pythonfmu FMUs."""
    for model_name in FMU_SOURCES:
        if force or is_stale(model_name):
            if not quiet:
                print(f"[build] {model_name}.fmu", file=sys.stderr, flush=True)
            build_fmu(model_name)
    build_native_fmus(force=force, quiet=quiet)
    build_ssps(force=force, quiet=quiet)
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
