"""Build step for the SSP systems: build/ssp/auvms_<system>.ssp, one per configuration (each
controller, and a controller with values of its own such as pid_tuned), on the pythonfmu FMUs
of build/fmus/, and auvms_<system>_native.ssp on the native FMUs of build/fmus/native/ when
those are built. A variant of the FMUs (FmuVariant) is a folder of
<ModelName>.fmu files and a name; write_ssp and build_ssp take any.

Each archive holds the three FMUs under resources/, the parameter sets of ssp/parameter_sets/
(copied to resources/<component>.<set>.ssv; a configuration's parameters appended to each
controller set) and these system descriptions (SSP 1.0), written
so that our master, libcosim and OMSimulator (command line and Python API) run the archive as
it is:
  SystemStructure.ssd  named <system>: binds the default set (DEFAULT_PARAMETER_SET, the
                       paper scenario) only; what an engine runs when it is given the archive;
  <set>.ssd            named <system>_<set>: the same system binding only that set, for every
                       set; our master and libcosim open it by file name, OMSimulator's Python
                       API by variant (= description) name.
One set per description because engines disagree on several bindings of one component: our
master and libcosim apply the first by default, OMSimulator's library the alphabetically last
source, its Python API the last in document order. Beside that, every description has:
  - the communication step twice: in DefaultExperiment, libcosim's osp:FixedStepAlgorithm
    annotation (libcosim matches the literal prefixes ssd, ssc, ssv, osp); as the system's
    first ssc:Annotation, after ssd:Connections, OMSimulator's oms:FixedStepMaster, from
    which alone it recognizes the system's type (it reads only that first annotation);
  - an explicit type on every component (OMSimulator's Python API drops components without);
  - no annotations on components (OMSimulator refuses them: no osp:StepSizeHint).
An archive is rebuilt only when the digest of its inputs (FMUs, parameter sets, this file and
format.py) differs from the one recorded beside it. The components, connections, default
experiment and parameter sets are those of auvmslib.interface. `python -m
orchestration.ssp.builder [--force]` builds the archives of FMUs already built
(orchestration/build.py builds both).
"""
from __future__ import annotations

import argparse
import hashlib
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description
from lxml import etree

from auvmslib.interface import (CONFIGURATIONS, CONNECTIONS, CONTROLLER_COMPONENT,
                                DEFAULT_EXPERIMENT, DEFAULT_PARAMETER_SET, PARAMETER_SETS,
                                system_components)

from orchestration.errors import SspBuildError, SspError
from orchestration.paths import (FMU_DIR, NATIVE_FMU_DIR, PARAMETER_SET_DIR, SSP_DIR,
                                 shown)
from orchestration.paths import system_name as registry_system_name
from orchestration.ssp.format import (BASE_UNIT_KEYS, DEFAULT_SSD, FMU_COMPONENT_TYPE, NS,
                                      OMS_ANNOTATION_TYPE, OSP_ANNOTATION_TYPE, base_unit,
                                      is_default_base_unit_value, parameter_set_ssd,
                                      validate_against_schema)

# libcosim matches the prefixes ssd, ssc, ssv, osp literally, OMSimulator the prefix oms.
SSD_NSMAP = {p: NS[p] for p in ("ssd", "ssc", "ssv", "osp", "oms")}
# OMSimulator's fixed-step master ("oms-ma"). It passes the relative tolerance to each FMU's
# setupExperiment, which our FMUs ignore (its command line sets its own, --tolerance).
OMS_MASTER, OMS_RELATIVE_TOLERANCE = "oms-ma", "1e-06"


@dataclass(frozen=True)
class FmuVariant:
    """A form of the components: the folder holding its <ModelName>.fmu files, and its name
    (None for the pythonfmu FMUs; else the suffix of its systems' names, auvms_<c>_<name>)."""
    name: str | None
    fmu_dir: Path

    def fmus(self, controller: str) -> dict[str, Path]:
        """Component name -> FMU of the system of the configuration `controller`, in SSD
        order."""
        return {c.name: self.fmu_dir / f"{c.model.name}.fmu"
                for c in system_components(controller)}

    def system_name(self, controller: str) -> str:
        return registry_system_name(controller, self.name)

    def missing(self, controller: str) -> list[Path]:
        return [p for p in self.fmus(controller).values() if not p.is_file()]


PYTHONFMU = FmuVariant(None, FMU_DIR)
NATIVE = FmuVariant("native", NATIVE_FMU_DIR)


@dataclass(frozen=True)
class ParameterSetSource:
    component: str
    name: str
    path: Path

    @property
    def resource(self) -> str:
        return f"resources/{self.path.name}"


def system_fmus(controller: str, variant: FmuVariant = PYTHONFMU) -> dict[str, Path]:
    """Component name -> FMU of the system with `controller`, in SSD order."""
    return variant.fmus(controller)


def parameter_set_sources(components, directory: Path = PARAMETER_SET_DIR,
                          names=PARAMETER_SETS) -> list[ParameterSetSource]:
    """The files <component>.<set>.ssv that exist in `directory`, in set order."""
    return [ParameterSetSource(c, n, directory / f"{c}.{n}.ssv")
            for n in names for c in components if (directory / f"{c}.{n}.ssv").is_file()]


# -- reading the inputs ----------------------------------------------------------------------
def _variables(description) -> dict:
    return {v.name: v for v in description.modelVariables}


def _check_connections(descriptions: dict) -> None:
    for start, start_name, end, end_name in CONNECTIONS:
        for component, name, causality in ((start, start_name, "output"),
                                           (end, end_name, "input")):
            variable = _variables(descriptions[component]).get(name)
            if variable is None or variable.causality != causality or variable.type != "Real":
                found = "missing" if variable is None else \
                    f"a {variable.type} {variable.causality}"
                raise SspBuildError(
                    f"{descriptions[component].coSimulation.modelIdentifier}: '{name}' must be "
                    f"a Real {causality} (docs/interfaces.md), but it is {found}")
        units = (_variables(descriptions[start])[start_name].unit,
                 _variables(descriptions[end])[end_name].unit)
        if units[0] != units[1]:
            raise SspBuildError(f"connection {start}.{start_name} -> {end}.{end_name}: units "
                                f"differ ({units[0]} vs {units[1]})")


def _read_parameter_set(source: ParameterSetSource, description,
                        foreign: bool = False) -> tuple[list[str], list[str], etree._Element]:
    """Check one .ssv against the schema and the FMU; returns its parameter names, the names
    left out and the set's document. A parameter the FMU lacks is an error, unless the FMU is
    `foreign` (a user's, for a component of the contract): then it is left out of the set."""
    what = shown(source.path)
    try:
        root = etree.parse(str(source.path)).getroot()
        validate_against_schema(root, "ssv", what)
    except (etree.XMLSyntaxError, SspError) as error:
        raise SspBuildError(str(error)) from None
    if root.get("name") != source.name:
        raise SspBuildError(f"{what}: the set is named '{root.get('name')}', the file name "
                            f"says '{source.name}'")
    variables, names, left_out = _variables(description), [], []
    for parameter in list(root.iterfind("ssv:Parameters/ssv:Parameter", NS)):
        name = parameter.get("name")
        kind = etree.QName(next(c for c in parameter if isinstance(c.tag, str))).localname
        variable = variables.get(name)
        if variable is None or variable.causality != "parameter" or variable.type != kind:
            if foreign:
                left_out.append(name)
                parameter.getparent().remove(parameter)
                continue
            raise SspBuildError(f"{what}: '{name}' is not a {kind} parameter of "
                                f"{description.coSimulation.modelIdentifier}")
        names.append(name)
    return names, left_out, root


# -- writing the system description ----------------------------------------------------------
def _element(parent, tag: str, **attributes):
    prefix, local = tag.split(":")
    return etree.SubElement(parent, f"{{{NS[prefix]}}}{local}",
                            {k: str(v) for k, v in attributes.items()})


def _connector(parent, variable, kind: str) -> None:
    connector = _element(parent, "ssd:Connector", name=variable.name, kind=kind)
    if variable.description:
        connector.set("description", variable.description)
    type_element = _element(connector, f"ssc:{variable.type}")
    if variable.type == "Real" and variable.unit:
        type_element.set("unit", variable.unit)


def _unit_definitions(descriptions: dict) -> dict[str, tuple]:
    units: dict[str, tuple] = {}
    for component, description in descriptions.items():
        for unit in description.unitDefinitions:
            base = base_unit(lambda key, base=unit.baseUnit: getattr(base, key, None))
            if units.setdefault(unit.name, base) != base:
                raise SspBuildError(f"unit '{unit.name}' is defined differently in the FMU of "
                                    f"component '{component}'")
    return units


def ssd_document(name: str, system_name: str, description_text: str, fmus: dict[str, Path],
                 descriptions: dict, bindings: list[ParameterSetSource],
                 parameter_names: dict[str, list[str]]) -> etree._Element:
    """A system description `name` of the system: components with their connectors and
    parameter bindings, the connections of the contract, OMSimulator's system annotation,
    units, default experiment with libcosim's step annotation."""
    root = etree.Element(f"{{{NS['ssd']}}}SystemStructureDescription", nsmap=SSD_NSMAP,
                         name=name, version="1.0",
                         generationTool="auvms-cosim orchestration.ssp.builder")
    system = _element(root, "ssd:System", name=system_name, description=description_text)
    elements = _element(system, "ssd:Elements")
    used_units = set()
    for component, fmu in fmus.items():
        description = descriptions[component]
        element = _element(elements, "ssd:Component", name=component,
                           type=FMU_COMPONENT_TYPE, source=f"resources/{fmu.name}",
                           implementation="CoSimulation")
        connectors = _element(element, "ssd:Connectors")
        variables = _variables(description)
        for causality in ("input", "output"):
            for variable in description.modelVariables:
                if variable.causality == causality:
                    _connector(connectors, variable, causality)
                    used_units.add(variable.unit)
        for name in parameter_names.get(component, []):
            _connector(connectors, variables[name], "parameter")
            used_units.add(variables[name].unit)
        component_bindings = [b for b in bindings if b.component == component]
        if component_bindings:
            parameter_bindings = _element(element, "ssd:ParameterBindings")
            for binding in component_bindings:
                _element(parameter_bindings, "ssd:ParameterBinding", source=binding.resource,
                         description=f"parameter set '{binding.name}'")
    connections = _element(system, "ssd:Connections")
    for start, start_name, end, end_name in CONNECTIONS:
        _element(connections, "ssd:Connection", startElement=start, startConnector=start_name,
                 endElement=end, endConnector=end_name)
    oms = _element(_element(_element(system, "ssd:Annotations"), "ssc:Annotation",
                            type=OMS_ANNOTATION_TYPE), "oms:Annotations")
    _element(_element(oms, "oms:SimulationInformation"), "oms:FixedStepMaster",
             description=OMS_MASTER, stepSize=repr(DEFAULT_EXPERIMENT.step),
             relativeTolerance=OMS_RELATIVE_TOLERANCE)
    definitions = _unit_definitions(descriptions)
    used_units = sorted(u for u in used_units if u)
    units = _element(root, "ssd:Units") if used_units else None
    for name in used_units:
        base = _element(_element(units, "ssc:Unit", name=name), "ssc:BaseUnit")
        for key, value in zip(BASE_UNIT_KEYS, definitions[name]):
            if not is_default_base_unit_value(key, value):
                base.set(key, repr(value) if isinstance(value, float) else str(value))
    experiment = _element(root, "ssd:DefaultExperiment",
                          startTime=repr(DEFAULT_EXPERIMENT.start),
                          stopTime=repr(DEFAULT_EXPERIMENT.stop))
    annotation = _element(_element(experiment, "ssd:Annotations"), "ssc:Annotation",
                          type=OSP_ANNOTATION_TYPE)
    _element(_element(annotation, "osp:Algorithm"), "osp:FixedStepAlgorithm",
             baseStepSize=repr(DEFAULT_EXPERIMENT.step))
    return root


def _xml_bytes(root) -> bytes:
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _configured_set(data: bytes, configuration) -> bytes:
    """A controller's parameter set (.ssv bytes) with the configuration's parameters
    appended (auvmslib.interface.Configuration.parameters, Reals)."""
    if not configuration:
        return data
    root = etree.fromstring(data)
    parameters = root.find("ssv:Parameters", NS)
    for name, value in configuration:
        _element(_element(parameters, "ssv:Parameter", name=name), "ssv:Real", value=repr(value))
    etree.indent(root, space="  ")
    return _xml_bytes(root)


def write_ssp(target: Path, system_name: str, description_text: str, fmus: dict[str, Path],
              parameter_set_dir: Path = PARAMETER_SET_DIR,
              default_set: str = DEFAULT_PARAMETER_SET,
              foreign: frozenset[str] = frozenset(),
              left_out: dict[str, list[str]] | None = None, configuration=()) -> Path:
    """Write the archive `target` for the components `fmus` (name -> FMU file), its
    SystemStructure.ssd binding `default_set`; the controller's parameter sets get the
    `configuration`'s (name, value) pairs. The FMUs of the components in `foreign` are a
    user's: they get the parameters of each set that they have, and the rest are left out
    (recorded in `left_out`, if given: '<component>.<set>' -> parameter names)."""
    missing = [str(p) for p in fmus.values() if not p.is_file()]
    if missing:
        raise SspBuildError(f"{system_name}: FMU not built: {', '.join(missing)}")
    names = [p.name for p in fmus.values()]
    twice = next((n for n in names if names.count(n) > 1), None)
    if twice:
        raise SspBuildError(f"{system_name}: two components' FMUs are named {twice} (each is "
                            "resources/<file name> in the archive): rename one")
    descriptions = {c: read_model_description(p) for c, p in fmus.items()}
    _check_connections(descriptions)
    parameter_names: dict[str, list[str]] = {}
    bindings, set_files = [], {}
    left_out = {} if left_out is None else left_out
    sources = parameter_set_sources(fmus, parameter_set_dir)
    for binding in sources:
        names, dropped, document = _read_parameter_set(
            binding, descriptions[binding.component], binding.component in foreign)
        if dropped:
            left_out[f"{binding.component}.{binding.name}"] = dropped
        if not names:       # nothing of the set applies to this FMU: no binding
            continue
        bindings.append(binding)
        set_files[binding.resource] = _xml_bytes(document) if dropped \
            else binding.path.read_bytes()
        for name in names:
            if name not in parameter_names.setdefault(binding.component, []):
                parameter_names[binding.component].append(name)
    if configuration:
        parameter_names.setdefault(CONTROLLER_COMPONENT, []).extend(n for n, _ in configuration)
    set_names = list(dict.fromkeys(b.name for b in sources))
    if set_names and default_set not in set_names:
        raise SspBuildError(f"{system_name}: the default parameter set '{default_set}' has no "
                            f"files in {parameter_set_dir} (sets found: {', '.join(set_names)})")
    # file -> (description name, the set it binds)
    documents = {DEFAULT_SSD: (system_name, default_set if set_names else None),
                 **{parameter_set_ssd(n): (f"{system_name}_{n}", n) for n in set_names}}
    files: dict[str, bytes] = {}
    for file_name, (name, set_name) in documents.items():
        root = ssd_document(name, system_name, description_text, fmus, descriptions,
                            [b for b in bindings if b.name == set_name], parameter_names)
        validate_against_schema(root, "ssd", f"{system_name}/{file_name}")
        files[file_name] = _xml_bytes(root)
    for binding in bindings:
        data = set_files[binding.resource]
        files[binding.resource] = _configured_set(data, configuration) \
            if binding.component == CONTROLLER_COMPONENT else data
    for fmu in fmus.values():
        files[f"resources/{fmu.name}"] = fmu.read_bytes()
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(".ssp.partial")
    with zipfile.ZipFile(partial, "w") as archive:
        for name, data in files.items():  # fixed timestamps: same inputs, same bytes
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_STORED if name.endswith(".fmu") \
                else zipfile.ZIP_DEFLATED
            archive.writestr(info, data)
    partial.replace(target)
    return target


# -- the build step --------------------------------------------------------------------------
def input_digest(fmus: dict[str, Path], parameter_set_dir: Path = PARAMETER_SET_DIR,
                 configuration=()) -> str:
    digest = hashlib.sha256(repr(tuple(configuration)).encode())
    for source in (Path(__file__), Path(__file__).with_name("format.py")):
        digest.update(source.read_bytes())
    for component, fmu in fmus.items():
        digest.update(component.encode() + fmu.name.encode() + fmu.read_bytes())
    for source in parameter_set_sources(fmus, parameter_set_dir):
        digest.update(source.path.name.encode() + source.path.read_bytes())
    return digest.hexdigest()


def _stamp(target: Path) -> Path:
    return target.with_name(target.name + ".sha256")


def build_ssp(controller: str, variant: FmuVariant = PYTHONFMU, directory: Path = SSP_DIR,
              force: bool = False, quiet: bool = False) -> Path:
    """Build directory/<system>.ssp, the system of the configuration `controller` on the FMUs
    of `variant`, unless it is up to date."""
    name, fmus = variant.system_name(controller), variant.fmus(controller)
    system = CONFIGURATIONS[controller]
    target = directory / f"{name}.ssp"
    missing = variant.missing(controller)
    if missing:
        raise SspBuildError(f"{target.name} needs FMUs that are not built: "
                            f"{', '.join(map(str, missing))}")
    digest = input_digest(fmus, configuration=system.parameters)
    stamp = _stamp(target)
    if not force and target.is_file() and stamp.is_file() and stamp.read_text() == digest:
        return target
    if not quiet:
        print(f"[build] {target.name}", file=sys.stderr, flush=True)
    form = ", ".join(([system.label] if system.parameters else []) +
                     ([f"{variant.name} FMUs"] if variant.name else []))
    write_ssp(target, name, f"AUVMS task-space tracking with the "
                            f"{system.controller.model.name}" + (f" ({form})" if form else ""),
              fmus, configuration=system.parameters)
    stamp.write_text(digest)
    return target


def build_ssps(force: bool = False, quiet: bool = False, directory: Path = SSP_DIR,
               variants: tuple[FmuVariant, ...] = (PYTHONFMU, NATIVE)) -> list[Path]:
    """Build the system of every configuration on the first variant (its FMUs must be built)
    and on each further variant whose FMUs of that system are all built (the native FMUs
    exist only once built)."""
    built = [build_ssp(controller, variants[0], directory, force, quiet)
             for controller in CONFIGURATIONS]
    for variant in variants[1:]:
        for controller in CONFIGURATIONS:
            missing = variant.missing(controller)
            if not missing:
                built.append(build_ssp(controller, variant, directory, force, quiet))
            elif len(missing) < len(variant.fmus(controller)) and not quiet:
                print(f"[build] {variant.system_name(controller)}.ssp skipped: "
                      f"{', '.join(p.name for p in missing)} not built in {variant.fmu_dir}",
                      file=sys.stderr, flush=True)
    return built


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help="rebuild every archive")
    args = parser.parse_args(argv)
    try:
        for path in build_ssps(force=args.force):
            print(path)
    except SspBuildError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
