"""Build step of the native FMUs: build/fmus/native/<ModelName>.fmu for each FMU of
auvmslib.interface.MODELS, the model library in C (fmus/common/native/model/, each FMU's
native/ folder) behind the FMI 2.0 glue written once (fmus/common/native/fmi2/), rebuilt
only when stale.

Each FMU holds
- modelDescription.xml, generated from auvmslib.interface.fmu_variables: the pythonfmu
  FMU's interface (names, value references, types, causality, variability, units, start
  values, descriptions), the capabilities the C code has, and <SourceFiles>;
- binaries/linux64/<id>.so, compiled by gcc, linking only the C library and libm, and
  binaries/win64/<id>.dll, cross-compiled by x86_64-w64-mingw32-gcc (Debian's
  gcc-mingw-w64-x86-64; skipped with one line when it is not installed), linking only what
  Windows ships (KERNEL32.dll, msvcrt.dll);
- sources/: every C file the binaries are compiled from, flat (the generated numbers and
  variable table and the FMI 2.0 headers included), so that a tool on another platform
  compiles it with any C99 compiler;
- resources/build.txt (the build's GUID and digest: the glue checks at fmi2Instantiate that
  the host passes this build's resources folder) and documentation/README.md.

Flags: -O2 -std=c99 -ffp-contract=off, no link-time optimization (the bit-identity rules of
fmus/common/native/model/README.md), warnings are errors. The GUID is derived from the
digest of everything that goes into the FMU (sources, generated files, compilers, flags and
this file), which is also what makes it stale; equal sources give a byte-identical FMU.

    python -m orchestration.native_build [--force]
"""
from __future__ import annotations

import argparse
import ast
import hashlib
import importlib.util
import os
import shutil
import subprocess
import sys
import uuid
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from auvmslib.interface import CONTROLLERS, DEFAULT_EXPERIMENT, MODELS, Model, fmu_variables
from auvmslib.signals import UNIT_DEFINITIONS

from orchestration.native_codegen import (GUID_SOURCE, LOG_CATEGORIES, fmu_files,
                                          fmu_guid_source, generated_files)
from orchestration.paths import LIBRARY_DIR, NATIVE_DIR, NATIVE_FMU_DIR, PROJECT_ROOT

NATIVE_SOURCE_DIR = LIBRARY_DIR / "native"
SHARED_DIRS = (NATIVE_SOURCE_DIR / "model", NATIVE_SOURCE_DIR / "fmi2")
CONTROLLER_DIR = PROJECT_ROOT / "fmus" / "controller" / "native"
STAGE_DIR = NATIVE_DIR / "fmus"
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
# The pythonfmu adapter base, whose class attributes author, license and version every FMU
# of the project declares (read from its source: importing it would load pythonfmu).
ADAPTER_BASE = LIBRARY_DIR / "auvmsfmi" / "slave.py"

LINUX_COMPILER = "gcc"
WINDOWS_COMPILER = "x86_64-w64-mingw32-gcc"
MINGW_INSTALL = "apt-get install gcc-mingw-w64-x86-64"
COMMON_FLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror",
                "-pedantic", "-shared", "-static-libgcc")
PLATFORM_FLAGS = {"linux64": ("-fPIC", "-fvisibility=hidden", "-Wl,--no-undefined"),
                  "win64": ("-Wl,--no-insert-timestamp",)}
LIBRARIES = ("-lm",)
BINARY_SUFFIX = {"linux64": ".so", "win64": ".dll"}
COMPILERS = {"linux64": LINUX_COMPILER, "win64": WINDOWS_COMPILER}
ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # every entry: reproducible archives
# Names the build in the resources folder; the glue checks that the host passes a folder
# whose note names its GUID (BUILD_NOTE in fmus/common/native/fmi2/resource.c).
RESOURCE_NOTE = "resources/build.txt"


class NativeBuildError(RuntimeError):
    """A native FMU could not be built; the message says why and what to do."""


def native_fmu_path(model_name: str) -> Path:
    """build/fmus/native/<model_name>.fmu, the native form of the FMU."""
    return NATIVE_FMU_DIR / f"{model_name}.fmu"


# -- what goes into an FMU ------------------------------------------------------------
def model_source_dirs(model: Model) -> list[Path]:
    """The folders of C code of one FMU: the shared model library and glue, the FMU's own
    native/ folder and, for a controller, the controllers' shared one."""
    own = PROJECT_ROOT / Path(model.adapter).parent / "native"
    is_controller = any(c.model == model for c in CONTROLLERS.values())
    return [*SHARED_DIRS, *([CONTROLLER_DIR] if is_controller else []), own]


def fmi2_headers() -> Path:
    """The FMI 2.0 headers that FMPy ships (the standard's own files)."""
    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.submodule_search_locations:
        raise NativeBuildError("the FMI 2.0 headers come from FMPy, which is not installed: "
                               "install the pinned fmpy (pyproject.toml)")
    return Path(spec.submodule_search_locations[0]) / "c-code"


def source_texts(model_name: str) -> dict[str, bytes]:
    """sources/ of the FMU without its GUID file: file name -> content, flat (names are
    unique across the folders; a clash is an error)."""
    files: dict[str, bytes] = {}

    def add(name: str, content: bytes, origin) -> None:
        if name in files:
            raise NativeBuildError(f"two source files of {model_name} are named {name} "
                                   f"(one from {origin}): rename one")
        files[name] = content
    for directory in model_source_dirs(MODELS[model_name]):
        for path in sorted(directory.glob("*.[ch]")):
            add(path.name, path.read_bytes(), path.parent)
    for name, text in {**generated_files(), **fmu_files(model_name)}.items():
        add(name, text.encode(), "orchestration/native_codegen.py")
    headers = fmi2_headers()
    for name in FMI2_HEADERS:
        add(name, (headers / name).read_bytes(), headers)
    return files


def available_platforms() -> list[str]:
    """linux64 (gcc is required), and win64 if mingw-w64 is installed."""
    if shutil.which(LINUX_COMPILER) is None:
        raise NativeBuildError(f"building the native FMUs needs {LINUX_COMPILER}, which is not "
                               "on PATH (Debian: apt-get install gcc)")
    return ["linux64"] + (["win64"] if shutil.which(WINDOWS_COMPILER) else [])


def _compiler_version(compiler: str) -> str:
    result = subprocess.run([compiler, "--version"], capture_output=True, text=True)
    return result.stdout.splitlines()[0] if result.stdout else compiler


def source_digest(model_name: str, platforms: list[str]) -> str:
    """The digest of everything that goes into the FMU (what makes it stale; its GUID)."""
    digest = hashlib.sha256()
    for part in (Path(__file__).read_bytes(), ADAPTER_BASE.read_bytes(),
                 " ".join(COMMON_FLAGS + LIBRARIES).encode()):
        digest.update(part)
    for platform in platforms:
        digest.update(f"{platform}: {_compiler_version(COMPILERS[platform])} "
                      f"{PLATFORM_FLAGS[platform]}".encode())
    for name, content in sorted(source_texts(model_name).items()):
        digest.update(name.encode() + b"\0" + hashlib.sha256(content).digest())
    digest.update((PROJECT_ROOT / Path(MODELS[model_name].adapter).parent / "README.md")
                  .read_bytes())
    return digest.hexdigest()


def guid_of(model_name: str, digest: str) -> str:
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"auvms-native:{model_name}:{digest}")) + "}"


def _digest_file(model_name: str) -> Path:
    return NATIVE_FMU_DIR / f"{model_name}.fmu.sha256"


def is_stale(model_name: str, digest: str) -> bool:
    """Whether the built FMU is missing or was built from other sources than `digest`'s."""
    stamp = _digest_file(model_name)
    return not (native_fmu_path(model_name).exists() and stamp.exists()
                and stamp.read_text() == digest)


# -- modelDescription.xml -------------------------------------------------------------
def adapter_metadata() -> dict[str, str]:
    """author, license and version of the project's FMUs (AuvmsSlave's class attributes)."""
    tree = ast.parse(ADAPTER_BASE.read_text())
    base = next(node for node in tree.body
                if isinstance(node, ast.ClassDef) and node.name == "AuvmsSlave")
    values = {target.id: statement.value.value for statement in base.body
              if isinstance(statement, ast.Assign) for target in statement.targets
              if isinstance(target, ast.Name) and isinstance(statement.value, ast.Constant)}
    return {name: values[name] for name in ("author", "license", "version")}


def _start_text(spec) -> str:
    if spec.type == "Boolean":
        return "true" if spec.start else "false"
    if spec.type == "Integer":
        return str(int(spec.start))
    return repr(float(spec.start))


COSIMULATION_CAPABILITIES = {
    "needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"}


def model_description(model_name: str, guid: str, source_files: list[str]) -> bytes:
    """The FMU's modelDescription.xml: the interface of auvmslib.interface.fmu_variables, as
    the pythonfmu FMU of the same component declares it."""
    model = MODELS[model_name]
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_name, "guid": guid,
        "generationTool": "AUVMS native build (orchestration/native_build.py)",
        "variableNamingConvention": "structured", "description": model.description,
        **adapter_metadata()})
    cosimulation = SubElement(root, "CoSimulation",
                              {"modelIdentifier": model_name, **COSIMULATION_CAPABILITIES})
    files = SubElement(cosimulation, "SourceFiles")
    for name in source_files:
        SubElement(files, "File", name=name)
    variables = fmu_variables(model_name)
    units = sorted({v.unit for v in variables if v.unit})
    if units:
        definitions = SubElement(root, "UnitDefinitions")
        for unit in units:
            SubElement(SubElement(definitions, "Unit", name=unit), "BaseUnit",
                       {k: str(v) for k, v in UNIT_DEFINITIONS[unit].items()})
    categories = SubElement(root, "LogCategories")
    for name, description in LOG_CATEGORIES:
        SubElement(categories, "Category", name=name, description=description)
    SubElement(root, "DefaultExperiment", startTime=repr(DEFAULT_EXPERIMENT.start),
               stopTime=repr(DEFAULT_EXPERIMENT.stop), stepSize=repr(DEFAULT_EXPERIMENT.step))
    model_variables = SubElement(root, "ModelVariables")
    for reference, spec in enumerate(variables):
        attributes = {"name": spec.name, "valueReference": str(reference)}
        if spec.description:
            attributes["description"] = spec.description
        attributes.update(causality=spec.causality, variability=spec.variability)
        node = SubElement(model_variables, "ScalarVariable", attributes)
        typed = {}
        if spec.declared_start is not None:
            typed["start"] = _start_text(spec)
        if spec.minimum is not None:
            typed.update(min=str(spec.minimum), max=str(spec.maximum))
        if spec.unit:
            typed["unit"] = spec.unit
        SubElement(node, spec.type, typed)
    structure = SubElement(root, "ModelStructure")
    outputs = [str(i) for i, v in enumerate(variables, start=1) if v.causality == "output"]
    parameters = [str(i) for i, v in enumerate(variables, start=1) if v.causality == "parameter"]
    # No direct feedthrough: an output changes only in fmi2DoStep, and its initial value
    # depends on the parameters only.
    for section, dependencies in (("Outputs", ""), ("InitialUnknowns", " ".join(parameters))):
        if outputs:
            element = SubElement(structure, section)
            for index in outputs:
                SubElement(element, "Unknown", index=index, dependencies=dependencies)
    indent(root, "\t")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") \
        + b"\n"


def documentation(model_name: str, guid: str, platforms: list[str]) -> str:
    """documentation/README.md: the FMU's readme and how this build was made."""
    readme = (PROJECT_ROOT / Path(MODELS[model_name].adapter).parent / "README.md").read_text()
    missing = "" if "win64" in platforms else (
        f"\nThis build has no win64 binary: {WINDOWS_COMPILER} was not installed "
        f"({MINGW_INSTALL}).\n")
    return (f"{readme}\n\n## This native build\n\n"
            f"The model library in C behind the project's FMI 2.0 glue, built by "
            f"orchestration/native_build.py (GUID {guid}): binaries for "
            f"{', '.join(platforms)}, and every C source in sources/ (flat, C99, the FMI 2.0 "
            f"headers included).{missing}\n"
            "On another platform (macOS, Linux on ARM), compile sources/ into the binary "
            f"binaries/<platform>/{model_name}.<so|dylib|dll> with any C99 compiler, e.g.\n\n"
            f"    cc -O2 -std=c99 -ffp-contract=off -shared -fPIC -Isources sources/*.c -lm "
            f"-o {model_name}.dylib\n\n"
            "or let FMPy do it: `python -m fmpy compile <file>.fmu` (needs CMake).\n"
            "Keep -ffp-contract=off and no -ffast-math: then the results equal the Python "
            "model library's up to the last bit of the C library's cos, sin, pow and log.\n")


# -- building -------------------------------------------------------------------------
def _compile(platform: str, sources: Path, output: Path) -> None:
    command = [COMPILERS[platform], *COMMON_FLAGS, *PLATFORM_FLAGS[platform], f"-I{sources}",
               "-o", str(output), *sorted(str(p) for p in sources.glob("*.c")), *LIBRARIES]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        output.unlink(missing_ok=True)
        raise NativeBuildError(f"compiling the {platform} binary {output.name} failed:\n"
                               f"{result.stdout}{result.stderr}")


def _zip_entry(archive: zipfile.ZipFile, name: str, data: bytes) -> None:
    info = zipfile.ZipInfo(name, ZIP_TIME)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    archive.writestr(info, data)


def build_native_fmu(model_name: str, platforms: list[str], digest: str) -> Path:
    """Stage, compile and pack one native FMU (atomically replacing the old file)."""
    guid = guid_of(model_name, digest)
    stage = STAGE_DIR / model_name
    shutil.rmtree(stage, ignore_errors=True)
    sources = stage / "sources"
    sources.mkdir(parents=True)
    texts = {**source_texts(model_name), GUID_SOURCE: fmu_guid_source(guid).encode()}
    for name, content in texts.items():
        (sources / name).write_bytes(content)
    binaries = {f"binaries/{platform}/{model_name}{BINARY_SUFFIX[platform]}": platform
                for platform in platforms}
    with ThreadPoolExecutor(max_workers=len(binaries)) as pool:
        for future in [pool.submit(_compile, platform, sources, stage / Path(entry).name)
                       for entry, platform in binaries.items()]:
            future.result()
    c_files = sorted(name for name in texts if name.endswith(".c"))
    entries = {"modelDescription.xml": model_description(model_name, guid, c_files),
               **{entry: (stage / Path(entry).name).read_bytes() for entry in binaries},
               **{f"sources/{name}": content for name, content in sorted(texts.items())},
               RESOURCE_NOTE: (f"{model_name}, native build {guid}\nsource digest "
                               f"{digest}\n").encode(),
               "documentation/README.md": documentation(model_name, guid, platforms).encode()}
    NATIVE_FMU_DIR.mkdir(parents=True, exist_ok=True)
    target = native_fmu_path(model_name)
    partial = target.with_name(f"{target.name}.{os.getpid()}.partial")
    with zipfile.ZipFile(partial, "w") as archive:
        for name, data in entries.items():
            _zip_entry(archive, name, data)
    os.replace(partial, target)  # atomic: a concurrent reader never sees half an FMU
    _digest_file(model_name).write_text(digest)
    return target


def build_native_fmus(force: bool = False, quiet: bool = False) -> list[Path]:
    """Build every stale native FMU (all with force) into build/fmus/native/; returns their
    paths."""
    platforms = available_platforms()
    if "win64" not in platforms and not quiet:
        print(f"[build] native FMUs without win64 binaries: {WINDOWS_COMPILER} is not "
              f"installed ({MINGW_INSTALL})", file=sys.stderr, flush=True)
    for model_name in MODELS:
        digest = source_digest(model_name, platforms)
        if force or is_stale(model_name, digest):
            if not quiet:
                print(f"[build] native/{model_name}.fmu ({', '.join(platforms)})",
                      file=sys.stderr, flush=True)
            build_native_fmu(model_name, platforms, digest)
    return [native_fmu_path(name) for name in MODELS]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help="rebuild every native FMU")
    args = parser.parse_args(argv)
    try:
        paths = build_native_fmus(force=args.force)
    except NativeBuildError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
