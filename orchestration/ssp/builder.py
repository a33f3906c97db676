"""Build step for the SSP systems: build/ssp/auvms_<controller>.ssp, one per controller.

Each archive holds the three FMUs under resources/, the parameter sets of ssp/parameter_sets/
(copied to resources/<component>.<set>.ssv) and three system descriptions (SSP 1.0):
  SystemStructure.ssd  binds every set, nominal first: libcosim's default set is each
                       component's first binding, so it runs 'nominal'; our master or
                       libcosim's C++ API can choose 'paper' by name;
  nominal.ssd, paper.ssd  the same system binding one set only, for hosts that cannot choose
                       a set by name (libcosimpy, the cosim command line) or that apply every
                       binding of a component (the SSP 1.0 text's reading).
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
                                DEFAULT_EXPERIMENT, PARAMETER_SETS, system_components)

from orchestration.errors import SspBuildError, SspError
from orchestration.paths import PARAMETER_SET_DIR, PROJECT_ROOT, fmu_path, ssp_path
from orchestration.ssp.format import (BASE_UNIT_KEYS, NS, OSP_ANNOTATION_TYPE, base_unit,
                                      is_default_base_unit_value, validate_against_schema)

SSD_NSMAP = {p: NS[p] for p in ("ssd", "ssc", "ssv", "osp")}  # libcosim matches these prefixes


@dataclass(frozen=True)
class ParameterSetSource:
    component: str
    name: str
    path: Path

    @property
    def resource(self) -> str:
        return f"resources/{self.path.name}"


def system_fmus(controller: str) -> dict[str, Path]:
    """Component name -> FMU of the system with `controller`, in SSD order."""
    return {c.name: fmu_path(c.model.name) for c in system_components(controller)}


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


def _read_parameter_set(source: ParameterSetSource, description) -> list[str]:
    """Check one .ssv against the schema and the FMU; returns its parameter names."""
    what = str(source.path.relative_to(PROJECT_ROOT)) \
        if source.path.is_relative_to(PROJECT_ROOT) else str(source.path)
    try:
        root = etree.parse(str(source.path)).getroot()
        validate_against_schema(root, "ssv", what)
    except (etree.XMLSyntaxError, SspError) as error:
        raise SspBuildError(str(error)) from None
    if root.get("name") != source.name:
        raise SspBuildError(f"{what}: the set is named '{root.get('name')}', the file name "
                            f"says '{source.name}'")
    variables, names = _variables(description), []
    for parameter in root.iterfind("ssv:Parameters/ssv:Parameter", NS):
        name = parameter.get("name")
        kind = etree.QName(next(c for c in parameter if isinstance(c.tag, str))).localname
        variable = variables.get(name)
        if variable is None or variable.causality != "parameter" or variable.type != kind:
            raise SspBuildError(f"{what}: '{name}' is not a {kind} parameter of "
                                f"{description.coSimulation.modelIdentifier}")
        names.append(name)
    return names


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


def ssd_document(system_name: str, description_text: str, fmus: dict[str, Path],
                 descriptions: dict, bindings: list[ParameterSetSource],
                 parameter_names: dict[str, list[str]]) -> etree._Element:
    """The SystemStructure.ssd of the system: components with their connectors and
    parameter bindings, the connections of the contract, units, default experiment."""
    root = etree.Element(f"{{{NS['ssd']}}}SystemStructureDescription", nsmap=SSD_NSMAP,
                         name=system_name, version="1.0",
                         generationTool="auvms-cosim orchestration.ssp.builder")
    system = _element(root, "ssd:System", name=system_name, description=description_text)
    elements = _element(system, "ssd:Elements")
    used_units = set()
    for component, fmu in fmus.items():
        description = descriptions[component]
        element = _element(elements, "ssd:Component", name=component,
                           source=f"resources/{fmu.name}", implementation="CoSimulation")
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
              parameter_set_dir: Path = PARAMETER_SET_DIR, configuration=()) -> Path:
    """Write the archive `target` for the components `fmus` (name -> FMU file); the
    controller's parameter sets get the `configuration`'s (name, value) pairs."""
    missing = [str(p) for p in fmus.values() if not p.is_file()]
    if missing:
        raise SspBuildError(f"{system_name}: FMU not built: {', '.join(missing)}")
    descriptions = {c: read_model_description(p) for c, p in fmus.items()}
    _check_connections(descriptions)
    bindings = parameter_set_sources(fmus, parameter_set_dir)
    parameter_names: dict[str, list[str]] = {}
    for binding in bindings:
        for name in _read_parameter_set(binding, descriptions[binding.component]):
            if name not in parameter_names.setdefault(binding.component, []):
                parameter_names[binding.component].append(name)
    if configuration:
        parameter_names.setdefault(CONTROLLER_COMPONENT, []).extend(n for n, _ in configuration)
    documents = {"SystemStructure.ssd": bindings}
    for set_name in dict.fromkeys(b.name for b in bindings):
        documents[f"{set_name}.ssd"] = [b for b in bindings if b.name == set_name]
    files: dict[str, bytes] = {}
    for file_name, chosen in documents.items():
        root = ssd_document(system_name, description_text, fmus, descriptions, chosen,
                            parameter_names)
        validate_against_schema(root, "ssd", f"{system_name}/{file_name}")
        files[file_name] = _xml_bytes(root)
    for binding in bindings:
        data = binding.path.read_bytes()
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


def build_ssp(controller: str, force: bool = False, quiet: bool = False) -> Path:
    """Build build/ssp/auvms_<controller>.ssp (a configuration's key) unless it is up to
    date."""
    target, fmus = ssp_path(controller), system_fmus(controller)
    configuration = CONFIGURATIONS[controller].parameters
    missing = [str(p) for p in fmus.values() if not p.is_file()]
    if missing:
        raise SspBuildError(f"auvms_{controller}.ssp needs FMUs that are not built: "
                            f"{', '.join(missing)}")
    digest = input_digest(fmus, configuration=configuration)
    stamp = _stamp(target)
    if not force and target.is_file() and stamp.is_file() and stamp.read_text() == digest:
        return target
    if not quiet:
        print(f"[build] {target.name}", file=sys.stderr, flush=True)
    system = CONFIGURATIONS[controller]
    configured = f" ({system.label})" if configuration else ""
    write_ssp(target, f"auvms_{controller}", f"AUVMS task-space tracking with the "
              f"{system.controller.model.name}{configured}", fmus, configuration=configuration)
    stamp.write_text(digest)
    return target


def build_ssps(force: bool = False, quiet: bool = False) -> list[Path]:
    """Build the system of every configuration (its FMUs must be built)."""
    return [build_ssp(controller, force=force, quiet=quiet) for controller in CONFIGURATIONS]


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
