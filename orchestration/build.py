"""Build step: each FMU source becomes build/fmus/<ModelName>.fmu, rebuilt only when stale.

An FMU is stale when the digest of everything that goes into it (its adapter script, the
bundled packages auvmslib and auvmsfmi, the native shim's source, this file, the Python
runtime and pythonfmu's version) differs from the digest recorded beside it at its last
build. `python -m orchestration.build [--force]` builds by hand.

After pythonfmu has built an FMU, _install_shim makes it the project's:

- Its binary becomes binaries/linux64/<id>_pythonfmu.so and the shim
  fmus/common/native/auvms_fmi2_shim.c (compiled into build/native/ when its source
  changed; its header says what it is for) takes its place as binaries/linux64/<id>.so. The
  FMUs ship linux64 binaries only: the other platforms' pythonfmu binaries are dropped, since
  they would bypass the shim.
- Every module it bundles gets a name unique to the build: auvmslib_b<D>, auvmsfmi_b<D>,
  pythonfmu_b<D> and the adapter <Model>_b<D>, with D the first 12 hex digits of the digest
  of the bundle (the files in resources/, the shim, the Python runtime), imports rewritten
  and checked. The FMUs of one process share one module cache; so each build runs its own
  code. The modelName, modelIdentifier and class name stay; the GUID is derived from D and
  written into resources/guid.txt, which the shim compares with fmuGUID. Each module's
  bytecode ships beside it (_bytecode), so that no host compiles the bundle again.

The FMUs run on the Python that builds them: the shim records this interpreter and its
libpython (python_runtime()) for hosts that are not Python processes, and looks for another
Python of the same version when that one is missing; each FMU documents this in
documentation/python-runtime.txt.
"""
from __future__ import annotations

import argparse
import ast
import hashlib
import importlib.metadata
import importlib.util
import json
import marshal
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import uuid
import zipfile
from collections.abc import Callable
from pathlib import Path
from xml.etree import ElementTree

from auvmslib.interface import MODELS

from orchestration.native_build import build_native_fmus, fmi2_headers
from orchestration.paths import (FMU_DIR, LIBRARY_DIR, LIBRARY_PACKAGES, NATIVE_DIR,
                                 PROJECT_ROOT, fmu_path)
from orchestration.ssp import stepper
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
RESOURCES = "resources/"
MODULE_FILE = "resources/slavemodule.txt"  # pythonfmu's: the adapter's module name
GUID_FILE = "resources/guid.txt"  # the shim compares fmi2Instantiate's fmuGUID with it
DIGEST_LENGTH = 12  # hex digits of the bundle digest in the module names
# GUID = uuid5 of the model name and the bundle digest in this namespace.
GUID_NAMESPACE = uuid.UUID("5d0c3f9a-7f7e-4a44-9f0e-6a7f0b1e2c3d")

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
    """The Python the FMUs run on in hosts without Python: this interpreter, the libpython it
    runs on, its version X.Y (another interpreter must have it) and the platform's multiarch
    triplet (where a prefix keeps its libraries)."""
    library = Path(sysconfig.get_config_var("LIBDIR") or "") / (
        sysconfig.get_config_var("INSTSONAME") or f"libpython{sysconfig.get_python_version()}.so")
    return {"program": sys.executable, "libpython": str(library),
            "version": sysconfig.get_python_version(),
            "multiarch": sysconfig.get_config_var("MULTIARCH") or ""}


def pythonfmu_version() -> str:
    return importlib.metadata.version("pythonfmu")


def source_digest(script: Path) -> str:
    digest = hashlib.sha256(json.dumps({**python_runtime(), "pythonfmu": pythonfmu_version()},
                                       sort_keys=True).encode())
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


def _shim_command(output: Path, runtime: dict[str, str]) -> list[str]:
    # C string literals: JSON's escaping suits file paths.
    defines = [f"-DAUVMS_{name}={json.dumps(runtime[key])}" for name, key in (
        ("LIBPYTHON", "libpython"), ("PYTHON_PROGRAM", "program"),
        ("PYTHON_VERSION", "version"), ("MULTIARCH", "multiarch"))]
    return ["gcc", *SHIM_FLAGS, *defines, f"-I{fmi2_headers()}", "-o", str(output),
            str(SHIM_SOURCE), *SHIM_LIBRARIES]


def _runtime_note() -> str:
    runtime = python_runtime()
    version = runtime["version"]
    return (f"This FMU embeds Python through pythonfmu. In a Python host it runs on the host's "
            f"interpreter, which must be Python {version}. In other hosts its binary loads a "
            f"Python {version} itself, the first of:\n"
            f"  1. the Python that built it:  {runtime['program']}\n"
            f"     with its libpython:        {runtime['libpython']}\n"
            f"  2. the interpreter named by the environment variable AUVMS_FMU_PYTHON\n"
            f"  3. python{version} on PATH\n"
            f"(2 and 3 with the libpython{version} shared library of their installation, e.g. "
            f"Debian's libpython{version} package). The model code and pythonfmu are bundled "
            f"in resources/; nothing else is needed (no numpy). The host's environment needs "
            f"nothing else either: the binary names the interpreter itself.\n")


def compile_library(command: list[str], source: Path, output: Path) -> None:
    """Run `command` (a C compiler writing `output` from `source`); a missing compiler or a
    failed compile is a RuntimeError saying so, and leaves no `output`."""
    try:
        result = subprocess.run(command, capture_output=True, text=True)
    except FileNotFoundError:
        raise RuntimeError(f"compiling {source.name} needs {command[0]}, which is not on PATH: "
                           "install gcc (Debian: apt-get install gcc)") from None
    if result.returncode != 0:
        output.unlink(missing_ok=True)
        raise RuntimeError(f"compiling {source} failed:\n{result.stdout}{result.stderr}")


def build_library(binary: Path, command: Callable[[Path], list[str]], source: Path) -> Path:
    """Compile `source` into `binary` with command(output) unless the source and the command
    are those of its last build (a .sha256 stamp beside it); a concurrent run never sees half
    a library."""
    stamp = binary.with_name(binary.name + ".sha256")
    digest = hashlib.sha256(source.read_bytes() + " ".join(command(binary)).encode()).hexdigest()
    if binary.exists() and stamp.exists() and stamp.read_text() == digest:
        return binary
    binary.parent.mkdir(parents=True, exist_ok=True)
    partial = binary.with_name(f"{binary.name}.{os.getpid()}.partial")
    compile_library(command(partial), source, partial)
    os.replace(partial, binary)
    stamp.write_text(digest)
    return binary


def compile_shim(output: Path, runtime: dict[str, str]) -> None:
    """Compile the shim into `output` for the Python `runtime` (as python_runtime())."""
    compile_library(_shim_command(output, runtime), SHIM_SOURCE, output)


def build_shim() -> Path:
    """Compile the shim into build/native/ unless its source and command are unchanged."""
    return build_library(SHIM_BINARY, lambda output: _shim_command(output, python_runtime()),
                         SHIM_SOURCE)


def build_stepper() -> Path | None:
    """Compile the master's C loop (orchestration/ssp/stepper.py) into build/native/ unless it
    is current; None without a C compiler (the master then steps in Python)."""
    if shutil.which(stepper.COMPILER) is None:
        return None
    return build_library(stepper.LIBRARY, stepper.compile_command, stepper.SOURCE)


def _install_shim(fmu: Path, shim: Path) -> None:
    """Rewrite a pythonfmu-built FMU into the project's form (module docstring): the shim as
    <id>.so in front of pythonfmu's linux64 binary, every other platform's binary dropped,
    the bundled modules under build-unique names, the GUID derived from their digest."""
    partial = fmu.with_name(f"{fmu.name}.{os.getpid()}.partial")
    with zipfile.ZipFile(fmu) as source:
        text = source.read("modelDescription.xml").decode("utf-8")
        description = ElementTree.fromstring(text)
        identifier = description.find("CoSimulation").get("modelIdentifier")
        binary = f"{BINARY_DIR}{identifier}.so"
        if binary not in source.namelist():
            raise RuntimeError(f"{fmu} has no {binary}: pythonfmu's layout changed")
        entries = [e for e in source.infolist() if not e.filename.startswith("binaries/")
                   or e.filename.startswith(BINARY_DIR)]
        contents = {e.filename: source.read(e) for e in entries}
    digest = bundle_digest(contents, shim.read_bytes())
    names = build_unique_names(contents, digest)
    guid = fmu_guid(description.get("modelName"), digest)
    old_guid = description.get("guid")
    if text.count(f'guid="{old_guid}"') != 1:
        raise RuntimeError(f"{fmu}: cannot find the GUID {old_guid} in modelDescription.xml")
    contents["modelDescription.xml"] = text.replace(f'guid="{old_guid}"', f'guid="{guid}"',
                                                    1).encode("utf-8")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as target:
        for entry in entries:
            name, data = entry.filename, contents[entry.filename]
            if name == binary:
                name = f"{BINARY_DIR}{identifier}{BACKEND_SUFFIX}"
            elif name == MODULE_FILE:
                data = (names[data.decode().strip()] + "\n").encode()
            elif name.startswith(RESOURCES):
                name, data = _renamed_module(name, data, names)
                if name.endswith(".py"):
                    target.writestr(*_bytecode(name, data))
            target.writestr(_renamed(entry, name), data)
        target.write(shim, binary)
        target.writestr(GUID_FILE, guid + "\n")
        target.writestr(RUNTIME_NOTE, _runtime_note())
    os.replace(partial, fmu)


def bundle_digest(contents: dict[str, bytes], shim: bytes) -> str:
    """The first DIGEST_LENGTH hex digits of the digest of an FMU's bundle: its resources, the
    shim and the Python runtime (the same bundle gives the same names and GUID)."""
    digest = hashlib.sha256(json.dumps(python_runtime(), sort_keys=True).encode())
    for name in sorted(n for n in contents if n.startswith(RESOURCES)):
        digest.update(name.encode() + b"\0" + contents[name] + b"\0")
    digest.update(shim)
    return digest.hexdigest()[:DIGEST_LENGTH]


def fmu_guid(model_name: str, digest: str) -> str:
    """The GUID of a build: the same bundle, the same GUID."""
    return str(uuid.uuid5(GUID_NAMESPACE, f"{model_name}/{digest}"))


def build_unique_names(contents: dict[str, bytes], digest: str) -> dict[str, str]:
    """Each top-level module and package in resources/ -> its name in the FMU, <name>_b<D>."""
    tops = set()
    for name in contents:
        if name.startswith(RESOURCES) and name.endswith(".py"):
            top = name[len(RESOURCES):].split("/")[0]
            tops.add(top[:-3] if top.endswith(".py") else top)
    return {top: f"{top}_b{digest}" for top in sorted(tops)}


def _renamed_module(name: str, data: bytes, names: dict[str, str]) -> tuple[str, bytes]:
    """A resources/ entry under its module's build-unique name, its imports rewritten."""
    relative = name[len(RESOURCES):]
    top, slash, rest = relative.partition("/")
    stem = top[:-3] if not slash and top.endswith(".py") else top
    if stem not in names:
        return name, data
    renamed = RESOURCES + (names[stem] + ".py" if not slash else f"{names[stem]}/{rest}")
    if not name.endswith(".py"):
        return renamed, data
    return renamed, rewrite_imports(data.decode("utf-8"), names, name).encode("utf-8")


def rewrite_imports(source: str, names: dict[str, str], where: str = "<source>") -> str:
    """`source` with every absolute import of a module in `names` (old -> new) using the new
    name; RuntimeError if an import of an old name is left (e.g. `import a, b`)."""
    pattern = re.compile(r"^(\s*(?:from|import)\s+)(" + "|".join(map(re.escape, names))
                         + r")(?=[\s.])", re.MULTILINE)
    rewritten = pattern.sub(lambda m: m.group(1) + names[m.group(2)], source)
    for node in ast.walk(ast.parse(rewritten, where)):
        modules = ([alias.name for alias in node.names] if isinstance(node, ast.Import) else
                   [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0
                   else [])
        for module in modules:
            if module and module.split(".")[0] in names:
                raise RuntimeError(f"{where} line {node.lineno}: the import of {module} was not "
                                   "rewritten to the build-unique name: write it as one "
                                   "`import x` or `from x import ...` per line")
    return rewritten


def _bytecode(name: str, source: bytes) -> tuple[str, bytes]:
    """The compiled module of the FMU entry `name` (a .py file with `source`): a .pyc that
    Python validates by the source's hash (PEP 552), so that it holds wherever the FMU is
    unpacked (unpacking sets no reliable times), for this Python version (its cache tag).
    Without it every process would compile each FMU's bundle again (about 0.4 s)."""
    folder, _, file = name.rpartition("/")
    code = compile(source, name, "exec", dont_inherit=True)
    flags = 0b11  # hash-based, checked against the source
    header = importlib.util.MAGIC_NUMBER + flags.to_bytes(4, "little") + \
        importlib.util.source_hash(source)
    return (f"{folder}/__pycache__/{file[:-3]}.{sys.implementation.cache_tag}.pyc",
            header + marshal.dumps(code))


def _renamed(entry: zipfile.ZipInfo, name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, entry.date_time)
    info.compress_type, info.external_attr = entry.compress_type, entry.external_attr
    return info


def build_fmu_from(script: Path, packages, output_dir: Path) -> Path:
    """Build the FMU of the adapter `script` with the `packages` (folders) bundled into
    `output_dir` with pythonfmu in a separate process (keeps this process's module cache
    clean), and make it the project's (_install_shim)."""
    output_dir.mkdir(parents=True, exist_ok=True)
    target = output_dir / f"{script.stem}.fmu"
    target.unlink(missing_ok=True)
    packages = [Path(p) for p in packages]
    command = [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d",
               str(output_dir), *PYTHONFMU_OPTIONS, *map(str, packages)]
    search_path = os.pathsep.join(sorted({str(p.parent) for p in packages}))
    result = subprocess.run(command, capture_output=True, text=True,
                            env={"PYTHONPATH": search_path, "PATH": "/usr/bin:/bin"})
    if result.returncode != 0 or not target.exists():
        raise RuntimeError(f"building {script.stem} failed:\n{result.stdout}{result.stderr}")
    _install_shim(target, build_shim())
    return target


def build_fmu(model_name: str) -> Path:
    """Build one of the project's FMUs into build/fmus/ and record its source digest."""
    script = FMU_SOURCES[model_name]
    target = build_fmu_from(script, BUNDLED_PACKAGES, FMU_DIR)
    _digest_file(model_name).write_text(source_digest(script))
    return target


def build_all(force: bool = False, quiet: bool = False) -> list[Path]:
    """Build every stale FMU (all with force), the native FMUs (orchestration/native_build.py),
    the master's C loop (orchestration/ssp/stepper.py), then the SSP archives that contain them (build/ssp/, orchestration/ssp/builder.py);
    returns the paths of all pythonfmu FMUs."""
    for model_name in FMU_SOURCES:
        if force or is_stale(model_name):
            if not quiet:
                print(f"[build] {model_name}.fmu", file=sys.stderr, flush=True)
            build_fmu(model_name)
    build_native_fmus(force=force, quiet=quiet)
    build_stepper()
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
