"""The native FMUs as artifacts (build/fmus/native/<Name>.fmu, orchestration/native_build.py):
fmpy validate finds no problem; the modelDescription declares the pythonfmu FMU's interface
variable by variable (only the documented differences); the linux64 binary links only libc
and libm and exports only the FMI functions; the win64 binary imports only what Windows
ships; sources/ is complete and self-contained, with no writable global data; the build is
stale-checked by a digest that is also the GUID."""
from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest
from fmpy.validation import validate_fmu

from auvmslib.interface import MODELS, fmu_variables
from orchestration import native_build
from orchestration.native_build import native_fmu_path
from orchestration.paths import fmu_path

MODEL_NAMES = sorted(MODELS)
MINGW = native_build.WINDOWS_COMPILER
# What the native modelDescription may declare otherwise than the pythonfmu one: the
# build's identity, and the capabilities of the C code (no execution tool; the defaults
# written out; the sources).
DIFFERENT_ATTRIBUTES = {"guid", "generationTool", "generationDateAndTime"}
NATIVE_CAPABILITIES = {"needsExecutionTool": "false", "maxOutputDerivativeOrder": "0",
                       "canRunAsynchronuously": "false",
                       "providesDirectionalDerivative": "false"}


def canonical(element: ElementTree.Element) -> tuple:
    """An element as (tag, attributes, children), whitespace aside."""
    return element.tag, dict(element.attrib), [canonical(child) for child in element]


def description(fmu: Path) -> ElementTree.Element:
    with zipfile.ZipFile(fmu) as archive:
        return ElementTree.fromstring(archive.read("modelDescription.xml"))


@pytest.fixture(scope="module")
def unpacked(tmp_path_factory) -> dict[str, Path]:
    folders = {}
    for model in MODEL_NAMES:
        folder = tmp_path_factory.mktemp(model)
        with zipfile.ZipFile(native_fmu_path(model)) as archive:
            archive.extractall(folder)
        folders[model] = folder
    return folders


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_fmpy_validate_finds_no_problem(model):
    assert validate_fmu(str(native_fmu_path(model))) == []


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_the_interface_is_the_pythonfmu_fmus(model):
    native, python = description(native_fmu_path(model)), description(fmu_path(model))
    for attribute in set(native.attrib) | set(python.attrib):
        if attribute not in DIFFERENT_ATTRIBUTES:
            assert native.get(attribute) == python.get(attribute), attribute
    native_cs, python_cs = native.find("CoSimulation"), python.find("CoSimulation")
    for attribute in set(native_cs.attrib) | set(python_cs.attrib):
        expected = NATIVE_CAPABILITIES.get(attribute, python_cs.get(attribute))
        assert native_cs.get(attribute) == expected, attribute
    for section in ("UnitDefinitions", "LogCategories", "ModelStructure"):
        assert canonical(native.find(section)) == canonical(python.find(section)), section
    assert native.find("DefaultExperiment").attrib == python.find("DefaultExperiment").attrib
    native_variables = list(native.find("ModelVariables"))
    python_variables = list(python.find("ModelVariables"))
    assert [v.get("name") for v in native_variables] == [v.get("name") for v in python_variables]
    for spec, ours, theirs in zip(fmu_variables(model), native_variables, python_variables):
        assert ours.attrib == theirs.attrib, spec.name
        (our_type,), (their_type,) = list(ours), list(theirs)
        assert our_type.tag == their_type.tag, spec.name
        mine = dict(our_type.attrib)
        if "min" not in their_type.attrib:  # declared ranges: the pythonfmu FMU may lack them
            assert (mine.pop("min", None), mine.pop("max", None)) == (
                (None, None) if spec.minimum is None else (str(spec.minimum), str(spec.maximum)))
        assert mine == their_type.attrib, spec.name


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_source_files_are_every_c_file_and_the_guid_is_the_digest(model, unpacked):
    folder = unpacked[model]
    root = ElementTree.parse(folder / "modelDescription.xml").getroot()
    listed = [f.get("name") for f in root.find("CoSimulation/SourceFiles")]
    assert listed == sorted(p.name for p in (folder / "sources").glob("*.c"))
    digest = (native_build.NATIVE_FMU_DIR / f"{model}.fmu.sha256").read_text()
    guid = root.get("guid")
    assert guid == native_build.guid_of(model, digest)
    assert f'"{guid}"' in (folder / "sources" / "fmu_guid.c").read_text()
    assert digest in (folder / "resources" / "build.txt").read_text()
    readme = (folder / "documentation" / "README.md").read_text()
    assert "## This native build" in readme and "-ffp-contract=off" in readme
    assert not native_build.is_stale(model, native_build.source_digest(
        model, native_build.available_platforms()))


def test_the_digest_follows_every_source_byte(tmp_path, monkeypatch):
    platforms = native_build.available_platforms()
    before = native_build.source_digest("AuvmsPlant", platforms)
    copy = tmp_path / "native"
    shutil.copytree(native_build.PROJECT_ROOT / "fmus" / "plant" / "native", copy)
    (copy / "plant.c").write_bytes((copy / "plant.c").read_bytes() + b"\n")
    monkeypatch.setattr(native_build, "model_source_dirs",
                        lambda model: [*native_build.SHARED_DIRS, copy])
    after = native_build.source_digest("AuvmsPlant", platforms)
    assert after != before
    assert native_build.guid_of("AuvmsPlant", after) != native_build.guid_of("AuvmsPlant",
                                                                              before)


def _tool_lines(command: list[str]) -> list[str]:
    return subprocess.run(command, capture_output=True, text=True, check=True).stdout.splitlines()


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_the_linux_binary_links_only_libc_and_libm(model, unpacked):
    binary = unpacked[model] / "binaries" / "linux64" / f"{model}.so"
    needed = [line.split("[")[1].rstrip("]") for line in _tool_lines(["readelf", "-d", str(binary)])
              if "(NEEDED)" in line]
    assert sorted(needed) == ["libc.so.6", "libm.so.6"]
    libraries = {line.split()[0] for line in _tool_lines(["ldd", str(binary)])}
    assert {name for name in libraries if not name.startswith(("linux-vdso", "/lib64/ld-linux"))} \
        == {"libc.so.6", "libm.so.6"}
    exported = {line.split()[-1] for line in _tool_lines(["nm", "-D", "--defined-only",
                                                          str(binary)])}
    assert exported and all(name.startswith("fmi2") for name in exported), exported


@pytest.mark.skipif(shutil.which(f"{MINGW.rsplit('-', 1)[0]}-objdump") is None,
                    reason=f"needs mingw-w64: {native_build.MINGW_INSTALL}")
@pytest.mark.parametrize("model", MODEL_NAMES)
def test_the_windows_binary_imports_only_what_windows_ships(model, unpacked):
    binary = unpacked[model] / "binaries" / "win64" / f"{model}.dll"
    assert binary.exists(), "the build had mingw-w64 but made no win64 binary"
    lines = _tool_lines([f"{MINGW.rsplit('-', 1)[0]}-objdump", "-p", str(binary)])
    imported = {line.split(":")[1].strip() for line in lines if "DLL Name:" in line}
    assert imported == {"KERNEL32.dll", "msvcrt.dll"}


def test_sources_compile_alone_without_writable_global_data(unpacked, tmp_path):
    """sources/ of each FMU compiles by itself (only -Isources, C99, warnings as errors), and
    no object file has a .data or .bss section with anything in it: every value the FMUs
    change lives in an instance."""
    compiled = set()
    for model in MODEL_NAMES:
        sources = unpacked[model] / "sources"
        for source in sorted(sources.glob("*.c")):
            content = hashlib.sha256(b"".join(p.read_bytes()
                                              for p in sorted(sources.iterdir()))).hexdigest() \
                if source.name in ("model.c", "controller_model.c") else source.read_bytes()
            if (source.name, content) in compiled:
                continue  # the same file with the same headers: compiled for another FMU
            compiled.add((source.name, content))
            target = tmp_path / f"{model}-{source.stem}.o"
            subprocess.run(["gcc", "-c", "-O2", "-std=c99", "-ffp-contract=off", "-Wall",
                            "-Wextra", "-Werror", "-pedantic", f"-I{sources}", "-o", str(target),
                            str(source)], check=True, capture_output=True)
            sections = _tool_lines(["readelf", "-S", "-W", str(target)])
            writable = [line for line in sections
                        if re.search(r"\] \.(data|bss)(\.\S*)?\s", line)
                        and not re.search(r"\.data\.rel\.ro", line)
                        and int(line.split("]")[1].split()[4], 16) > 0]
            assert not writable, (model, source.name, writable)
