"""SSP 1.0 co-simulation master on FMPy's FMI 2.0 Co-Simulation API.

    with SspSystem("build/ssp/auvms_rsiflc.ssp") as system:
        result = system.simulate(parameter_set="paper", stop_time=10.0)
    write_csv(result, "run.csv")

What it reads (any SSP 1.0 archive or unpacked folder, ours or a user's): the FMU components
of the top-level system with their connectors, the connections (optionally with
ssc:LinearTransformation), component ParameterBindings (.ssv files or inline
ssv:ParameterSet, with prefix), the DefaultExperiment (start, stop) and libcosim's step
annotation (ssc:Annotation type="com.opensimulationplatform" holding
osp:Algorithm/osp:FixedStepAlgorithm baseStepSize). Every SSP 1.0 feature it does not
implement (nested systems, system connectors or bindings, signal dictionaries, parameter
mappings, non-FMU or Model-Exchange components, unit conversion, mapping transformations,
Enumeration/Binary types, multi-rate step hints) raises SspUnsupported naming the feature.
Annotations of other tools are ignored, as SSP allows.

Parameter sets follow libcosim (src/cosim/ssp/ssp_loader.cpp): the sets of a system are the
names of the ssv:ParameterSets bound to its components; choosing set "paper" applies, on every
component, each binding whose set is named "paper", in document order; choosing none applies
each component's first binding (libcosim's default set ""). Caller overrides come after that.

Stepping (Jacobi, fixed communication step h, t_k = start + k h):
  instantiate, setupExperiment, parameter set, overrides; enterInitializationMode; exchange
  once per component (so values can travel along a chain of components in initialization
  mode); exitInitializationMode; exchange; record row 0 (time t_0);
  for k = 0 .. n-1: every component does doStep(t_k, h); exchange; record row k+1 (t_{k+1}).
An exchange reads the outputs of every component (one get call per component and type), then
sets every connected input (one set call per component and type). Each row is labelled with
the time its values belong to: the outputs after the step that ended at that time and the
inputs as set for the step that starts there. The order in which components step within one
communication step does not affect the results.
"""
from __future__ import annotations

import ctypes
import math
import shutil
import sys
import tempfile
import time
import zipfile
from collections import deque
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2Boolean, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, fmi2Integer, fmi2Real, fmi2True, fmi2Warning,
                       fmi2ValueReference)
from fmpy.fmi2 import calloc, free
from lxml import etree

SSP1 = "http://ssp-standard.org/SSP1/"
NS = {"ssd": SSP1 + "SystemStructureDescription",
      "ssc": SSP1 + "SystemStructureCommon",
      "ssv": SSP1 + "SystemStructureParameterValues",
      "ssm": SSP1 + "SystemStructureParameterMapping",
      "ssb": SSP1 + "SystemStructureSignalDictionary",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"
DEFAULT_SSD = "SystemStructure.ssd"
FMU_COMPONENT_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
SCHEMA_DIR = Path(__import__("fmpy").__file__).parent / "ssp" / "schema"
SCHEMA_FILES = {"ssd": "SystemStructureDescription.xsd", "ssv": "SystemStructureParameterValues.xsd"}
# Types the master exchanges and records, with their ctypes and numpy types.
EXCHANGED_TYPES = {"Real": (fmi2Real, np.float64), "Integer": (fmi2Integer, np.int32),
                   "Boolean": (fmi2Boolean, np.bool_)}
PROGRESS_INTERVAL_S = 1.0


class SspError(Exception):
    """A problem with an SSP file, the request or the run; the message is one line."""


class SspUnsupported(SspError):
    """The file uses an SSP 1.0 feature this master does not implement."""


class SspSimulationError(SspError):
    """An FMU call failed during the run."""


def _tag(element) -> str:
    """'ssd:System' style name of an lxml element (for messages and dispatch)."""
    qname = etree.QName(element)
    prefix = next((p for p, uri in NS.items() if uri == qname.namespace), qname.namespace)
    return f"{prefix}:{qname.localname}"


def _q(name: str) -> str:
    prefix, local = name.split(":")
    return f"{{{NS[prefix]}}}{local}"


@cache
def _schema(kind: str) -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(SCHEMA_DIR / SCHEMA_FILES[kind])))


def validate_against_schema(element, kind: str, what: str) -> None:
    """Raise SspError unless `element` (tree or element) conforms to the SSP 1.0 schema of
    `kind` ('ssd' or 'ssv'); `what` names the file in the message."""
    schema = _schema(kind)
    document = element if isinstance(element, etree._ElementTree) else etree.ElementTree(element)
    if not schema.validate(document):
        error = schema.error_log.last_error
        raise SspError(f"{what} does not conform to the SSP 1.0 {kind} schema: "
                       f"line {error.line}: {error.message}")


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


class SspSystem:
    """An SSP 1.0 system, read and checked once; simulate() runs it (any number of times)."""

    def __init__(self, path: str | Path, ssd_name: str = DEFAULT_SSD):
        self.path = Path(path)
        self._temp = Path(tempfile.mkdtemp(prefix="auvms-ssp-"))
        try:
            self._root = self._unpack(self.path)
            self.ssd_path = self._root / ssd_name
            if not self.ssd_path.is_file():
                present = sorted(p.name for p in self._root.glob("*.ssd")) or ["none"]
                raise SspError(f"{self.path}: has no {ssd_name} (.ssd files present: "
                               f"{', '.join(present)})")
            self._read_ssd()
        except BaseException:
            self.close()
            raise

    # -- lifetime ----------------------------------------------------------------------------
    def close(self) -> None:
        shutil.rmtree(self._temp, ignore_errors=True)

    def __enter__(self) -> "SspSystem":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- reading -----------------------------------------------------------------------------
    def _unpack(self, path: Path) -> Path:
        if path.is_dir():
            return path
        if not path.is_file():
            raise SspError(f"{path}: no such SSP file or folder")
        try:
            with zipfile.ZipFile(path) as archive:
                archive.extractall(self._temp / "ssp")
        except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError) as error:
            raise SspError(f"{path}: not a readable SSP archive (zip): {error}") from None
        return self._temp / "ssp"

    def _read_ssd(self) -> None:
        what = f"{self.path}: {self.ssd_path.name}"
        tree = _parse_xml(self.ssd_path, what)
        validate_against_schema(tree, "ssd", what)
        root = tree.getroot()
        self.name = root.get("name")
        system = root.find(_q("ssd:System"))
        self.system_name = system.get("name")
        for feature in ("ssd:Connectors", "ssd:ParameterBindings", "ssd:SignalDictionaries"):
            if system.find(_q(feature)) is not None:
                raise SspUnsupported(f"{what}: {feature} on the system itself is not supported "
                                     "(only connectors and bindings of FMU components)")
        self.units = self._read_units(root.find(_q("ssd:Units")))
        self.components: dict[str, Component] = {}
        extracted: dict[Path, Path] = {}
        elements = system.find(_q("ssd:Elements"))
        for element in (elements if elements is not None else ()):
            if not isinstance(element.tag, str):
                continue
            if _tag(element) != "ssd:Component":
                raise SspUnsupported(f"{what}: element '{element.get('name')}' is an "
                                     f"{_tag(element)} (nested systems and signal dictionaries "
                                     "are not supported)")
            component = self._read_component(element, extracted)
            if component.name in self.components:
                raise SspError(f"{what}: two components are named '{component.name}'")
            self.components[component.name] = component
        if not self.components:
            raise SspError(f"{what}: the system has no components")
        self.connections = self._read_connections(system.find(_q("ssd:Connections")))
        self.start_time, self.stop_time, self.step_size = self._read_default_experiment(
            root.find(_q("ssd:DefaultExperiment")))

    @staticmethod
    def _read_units(units_element) -> dict[str, tuple]:
        units = {}
        for unit in (units_element if units_element is not None else ()):
            base = unit.find(_q("ssc:BaseUnit"))
            units[unit.get("name")] = tuple(float(base.get(k, d)) for k, d in (
                ("kg", 0), ("m", 0), ("s", 0), ("A", 0), ("K", 0), ("mol", 0), ("cd", 0),
                ("rad", 0), ("factor", 1), ("offset", 0)))
        return units

    def _same_unit(self, a: str | None, b: str | None, fmu_units: dict[str, tuple]) -> bool:
        if not a or not b or a == b:
            return True
        definitions = {**fmu_units, **self.units}
        return a in definitions and definitions.get(a) == definitions.get(b)

    def _resolve(self, uri: str, context: str) -> Path:
        parsed = urlparse(uri)
        if parsed.scheme not in ("", "file") or parsed.netloc:
            raise SspUnsupported(f"{context}: source '{uri}' is not a relative path in the SSP "
                                 "(URIs with a scheme are not supported)")
        path = (self.ssd_path.parent / unquote(parsed.path)).resolve()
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
            try:
                extracted[fmu_file] = Path(extract(fmu_file, self._temp / f"fmu{len(extracted)}"))
            except (zipfile.BadZipFile, OSError) as error:
                raise SspError(f"{context}: {source} is not a readable FMU: {error}") from None
        unzip_dir = extracted[fmu_file]
        try:
            description = read_model_description(unzip_dir)
        except Exception as error:  # FMPy raises plain Exception for invalid descriptions
            raise SspError(f"{context}: {source} has an invalid modelDescription.xml: "
                           f"{error}") from None
        if description.fmiVersion != "2.0" or description.coSimulation is None:
            raise SspUnsupported(f"{context}: {source} is not an FMI 2.0 Co-Simulation FMU "
                                 f"(FMI {description.fmiVersion})")
        variables = {v.name: Variable(v.name, v.valueReference, v.type, v.causality,
                                      v.variability, v.unit)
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
                hint = annotation.find(_q("osp:StepSizeHint"))
                if hint is not None:
                    component.step_size_hint = float(hint.get("value"))
        return component

    @staticmethod
    def _read_fmu_units(description) -> dict[str, tuple]:
        return {u.name: tuple(float(getattr(u.baseUnit, k)) for k in (
                    "kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset"))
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
        if element.find(_q("ssd:ParameterMapping")) is not None:
            raise SspUnsupported(f"{context}: ssd:ParameterMapping (ssm parameter mappings) is "
                                 "not supported")
        if element.get("sourceBase", "SSD") != "SSD":
            raise SspUnsupported(f"{context}: sourceBase='component' is not supported")
        source, inline = element.get("source"), element.find(_q("ssd:ParameterValues"))
        if source and inline is not None:
            raise SspError(f"{context}: has both a source and inline ssd:ParameterValues")
        if source:
            origin = source
            path = self._resolve(source, context)
            parameter_set = _parse_xml(path, f"{self.path}: {source}").getroot()
        elif inline is not None:
            origin = f"inline in component '{component.name}'"
            parameter_set = next((c for c in inline if isinstance(c.tag, str)), None)
            if parameter_set is None or _tag(parameter_set) != "ssv:ParameterSet":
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
                if _tag(transformation) != "ssc:LinearTransformation":
                    raise SspUnsupported(f"{label}: {_tag(transformation)} is not supported "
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
            algorithm = annotation.find(_q("osp:Algorithm"))
            chosen = [c for c in (algorithm if algorithm is not None else ())
                      if isinstance(c.tag, str)]
            if len(chosen) != 1 or _tag(chosen[0]) != "osp:FixedStepAlgorithm":
                found = ", ".join(_tag(c) for c in chosen) or "nothing"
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
            raise SspError(f"unknown parameter set '{parameter_set}' (this system has: "
                           f"{available})")
        values = {}
        for component in self.components.values():
            chosen = component.parameter_sets[:1] if parameter_set is None else \
                [s for s in component.parameter_sets if s.name == parameter_set]
            for parameter_set_ in chosen:
                for name, _, value in parameter_set_.values:
                    values[f"{component.name}.{name}"] = value
        return values

    def resolve(self, key: str, context: str) -> tuple[Component, Variable]:
        """The component and variable named by 'component.variable'."""
        owner = max((c for c in self.components if key.startswith(c + ".")), key=len, default=None)
        if owner is None:
            raise SspError(f"{context} '{key}': no component of that name (use "
                           f"'component.variable'; components: {', '.join(self.components)})")
        component = self.components[owner]
        return component, component.variable(key[len(owner) + 1:], context + f" '{key}'")

    # -- running -----------------------------------------------------------------------------
    def simulate(self, parameter_set: str | None = None, parameters: dict | None = None,
                 start_time: float | None = None, stop_time: float | None = None,
                 step_size: float | None = None, output_interval: int = 1,
                 record_inputs: bool = False, progress: bool | None = None) -> np.ndarray:
        """Run the system; returns a structured array with a 'time' field and one
        'component.variable' field per output (and per input with record_inputs), one row
        every output_interval steps plus the last. progress=None: a progress line on stderr
        when it is a terminal."""
        start = self.start_time if start_time is None else float(start_time)
        stop = self.stop_time if stop_time is None else stop_time
        step = self.step_size if step_size is None else step_size
        if stop is None:
            raise SspError("no stop time: the SSD's DefaultExperiment has none, give stop_time")
        if step is None:
            raise SspError("no communication step: the SSD has no osp:FixedStepAlgorithm "
                           "annotation, give step_size")
        stop, step = float(stop), float(step)
        if not (math.isfinite(step) and step > 0):
            raise SspError(f"step size {step!r} refused: it must be a finite number > 0")
        if not (math.isfinite(stop) and stop > start):
            raise SspError(f"stop time {stop!r} refused: it must be after the start time {start!r}")
        n_steps = round((stop - start) / step)
        if n_steps < 1 or abs(start + n_steps * step - stop) > 1e-9 * max(1.0, abs(stop)):
            raise SspError(f"stop time {stop!r} is not a whole number of steps of {step!r} "
                           f"after {start!r}")
        if not (isinstance(output_interval, int) and output_interval >= 1):
            raise SspError(f"output_interval {output_interval!r} refused: it must be an "
                           "integer >= 1")
        for component in self.components.values():
            hint = component.step_size_hint
            if hint is not None and not math.isclose(hint, step, rel_tol=1e-12):
                raise SspUnsupported(f"component '{component.name}': osp:StepSizeHint {hint} "
                                     f"differs from the step {step} (multi-rate stepping is not "
                                     "supported)")
        values = self.parameter_values(parameter_set)
        for key, value in (parameters or {}).items():
            component, variable = self.resolve(key, "parameter override")
            if variable.causality not in ("parameter", "input") or \
                    variable.variability == "constant":
                raise SspError(f"parameter override '{key}': not a parameter or input "
                               f"(causality {variable.causality})")
            values[key] = value
        run = _Run(self, start, step, n_steps, output_interval, record_inputs,
                   sys.stderr.isatty() if progress is None else progress)
        return run.execute(values)


class _Run:
    """One simulation: instances, exchange buffers, result table."""

    def __init__(self, system: SspSystem, start: float, step: float, n_steps: int,
                 output_interval: int, record_inputs: bool, progress: bool):
        self.system, self.start, self.step, self.n_steps = system, start, step, n_steps
        self.output_interval, self.progress = output_interval, progress
        self.components = list(system.components.values())
        # The latest warnings and errors each instance logged (for the error message).
        self.messages: dict[str, deque] = {}
        self._callbacks = self._make_callbacks()
        self._layout(record_inputs)

    # -- FMU log messages --------------------------------------------------------------------
    def _make_callbacks(self):
        def logger(component, instance_name, status, category, message):
            name = instance_name.decode(errors="replace") if instance_name else "?"
            text = message.decode(errors="replace") if message else ""
            if status >= 1:
                self.messages.setdefault(name, deque(maxlen=10)).append((status, text))
            if status in (1, 2):  # warning, discard: worth seeing, does not stop the run
                print(f"[ssp] {name}: {['', 'warning', 'discard'][status]}: {text}",
                      file=sys.stderr)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        from fmpy.logging import addLoggerProxy  # formats the variadic FMI log message
        addLoggerProxy(ctypes.byref(callbacks))
        return callbacks

    def _failure(self, component: Component, action: str, error: Exception) -> SspSimulationError:
        errors = [text for status, text in self.messages.get(component.name, []) if status >= 3]
        detail = errors[-1] if errors else str(error)
        return SspSimulationError(f"component '{component.name}' ({component.model_name}) "
                                  f"failed {action}: {' '.join(detail.split())}")

    # -- buffers -----------------------------------------------------------------------------
    def _layout(self, record_inputs: bool) -> None:
        """Per type, all components' outputs live in one ctypes array (each component reads
        into its slice with one call); connected inputs likewise; routing is index arrays."""
        self.outputs = {t: [] for t in EXCHANGED_TYPES}     # type -> [(component, variable)]
        for component in self.components:
            for variable in component.variables.values():
                if variable.causality == "output" and variable.type in EXCHANGED_TYPES:
                    self.outputs[variable.type].append((component, variable))
        position = {t: {(c.name, v.name): i for i, (c, v) in enumerate(entries)}
                    for t, entries in self.outputs.items()}
        self.inputs = {t: [] for t in EXCHANGED_TYPES}      # type -> [(component, variable)]
        routes = {t: [] for t in EXCHANGED_TYPES}           # type -> source index per input
        self.transformed = []                               # (input index, factor, offset)
        for connection in sorted(self.system.connections,
                                 key=lambda c: [x.name for x in self.components].index(
                                     c.end_component)):
            target = self.system.components[connection.end_component]
            variable = target.variables[connection.end_connector]
            kind = variable.type
            self.inputs[kind].append((target, variable))
            routes[kind].append(position[kind][(connection.start_component,
                                                connection.start_connector)])
            if connection.factor is not None:
                self.transformed.append((len(self.inputs[kind]) - 1, connection.factor,
                                         connection.offset))
        self.routes = {t: np.array(r, dtype=np.intp) for t, r in routes.items()}
        self.out_buffers, self.out_views, self.out_calls = self._buffers(self.outputs)
        self.in_buffers, self.in_views, self.in_calls = self._buffers(self.inputs)
        self.route_views = [(self.in_views[kind], self.out_views[kind], route)
                            for kind, route in self.routes.items() if len(route)]
        connected = {(c.name, v.name): i for entries in self.inputs.values()
                     for i, (c, v) in enumerate(entries)}
        columns = [("time", np.float64, None)]
        for component in self.components:
            for variable in component.variables.values():
                if variable.type not in EXCHANGED_TYPES:
                    continue
                if variable.causality == "output":
                    source = ("out", variable.type, position[variable.type][
                        (component.name, variable.name)])
                elif record_inputs and (component.name, variable.name) in connected:
                    source = ("in", variable.type, connected[(component.name, variable.name)])
                else:
                    continue
                columns.append((f"{component.name}.{variable.name}",
                                EXCHANGED_TYPES[variable.type][1], source))
        self.columns = columns
        # Per buffer: which table columns take which buffer entries when a row is recorded.
        self.gather = []
        for side, views in (("out", self.out_views), ("in", self.in_views)):
            for kind in EXCHANGED_TYPES:
                picked = [(i, s[2]) for i, (_, _, s) in enumerate(columns)
                          if s and s[0] == side and s[1] == kind]
                if picked:
                    self.gather.append((views[kind], _index([c for c, _ in picked]),
                                        _index([e for _, e in picked])))

    @staticmethod
    def _buffers(entries_by_type):
        buffers, views, calls = {}, {}, []
        for kind, entries in entries_by_type.items():
            ctype = EXCHANGED_TYPES[kind][0]
            buffer = (ctype * max(1, len(entries)))()
            buffers[kind] = buffer
            views[kind] = np.ctypeslib.as_array(buffer)[:len(entries)]
            start = 0
            while start < len(entries):
                component = entries[start][0]
                end = start
                while end < len(entries) and entries[end][0] is component:
                    end += 1
                count = end - start
                references = (fmi2ValueReference * count)(
                    *[v.value_reference for _, v in entries[start:end]])
                window = (ctype * count).from_buffer(buffer, start * ctypes.sizeof(ctype))
                calls.append((component, kind, references, count, window))
                start = end
        return buffers, views, calls

    # -- the run -----------------------------------------------------------------------------
    def execute(self, values: dict[str, object]) -> np.ndarray:
        self.fmus: dict[str, FMU2Slave] = {}
        n_rows = self.n_steps // self.output_interval + 1 + \
            (1 if self.n_steps % self.output_interval else 0)
        table = np.zeros((n_rows, len(self.columns)), dtype=np.float64)
        initialized = []
        try:
            for component in self.components:
                self.fmus[component.name] = self._instantiate(component)
            self._apply(values)
            for component in self.components:
                self._call(component, "entering initialization mode",
                           self.fmus[component.name].enterInitializationMode)
            self._bind_calls()
            for _ in self.components:
                self._exchange("during initialization")
            for component in self.components:
                self._call(component, "exiting initialization mode",
                           self.fmus[component.name].exitInitializationMode)
                initialized.append(component)
            self._exchange(self.start)
            self._record(table, 0, self.start)
            row, started, shown = 1, time.monotonic(), time.monotonic()
            # Locals: this loop runs once per communication step.
            start, step, n_steps, interval = self.start, self.step, self.n_steps, \
                self.output_interval
            step_calls, exchange, record = self.step_calls, self._exchange, self._record
            for k in range(n_steps):
                t = start + k * step
                for component, do_step, handle in step_calls:
                    status = do_step(handle, t, step, fmi2True)
                    if status > fmi2Warning:
                        raise self._failure(component, f"in the step from t = {t!r} s",
                                            FMICallException("fmi2DoStep", status))
                t_next = start + (k + 1) * step
                exchange(t_next)
                if (k + 1) % interval == 0 or k + 1 == n_steps:
                    record(table, row, t_next)
                    row += 1
                if self.progress and time.monotonic() - shown >= PROGRESS_INTERVAL_S:
                    shown = time.monotonic()
                    self._show_progress(t_next, shown - started)
            if self.progress:
                self._show_progress(self.start + self.n_steps * self.step,
                                    time.monotonic() - started, end="\n")
        finally:
            self._free(initialized)
        return self._to_structured(table)

    def _call(self, component: Component, action: str, function, *args):
        try:
            return function(*args)
        except FMICallException as error:
            raise self._failure(component, action, error) from None

    def _instantiate(self, component: Component) -> FMU2Slave:
        description = component.model_description
        fmu = FMU2Slave(guid=description.guid, unzipDirectory=str(component.unzip_dir),
                        modelIdentifier=description.coSimulation.modelIdentifier,
                        instanceName=component.name)
        try:
            fmu.instantiate(callbacks=self._callbacks)
        except Exception as error:  # FMPy raises plain Exception when instantiation fails
            raise self._failure(component, "to instantiate", error) from None
        self._call(component, "in setupExperiment", fmu.setupExperiment,
                   None, self.start, self.start + self.n_steps * self.step)
        return fmu

    def _apply(self, values: dict[str, object]) -> None:
        """Set parameter values: one call per component and type."""
        grouped: dict[tuple[str, str], list[tuple[int, object]]] = {}
        for key, value in values.items():
            component, variable = self.system.resolve(key, "parameter")
            grouped.setdefault((component.name, variable.type), []).append(
                (variable.value_reference, value))
        setters = {"Real": ("setReal", float), "Integer": ("setInteger", int),
                   "Boolean": ("setBoolean", bool), "String": ("setString", str)}
        for (name, kind), items in grouped.items():
            setter, convert = setters[kind]
            try:
                converted = [convert(v) for _, v in items]
            except (TypeError, ValueError):
                raise SspError(f"component '{name}': a {kind} parameter got a value that is not "
                               f"a {kind}: {[v for _, v in items]}") from None
            self._call(self.system.components[name], "while setting parameters",
                       getattr(self.fmus[name], setter), [r for r, _ in items], converted)

    def _bind_calls(self) -> None:
        """The FMI functions of the stepping loop, bound once: FMPy's ctypes functions (its
        Python wrappers cost a microsecond per call) with their instance and buffers."""
        def bound(name, fmu):
            return getattr(fmu.dll, name)  # the ctypes function FMPy typed
        self.step_calls = [(c, bound("fmi2DoStep", self.fmus[c.name]),
                            self.fmus[c.name].component) for c in self.components]
        self.get_calls, self.set_calls = (
            [(c, f"fmi2{verb}{kind}", bound(f"fmi2{verb}{kind}", self.fmus[c.name]),
              self.fmus[c.name].component, references, count, window)
             for c, kind, references, count, window in calls]
            for verb, calls in (("Get", self.out_calls), ("Set", self.in_calls)))

    def _exchange(self, when: str | float) -> None:
        """Read every output, route it, set every connected input; `when` (a time or a
        phrase) only names the moment in an error message."""
        for component, name, function, handle, references, count, window in self.get_calls:
            status = function(handle, references, count, window)
            if status > fmi2Warning:
                raise self._failure(component, f"reading outputs {_moment(when)}",
                                    FMICallException(name, status))
        for in_view, out_view, route in self.route_views:
            in_view[:] = out_view[route]
        if self.transformed:
            real_in, real_out = self.in_views["Real"], self.out_views["Real"]
            for index, factor, offset in self.transformed:
                real_in[index] = factor * real_out[self.routes["Real"][index]] + offset
        for component, name, function, handle, references, count, window in self.set_calls:
            status = function(handle, references, count, window)
            if status > fmi2Warning:
                raise self._failure(component, f"setting inputs {_moment(when)}",
                                    FMICallException(name, status))

    def _record(self, table: np.ndarray, row: int, t: float) -> None:
        table[row, 0] = t
        for view, columns, entries in self.gather:
            table[row, columns] = view[entries]

    def _show_progress(self, t: float, elapsed: float, end: str = "") -> None:
        total = self.n_steps * self.step
        done = t - self.start
        rate = f", {done / elapsed:.2f}x real time" if elapsed > 0 else ""
        print(f"\r[ssp] {self.system.name}: t = {t:.2f} s of {self.start + total:.2f} s "
              f"({100 * done / total:.0f} %){rate}", end=end, file=sys.stderr, flush=True)

    def _free(self, initialized: list[Component]) -> None:
        for component in initialized:
            try:
                self.fmus[component.name].terminate()
            except FMICallException:
                pass  # the run already failed or ends here; freeing below still matters
        for fmu in self.fmus.values():
            fmu.freeInstance()

    def _to_structured(self, table: np.ndarray) -> np.ndarray:
        result = np.empty(len(table), dtype=[(name, dtype) for name, dtype, _ in self.columns])
        for index, (name, dtype, _) in enumerate(self.columns):
            result[name] = table[:, index].astype(dtype)
        return result


def _index(positions: list[int]) -> slice | np.ndarray:
    """A slice where the positions are consecutive (numpy copies a slice several times faster
    than it gathers an index array), the index array otherwise."""
    if positions == list(range(positions[0], positions[0] + len(positions))):
        return slice(positions[0], positions[0] + len(positions))
    return np.array(positions)


def _moment(when: str | float) -> str:
    return when if isinstance(when, str) else f"at t = {when!r} s"


def simulate_ssp(path: str | Path, ssd_name: str = DEFAULT_SSD, **options) -> np.ndarray:
    """Read `path` (.ssp or folder) and run it once; options as SspSystem.simulate."""
    with SspSystem(path, ssd_name) as system:
        return system.simulate(**options)


def write_csv(result: np.ndarray, path: str | Path) -> None:
    """Write a result of simulate() as CSV: a header of field names, floats in their shortest
    round-trip form (repr: they read back bit for bit), integers and booleans as digits."""
    names = result.dtype.names
    columns = [result[name].astype(np.int64) if result.dtype[name].kind in "biu"
               else result[name] for name in names]
    lines = [",".join(names)]
    lines += [",".join(map(repr, row)) for row in zip(*(c.tolist() for c in columns))]
    Path(path).write_text("\n".join(lines) + "\n")
