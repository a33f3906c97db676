"""C source of the model library's numbers: the one source of both model codes.

The native model code (fmus/common/native/model/ and the native/ folder of each FMU) takes
every number the Python model library defines from the two files written here, never from a
retyped copy: auvms_generated.h (the settings structs with their members' units, the
constants, declarations) and auvms_generated.c (the defaults, the field tables, the SIFLC
table and the loop's segments). Doubles are written as hexadecimal literals (float.hex),
which a C99 compiler reads back as exactly the same double, so both model codes compute
with identical numbers.

For each native FMU, fmu_files() writes its variable table (fmu_variables.h, .c: the
FMU_DESCRIPTION of fmus/common/native/fmi2/fmu_model.h) from auvmslib.interface.
fmu_variables, the one definition of an FMU's variables, and the settings structs its
parameters are members of (PARAMETER_GROUPS).

    python -m orchestration.native_codegen [DIRECTORY]    (default build/native/generated)

Imports only the standard library and the model library auvmslib.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import sys
from dataclasses import MISSING, fields
from pathlib import Path

from auvmslib import control, controllers, dynamics, fuzzy, interface, noise, parameters, \
    plant, trajectory

from orchestration.paths import NATIVE_DIR, PROJECT_ROOT

GENERATED_DIR = NATIVE_DIR / "generated"
HEADER = "auvms_generated.h"
SOURCE = "auvms_generated.c"

# The dataclasses whose fields become C structs (same names as in Python), with their
# defaults and field tables.
SETTINGS_CLASSES = (parameters.PlantParameters, plant.PlantSettings,
                    trajectory.TrajectorySettings, control.TaskControlSettings,
                    controllers.RsiflcSettings, controllers.CflcSettings,
                    controllers.SmcSettings, controllers.PidSettings)
# Python field types -> (C type, array length or None, field kind of native/model/fields.h).
FIELD_TYPES = {"float": ("double", None, "AUVMS_REAL"), "int": ("int", None, "AUVMS_INTEGER"),
               "bool": ("int", None, "AUVMS_BOOLEAN"),
               "tuple[float, float]": ("double", 2, None)}
REQUIREMENTS = {parameters.FINITE: "AUVMS_FINITE", parameters.NONNEGATIVE: "AUVMS_NONNEGATIVE",
                parameters.POSITIVE: "AUVMS_POSITIVE"}


def c_double(value: float) -> str:
    """The exact C99 literal of a finite double, e.g. 0x1.004p+10 for 1025.0."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"no C literal for the non-finite number {value!r}")
    return value.hex()


def c_value(value, c_type: str) -> str:
    if c_type == "double":
        return c_double(value)
    return str(int(value))


def upper_snake(name: str) -> str:
    """The C prefix of a struct's defaults and field table: PlantParameters ->
    PLANT_PARAMETERS."""
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name).upper()


def _comment(text: str) -> str:
    return "/* " + text.replace("*/", "* /") + " */"


def _field_type(cls, f) -> tuple[str, int | None, str | None]:
    try:
        return FIELD_TYPES[f.type if isinstance(f.type, str) else f.type.__name__]
    except KeyError:
        raise TypeError(f"{cls.__name__}.{f.name}: no C type for {f.type!r}") from None


def struct_definition(cls) -> list[str]:
    """typedef struct of a dataclass: one member per field, its unit and meaning."""
    lines = [_comment(f"{cls.__module__}.{cls.__qualname__}"), f"typedef struct {cls.__name__} {{"]
    for f in fields(cls):
        c_type, length, _ = _field_type(cls, f)
        member = f"{f.name}[{length}]" if length else f.name
        meta = f.metadata
        unit = f"[{meta['unit']}] " if meta.get("unit") else ""
        note = " " + _comment(f"{unit}{meta['description']}") if meta else ""
        lines.append(f"    {c_type} {member};{note}")
    lines.append(f"}} {cls.__name__};")
    return lines


def struct_initializer(instance, one_per_line: bool = False) -> str:
    """A designated initializer {.name = value, ...} of a dataclass instance; one member per
    line with its decimal value in a comment if one_per_line."""
    items = []
    for f in fields(instance):
        c_type, length, _ = _field_type(type(instance), f)
        value = getattr(instance, f.name)
        if length:
            items.append(f".{f.name} = {{{', '.join(c_value(v, c_type) for v in value)}}}")
        else:
            items.append(f".{f.name} = {c_value(value, c_type)}")
        if one_per_line and c_type == "double" and not length:
            items[-1] += f", {_comment(repr(float(value)))}"
        elif one_per_line:
            items[-1] += ","
    if one_per_line:
        return "{\n" + "".join(f"    {item}\n" for item in items) + "}"
    return "{" + ", ".join(items) + "}"


def _defaults(cls):
    """An instance of cls with every field at its default."""
    missing = [f.name for f in fields(cls) if f.default is MISSING]
    if missing:
        raise TypeError(f"{cls.__name__}: fields without a default: {missing}")
    return cls()


def _constant(name: str, value, source: str) -> str:
    if isinstance(value, float):
        literal = c_double(value)
        return f"#define {name} {literal} {_comment(f'{source} = {value!r}')}"
    return f"#define {name} {int(value)} {_comment(source)}"


def _string(name: str, text: str, source: str) -> str:
    if not text.isascii() or '"' in text or "\\" in text:
        raise ValueError(f"{source}: only plain ASCII text becomes a C string here: {text!r}")
    return f'#define {name} "{text}" {_comment(source)}'


def _uint64(name: str, value: int, source: str) -> str:
    return f"#define {name} UINT64_C({value:#018x}) {_comment(source)}"


def header_text() -> str:
    lines = ["/* Generated by orchestration/native_codegen.py from the model library",
             "   fmus/common/auvmslib (the one source of these numbers): do not edit. */",
             "#ifndef AUVMS_GENERATED_H", "#define AUVMS_GENERATED_H", "",
             "#include <stdint.h>", "", '#include "fields.h"', ""]
    lines += ["/* Python's math module */",
              _constant("PY_PI", math.pi, "math.pi"),
              _constant("PY_TAU", math.tau, "math.tau"),
              _constant("PY_DEG_TO_RAD", math.radians(1.0), "math.radians(1.0), CPython's pi / 180"),
              ""]
    for cls in SETTINGS_CLASSES:
        upper = upper_snake(cls.__name__)
        lines += struct_definition(cls)
        lines += [f"#define {upper}_FIELD_COUNT {len(fields(cls))}",
                  f"extern const {cls.__name__} {upper}_DEFAULTS;",
                  f"extern const AuvmsField {upper}_FIELDS[{upper}_FIELD_COUNT];", ""]
    lines += ["/* auvmslib.parameters: the words of a refusal */"]
    lines += [_string(f"REQUIREMENT_TEXT_{requirement.upper()}", text,
                      f"parameters.REQUIREMENT_TEXT[{requirement.upper()}]")
              for requirement, text in parameters.REQUIREMENT_TEXT.items()]
    lines += [_string("PASSIVE_SIGNS", parameters.PASSIVE_SIGNS, "parameters.PASSIVE_SIGNS"),
              _string("NO_YAW_LEVER", parameters.NO_YAW_LEVER, "parameters.NO_YAW_LEVER"), ""]
    lines += ["/* auvmslib.dynamics */",
              _constant("N_DOF", dynamics.N_DOF, "dynamics.N_DOF"),
              _constant("N_THRUSTERS", dynamics.N_THRUSTERS, "dynamics.N_THRUSTERS"),
              _constant("GAUSS2", dynamics._GAUSS2,
                        "dynamics._GAUSS2, the two-point Gauss-Legendre node 1 / sqrt(3)"), "",
              "/* auvmslib.plant: sizes and the layout of the integrated state */",
              _constant("N_JOINTS", plant.N_JOINTS, "plant.N_JOINTS"),
              _constant("N_MEASURED", plant.N_MEASURED, "plant.N_MEASURED"),
              _constant("STATE_SIZE", plant.STATE_SIZE, "plant.STATE_SIZE")]
    for name in ("Q", "QD", "THRUST", "TORQUE", "SENSOR"):
        lines.append(_constant(f"STATE_{name}", getattr(plant, name).start,
                               f"plant.{name}.start"))
    lines.append("extern const char *const STATE_NAMES[STATE_SIZE]; /* plant.STATE_NAMES */")
    lines += ["", "/* auvmslib.fuzzy */",
              _constant("SIFLC_TABLE_SIZE", len(fuzzy.SIFLC_TABLE_DS), "len(SIFLC_TABLE_DS)"),
              "extern const double SIFLC_TABLE_DS[SIFLC_TABLE_SIZE];",
              "extern const double SIFLC_TABLE_MINUS_U[SIFLC_TABLE_SIZE];",
              _constant("CFLC_LEVELS", fuzzy.CFLC_LEVELS, "fuzzy.CFLC_LEVELS"), "",
              "/* auvmslib.trajectory */",
              _constant("SEGMENT_DURATION", trajectory.SEGMENT_DURATION, "trajectory.SEGMENT_DURATION"),
              _constant("ARC_RATE_DEG", trajectory.ARC_RATE_DEG, "trajectory.ARC_RATE_DEG"),
              _constant("LOOP_END_TIME", trajectory.LOOP_END_TIME, "trajectory.LOOP_END_TIME"),
              _constant("JOINT_TOLERANCE", trajectory.JOINT_TOLERANCE, "trajectory.JOINT_TOLERANCE"),
              "typedef enum Profile {"
              + ", ".join(f"PROFILE_{p.name} = {p.value}" for p in trajectory.Profile)
              + "} Profile;", ""]
    lines += struct_definition(trajectory.Blend) + [""] + struct_definition(trajectory.Arc)
    lines += ["", "/* One entry of trajectory.LOOP_SEGMENTS: (start time, Blend or Arc). */",
              "typedef enum LoopSegmentKind { LOOP_BLEND, LOOP_ARC } LoopSegmentKind;",
              "typedef struct LoopSegment {", "    double start_time;", "    LoopSegmentKind kind;",
              "    Blend blend; /* kind LOOP_BLEND */", "    Arc arc; /* kind LOOP_ARC */",
              "} LoopSegment;",
              _constant("LOOP_SEGMENT_COUNT", len(trajectory.LOOP_SEGMENTS), "len(LOOP_SEGMENTS)"),
              "extern const LoopSegment LOOP_SEGMENTS[LOOP_SEGMENT_COUNT];", "",
              "/* auvmslib.noise */",
              _uint64("NOISE_GAMMA", noise.GAMMA, "noise.GAMMA"),
              _uint64("NOISE_MIX_MULTIPLIER_1", noise.MIX_MULTIPLIER_1, "noise.MIX_MULTIPLIER_1"),
              _uint64("NOISE_MIX_MULTIPLIER_2", noise.MIX_MULTIPLIER_2, "noise.MIX_MULTIPLIER_2"),
              _constant("NOISE_CHANNEL_STRIDE", noise.CHANNEL_STRIDE, "noise.CHANNEL_STRIDE"),
              _constant("NOISE_UNIT", noise.UNIT, "noise.UNIT"), "",
              "#endif /* AUVMS_GENERATED_H */", ""]
    return "\n".join(lines)


def _segment_initializer(start_time: float, segment) -> str:
    if isinstance(segment, trajectory.Blend):
        return (f"{{{c_double(start_time)}, LOOP_BLEND, .blend = "
                f"{struct_initializer(segment)}}}")
    if isinstance(segment, trajectory.Arc):
        return f"{{{c_double(start_time)}, LOOP_ARC, .arc = {struct_initializer(segment)}}}"
    raise TypeError(f"no C form of the loop segment {segment!r}")


def source_text() -> str:
    lines = ["/* Generated by orchestration/native_codegen.py from the model library",
             "   fmus/common/auvmslib (the one source of these numbers): do not edit. */",
             "#include <stddef.h>", "", f'#include "{HEADER}"', ""]
    for cls in SETTINGS_CLASSES:
        upper = upper_snake(cls.__name__)
        lines.append(f"const {cls.__name__} {upper}_DEFAULTS = "
                     f"{struct_initializer(_defaults(cls), one_per_line=True)};")
        lines.append(f"const AuvmsField {upper}_FIELDS[{upper}_FIELD_COUNT] = {{")
        for f in fields(cls):
            _, _, kind = _field_type(cls, f)
            requirement = REQUIREMENTS[f.metadata["requirement"]]
            lines.append(f'    {{"{f.name}", {kind}, offsetof({cls.__name__}, {f.name}), '
                         f"{requirement}}},")
        lines += ["};", ""]
    lines.append("const char *const STATE_NAMES[STATE_SIZE] = {"
                 + ", ".join(f'"{name}"' for name in plant.STATE_NAMES) + "};")
    for name in ("SIFLC_TABLE_DS", "SIFLC_TABLE_MINUS_U"):
        values = ", ".join(c_double(v) for v in getattr(fuzzy, name))
        lines.append(f"const double {name}[SIFLC_TABLE_SIZE] = {{{values}}};")
    lines += ["", "const LoopSegment LOOP_SEGMENTS[LOOP_SEGMENT_COUNT] = {"]
    lines += [f"    {_segment_initializer(t, s)}," for t, s in trajectory.LOOP_SEGMENTS]
    lines += ["};", ""]
    return "\n".join(lines)


# -- the variable table of each native FMU ---------------------------------------------------
VARIABLES_HEADER = "fmu_variables.h"
VARIABLES_SOURCE = "fmu_variables.c"
GUID_SOURCE = "fmu_guid.c"
C_TYPES = {"Real": "AUVMS_REAL", "Integer": "AUVMS_INTEGER", "Boolean": "AUVMS_BOOLEAN"}
C_CAUSALITIES = {"input": "FMU_INPUT", "output": "FMU_OUTPUT", "parameter": "FMU_PARAMETER"}
# The modelDescription's LogCategories (name, description), the pythonfmu FMUs' own: the host
# may enable them by fmi2SetDebugLogging (messages of status fmi2Discard, fmi2Error and
# fmi2Fatal reach the host whatever it enables).
LOG_CATEGORIES = (("logStatusWarning", "Log messages with fmi2Warning status."),
                  ("logStatusDiscard", "Log messages with fmi2Discard status."),
                  ("logStatusError", "Log messages with fmi2Error status."),
                  ("logStatusFatal", "Log messages with fmi2Fatal status."),
                  ("logAll", "Log all messages."))


def parameter_groups(model_name: str) -> tuple[type, ...]:
    """The settings dataclasses whose fields are the FMU's parameters, in the order the
    model's create() receives them (auvmslib.factories builds the same objects): the plant's
    PlantSettings and PlantParameters, the trajectory's TrajectorySettings, a controller's
    law Settings, TaskControlSettings and its nominal model's PlantParameters."""
    if model_name == interface.PLANT.name:
        return plant.PlantSettings, parameters.PlantParameters
    if model_name == interface.TRAJECTORY.name:
        return (trajectory.TrajectorySettings,)
    law = interface.controller_of_model(model_name).law
    return law.Settings, control.TaskControlSettings, parameters.PlantParameters


def _group_members(model_name: str) -> dict[str, tuple[int, type]]:
    """Parameter name -> (group index, its dataclass); every parameter in exactly one group,
    of the same type."""
    groups = parameter_groups(model_name)
    members: dict[str, tuple[int, type]] = {}
    for spec in interface.fmu_variables(model_name):
        if spec.causality != "parameter":
            continue
        found = [(index, cls) for index, cls in enumerate(groups)
                 if spec.name in {f.name for f in fields(cls)}]
        if len(found) != 1:
            raise TypeError(f"{model_name}.{spec.name} is a member of {len(found)} of the "
                            f"settings structs {[c.__name__ for c in groups]}, not of one")
        index, cls = found[0]
        member = next(f for f in fields(cls) if f.name == spec.name)
        if _field_type(cls, member)[2] != C_TYPES[spec.type]:
            raise TypeError(f"{model_name}.{spec.name} is a {spec.type}, "
                            f"{cls.__name__}.{spec.name} is not")
        members[spec.name] = found[0]
    return members


def _variable_initializer(spec, members: dict) -> str:
    start = spec.start
    start_literal = c_double(float(start))
    has_range = spec.minimum is not None
    bounds = f"1, {int(spec.minimum)}, {int(spec.maximum)}" if has_range else "0, 0, 0"
    if spec.causality == "parameter":
        index, cls = members[spec.name]
        place = f"{index}, offsetof({cls.__name__}, {spec.name})"
    else:
        place = "0, 0"
    requirement = REQUIREMENTS[spec.requirement]
    return (f'    {{"{spec.name}", {C_TYPES[spec.type]}, {C_CAUSALITIES[spec.causality]}, '
            f"{requirement}, {bounds}, {start_literal}, {place}}},")


def _io(model_name: str) -> tuple[list, list]:
    variables = interface.fmu_variables(model_name)
    inputs = [v for v in variables if v.causality == "input"]
    outputs = [v for v in variables if v.causality == "output"]
    order = [v.causality for v in variables]
    expected = sorted(order, key=("input", "output", "parameter").index)
    if order != expected:
        raise TypeError(f"{model_name}: the variables are not inputs, outputs, parameters")
    return inputs, outputs


def fmu_variables_header(model_name: str) -> str:
    inputs, outputs = _io(model_name)
    lines = [f"/* Generated by orchestration/native_codegen.py from auvmslib.interface."
             f"fmu_variables(\"{model_name}\"): do not edit.",
             "   The index of each input and output in the arrays the glue passes to the "
             "model. */",
             "#ifndef AUVMS_FMU_VARIABLES_H", "#define AUVMS_FMU_VARIABLES_H", "",
             f"#define FMU_MODEL_NAME \"{model_name}\"",
             f"#define FMU_INPUT_COUNT {len(inputs)}", f"#define FMU_OUTPUT_COUNT {len(outputs)}"]
    lines += [f"#define FMU_IN_{v.name} {i}" for i, v in enumerate(inputs)]
    lines += [f"#define FMU_OUT_{v.name} {i}" for i, v in enumerate(outputs)]
    lines += ["", "#endif /* AUVMS_FMU_VARIABLES_H */", ""]
    return "\n".join(lines)


def fmu_variables_source(model_name: str) -> str:
    variables = interface.fmu_variables(model_name)
    inputs, outputs = _io(model_name)
    members = _group_members(model_name)
    groups = parameter_groups(model_name)
    lines = ["/* Generated by orchestration/native_codegen.py from auvmslib.interface."
             f"fmu_variables(\"{model_name}\"): do not edit. */",
             "#include <stddef.h>", "", f'#include "{HEADER}"', '#include "fmu_model.h"', "",
             "extern const char FMU_GUID[]; /* fmu_guid.c */", "",
             f"static const FmuVariable VARIABLES[{len(variables)}] = {{",
             "    /* name, type, causality, requirement, has_range, minimum, maximum, start, "
             "group, offset */"]
    lines += [_variable_initializer(spec, members) for spec in variables]
    lines += ["};", "", f"static const FmuGroup GROUPS[{len(groups)}] = {{"]
    lines += [f'    {{"{cls.__name__}", sizeof({cls.__name__}), '
              f"&{upper_snake(cls.__name__)}_DEFAULTS}}," for cls in groups]
    lines += ["};", "", f"static const char *const LOG_CATEGORIES[{len(LOG_CATEGORIES)}] = {{"
              + ", ".join(f'"{name}"' for name, _ in LOG_CATEGORIES) + "};", "",
              "const FmuDescription FMU_DESCRIPTION = {",
              f'    "{model_name}", FMU_GUID, VARIABLES, {len(variables)},',
              f"    {len(inputs) and variables.index(inputs[0])}, {len(inputs)}, "
              f"{variables.index(outputs[0])}, {len(outputs)},",
              f"    GROUPS, {len(groups)}, LOG_CATEGORIES, {len(LOG_CATEGORIES)}", "};", ""]
    return "\n".join(lines)


def fmu_guid_source(guid: str) -> str:
    """fmu_guid.c: the build's GUID (the digest of every other source of the FMU)."""
    return ("/* Generated by orchestration/native_build.py: the GUID of this build, derived "
            "from the digest\n   of every other source file of the FMU. */\n"
            f'const char FMU_GUID[] = "{guid}";\n')


def fmu_files(model_name: str) -> dict[str, str]:
    """File name -> text of the variable table of the native FMU `model_name` (the GUID
    file is fmu_guid_source's, written once the other sources' digest is known)."""
    return {VARIABLES_HEADER: fmu_variables_header(model_name),
            VARIABLES_SOURCE: fmu_variables_source(model_name)}


def generated_files() -> dict[str, str]:
    """File name -> text of every generated file."""
    return {HEADER: header_text(), SOURCE: source_text()}


def write_generated(directory: Path = GENERATED_DIR) -> list[Path]:
    """Write the generated files into `directory` (created if missing); a file whose text
    is unchanged is left alone (its time stamp too). Returns the paths."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in generated_files().items():
        path = directory / name
        if not path.exists() or path.read_text() != text:
            partial = path.with_name(f"{name}.{os.getpid()}.partial")
            partial.write_text(text)
            os.replace(partial, path)  # atomic: a concurrent build never reads half a file
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("directory", nargs="?", type=Path, default=GENERATED_DIR,
                        help=f"output folder (default {GENERATED_DIR.relative_to(PROJECT_ROOT)})")
    args = parser.parse_args(argv)
    try:
        paths = write_generated(args.directory)
    except OSError as error:
        print(f"error: cannot write the generated C files into {args.directory}: "
              f"{error.strerror or error}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
