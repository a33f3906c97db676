"""Reading an SSP 1.0 system: an archive (.ssp) or unpacked folder, ours or a user's, read
and checked once into an SspSystem that the master (orchestration/ssp/master.py) runs any
number of times.

    with SspSystem("build/ssp/auvms_rsiflc.ssp") as system:
        values = system.parameter_values("paper")

What it reads: the FMU components of the top-level system with their connectors, the
connections (optionally with ssc:LinearTransformation), component ParameterBindings (.ssv
files or inline ssv:ParameterSet, with prefix), the DefaultExperiment (start, stop) and
libcosim's step annotation (ssc:Annotation type="com.opensimulationplatform" holding
osp:Algorithm/osp:FixedStepAlgorithm baseStepSize). Every SSP 1.0 feature the master does not
implement (nested systems, system connectors or bindings, signal dictionaries, parameter
mappings, non-FMU or Model-Exchange components, unit conversion, mapping transformations,
Enumeration/Binary types) raises SspUnsupported naming the feature. Annotations of other
tools are ignored, as SSP allows.

Parameter sets follow libcosim (src/cosim/ssp/ssp_loader.cpp): the sets of a system are the
names of the ssv:ParameterSets bound to its components; choosing set "paper" applies, on every
component, each binding whose set is named "paper", in document order; choosing none applies
each component's first binding (libcosim's default set "").

Files: every source (FMU, parameter set) must lie inside the archive or folder, after
resolving `..` and symbolic links, unless the caller opts in with
allow_external_sources=True (the command line's --allow-external-sources); a file outside is
refused before it is opened. An archive is read safely (orchestration/ssp/archive.py) and
only what the system references is extracted, into a locked temporary folder
(orchestration/scratch.py) that close() removes (or, failing that, the object's finalizer or
the next process). Each FMU must carry its binary for this platform.
"""
from __future__ import annotations

import functools
import math
import os
import posixpath
import weakref
from dataclasses import dataclass, field
from decimal import Decimal, InvalidOperation
from pathlib import Path
from urllib.parse import unquote, urlparse

from fmpy import platform as FMU_PLATFORM
from fmpy import read_model_description, sharedLibraryExtension
from lxml import etree

from auvmslib.parameters import INT32_RANGE

from orchestration import scratch
from orchestration.errors import SspError, SspUnsupported
from orchestration.ssp.format import (DEFAULT_SSD, FMU_COMPONENT_TYPE, NS, OSP_ANNOTATION_TYPE,
                                      PARAMETER_SET_TYPE, base_unit, prefixed, qualified,
                                      ssd_for_parameter_set, validate_against_schema)
from orchestration.ssp.archive import Archive

EXTERNAL_SOURCES_HINT = "--allow-external-sources permits it"


def _parse_xml(path: Path, what: str) -> etree._ElementTree:
    try:
        return etree.parse(str(path))
    except (OSError, etree.XMLSyntaxError) as error:
        raise SspError(f"{what} is not readable XML: {error}") from None


@dataclass(frozen=True)
class Variable:
    name: str
    value_reference: int
    type: str           # Real, Integer, Boolean, String, Enumeration
    causality: str
    variability: str
    unit: str | None
    minimum: str | None = None          # as declared in the modelDescription
    maximum: str | None = None

    @property
    def integer_range(self) -> tuple[int, int]:
        """The values an Integer may take: the declared min..max within fmi2Integer's."""
        low, high = INT32_RANGE
        try:
            low = max(low, int(self.minimum)) if self.minimum is not None else low
            high = min(high, int(self.maximum)) if self.maximum is not None else high
        except ValueError:
            pass
        return low, high


def typed_value(variable: Variable, value, path: str):
    """The value that `value` (the text a user typed, or a Python number or bool) gives the
    FMU variable named `path`: a Real is a finite number (not true/false), an Integer a whole
    number within the declared min..max and fmi2Integer's range, a Boolean true/false or 1/0.
    Anything else raises SspError naming the variable, the value and what it accepts. The one
    parser of every value a user sets (run --set, sweep --set, --param, --seeds)."""
    shown = value.strip() if isinstance(value, str) else repr(value)
    text = value.strip().lower() if isinstance(value, str) else None
    kind = variable.type
    if kind == "Boolean":
        if isinstance(value, bool):
            return value
        if text in ("true", "1", "false", "0") or (text is None and value in (0, 1)):
            return text in ("true", "1") if text is not None else bool(value)
        raise SspError(f"{path} is a Boolean: give true or false (or 1/0), not {shown}")
    if isinstance(value, bool) or text in ("true", "false"):
        raise SspError(f"{path} is {'an' if kind == 'Integer' else 'a'} {kind}: {shown} is not "
                       "a number")
    if kind == "Real":
        try:
            number = float(value)
        except (TypeError, ValueError, OverflowError):
            raise SspError(f"{path} is a Real: {shown} is not a number") from None
        if not math.isfinite(number):
            raise SspError(f"{path} is a Real: {shown} is not a finite number")
        return number
    if kind == "Integer":
        try:
            exact = Decimal(value) if isinstance(value, (str, int)) else Decimal(float(value))
        except (InvalidOperation, TypeError, ValueError):
            raise SspError(f"{path} is an Integer: {shown} is not a whole number") from None
        if not exact.is_finite() or exact != exact.to_integral_value():
            raise SspError(f"{path} is an Integer: {shown} is not a whole number")
        low, high = variable.integer_range
        if not low <= exact <= high:
            origin = "fmi2Integer's range" if (low, high) == INT32_RANGE else \
                "as its modelDescription declares"
            raise SspError(f"{path} = {shown} is out of range {low}..{high} ({origin})")
        return int(exact)
    raise SspError(f"{path} is of type {kind}, which cannot be set by value here")


@dataclass(frozen=True)
class Connector:
    name: str
    kind: str
    type: str
    unit: str | None


@dataclass(frozen=True)
class ParameterSet:
    name: str
    origin: str                         # where it came from, for messages
    values: tuple[tuple[str, str, object], ...]   # (variable name, type, value)


@dataclass
class Component:
    name: str
    source: str
    unzip_dir: Path
    model_description: object
    variables: dict[str, Variable]
    units: dict[str, tuple]             # the FMU's UnitDefinitions: name -> base-unit tuple
    connectors: dict[str, Connector] = field(default_factory=dict)
    parameter_sets: list[ParameterSet] = field(default_factory=list)
    step_size_hint: float | None = None

    @property
    def model_name(self) -> str:
        return self.model_description.coSimulation.modelIdentifier

    @property
    def library(self) -> Path:
        """Its binary for this platform, relative to the unzip folder."""
        return library_path(self.model_name)

    def variable(self, name: str, context: str) -> Variable:
        try:
            return self.variables[name]
        except KeyError:
            raise SspError(f"{context}: '{name}' is not a variable of component '{self.name}' "
                           f"({self.source})") from None


@dataclass(frozen=True)
class Connection:
    start_component: str
    start_connector: str
    end_component: str
    end_connector: str
    factor: float | None = None         # ssc:LinearTransformation, if any
    offset: float | None = None


def _parse_value(type_name: str, text: str):
    if type_name == "Real":
        return float(text)
    if type_name == "Integer":
        return int(text)
    if type_name == "Boolean":
        return text.strip() in ("true", "1")
    return text


_reclaimed = False


def _reclaim_once() -> None:
    """At the first system of a process: remove the temporary folders of processes that were
    killed (orchestration/scratch.py)."""
    global _reclaimed
    if not _reclaimed:
        _reclaimed = True
        scratch.reclaim_temp_folders()


def library_path(model_identifier: str) -> Path:
    """An FMU's binary for this platform, relative to its unzip folder."""
    return Path("binaries") / FMU_PLATFORM / f"{model_identifier}{sharedLibraryExtension}"


def _check_binary(unzip_dir: Path, model_identifier: str, what: str) -> None:
    binary = library_path(model_identifier)
    if not (unzip_dir / binary).is_file():
        platforms = sorted(p.name for p in (unzip_dir / "binaries").glob("*") if p.is_dir()) \
            if (unzip_dir / "binaries").is_dir() else []
        raise SspError(f"{what} has no {binary.as_posix()} (platforms present: "
                       f"{', '.join(platforms) or 'none'}): this FMU cannot run on "
                       f"{FMU_PLATFORM}")


def _bound(value) -> str | None:
    return None if value is None else str(value)


class SspSystem:
    """An SSP 1.0 system, read and checked once; orchestration.ssp.master.simulate runs it
    (any number of times). Close it (or use it as a context manager) to delete its unpacked
    files."""

    def __init__(self, path: str | Path, ssd_name: str = DEFAULT_SSD,
                 allow_external_sources: bool = False):
        self.path = Path(path)
        self.allow_external_sources = allow_external_sources
        _reclaim_once()
        folder = scratch.temp_folder()
        self._temp = folder.path
        # Removed by close(), or when the object is collected, or at the interpreter's exit.
        self._remove_temp = weakref.finalize(self, folder.remove)
        self._archive: Archive | None = None
        try:
            self._root = self._unpack(self.path, ssd_name)
            self.ssd_path = self._root / ssd_name
            self._read_ssd()
        except BaseException:
            self.close()
            raise
        finally:
            if self._archive is not None:
                self._archive.close()
                self._archive = None

    # -- lifetime ----------------------------------------------------------------------------
    def close(self) -> None:
        self._remove_temp()

    def __enter__(self) -> "SspSystem":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- reading -----------------------------------------------------------------------------
    def _unpack(self, path: Path, ssd_name: str) -> Path:
        """The folder of the system: `path` itself, or for an archive a folder in the
        temporary one that receives, member by member, what the system references."""
        if path.is_dir():
            root = path
            present = sorted(p.name for p in root.glob("*.ssd"))
            found = (root / ssd_name).is_file()
        elif path.is_file():
            self._archive = Archive(path, f"{path}", "SSP archive")
            root = self._temp / "ssp"
            present = sorted(n for n in self._archive.members if n.endswith(".ssd")
                             and "/" not in n)
            found = ssd_name in self._archive.members
            if found:
                self._archive.extract(ssd_name, root)
        else:
            raise SspError(f"{path}: no such SSP file or folder")
        if not found:
            raise SspError(f"{path}: has no {ssd_name} (.ssd files present: "
                           f"{', '.join(present) or 'none'})")
        return root

    def _read_ssd(self) -> None:
        what = f"{self.path}: {self.ssd_path.name}"
        tree = _parse_xml(self.ssd_path, what)
        validate_against_schema(tree, "ssd", what)
        root = tree.getroot()
        self.name = root.get("name")
        system = root.find(qualified("ssd:System"))
        self.system_name = system.get("name")
        for feature in ("ssd:Connectors", "ssd:ParameterBindings", "ssd:SignalDictionaries"):
            if system.find(qualified(feature)) is not None:
                raise SspUnsupported(f"{what}: {feature} on the system itself is not supported "
                                     "(only connectors and bindings of FMU components)")
        self.units = self._read_units(root.find(qualified("ssd:Units")))
        self.components: dict[str, Component] = {}
        extracted: dict[Path, Path] = {}
        elements = system.find(qualified("ssd:Elements"))
        for element in (elements if elements is not None else ()):
            if not isinstance(element.tag, str):
                continue
            if prefixed(element) != "ssd:Component":
                raise SspUnsupported(f"{what}: element '{element.get('name')}' is an "
                                     f"{prefixed(element)} (nested systems and signal dictionaries "
                                     "are not supported)")
            component = self._read_component(element, extracted)
            if component.name in self.components:
                raise SspError(f"{what}: two components are named '{component.name}'")
            self.components[component.name] = component
        if not self.components:
            raise SspError(f"{what}: the system has no components")
        self.connections = self._read_connections(system.find(qualified("ssd:Connections")))
        self.start_time, self.stop_time, self.step_size = self._read_default_experiment(
            root.find(qualified("ssd:DefaultExperiment")))

    @staticmethod
    def _read_units(units_element) -> dict[str, tuple]:
        return {unit.get("name"): base_unit(unit.find(qualified("ssc:BaseUnit")).get)
                for unit in (units_element if units_element is not None else ())}

    def _same_unit(self, a: str | None, b: str | None, fmu_units: dict[str, tuple]) -> bool:
        if not a or not b or a == b:
            return True
        definitions = {**fmu_units, **self.units}
        return a in definitions and definitions.get(a) == definitions.get(b)

    def _resolve(self, uri: str, context: str) -> Path:
        """The file that the source `uri` names: inside the archive or folder (found before
        anything outside is opened), or, with allow_external_sources, anywhere."""
        parsed = urlparse(uri)
        if parsed.scheme not in ("", "file") or parsed.netloc:
            raise SspUnsupported(f"{context}: source '{uri}' is not a relative path in the SSP "
                                 "(URIs with a scheme are not supported)")
        relative = unquote(parsed.path)
        outside = SspError(f"{context}: source '{uri}' is outside the SSP {self.path} (sources "
                           f"must be inside the archive or folder; {EXTERNAL_SOURCES_HINT})")
        if self._archive is not None:
            inner = posixpath.dirname(posixpath.relpath(self.ssd_path, self._root))
            member = posixpath.normpath(posixpath.join(inner, relative))
            if not (posixpath.isabs(relative) or member == ".." or member.startswith("../")):
                if member not in self._archive.members:
                    raise SspError(f"{context}: source '{uri}' does not exist in {self.path}")
                target = self._root / member
                return target if target.is_file() else self._archive.extract(member, self._root)
            if not self.allow_external_sources:
                raise outside
            # Outside references of an archive count from the archive as if it were its
            # folder (as they would once it is unpacked beside itself).
            path = Path(relative).resolve() if posixpath.isabs(relative) else \
                Path(os.path.normpath(self.path.resolve() / member)).resolve()
        else:
            path = (self.ssd_path.parent / relative).resolve()    # follows symbolic links
            if not path.is_relative_to(self._root.resolve()) and not self.allow_external_sources:
                raise outside
        if not path.is_file():
            raise SspError(f"{context}: source '{uri}' does not exist in {self.path}")
        return path

    def _read_component(self, element, extracted: dict[Path, Path]) -> Component:
        name, source = element.get("name"), element.get("source")
        context = f"component '{name}'"
        kind = element.get("type", FMU_COMPONENT_TYPE)
        if kind != FMU_COMPONENT_TYPE:
            raise SspUnsupported(f"{context}: components of type '{kind}' are not supported "
                                 "(only FMUs)")
        if element.get("implementation", "any") == "ModelExchange":
            raise SspUnsupported(f"{context}: implementation 'ModelExchange' is not supported "
                                 "(only Co-Simulation)")
        fmu_file = self._resolve(source, context)
        if fmu_file not in extracted:
            with Archive(fmu_file, f"{context}: {source}", "FMU") as fmu:
                extracted[fmu_file] = fmu.extract_all(self._temp / f"fmu{len(extracted)}")
        unzip_dir = extracted[fmu_file]
        try:
            description = read_model_description(unzip_dir)
        except Exception as error:  # FMPy raises plain Exception for invalid descriptions
            raise SspError(f"{context}: {source} has an invalid modelDescription.xml: "
                           f"{error}") from None
        if description.fmiVersion != "2.0" or description.coSimulation is None:
            raise SspUnsupported(f"{context}: {source} is not an FMI 2.0 Co-Simulation FMU "
                                 f"(FMI {description.fmiVersion})")
        _check_binary(unzip_dir, description.coSimulation.modelIdentifier, f"{context}: {source}")
        variables = {v.name: Variable(v.name, v.valueReference, v.type, v.causality,
                                      v.variability, v.unit, _bound(v.min), _bound(v.max))
                     for v in description.modelVariables}
        component = Component(name, source, unzip_dir, description, variables,
                              self._read_fmu_units(description))
        for connector in element.iterfind("ssd:Connectors/ssd:Connector", NS):
            parsed = self._read_connector(component, connector)
            component.connectors[parsed.name] = parsed
        for binding in element.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            component.parameter_sets.append(self._read_binding(component, binding))
        for annotation in element.iterfind("ssd:Annotations/ssc:Annotation", NS):
            if annotation.get("type") == OSP_ANNOTATION_TYPE:
                hint = annotation.find(qualified("osp:StepSizeHint"))
                if hint is not None:
                    component.step_size_hint = float(hint.get("value"))
        return component

    @staticmethod
    def _read_fmu_units(description) -> dict[str, tuple]:
        return {u.name: base_unit(lambda key, base=u.baseUnit: getattr(base, key))
                for u in description.unitDefinitions if u.baseUnit is not None}

    def _read_connector(self, component: Component, element) -> Connector:
        name, kind = element.get("name"), element.get("kind")
        context = f"component '{component.name}', connector '{name}'"
        type_element = next((c for c in element if isinstance(c.tag, str)
                             and etree.QName(c).namespace == NS["ssc"]), None)
        if type_element is None:  # SSP 1.0 allows a connector without type: the FMU's type
            variable = component.variable(name, context)
            connector = Connector(name, kind, variable.type, variable.unit)
        else:
            connector = Connector(name, kind, etree.QName(type_element).localname,
                                  type_element.get("unit"))
        if connector.type not in ("Real", "Integer", "Boolean", "String"):
            raise SspUnsupported(f"{context}: connector type ssc:{connector.type} is not "
                                 "supported")
        if kind == "inout":
            raise SspUnsupported(f"{context}: connector kind 'inout' is not supported")
        variable = component.variable(name, context)
        if variable.type != connector.type:
            raise SspError(f"{context}: declared ssc:{connector.type} but the FMU variable is "
                           f"{variable.type}")
        if variable.causality != kind:
            raise SspError(f"{context}: declared kind '{kind}' but the FMU variable's causality "
                           f"is '{variable.causality}'")
        if not self._same_unit(connector.unit, variable.unit, component.units):
            raise SspUnsupported(f"{context}: unit conversion between the connector's unit "
                                 f"'{connector.unit}' and the FMU's '{variable.unit}' is not "
                                 "supported")
        return Connector(name, kind, connector.type, connector.unit or variable.unit)

    def _read_binding(self, component: Component, element) -> ParameterSet:
        context = f"component '{component.name}', parameter binding"
        if element.get("type", PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
            raise SspUnsupported(f"{context}: parameter source type '{element.get('type')}' is "
                                 "not supported (only SSV parameter sets)")
        if element.find(qualified("ssd:ParameterMapping")) is not None:
            raise SspUnsupported(f"{context}: ssd:ParameterMapping (ssm parameter mappings) is "
                                 "not supported")
        if element.get("sourceBase", "SSD") != "SSD":
            raise SspUnsupported(f"{context}: sourceBase='component' is not supported")
        source, inline = element.get("source"), element.find(qualified("ssd:ParameterValues"))
        if source and inline is not None:
            raise SspError(f"{context}: has both a source and inline ssd:ParameterValues")
        if source:
            origin = source
            path = self._resolve(source, context)
            parameter_set = _parse_xml(path, f"{self.path}: {source}").getroot()
        elif inline is not None:
            origin = f"inline in component '{component.name}'"
            parameter_set = next((c for c in inline if isinstance(c.tag, str)), None)
            if parameter_set is None or prefixed(parameter_set) != "ssv:ParameterSet":
                raise SspUnsupported(f"{context}: inline parameter values other than an "
                                     "ssv:ParameterSet are not supported")
        else:
            raise SspError(f"{context}: has neither a source nor inline ssd:ParameterValues")
        validate_against_schema(parameter_set, "ssv", f"parameter set {origin}")
        set_name = parameter_set.get("name")
        context = f"parameter set '{set_name}' ({origin})"
        prefix = element.get("prefix", "")
        values = []
        for parameter in parameter_set.iterfind("ssv:Parameters/ssv:Parameter", NS):
            name = prefix + parameter.get("name")
            value_element = next(c for c in parameter if isinstance(c.tag, str))
            kind = etree.QName(value_element).localname
            if kind not in ("Real", "Integer", "Boolean", "String"):
                raise SspUnsupported(f"{context}: parameter '{name}' of type ssv:{kind} is not "
                                     "supported")
            variable = component.variable(name, context)
            if variable.causality not in ("parameter", "input") or \
                    variable.variability == "constant":
                raise SspError(f"{context}: '{name}' of component '{component.name}' is "
                               f"not a parameter or input (causality {variable.causality})")
            if variable.type != kind:
                raise SspError(f"{context}: '{name}' is given as ssv:{kind} but is "
                               f"{variable.type} in component '{component.name}'")
            unit = value_element.get("unit")
            if not self._same_unit(unit, variable.unit, component.units):
                raise SspUnsupported(f"{context}: '{name}' in '{unit}' needs a unit conversion "
                                     f"to '{variable.unit}', which is not supported")
            values.append((name, kind, _parse_value(kind, value_element.get("value"))))
        return ParameterSet(set_name, origin, tuple(values))

    def _read_connections(self, element) -> list[Connection]:
        connections, fed = [], {}
        for item in (element if element is not None else ()):
            if not isinstance(item.tag, str):
                continue
            start, end = item.get("startElement"), item.get("endElement")
            label = f"connection {start}.{item.get('startConnector')} -> " \
                    f"{end}.{item.get('endConnector')}"
            if start is None or end is None:
                raise SspUnsupported(f"{label}: connections to the system's own connectors are "
                                     "not supported")
            ends = []
            for component_name, connector_name in ((start, item.get("startConnector")),
                                                   (end, item.get("endConnector"))):
                if component_name not in self.components:
                    raise SspError(f"{label}: there is no component named '{component_name}'")
                component = self.components[component_name]
                if connector_name not in component.connectors:
                    detail = "a variable of its FMU, but not declared as a connector" \
                        if connector_name in component.variables else "not a variable of its FMU"
                    raise SspError(f"{label}: component '{component_name}' has no connector "
                                   f"'{connector_name}' ({detail})")
                ends.append(component.connectors[connector_name])
            source, target = ends
            if source.kind not in ("output", "calculatedParameter"):
                raise SspError(f"{label}: the start connector is an {source.kind}, not an output")
            if target.kind != "input":
                raise SspUnsupported(f"{label}: connections into a {target.kind} are not "
                                     "supported (only into inputs)")
            if source.type != target.type or source.type == "String":
                raise SspUnsupported(f"{label}: connecting {source.type} to {target.type} is not "
                                     "supported")
            key = (end, target.name)
            if key in fed:
                raise SspError(f"{label}: input {end}.{target.name} is already fed by {fed[key]}")
            fed[key] = f"{start}.{source.name}"
            factor = offset = None
            transformations = [c for c in item if isinstance(c.tag, str)
                               and etree.QName(c).namespace == NS["ssc"]]
            for transformation in transformations:
                if prefixed(transformation) != "ssc:LinearTransformation":
                    raise SspUnsupported(f"{label}: {prefixed(transformation)} is not supported "
                                         "(only ssc:LinearTransformation)")
                if source.type != "Real":
                    raise SspError(f"{label}: ssc:LinearTransformation on a {source.type} "
                                   "connection")
                factor = float(transformation.get("factor", 1.0))
                offset = float(transformation.get("offset", 0.0))
            fmu_units = {**self.components[start].units, **self.components[end].units}
            if item.get("suppressUnitConversion", "false") not in ("true", "1") and \
                    not self._same_unit(source.unit, target.unit, fmu_units):
                raise SspUnsupported(f"{label}: unit conversion from '{source.unit}' to "
                                     f"'{target.unit}' is not supported")
            connections.append(Connection(start, source.name, end, target.name, factor, offset))
        return connections

    def _read_default_experiment(self, element) -> tuple[float, float | None, float | None]:
        if element is None:
            return 0.0, None, None
        start = float(element.get("startTime", 0.0))
        stop = float(element.get("stopTime")) if element.get("stopTime") is not None else None
        step = None
        for annotation in element.iterfind("ssd:Annotations/ssc:Annotation", NS):
            if annotation.get("type") != OSP_ANNOTATION_TYPE:
                continue  # another tool's annotation: SSP lets tools ignore those
            algorithm = annotation.find(qualified("osp:Algorithm"))
            chosen = [c for c in (algorithm if algorithm is not None else ())
                      if isinstance(c.tag, str)]
            if len(chosen) != 1 or prefixed(chosen[0]) != "osp:FixedStepAlgorithm":
                found = ", ".join(prefixed(c) for c in chosen) or "nothing"
                raise SspUnsupported(f"DefaultExperiment: the {OSP_ANNOTATION_TYPE} annotation "
                                     f"holds {found}; only osp:Algorithm/osp:FixedStepAlgorithm "
                                     "is supported")
            step = float(chosen[0].get("baseStepSize"))
        return start, stop, step

    # -- queries -----------------------------------------------------------------------------
    @property
    def parameter_set_names(self) -> list[str]:
        names = []
        for component in self.components.values():
            names.extend(s.name for s in component.parameter_sets if s.name not in names)
        return names

    def parameter_values(self, parameter_set: str | None = None) -> dict[str, object]:
        """'component.variable' -> value of the chosen set (libcosim's rule, module doc)."""
        if parameter_set is not None and parameter_set not in self.parameter_set_names:
            available = ", ".join(f"'{n}'" for n in self.parameter_set_names) or "none"
            variant = ssd_for_parameter_set(self.path, parameter_set)
            hint = f"; {self.path} binds it in {variant}: SspSystem(path, '{variant}')" \
                if variant != DEFAULT_SSD else ""
            raise SspError(f"unknown parameter set '{parameter_set}' (this system has: "
                           f"{available}){hint}")
        values = {}
        for component in self.components.values():
            chosen = component.parameter_sets[:1] if parameter_set is None else \
                [s for s in component.parameter_sets if s.name == parameter_set]
            for parameter_set_ in chosen:
                for name, _, value in parameter_set_.values:
                    values[f"{component.name}.{name}"] = value
        return values

    @functools.cached_property
    def fed_inputs(self) -> dict[str, str]:
        """'component.input' -> 'component.output' of every connection."""
        return {f"{c.end_component}.{c.end_connector}": f"{c.start_component}.{c.start_connector}"
                for c in self.connections}

    def resolve(self, key: str, context: str) -> tuple[Component, Variable]:
        """The component and variable named by 'component.variable'."""
        owner = max((c for c in self.components if key.startswith(c + ".")), key=len, default=None)
        if owner is None:
            raise SspError(f"{context} '{key}': no component of that name (use "
                           f"'component.variable'; components: {', '.join(self.components)})")
        component = self.components[owner]
        return component, component.variable(key[len(owner) + 1:], context + f" '{key}'")

    # -- running -----------------------------------------------------------------------------
