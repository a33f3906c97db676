"""The project's systems a command runs: which form of the FMUs (the variant) and which
components a user swapped for FMUs of their own (`--fmu component=FILE`).

Variants: 'native', the C FMUs of build/fmus/native/ (the default: 10 to 40 times faster and
runnable without Python), and 'python', the pythonfmu FMUs of build/fmus/ (the model library
as it is in fmus/common/auvmslib/). Both give the same numbers (tests/test_native_closed_loop.py).

A swap replaces one component of the contract (trajectory, controller or plant) by a user's
FMU, checked first against that component's contract (docs/interfaces.md: every input and
output of the project's FMU for it, by name, causality, type and unit): one line per missing
or mismatched variable. A swapped plant or trajectory replaces that component in every system
of the command; a swapped controller is a system of its own beside the controllers of `-c`
(without `-c` it runs alone), named after its FMU's model name (else its file name). The
systems with a swapped component are written as SSP archives into a temporary folder of this
process (orchestration/scratch.py), removed when the command ends; the user's file is only
read. The parameter sets of the scenario give a user's FMU the parameters it has (same name,
causality parameter, same type); the others are left out and said so (`notes`).
"""
from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import read_model_description

from auvmslib.interface import (CONFIGURATIONS, CONTROLLER_COMPONENT, CONTROLLERS,
                                PLANT_COMPONENT, TRAJECTORY_COMPONENT, fmu_variables,
                                system_components)

from orchestration import scratch
from orchestration.errors import ContractError, SspBuildError, SspError, UsageError
from orchestration.paths import shown, ssp_path
from orchestration.ssp.archive import Archive
from orchestration.ssp.builder import NATIVE, PYTHONFMU, FmuVariant, write_ssp

VARIANTS: dict[str, FmuVariant] = {"native": NATIVE, "python": PYTHONFMU}
DEFAULT_VARIANT = "native"
VARIANT_DESCRIPTIONS = {"native": "the native C FMUs", "python": "the pythonfmu FMUs"}
COMPONENTS = (TRAJECTORY_COMPONENT, CONTROLLER_COMPONENT, PLANT_COMPONENT)
MODEL_DESCRIPTION = "modelDescription.xml"
# A system's name names its results (CSV, references): as regression.reference_paths allows.
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


@dataclass(frozen=True)
class Swap:
    """`--fmu component=path` as given."""

    component: str
    path: Path

    @property
    def option(self) -> str:
        return f"--fmu {self.component}={self.path}"


def parse_swap(text: str) -> Swap:
    """'component=path' (argparse type)."""
    component, sep, path = text.partition("=")
    component = component.strip()
    if not sep or not path.strip():
        raise argparse.ArgumentTypeError(f"'{text}' is not of the form component=FILE.fmu")
    if component not in COMPONENTS:
        raise argparse.ArgumentTypeError(f"'{component}' is not a component of the systems "
                                         f"(components: {', '.join(COMPONENTS)})")
    return Swap(component, Path(path.strip()))


def contract(component: str):
    """The variables of the component's contract: the inputs and outputs of the project's FMU
    for it (every controller has the same), in declaration order."""
    model = next(c.model for c in system_components(next(iter(CONTROLLERS)))
                 if c.name == component)
    return [v for v in fmu_variables(model.name) if v.causality in ("input", "output")]


def _unit(unit) -> str:
    return f"unit '{unit}'" if unit else "no unit"


def contract_problems(component: str, description) -> list[str]:
    """One line per variable of the contract that the FMU's modelDescription lacks or declares
    otherwise (causality, type, unit), each saying what the contract needs."""
    found = {v.name: v for v in description.modelVariables}
    needs = f"the {component}'s contract"
    problems = []
    for spec in contract(component):
        variable = found.get(spec.name)
        if variable is None:
            problems.append(f"{spec.causality} '{spec.name}' ({spec.type}, {_unit(spec.unit)}) "
                            f"is missing; {needs} needs it")
        elif variable.causality != spec.causality:
            problems.append(f"'{spec.name}' has causality '{variable.causality}'; {needs} says "
                            f"{spec.causality} ({spec.type}, {_unit(spec.unit)})")
        elif variable.type != spec.type:
            problems.append(f"{spec.causality} '{spec.name}' is of type {variable.type}; {needs} "
                            f"says {spec.type}")
        elif (variable.unit or "") != spec.unit:
            problems.append(f"{spec.causality} '{spec.name}' has {_unit(variable.unit)}; {needs} "
                            f"says {_unit(spec.unit)}")
    return problems


def read_swap(swap: Swap, folder: Path):
    """The modelDescription of the swap's FMU, read from a copy in `folder`. SspError for a
    file that is not a readable FMI 2.0 Co-Simulation FMU; ContractError with one line per
    variable that breaks the component's contract."""
    what = swap.option
    if not swap.path.is_file():
        raise SspError(f"{what}: no such file" if not swap.path.exists()
                       else f"{what}: not a file")
    with Archive(swap.path, what, "FMU") as archive:
        if MODEL_DESCRIPTION not in archive.members:
            raise SspError(f"{what}: not an FMU (no {MODEL_DESCRIPTION} in the archive)")
        xml = archive.extract(MODEL_DESCRIPTION, folder)
    try:
        description = read_model_description(str(xml))
    except Exception as error:  # FMPy raises plain Exception for invalid descriptions
        raise SspError(f"{what}: invalid {MODEL_DESCRIPTION}: "
                       f"{' '.join(str(error).split())}") from None
    if description.fmiVersion != "2.0" or description.coSimulation is None:
        raise SspError(f"{what}: not an FMI 2.0 Co-Simulation FMU (FMI "
                       f"{description.fmiVersion}, Co-Simulation "
                       f"{'yes' if description.coSimulation else 'no'})")
    problems = contract_problems(swap.component, description)
    if problems:
        raise ContractError([f"{what}: {line} (docs/interfaces.md)" for line in problems])
    return description


def swap_name(swap: Swap, description) -> str:
    """The name of a swapped controller's system: its FMU's model name, else the file name."""
    for name in (description.modelName, swap.path.stem):
        if name and _NAME.fullmatch(name):
            return name
    raise UsageError(f"{swap.option}: neither its model name '{description.modelName}' nor its "
                     "file name can name results (letters, digits, '_', '.', '-'): rename "
                     "the file")


@dataclass
class Selection:
    """The systems of a command (name -> SSP archive) and what they are made of."""

    systems: dict[str, Path]
    variant: str | None                 # None: the user's --ssp systems
    swaps: dict[str, dict] = field(default_factory=dict)    # option text -> model, GUID
    notes: list[str] = field(default_factory=list)

    def provenance(self) -> dict:
        """What the results record of the FMUs (metrics.json, report.md)."""
        if self.variant is None:
            return {"systems": {n: str(p) for n, p in self.systems.items()}}
        return {"variant": self.variant,
                "fmus": shown(VARIANTS[self.variant].fmu_dir),
                "swapped": self.swaps, "notes": self.notes}


def check_variant_option(variant: str | None, ssp_files, swaps) -> None:
    if ssp_files and variant is not None:
        raise UsageError("--variant chooses the project's FMUs; an --ssp system brings its "
                         "own: give one or the other")
    if ssp_files and swaps:
        raise UsageError("--fmu swaps a component of the project's systems; an --ssp system "
                         "is the user's own: give one or the other")


@contextmanager
def selected(controllers: Sequence[str] | None, default: Sequence[str], variant: str | None,
             swaps: Sequence[Swap] = (), quiet: bool = False) -> Iterator[Selection]:
    """The project's systems of the controllers (else `default` when no controller is
    swapped in) on the FMUs of `variant` (default DEFAULT_VARIANT), with the swaps applied
    (module docstring). Everything is checked before anything is written; the temporary
    archives live as long as the `with` block."""
    key = variant or DEFAULT_VARIANT
    form = VARIANTS[key]
    fixed: dict[str, Swap] = {}
    for swap in swaps:
        if swap.component != CONTROLLER_COMPONENT:
            if swap.component in fixed:
                raise UsageError(f"--fmu {swap.component}= is given twice "
                                 f"({fixed[swap.component].path}, {swap.path})")
            fixed[swap.component] = swap
    chosen = list(dict.fromkeys(controllers or ()))
    swapped_controllers = [s for s in swaps if s.component == CONTROLLER_COMPONENT]
    if not chosen and not swapped_controllers:
        chosen = list(default)
    if not swaps:
        yield Selection({c: ssp_path(c, form.name) for c in chosen}, key)
        return
    folder = scratch.temp_folder()
    try:
        descriptions, problems = {}, []
        for swap in swaps:
            try:
                descriptions[swap] = read_swap(swap, folder.path / f"check{len(descriptions)}")
            except ContractError as error:
                problems.extend(error.lines)
        if problems:
            raise ContractError(problems)
        selection = Selection({}, key)
        for swap, description in descriptions.items():
            selection.swaps[swap.option] = {"file": str(swap.path.resolve()),
                                            "model": description.modelName,
                                            "guid": description.guid}
        plans: dict[str, tuple[str, dict[str, Path]]] = {}
        for controller in chosen:
            fmus = {**form.fmus(controller), **{c: s.path for c, s in fixed.items()}}
            plans[controller] = (form.system_name(controller), fmus)
        for swap in swapped_controllers:
            name = swap_name(swap, descriptions[swap])
            if name in plans or name in CONFIGURATIONS:
                raise UsageError(f"{swap.option}: two systems would be named {name} (results "
                                 "are named after a controller's model name): rename the file "
                                 "or leave out the other")
            fmus = {**form.fmus(next(iter(CONTROLLERS))),
                    **{c: s.path for c, s in fixed.items()}, CONTROLLER_COMPONENT: swap.path}
            plans[name] = (form.system_name(name), fmus)
        foreign = frozenset(fixed)
        for name, (system_name, fmus) in plans.items():
            suffix = "".join(f"_{c}-{Path(fixed[c].path).stem}" for c in sorted(fixed))
            target = folder.path / "systems" / f"{system_name}{suffix}.ssp"
            left_out: dict[str, list[str]] = {}
            ours = CONFIGURATIONS.get(name)
            user_parts = foreign | ({CONTROLLER_COMPONENT} if ours is None else frozenset())
            try:
                write_ssp(target, system_name, f"AUVMS task-space tracking, system '{name}' "
                          "with components of the user's", fmus, foreign=user_parts,
                          left_out=left_out, configuration=ours.parameters if ours else ())
            except SspBuildError as error:
                raise SspError(str(error)) from None
            for where, names in left_out.items():
                component, set_name = where.split(".")
                selection.notes.append(f"system '{name}': the {component}'s FMU has no "
                                       f"parameter {', '.join(names)} of the '{set_name}' set; "
                                       "left out")
            selection.systems[name] = target
        for note in selection.notes if not quiet else ():
            print(f"[run] note: {note}", file=sys.stderr, flush=True)
        yield selection
    finally:
        folder.remove()
