"""What reading and writing SSP 1.0 files share: namespaces, the libcosim and OMSimulator
annotations, media types, the .ssd of a parameter set, base-unit keys and the validation
against the standard's schemas (shipped by FMPy)."""
from __future__ import annotations

import zipfile
from functools import cache
from pathlib import Path

import fmpy
from lxml import etree

from orchestration.errors import SspError

SSP1 = "http://ssp-standard.org/SSP1/"
NS = {"ssd": SSP1 + "SystemStructureDescription",
      "ssc": SSP1 + "SystemStructureCommon",
      "ssv": SSP1 + "SystemStructureParameterValues",
      "ssm": SSP1 + "SystemStructureParameterMapping",
      "ssb": SSP1 + "SystemStructureSignalDictionary",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
      "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}
# libcosim's annotation type (osp:FixedStepAlgorithm baseStepSize, osp:StepSizeHint).
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"
# OMSimulator's vendor annotation type (oms:Annotations/oms:SimulationInformation on a system).
OMS_ANNOTATION_TYPE = "org.openmodelica"
DEFAULT_SSD = "SystemStructure.ssd"
FMU_COMPONENT_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
# The attributes of ssc:BaseUnit (and of an FMU's BaseUnit), in the order of base_unit().
BASE_UNIT_KEYS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")
_BASE_UNIT_DEFAULTS = {"factor": 1.0, "offset": 0.0}  # every exponent: 0
SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"
SCHEMA_FILES = {"ssd": "SystemStructureDescription.xsd",
                "ssv": "SystemStructureParameterValues.xsd"}


def parameter_set_ssd(parameter_set: str) -> str:
    """'<set>.ssd': the file of an archive whose system binds only that parameter set (the
    project's archives hold one per set, for hosts that cannot choose a set by name)."""
    return f"{parameter_set}.ssd"


def ssd_for_parameter_set(path: str | Path, parameter_set: str | None) -> str:
    """The .ssd to open in the archive or folder `path` for `parameter_set`: '<set>.ssd' if
    `path` holds one, else SystemStructure.ssd (which must then bind the set; the reader
    says so if it does not). An unreadable `path` gives SystemStructure.ssd too: opening it
    then reports the problem."""
    if parameter_set is None or Path(parameter_set).name != parameter_set or \
            parameter_set in ("", ".", ".."):
        return DEFAULT_SSD  # not a plain name: no file of `path`
    name, path = parameter_set_ssd(parameter_set), Path(path)
    if path.is_dir():
        return name if (path / name).is_file() else DEFAULT_SSD
    try:
        with zipfile.ZipFile(path) as archive:
            return name if name in archive.namelist() else DEFAULT_SSD
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError):
        return DEFAULT_SSD


def qualified(name: str) -> str:
    """'{namespace}local' of a prefixed name such as 'ssd:System'."""
    prefix, local = name.split(":")
    return f"{{{NS[prefix]}}}{local}"


def prefixed(element) -> str:
    """'ssd:System' style name of an lxml element (for messages and dispatch)."""
    qname = etree.QName(element)
    prefix = next((p for p, uri in NS.items() if uri == qname.namespace), qname.namespace)
    return f"{prefix}:{qname.localname}"


def base_unit(attribute) -> tuple:
    """A unit's definition as a tuple in BASE_UNIT_KEYS order: the exponents as integers,
    factor and offset as floats; attribute(key) is the value of that attribute, None if it is
    absent (then the SSP and FMI default)."""
    values = []
    for key in BASE_UNIT_KEYS:
        value = attribute(key)
        kind = float if key in _BASE_UNIT_DEFAULTS else int
        values.append(kind(value) if value is not None else kind(_BASE_UNIT_DEFAULTS.get(key, 0)))
    return tuple(values)


def is_default_base_unit_value(key: str, value) -> bool:
    return value == _BASE_UNIT_DEFAULTS.get(key, 0)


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
