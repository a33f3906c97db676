"""SSP systems (orchestration/ssp/builder.py) and the SSP reader and master
(orchestration/ssp/reader.py, master.py).

The master is exercised on archives written by the builder from the real plant and stand-in
trajectory and controller FMUs (built here, in a temporary folder, with the interface of
docs/interfaces.md), so that the master's tests do not depend on the real controllers; the
real archives are checked too.
"""
from __future__ import annotations

import io
import math
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import zipfile
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from lxml import etree

from auvmslib.interface import (CONFIGURATIONS, CONNECTIONS, CONTROLLERS, PARAMETER_SETS,
                                system_components)
from auvmslib.plant import PlantSettings
from cli_helpers import rezip
from native_systems import libcosim_values
from orchestration import build, interrupt
from orchestration.errors import SspBuildError, SspError, SspSimulationError, SspUnsupported
from orchestration.paths import PARAMETER_SET_DIR, ssp_path
from orchestration.ssp import archive, builder, master, stepper
from orchestration.ssp.format import NS, ssd_for_parameter_set, validate_against_schema
from orchestration.ssp.master import simulate, simulate_ssp
from orchestration.ssp.reader import SspSystem, Variable, typed_value
from orchestration.ssp.results import write_csv

PROJECT_ROOT = Path(__file__).resolve().parent.parent

STUB_TRAJECTORY = '''
import math
from auvmsfmi.slave import AuvmsSlave
from auvmslib.interface import parameter_variable, signal_variables
from auvmslib.signals import TRAJECTORY_OUTPUTS

class StubTrajectory(AuvmsSlave):
    """Stand-in for TaskTrajectory: a slow drift with a wobble."""
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for spec in signal_variables(TRAJECTORY_OUTPUTS, "output"):
            self.declare(spec)
        self.declare(parameter_variable("profile", 1))
    def initial_outputs(self):
        return self._motion(self.start_time)
    def step(self, t, h):
        return self._motion(t + h)
    def _motion(self, t):  # (xd, yd, vxd, vyd, axd, ayd)
        return (2.5 + 0.05 * t, 0.5 + 0.1 * math.sin(t), 0.05, 0.1 * math.cos(t), 0.0,
                -0.1 * math.sin(t))
'''

STUB_CONTROLLER = '''
from auvmsfmi.slave import AuvmsSlave
from auvmslib.control import NOMINAL_MODEL_PARAMETERS
from auvmslib.interface import parameter_variable, signal_variables
from auvmslib.parameters import PlantParameters
from auvmslib.signals import CONTROLLER_INPUTS, CONTROLLER_OUTPUTS

class StubController(AuvmsSlave):
    """Stand-in with the controllers' interface (the contract's nominal-model parameters
    included): a PD law on the vehicle position."""
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for spec in (*signal_variables(CONTROLLER_INPUTS, "input"),
                     *signal_variables(CONTROLLER_OUTPUTS, "output"),
                     parameter_variable("model_scale", 1.0, "1"),
                     parameter_variable("kp", 40.0, "N/m"),
                     parameter_variable("fail_from", 1e9, "s"),
                     *(parameter_variable(name, float(getattr(PlantParameters(), name)))
                       for name in NOMINAL_MODEL_PARAMETERS)):
            self.declare(spec)
    def initial_outputs(self):
        return self._control()
    def step(self, t, h):
        if t >= self.values["fail_from"]:
            self.fail(f"stand-in failure requested from t = {self.values['fail_from']}")
        return self._control()
    def _control(self):
        v = self.values
        ee_x, ee_y = v["x_m"] + 0.933, v["y_m"] + 0.65
        fx = v["model_scale"] * (v["kp"] * (v["xd"] - ee_x) - 60 * v["u_m"])
        fy = v["model_scale"] * (v["kp"] * (v["yd"] - ee_y) - 60 * v["v_m"])
        outputs = {"thrust_cmd_1": fx / 2, "thrust_cmd_2": fx / 2, "thrust_cmd_3": fy / 2,
                   "thrust_cmd_4": fy / 2, "tau_cmd_1": -0.5 * v["dq1_m"],
                   "tau_cmd_2": -0.5 * v["dq2_m"], "fx_task": fx, "fy_task": fy,
                   "ee_x_m": ee_x, "ee_y_m": ee_y}
        return tuple(outputs.get(name, 0.0) for name in self.output_names)
'''


def _build_stub(source: str, name: str, directory: Path) -> Path:
    """Build a stand-in FMU the way orchestration/build.py builds ours (separate process)."""
    script = directory / f"{name}.py"
    script.write_text(textwrap.dedent(source))
    packages = [str(p) for p in build.BUNDLED_PACKAGES]
    result = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script),
                             "-d", str(directory), *packages], capture_output=True, text=True,
                            env={"PYTHONPATH": str(PROJECT_ROOT / "fmus" / "common"),
                                 "PATH": "/usr/bin:/bin"})
    assert result.returncode == 0, result.stdout + result.stderr
    fmu = directory / f"{name}.fmu"
    build._install_shim(fmu, build.build_shim())  # refusals become fmi2Error, as in ours
    return fmu


@pytest.fixture(scope="session")
def stub_fmus(plant_fmu, tmp_path_factory) -> dict[str, Path]:
    directory = tmp_path_factory.mktemp("stub_fmus")
    return {"trajectory": _build_stub(STUB_TRAJECTORY, "StubTrajectory", directory),
            "controller": _build_stub(STUB_CONTROLLER, "StubController", directory),
            "plant": plant_fmu}


@pytest.fixture(scope="session")
def stub_ssp(stub_fmus, tmp_path_factory) -> Path:
    target = tmp_path_factory.mktemp("stub_ssp") / "auvms_stub.ssp"
    return builder.write_ssp(target, "auvms_stub", "stand-in system", stub_fmus)


def _bind_both_sets(ssd: str) -> str:
    """SystemStructure.ssd text whose components bind their nominal set before their paper
    set: the layout of an archive whose host chooses the set by name (the builder binds one
    set per .ssd)."""
    def both(match):
        indent, paper = match.group(1), match.group(2)
        nominal = paper.replace(".paper.ssv", ".nominal.ssv").replace("'paper'", "'nominal'")
        return f"{indent}{nominal}{indent}{paper}"
    text, count = re.subn(r'(\n *)(<ssd:ParameterBinding source="resources/\w+\.paper\.ssv" '
                          r'description="parameter set \'paper\'"/>)', both, ssd)
    assert count == 2, ssd
    return text


@pytest.fixture(scope="session")
def two_set_ssp(stub_ssp, tmp_path_factory) -> Path:
    """The stand-in archive with _bind_both_sets applied to its SystemStructure.ssd."""
    target = tmp_path_factory.mktemp("two_set_ssp") / "auvms_stub.ssp"
    with zipfile.ZipFile(stub_ssp) as source, zipfile.ZipFile(target, "w") as copy:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "SystemStructure.ssd":
                data = _bind_both_sets(data.decode()).encode()
            copy.writestr(item, data)
    return target


@pytest.fixture
def unpacked(two_set_ssp, tmp_path) -> Path:
    """An unpacked copy of the two-set stand-in archive, for tests that edit its files."""
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(two_set_ssp) as archive:
        archive.extractall(folder)
    return folder


def _edit_ssd(folder: Path, old: str, new: str, name: str = "SystemStructure.ssd") -> None:
    path = folder / name
    text = path.read_text()
    assert old in text, f"{old!r} not in {name}"
    path.write_text(text.replace(old, new, 1))


# -- the generated files -----------------------------------------------------------------------
def _archive_xml(archive: zipfile.ZipFile, suffix: str):
    return [(n, etree.fromstring(archive.read(n))) for n in archive.namelist()
            if n.endswith(suffix)]


def test_every_ssd_and_ssv_validates_and_the_archive_holds_what_it_references(stub_ssp):
    with zipfile.ZipFile(stub_ssp) as archive:
        names = set(archive.namelist())
        ssds = _archive_xml(archive, ".ssd")
        ssvs = _archive_xml(archive, ".ssv")
    assert [n for n, _ in ssds] == ["SystemStructure.ssd",
                                   *(f"{s}.ssd" for s in PARAMETER_SETS)]
    assert sorted(n for n, _ in ssvs) == sorted(f"resources/{c}.{s}.ssv" for s in PARAMETER_SETS
                                                for c in ("controller", "plant"))
    for name, root in ssds:
        validate_against_schema(root, "ssd", name)
        referenced = {e.get("source") for e in root.iter(f"{{{NS['ssd']}}}Component",
                                                         f"{{{NS['ssd']}}}ParameterBinding")}
        assert referenced <= names, f"{name} references {referenced - names}"
    for name, root in ssvs:
        validate_against_schema(root, "ssv", name)
    assert names == {"SystemStructure.ssd", *(f"{s}.ssd" for s in PARAMETER_SETS),
                     *(n for n, _ in ssvs), "resources/StubTrajectory.fmu",
                     "resources/StubController.fmu", "resources/AuvmsPlant.fmu"}


def test_the_ssd_has_the_contract_connections_units_and_libcosim_step_annotation(stub_ssp):
    with zipfile.ZipFile(stub_ssp) as archive:
        root = etree.fromstring(archive.read("SystemStructure.ssd"))
    # libcosim reads the file with literal prefixes (boost property_tree, no namespaces), and
    # OMSimulator its own annotation's.
    assert root.nsmap == {p: NS[p] for p in ("ssd", "ssc", "ssv", "osp", "oms")}
    connections = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
                    c.get("endConnector")) for c in root.iterfind(".//ssd:Connection", NS)}
    assert connections == set(CONNECTIONS) and len(connections) == 22
    step = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation"
                     "[@type='com.opensimulationplatform']/osp:Algorithm/"
                     "osp:FixedStepAlgorithm", NS)
    assert float(step.get("baseStepSize")) == 0.01
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert (float(experiment.get("startTime")), float(experiment.get("stopTime"))) == (0, 180)
    units = {u.get("name"): u.find("ssc:BaseUnit", NS).attrib
             for u in root.iterfind("ssd:Units/ssc:Unit", NS)}
    assert units["N.m"] == {"kg": "1", "m": "2", "s": "-2"}
    plant = root.find(".//ssd:Component[@name='plant']", NS)
    x_m = plant.find("ssd:Connectors/ssd:Connector[@name='x_m']", NS)
    assert x_m.get("kind") == "output" and x_m.find("ssc:Real", NS).get("unit") == "m"
    noise = plant.find("ssd:Connectors/ssd:Connector[@name='noise_enabled']", NS)
    assert noise.get("kind") == "parameter" and noise.find("ssc:Boolean", NS) is not None
    used = {c.find("*").get("unit") for c in root.iterfind(".//ssd:Connector", NS)} - {None}
    assert used == set(units)
    bindings = [b.get("source") for b in plant.iterfind(".//ssd:ParameterBinding", NS)]
    assert bindings == ["resources/plant.paper.ssv"]


@pytest.mark.parametrize("ssd, name, parameter_set", [
    ("SystemStructure.ssd", "auvms_stub", "paper"),
    ("paper.ssd", "auvms_stub_paper", "paper"),
    ("nominal.ssd", "auvms_stub_nominal", "nominal")])
def test_each_ssd_binds_one_set_with_what_every_engine_needs(stub_ssp, ssd, name,
                                                             parameter_set):
    """One set per description, distinct description names (OMSimulator's Python API keys its
    variants by them), explicit component types (it drops components without), OMSimulator's
    system annotation as the system's first annotation (the only one it reads), libcosim's
    step in DefaultExperiment, nothing on the components (OMSimulator refuses that)."""
    with zipfile.ZipFile(stub_ssp) as archive:
        root = etree.fromstring(archive.read(ssd))
    assert root.get("name") == name
    system = root.find("ssd:System", NS)
    assert system.get("name") == "auvms_stub"
    components = system.findall("ssd:Elements/ssd:Component", NS)
    assert [c.get("type") for c in components] == ["application/x-fmu-sharedlibrary"] * 3
    assert [b.get("source") for b in system.iterfind(".//ssd:ParameterBinding", NS)] == \
        [f"resources/controller.{parameter_set}.ssv", f"resources/plant.{parameter_set}.ssv"]
    assert all(c.find("ssd:Annotations", NS) is None for c in components)
    assert [etree.QName(e).localname for e in system] == ["Elements", "Connections",
                                                          "Annotations"]
    first = system.find("ssd:Annotations", NS)[0]
    assert first.get("type") == "org.openmodelica"
    master = first.find("oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", NS)
    assert master.attrib == {"description": "oms-ma", "stepSize": "0.01",
                             "relativeTolerance": "1e-06"}
    assert root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                     "osp:FixedStepAlgorithm", NS).get("baseStepSize") == "0.01"
    with SspSystem(stub_ssp, ssd) as system_read:      # the SSP 1.0 schema accepts it all
        assert system_read.parameter_set_names == [parameter_set]
        assert system_read.step_size == 0.01


def _parameter_set(name: str) -> dict[str, object]:
    root = etree.parse(str(PARAMETER_SET_DIR / name)).getroot()
    values = {}
    for parameter in root.iterfind("ssv:Parameters/ssv:Parameter", NS):
        element = parameter[0]
        kind, text = etree.QName(element).localname, element.get("value")
        values[parameter.get("name")] = float(text) if kind == "Real" else \
            int(text) if kind == "Integer" else text == "true"
    return values


def test_parameter_sets_hold_the_scenarios_of_parameters_md():
    nominal, paper = _parameter_set("plant.nominal.ssv"), _parameter_set("plant.paper.ssv")
    assert nominal.keys() == paper.keys()
    initial = {f.name: f.default for f in fields(PlantSettings)
               if f.name in ("x0", "y0", "psi0", "q1_0", "q2_0")}
    assert {k: nominal[k] for k in initial} == initial == {k: paper[k] for k in initial}
    assert paper["current_x"] == 0.2 and paper["current_y"] == 0.1
    assert [paper[f"dist_{a}"] for a in ("X", "Y", "N", "tau1", "tau2")] == \
        [10, 5, 0.5, 0.2, 0.1]
    assert paper["noise_enabled"] is True and paper["noise_seed"] == 1
    assert (paper["noise_pos_mean"], paper["noise_pos_std"]) == (0.01, 0.01)
    assert paper["noise_ang_std"] == math.radians(0.2)
    assert not nominal["noise_enabled"] and nominal["current_x"] == nominal["dist_X"] == 0
    assert _parameter_set("controller.nominal.ssv") == {"model_scale": 1.0}
    assert _parameter_set("controller.paper.ssv") == {"model_scale": 0.8}


def test_the_archive_is_rebuilt_only_when_an_input_changed(stub_fmus, tmp_path):
    first = builder.write_ssp(tmp_path / "a.ssp", "auvms_stub", "x", stub_fmus).read_bytes()
    second = builder.write_ssp(tmp_path / "b.ssp", "auvms_stub", "x", stub_fmus).read_bytes()
    assert first == second  # deterministic, so the digest stamp is meaningful
    sets = tmp_path / "sets"
    shutil.copytree(PARAMETER_SET_DIR, sets)
    before = builder.input_digest(stub_fmus, sets)
    (sets / "controller.paper.ssv").write_text(
        (sets / "controller.paper.ssv").read_text().replace('"0.8"', '"0.7"'))
    assert builder.input_digest(stub_fmus, sets) != before


def test_a_parameter_set_naming_an_unknown_parameter_is_refused_at_build(stub_fmus, tmp_path):
    sets = tmp_path / "sets"
    shutil.copytree(PARAMETER_SET_DIR, sets)
    path = sets / "controller.paper.ssv"
    path.write_text(path.read_text().replace('name="model_scale"', 'name="model_scael"'))
    with pytest.raises(SspBuildError, match="'model_scael' is not a Real parameter"):
        builder.write_ssp(tmp_path / "x.ssp", "auvms_stub", "x", stub_fmus, sets)


def test_the_native_fmus_are_a_variant_with_archives_of_their_own():
    assert builder.NATIVE.fmu_dir == PROJECT_ROOT / "build" / "fmus" / "native"
    assert builder.NATIVE.system_name("pid") == "auvms_pid_native"
    assert builder.NATIVE.fmus("pid")["controller"].name == "PidController.fmu"
    assert builder.PYTHONFMU.system_name("pid") == "auvms_pid"
    assert builder.build_ssps.__defaults__[-1] == (builder.PYTHONFMU, builder.NATIVE)


def _copy_fmus(models, directory: Path) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    for model in models:
        shutil.copy(builder.PYTHONFMU.fmu_dir / f"{model}.fmu", directory)
    return directory


def test_a_variant_of_the_fmus_gets_archives_built_and_rebuilt_when_stale(tmp_path, capsys):
    """build_ssps builds the first variant's archives and those of every further variant
    whose FMUs of a system are built (the native FMUs, once they exist). Here: copies of the
    pythonfmu FMUs, all of them ('copy') and those of the RSIFLC system only ('part')."""
    every = {c.model.name for law in CONTROLLERS for c in system_components(law)}
    copy = builder.FmuVariant("copy", _copy_fmus(every, tmp_path / "copy"))
    rsiflc = {c.model.name for c in system_components("rsiflc")}
    part = builder.FmuVariant("part", _copy_fmus(rsiflc, tmp_path / "part"))
    empty = builder.FmuVariant("none", tmp_path / "none")
    ssp_dir = tmp_path / "ssp"
    built = builder.build_ssps(directory=ssp_dir, variants=(copy, part, empty))
    assert [p.name for p in built] == [*(f"auvms_{c}_copy.ssp" for c in CONFIGURATIONS),
                                       "auvms_rsiflc_part.ssp"]
    log = capsys.readouterr().err
    assert "[build] auvms_rsiflc_part.ssp" in log
    assert f"[build] auvms_cflc_part.ssp skipped: CflcController.fmu not built in " \
           f"{part.fmu_dir}" in log and "none" not in log    # a variant not built is quiet
    with zipfile.ZipFile(ssp_dir / "auvms_rsiflc_part.ssp") as archive:
        names = {n: etree.fromstring(archive.read(n)).get("name")
                 for n in ("SystemStructure.ssd", "paper.ssd", "nominal.ssd")}
        fmu = archive.read("resources/RsiflcController.fmu")
    assert names == {"SystemStructure.ssd": "auvms_rsiflc_part",
                     "paper.ssd": "auvms_rsiflc_part_paper",
                     "nominal.ssd": "auvms_rsiflc_part_nominal"}
    assert fmu == (part.fmu_dir / "RsiflcController.fmu").read_bytes()
    # up to date: nothing is written again
    stamps = {p: p.stat().st_mtime_ns for p in ssp_dir.iterdir()}
    builder.build_ssps(directory=ssp_dir, variants=(copy, part, empty))
    assert [line for line in capsys.readouterr().err.splitlines() if "skipped" not in line] == []
    assert {p: p.stat().st_mtime_ns for p in ssp_dir.iterdir()} == stamps
    # a changed FMU: its variant's archive of that system only
    changed = part.fmu_dir / "RsiflcController.fmu"
    with zipfile.ZipFile(changed, "a") as fmu_file:
        fmu_file.writestr("documentation/changed.txt", "a changed FMU")
    builder.build_ssps(directory=ssp_dir, variants=(copy, part, empty), quiet=True)
    assert [p.name for p in ssp_dir.glob("*.ssp") if p.stat().st_mtime_ns != stamps[p]] == \
        ["auvms_rsiflc_part.ssp"]
    with pytest.raises(SspBuildError, match=r"auvms_pid_part.ssp needs FMUs that are not "
                                            r"built: .*part/PidController.fmu"):
        builder.build_ssp("pid", part, ssp_dir)


def test_an_archive_of_a_variant_runs_like_the_original(tmp_path):
    copy = builder.FmuVariant("copy", _copy_fmus(
        {c.model.name for c in system_components("pid")}, tmp_path / "copy"))
    archive = builder.build_ssp("pid", copy, tmp_path, quiet=True)
    results = []
    for path in (archive, builder.build_ssp("pid", builder.PYTHONFMU, tmp_path, quiet=True)):
        with SspSystem(path, "nominal.ssd") as system:
            results.append(simulate(system, stop_time=0.5, progress=False))
    assert results[0].dtype == results[1].dtype
    assert all(np.array_equal(results[0][n], results[1][n]) for n in results[0].dtype.names)


@pytest.mark.parametrize("controller", sorted(CONTROLLERS))
def test_the_real_archives_validate(controller, tmp_path):
    for component in system_components(controller):
        if build.is_stale(component.model.name):
            build.build_fmu(component.model.name)
    target = builder.write_ssp(tmp_path / f"auvms_{controller}.ssp", f"auvms_{controller}", "x",
                               builder.system_fmus(controller))
    for ssd, sets in (("SystemStructure.ssd", ["paper"]),
                      *((f"{s}.ssd", [s]) for s in PARAMETER_SETS)):
        with SspSystem(target, ssd) as system:
            assert system.parameter_set_names == sets
            assert system.step_size == 0.01 and system.stop_time == 180.0


# -- the master ---------------------------------------------------------------------------------
def _hand_loop(fmus: dict[str, Path], parameters: dict[str, dict], stop: float, h: float):
    """The documented scheme written out plainly: FMPy's per-variable API, no SSP."""
    slaves, descriptions = {}, {}
    for name, path in fmus.items():
        description = read_model_description(path)
        slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(path),
                          modelIdentifier=description.coSimulation.modelIdentifier,
                          instanceName=name)
        slave.instantiate()
        slave.setupExperiment(startTime=0.0, stopTime=stop)
        variables = {v.name: v for v in description.modelVariables}
        for key, value in parameters.get(name, {}).items():
            setter = {"Real": slave.setReal, "Integer": slave.setInteger,
                      "Boolean": slave.setBoolean}[variables[key].type]
            setter([variables[key].valueReference], [value])
        slaves[name], descriptions[name] = slave, variables

    def vr(component, name):
        return [descriptions[component][name].valueReference]

    def exchange():
        values = [slaves[s].getReal(vr(s, a))[0] for s, a, _, _ in CONNECTIONS]
        for (_, _, e, b), value in zip(CONNECTIONS, values):
            slaves[e].setReal(vr(e, b), [value])

    def row(t):
        return [t] + [slaves[c].getReal([v.valueReference])[0]
                      for c in fmus for v in descriptions[c].values()
                      if v.causality == "output" and v.type == "Real"]

    for slave in slaves.values():
        slave.enterInitializationMode()
    for _ in slaves:
        exchange()
    for slave in slaves.values():
        slave.exitInitializationMode()
    exchange()
    rows, n = [row(0.0)], round(stop / h)
    for k in range(n):
        for slave in slaves.values():
            slave.doStep(k * h, h)
        exchange()
        rows.append(row((k + 1) * h))
    for slave in slaves.values():
        slave.terminate()
        slave.freeInstance()
    return np.array(rows)


def test_master_equals_a_hand_written_loop_bit_for_bit(stub_ssp, stub_fmus):
    with SspSystem(stub_ssp) as system:
        result = simulate(system, parameter_set="paper", stop_time=1.0, progress=False)
    paper = {"plant": _parameter_set("plant.paper.ssv"),
             "controller": _parameter_set("controller.paper.ssv")}
    expected = _hand_loop(stub_fmus, paper, 1.0, 0.01)
    real_fields = [n for n in result.dtype.names if result.dtype[n].kind == "f"]
    assert len(real_fields) == expected.shape[1]
    assert np.array_equal(np.column_stack([result[n] for n in real_fields]), expected)
    # Labelled with the time its values belong to: row k is t = k h, starting at the
    # initial state (FMPy's simulate_ssp labels one step early).
    assert np.array_equal(result["time"], np.arange(101) * 0.01)
    assert result["plant.x"][0] == PlantSettings().x0
    assert result["trajectory.xd"][50] == 2.5 + 0.05 * 0.5
    assert np.ptp(result["plant.x_m"]) > 1e-3   # the loop does move the vehicle


def test_parameter_sets_are_chosen_by_name_like_libcosim(two_set_ssp):
    with SspSystem(two_set_ssp) as system:
        assert system.parameter_set_names == ["nominal", "paper"]
        assert system.parameter_values()["plant.current_x"] == 0.0          # first binding
        paper = system.parameter_values("paper")
        assert paper["plant.current_x"] == 0.2 and paper["controller.model_scale"] == 0.8
        assert paper["plant.noise_enabled"] is True and paper["plant.noise_seed"] == 1
        with pytest.raises(SspError, match=r"unknown parameter set 'papr' \(this system has: "
                                           r"'nominal', 'paper'\)"):
            simulate(system, parameter_set="papr", stop_time=0.02)
    with SspSystem(two_set_ssp, ssd_name="paper.ssd") as variant:
        assert variant.parameter_set_names == ["paper"]
        assert variant.parameter_values()["plant.current_y"] == 0.1


def test_a_set_bound_only_in_its_own_ssd_is_found_there(stub_ssp, tmp_path):
    assert ssd_for_parameter_set(stub_ssp, "nominal") == "nominal.ssd"
    assert ssd_for_parameter_set(stub_ssp, None) == "SystemStructure.ssd"
    for name in ("inline", "../nominal", ""):
        assert ssd_for_parameter_set(stub_ssp, name) == "SystemStructure.ssd"
    assert ssd_for_parameter_set(tmp_path / "absent.ssp", "nominal") == "SystemStructure.ssd"
    with SspSystem(stub_ssp) as system:
        with pytest.raises(SspError, match=r"^unknown parameter set 'nominal' \(this system has: "
                                           r"'paper'\); .*auvms_stub.ssp binds it in "
                                           r"nominal.ssd: SspSystem\(path, 'nominal.ssd'\)$"):
            simulate(system, parameter_set="nominal", stop_time=0.02)
    with SspSystem(stub_ssp, ssd_for_parameter_set(stub_ssp, "nominal")) as system:
        assert system.parameter_values("nominal")["plant.current_x"] == 0.0


def _short_run(path, **options) -> np.ndarray:
    with SspSystem(path) as system:
        return simulate(system, stop_time=0.02, progress=False, **options)


def test_parameter_sets_and_overrides_reach_the_fmus(two_set_ssp, stub_fmus):
    nominal = _short_run(two_set_ssp)
    paper = _short_run(two_set_ssp, parameter_set="paper")
    override = _short_run(two_set_ssp, parameter_set="paper",
                         parameters={"plant.x0": 1.0, "controller.model_scale": 0.5})
    # x0 moves the recorded true state; noise and current change the measurements.
    assert nominal["plant.x"][0] == PlantSettings().x0 and override["plant.x"][0] == 1.0
    assert nominal["plant.x_m"][-1] != paper["plant.x_m"][-1]
    assert override["controller.fx_task"][1] != paper["controller.fx_task"][1]
    # current_x read back from the FMU itself, set exactly as the master sets it
    with SspSystem(two_set_ssp) as system:
        values = system.parameter_values("paper")
    description = read_model_description(stub_fmus["plant"])
    reference = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(stub_fmus["plant"]),
                      modelIdentifier="AuvmsPlant", instanceName="readback")
    slave.instantiate()
    slave.setReal([reference["current_x"]], [values["plant.current_x"]])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()  # values can be read from here on (FMI 2.0)
    assert slave.getReal([reference["current_x"]]) == [0.2]
    slave.freeInstance()


def test_output_interval_inputs_and_csv(stub_ssp, tmp_path):
    with SspSystem(stub_ssp) as system:
        every = simulate(system, stop_time=0.1, progress=False, record_inputs=True)
        thinned = simulate(system, stop_time=0.1, progress=False, output_interval=3)
    assert np.allclose(thinned["time"], [0, 0.03, 0.06, 0.09, 0.1])
    assert np.array_equal(thinned["plant.x"], every["plant.x"][[0, 3, 6, 9, 10]])
    assert "plant.thrust_cmd_1" in every.dtype.names and "plant.thrust_cmd_1" not in \
        thinned.dtype.names
    assert np.array_equal(every["plant.thrust_cmd_1"], every["controller.thrust_cmd_1"])
    assert every.dtype["plant.x"] == np.float64
    write_csv(every, tmp_path / "run.csv")
    back = np.genfromtxt(tmp_path / "run.csv", delimiter=",", names=True, deletechars="")
    assert back.dtype.names == every.dtype.names
    assert np.array_equal(back["plant.x_m"], every["plant.x_m"])


def test_linear_transformation_on_a_connection(unpacked):
    _edit_ssd(unpacked, 'startConnector="thrust_cmd_1" endElement="plant" '
                        'endConnector="thrust_cmd_1"/>',
              'startConnector="thrust_cmd_1" endElement="plant" endConnector="thrust_cmd_1">'
              '<ssc:LinearTransformation factor="2" offset="0.5"/></ssd:Connection>')
    result = simulate_ssp(unpacked, stop_time=0.05, progress=False, record_inputs=True)
    assert np.array_equal(result["plant.thrust_cmd_1"],
                          2 * result["controller.thrust_cmd_1"] + 0.5)


def test_inline_parameter_values_with_a_prefix(unpacked):
    _edit_ssd(unpacked, '<ssd:ParameterBinding source="resources/plant.paper.ssv" '
                        'description="parameter set \'paper\'"/>',
              '<ssd:ParameterBinding source="resources/plant.paper.ssv"/>'
              '<ssd:ParameterBinding prefix="noise_"><ssd:ParameterValues>'
              '<ssv:ParameterSet version="1.0" name="inline"><ssv:Parameters>'
              '<ssv:Parameter name="seed"><ssv:Integer value="7"/></ssv:Parameter>'
              '</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>'
              '</ssd:ParameterBinding>')
    with SspSystem(unpacked) as system:
        assert system.parameter_set_names == ["nominal", "paper", "inline"]
        assert system.parameter_values("inline") == {"plant.noise_seed": 7}


def test_progress_line_on_request_only(stub_ssp, capsys):
    with SspSystem(stub_ssp) as system:
        simulate(system, stop_time=0.02, progress=True)
        shown = capsys.readouterr().err
        simulate(system, stop_time=0.02, progress=False)
        quiet = capsys.readouterr().err
    assert re.fullmatch(r"\r\[ssp\] auvms_stub: t = 0.02 s of 0.02 s \(100 %\)"
                        r"(, [0-9.]+x real time)?\n", shown)
    assert quiet == ""


@pytest.mark.parametrize("ssd, parameter_set", [("SystemStructure.ssd", None),
                                                ("paper.ssd", "paper")])
def test_libcosim_runs_the_same_parameter_set_as_the_master(unpacked, ssd, parameter_set):
    theirs = libcosim_values(unpacked, ssd, steps=5,
                             components={"plant": "AuvmsPlant", "controller": "StubController"},
                             causalities=("output", "parameter"))
    with SspSystem(unpacked) as system:
        ours = simulate(system, parameter_set=parameter_set, stop_time=0.05, progress=False)[-1]
        values = system.parameter_values(parameter_set)
    assert theirs["plant.current_x"] == values["plant.current_x"] == \
        (0.2 if parameter_set else 0.0)
    assert theirs["controller.model_scale"] == values["controller.model_scale"]
    outputs = [k for k in theirs if k in ours.dtype.names]
    assert len(outputs) > 40
    # Equal up to rounding: the plant's arithmetic is not reproducible to the last bit
    # across hosts (observed: 1-ulp differences in velocities after a few steps).
    assert np.allclose([ours[k] for k in outputs], [theirs[k] for k in outputs],
                       rtol=1e-12, atol=1e-15)


def test_a_variant_ssd_equals_its_named_set(stub_ssp):
    with SspSystem(stub_ssp) as system:
        named = simulate(system, parameter_set="paper", stop_time=0.05, progress=False)
    with SspSystem(stub_ssp, ssd_name="paper.ssd") as variant:
        alone = simulate(variant, stop_time=0.05, progress=False)
    assert named.dtype == alone.dtype
    assert all(np.array_equal(named[n], alone[n]) for n in named.dtype.names)


# -- bad input ----------------------------------------------------------------------------------
def test_missing_and_corrupt_archives(tmp_path):
    with pytest.raises(SspError, match="no such SSP file or folder"):
        SspSystem(tmp_path / "absent.ssp")
    corrupt = tmp_path / "corrupt.ssp"
    corrupt.write_bytes(b"PK\x03\x04 this is not a zip")
    with pytest.raises(SspError, match=r"corrupt.ssp: not a readable SSP archive \(zip\)"):
        SspSystem(corrupt)
    with pytest.raises(SspError, match=r"has no SystemStructure.ssd \(.ssd files present: none"):
        SspSystem(tmp_path)


@pytest.mark.parametrize("old, new, error, message", [
    ('version="1.0"', 'version="one"', SspError,
     r"SystemStructure.ssd does not conform to the SSP 1.0 ssd schema: line \d+: .*version"),
    ('endConnector="thrust_cmd_2"', 'endConnector="thrust_cmd_9"', SspError,
     r"connection controller.thrust_cmd_2 -> plant.thrust_cmd_9: component 'plant' has no "
     r"connector 'thrust_cmd_9' \(not a variable of its FMU\)"),
    ('endElement="plant" endConnector="thrust_cmd_2"', 'endElement="plnt" '
     'endConnector="thrust_cmd_2"', SspError, "there is no component named 'plnt'"),
    ('<ssd:Connector name="x_m" kind="output"', '<ssd:Connector name="x_mm" kind="output"',
     SspError, r"component 'plant', connector 'x_mm': 'x_mm' is not a variable of component "
               r"'plant' \(resources/AuvmsPlant.fmu\)"),
    ('<ssc:Real unit="m"/>', '<ssc:Real unit="mm"/>', SspUnsupported,
     "unit conversion between the connector's unit 'mm' and the FMU's 'm'"),
    ('<ssd:Connections>', '<ssd:Connections><ssd:Connection startElement="plant" '
     'startConnector="x" endElement="controller" endConnector="x_m"/>', SspError,
     r"input controller.x_m is already fed by plant.x"),
    ('<ssd:Elements>', '<ssd:Elements><ssd:System name="inner"/>', SspUnsupported,
     "element 'inner' is an ssd:System"),
    ('<ssd:ParameterBinding source="resources/plant.nominal.ssv"',
     '<ssd:ParameterBinding source="resources/plant.nominal.ssv"><ssd:ParameterMapping '
     'source="map.ssm"/></ssd:ParameterBinding><ssd:ParameterBinding '
     'source="resources/plant.nominal.ssv"', SspUnsupported, "ssd:ParameterMapping"),
    ('<ssd:Connection startElement="trajectory" startConnector="xd" endElement="controller" '
     'endConnector="xd"/>', '<ssd:Connection startElement="trajectory" startConnector="xd" '
     'endElement="controller" endConnector="xd"><ssc:MapTransformation/></ssd:Connection>',
     SspError, r"ssd schema"),
    ('<ssd:Connection startElement="trajectory" startConnector="xd" endElement="controller" '
     'endConnector="xd"/>', '<ssd:Connection startElement="trajectory" startConnector="xd" '
     'endElement="controller" endConnector="xd"><ssc:IntegerMappingTransformation><ssc:MapEntry '
     'source="1" target="2"/></ssc:IntegerMappingTransformation></ssd:Connection>',
     SspUnsupported, "ssc:IntegerMappingTransformation is not supported"),
    ('<ssd:Elements>', '<ssd:Elements><ssd:SignalDictionaryReference name="bus" '
     'dictionary="signals"/>', SspUnsupported,
     "element 'bus' is an ssd:SignalDictionaryReference"),
    ('<osp:FixedStepAlgorithm', '<osp:VariableStepAlgorithm', SspUnsupported,
     "holds osp:VariableStepAlgorithm; only osp:Algorithm/osp:FixedStepAlgorithm"),
    ('source="resources/StubController.fmu"', 'source="resources/Nothing.fmu"', SspError,
     "component 'controller': source 'resources/Nothing.fmu' does not exist"),
    ('type="application/x-fmu-sharedlibrary" source="resources/StubController.fmu"',
     'type="application/x-ssp-definition" source="resources/StubController.fmu"', SspUnsupported,
     "components of type 'application/x-ssp-definition' are not supported"),
])
def test_bad_system_descriptions_name_the_problem(unpacked, old, new, error, message):
    _edit_ssd(unpacked, old, new)
    with pytest.raises(error, match=message):
        SspSystem(unpacked)


def test_a_step_size_hint_other_than_the_step_is_refused(unpacked):
    _edit_ssd(unpacked, '</ssd:ParameterBindings>\n      </ssd:Component>\n      '
                        '<ssd:Component name="plant"',
              '</ssd:ParameterBindings><ssd:Annotations><ssc:Annotation '
              'type="com.opensimulationplatform"><osp:StepSizeHint value="0.05"/></ssc:Annotation>'
              '</ssd:Annotations></ssd:Component><ssd:Component name="plant"')
    with SspSystem(unpacked) as system:
        with pytest.raises(SspUnsupported, match="component 'controller': osp:StepSizeHint 0.05 "
                                                 r"differs from the step 0.01 \(multi-rate"):
            simulate(system, stop_time=0.02)
        assert len(simulate(system, stop_time=0.1, step_size=0.05, progress=False)) == 3


@pytest.mark.parametrize("name, old, new, message", [
    ("plant.paper.ssv", 'name="current_x"', 'name="current_z"',
     r"parameter set 'paper' \(resources/plant.paper.ssv\): 'current_z' is not a variable of "
     r"component 'plant'"),
    ("controller.nominal.ssv", '<ssv:Real value="1"/>', '<ssv:Real value="x"/>',
     r"parameter set resources/controller.nominal.ssv does not conform to the SSP 1.0 ssv "
     r"schema"),
])
def test_bad_parameter_sets_name_the_problem(unpacked, name, old, new, message):
    path = unpacked / "resources" / name
    path.write_text(path.read_text().replace(old, new))
    with pytest.raises(SspError, match=message):
        SspSystem(unpacked)


def test_bad_run_requests(stub_ssp):
    with SspSystem(stub_ssp) as system:
        with pytest.raises(SspError, match=r"parameter override 'plant.x00': 'x00' is not a "
                                           r"variable of component 'plant'"):
            simulate(system, parameters={"plant.x00": 1.0}, stop_time=0.02)
        with pytest.raises(SspError, match="parameter override 'plant.x_m': not a parameter"):
            simulate(system, parameters={"plant.x_m": 1.0}, stop_time=0.02)
        with pytest.raises(SspError, match="not a whole number of steps"):
            simulate(system, stop_time=0.015)
        with pytest.raises(SspError, match="step size -0.01 refused"):
            simulate(system, stop_time=1.0, step_size=-0.01)
        with pytest.raises(SspError, match=r"step 5 s is longer than the run \(1 s from 0 s\)"):
            simulate(system, stop_time=1.0, step_size=5.0)
        with pytest.raises(SspError, match=r"1e\+11 steps: its results \(1e\+11 rows x \d+ "
                                           r"columns\) would need [\d.]+ TiB of memory, more "
                                           r"than the 1 GiB a run may hold"):
            simulate(system, stop_time=1e9)
        with pytest.raises(SspError, match="the input is fed by controller.thrust_cmd_1"):
            simulate(system, parameters={"plant.thrust_cmd_1": 1.0}, stop_time=0.02)
        with pytest.raises(SspError, match="plant.noise_seed is an Integer: 1.5 is not a whole "
                                           "number"):
            simulate(system, parameters={"plant.noise_seed": 1.5}, stop_time=0.02)


def test_the_size_limit_is_what_the_table_takes(stub_ssp, monkeypatch):
    """The largest run the limit allows runs; one row more is refused before any FMU."""
    with SspSystem(stub_ssp) as system:
        plan = master.plan_run(system, stop_time=0.05)
        assert (plan.n_steps, plan.rows) == (5, 6)
        assert plan.columns == len(simulate(system, stop_time=0.05, progress=False).dtype.names)
        limit = (plan.n_steps + 2) * plan.columns * 8   # the estimate counts two rows spare
        monkeypatch.setattr(master, "MAX_RESULT_BYTES", limit)
        assert len(simulate(system, stop_time=0.05, progress=False)) == 6
        with pytest.raises(SspError, match=f"more than the {limit} bytes a run may hold"):
            simulate(system, stop_time=0.06, progress=False)


# -- values: one parser (issue 13 item 7) -------------------------------------------------------
def _variable(kind, minimum=None, maximum=None):
    return Variable("v", 1, kind, "parameter", "fixed", None, minimum, maximum)


@pytest.mark.parametrize("kind, given, expected", [
    ("Real", "2", 2.0), ("Real", "2.0", 2.0), ("Real", "2e0", 2.0), ("Real", " -0.5 ", -0.5),
    ("Real", 3, 3.0), ("Real", 1.25, 1.25),
    ("Integer", "3", 3), ("Integer", "3.0", 3), ("Integer", "3e2", 300), ("Integer", 7.0, 7),
    ("Integer", "-2147483648", -2147483648), ("Integer", "2147483647", 2147483647),
    ("Boolean", "true", True), ("Boolean", "FALSE", False), ("Boolean", "1", True),
    ("Boolean", "0", False), ("Boolean", True, True), ("Boolean", 0, False),
])
def test_values_are_typed_by_their_variable(kind, given, expected):
    value = typed_value(_variable(kind), given, "c.v")
    assert value == expected and type(value) is type(expected)


@pytest.mark.parametrize("kind, given, message", [
    ("Real", "true", "c.v is a Real: true is not a number"),
    ("Real", True, "c.v is a Real: True is not a number"),
    ("Real", "abc", "c.v is a Real: abc is not a number"),
    ("Real", "nan", "c.v is a Real: nan is not a finite number"),
    ("Real", "-inf", "c.v is a Real: -inf is not a finite number"),
    ("Real", "1e400", "c.v is a Real: 1e400 is not a finite number"),
    ("Integer", "1.5", "c.v is an Integer: 1.5 is not a whole number"),
    ("Integer", 1.5, "c.v is an Integer: 1.5 is not a whole number"),
    ("Integer", "true", "c.v is an Integer: true is not a number"),
    ("Integer", "nan", "c.v is an Integer: nan is not a whole number"),
    ("Integer", "99999999999", "c.v = 99999999999 is out of range -2147483648..2147483647 "
                               "(fmi2Integer's range)"),
    ("Integer", "-2147483649", "out of range"),
    ("Boolean", "0.5", "c.v is a Boolean: give true or false (or 1/0), not 0.5"),
    ("Boolean", "2", "c.v is a Boolean: give true or false (or 1/0), not 2"),
    ("Boolean", 2, "not 2"), ("Boolean", "yes", "not yes"),
    ("String", "x", "c.v is of type String, which cannot be set"),
])
def test_a_value_its_variable_cannot_take_is_refused_naming_both(kind, given, message):
    with pytest.raises(SspError, match=re.escape(message)):
        typed_value(_variable(kind), given, "c.v")


def test_an_integer_keeps_to_its_declared_range():
    bounded = _variable("Integer", "0", "10")
    assert typed_value(bounded, "10", "c.n") == 10
    for outside in ("-1", "11"):
        with pytest.raises(SspError, match=r"c.n = -?\d+ is out of range 0..10 \(as its "
                                           r"modelDescription declares\)"):
            typed_value(bounded, outside, "c.n")


# -- sources and archives (issue 13 items 4 and 6) ----------------------------------------------
OUTSIDE_MESSAGE = ("is outside the SSP {path} (sources must be inside the archive or folder; "
                   "--allow-external-sources permits it)")


def _archive_with(stub_ssp, target: Path, ssd=None, extra=(), controller=None) -> Path:
    """The stand-in archive with every .ssd through ssd(text), and `extra` entries; the
    controller FMU's bytes through controller(bytes)."""
    def edit(name, data):
        if name.endswith(".ssd") and ssd is not None:
            data = ssd(data.decode()).encode()
        if name == "resources/StubController.fmu" and controller is not None:
            data = controller(data)
        return name, data
    target.write_bytes(rezip(stub_ssp.read_bytes(), edit, extra))
    return target


@pytest.fixture
def outside(tmp_path, stub_fmus) -> Path:
    """A folder outside every system, holding a copy of the controller FMU."""
    folder = tmp_path / "outside"
    folder.mkdir()
    shutil.copy(stub_fmus["controller"], folder / "StubController.fmu")
    return folder


CONTROLLER_SOURCE = 'source="resources/StubController.fmu"'
PLANT_SET = 'source="resources/plant.paper.ssv"'


@pytest.mark.parametrize("case", ["absolute", "parent", "file uri", "parameter set",
                                  "passwd", "missing outside"])
def test_a_source_outside_the_archive_is_refused_before_it_is_opened(stub_ssp, tmp_path,
                                                                     outside, case):
    """4.1-4.5: refused naming component, source and what to do; a missing outside file is
    refused as outside (not as missing: it was never looked at), /etc/passwd is never
    parsed."""
    ups = "../" * (len(tmp_path.parts) + 3)
    sources = {"absolute": (CONTROLLER_SOURCE, f'source="{outside}/StubController.fmu"'),
               "parent": (CONTROLLER_SOURCE, f'source="{ups}{str(outside).lstrip("/")}'
                                             '/StubController.fmu"'),
               "file uri": (CONTROLLER_SOURCE, f'source="file://{outside}/StubController.fmu"'),
               "parameter set": (PLANT_SET, f'source="{outside}/plant.paper.ssv"'),
               "passwd": (PLANT_SET, 'source="/etc/passwd"'),
               "missing outside": (CONTROLLER_SOURCE, f'source="{outside}/Nothing.fmu"')}
    old, new = sources[case]
    crafted = _archive_with(stub_ssp, tmp_path / "crafted.ssp", ssd=lambda t: t.replace(old, new))
    with pytest.raises(SspError, match=re.escape(OUTSIDE_MESSAGE.format(path=crafted))):
        SspSystem(crafted)


def test_external_sources_are_an_explicit_opt_in(stub_ssp, tmp_path, outside):
    crafted = _archive_with(stub_ssp, tmp_path / "crafted.ssp", ssd=lambda t: t.replace(
        CONTROLLER_SOURCE, f'source="{outside}/StubController.fmu"'))
    with SspSystem(crafted, allow_external_sources=True) as system:
        assert len(simulate(system, stop_time=0.02, progress=False)) == 3
    relative = _archive_with(stub_ssp, tmp_path / "relative.ssp", ssd=lambda t: t.replace(
        CONTROLLER_SOURCE, 'source="outside/StubController.fmu"'))
    with pytest.raises(SspError, match="does not exist in"):
        SspSystem(relative, allow_external_sources=True)        # inside: must be in the zip
    beside = _archive_with(stub_ssp, tmp_path / "beside.ssp", ssd=lambda t: t.replace(
        CONTROLLER_SOURCE, 'source="../outside/StubController.fmu"'))
    with SspSystem(beside, allow_external_sources=True) as system:  # relative to the archive
        assert system.components["controller"].source == "../outside/StubController.fmu"


def test_a_folder_system_is_confined_after_resolving_links(unpacked, tmp_path, outside):
    """4.6, 4.7: `..` out of an unpacked system, and a symbolic link inside it that leads
    out; a link that stays inside is fine."""
    _edit_ssd(unpacked, CONTROLLER_SOURCE, 'source="../outside/StubController.fmu"')
    with pytest.raises(SspError, match=re.escape(OUTSIDE_MESSAGE.format(path=unpacked))):
        SspSystem(unpacked)
    _edit_ssd(unpacked, 'source="../outside/StubController.fmu"', CONTROLLER_SOURCE)
    fmu = unpacked / "resources" / "StubController.fmu"
    fmu.unlink()
    fmu.symlink_to(outside / "StubController.fmu")
    with pytest.raises(SspError, match="is outside the SSP"):
        SspSystem(unpacked)
    fmu.unlink()
    shutil.copy(outside / "StubController.fmu", unpacked / "resources" / "real.fmu")
    fmu.symlink_to("real.fmu")
    with SspSystem(unpacked) as system:
        assert len(simulate(system, stop_time=0.02, progress=False)) == 3


def test_only_what_the_system_references_is_extracted(stub_ssp, tmp_path, monkeypatch):
    """4.8: a large entry that nothing references is never written; one that is (inside an
    FMU) is refused by the limit before it is written; the temp folder goes with the
    system."""
    padding = b"\0" * (32 << 20)
    bomb = _archive_with(stub_ssp, tmp_path / "bomb.ssp",
                         extra=[("resources/padding.bin", padding)])
    assert bomb.stat().st_size < stub_ssp.stat().st_size + (1 << 20)
    monkeypatch.setattr(archive, "MAX_EXTRACTED_BYTES", 16 << 20)
    with SspSystem(bomb) as system:
        written = sum(p.stat().st_size for p in system._temp.rglob("*") if p.is_file())
        assert not (system._root / "resources" / "padding.bin").exists()
        assert written < 16 << 20
        temp = system._temp
    assert not temp.exists()
    inner = _archive_with(stub_ssp, tmp_path / "inner.ssp", controller=lambda fmu: rezip(
        fmu, extra=[("resources/padding.bin", padding)]))
    with pytest.raises(SspError, match=r"component 'controller': resources/StubController.fmu: "
                                       r"entry resources/padding.bin is 32.0 MiB uncompressed; "
                                       r"with what is extracted already that is more than the "
                                       r"16.0 MiB an archive may unpack"):
        SspSystem(inner)


@pytest.mark.parametrize("entry, message", [
    ("/etc/evil", "entry '/etc/evil' is an absolute path or leaves the archive"),
    ("resources/../../evil", "entry 'resources/../../evil' is an absolute path or leaves"),
    ("C:/evil", "entry 'C:/evil' is an absolute path or leaves"),
    ("resources\\evil", "entry 'resources\\evil' is an absolute path or leaves"),
])
def test_an_archive_entry_that_leaves_the_archive_is_refused(stub_ssp, tmp_path, entry,
                                                             message):
    """6.6 for the .ssp and for an FMU in it; nothing is written outside."""
    for where in ("ssp", "fmu"):
        crafted = _archive_with(stub_ssp, tmp_path / f"{where}.ssp",
                                extra=[(entry, b"x")] if where == "ssp" else (),
                                controller=(lambda fmu: rezip(fmu, extra=[(entry, b"x")]))
                                if where == "fmu" else None)
        with pytest.raises(SspError, match=re.escape(message)):
            SspSystem(crafted)
    assert not Path("/etc/evil").exists() and not (tmp_path.parent / "evil").exists()


def test_an_archive_with_a_link_or_too_many_entries_is_refused(stub_ssp, tmp_path, monkeypatch):
    stream = io.BytesIO(stub_ssp.read_bytes())
    with zipfile.ZipFile(stream, "a") as target:
        link = zipfile.ZipInfo("resources/link")
        link.external_attr = (0o120777 << 16)
        target.writestr(link, "/etc/passwd")
    linked = tmp_path / "linked.ssp"
    linked.write_bytes(stream.getvalue())
    with pytest.raises(SspError, match="entry 'resources/link' is a symbolic link: refused"):
        SspSystem(linked)
    monkeypatch.setattr(archive, "MAX_ENTRIES", 5)
    with pytest.raises(SspError, match=r"auvms_stub.ssp: has \d+ entries \(limit 5\)"):
        SspSystem(stub_ssp)


def test_an_fmu_without_a_binary_for_this_platform_is_refused_at_read(stub_ssp, tmp_path):
    """6.5"""
    crafted = _archive_with(stub_ssp, tmp_path / "nobinary.ssp", controller=lambda fmu: rezip(
        fmu, lambda name, data: None if name.startswith("binaries/") else (name, data)))
    with pytest.raises(SspError, match=r"component 'controller': resources/StubController.fmu "
                                       r"has no binaries/linux64/StubController.so \(platforms "
                                       r"present: none\)"):
        SspSystem(crafted)


# -- stopping and the progress line (issue 13 items 5 and 9) ------------------------------------
def test_a_stop_request_ends_the_run_between_steps(stub_ssp):
    """The master tests the request once per step and frees every instance: the system runs
    again afterwards."""
    with SspSystem(stub_ssp) as system:
        with interrupt.stop_on_signals():
            interrupt.STOP.signal = signal.SIGTERM
            with pytest.raises(interrupt.Interrupted, match=r"interrupted \(SIGTERM\)") as stop:
                simulate(system, stop_time=0.05, progress=False)
            assert stop.value.exit_code == 143
        assert len(simulate(system, stop_time=0.02, progress=False)) == 3


def test_an_error_after_a_progress_line_starts_a_line_of_its_own(stub_ssp, capsys, monkeypatch):
    """9.6: the progress line is redrawn with \\r and has no newline while the run goes on;
    a failure ends it first, so that the error is a line of its own."""
    monkeypatch.setattr(master, "PROGRESS_INTERVAL_S", 0.0)
    with SspSystem(stub_ssp) as system:
        with pytest.raises(SspSimulationError):
            simulate(system, parameters={"controller.fail_from": 0.03}, stop_time=0.05,
                     progress=True)
    err = capsys.readouterr().err
    assert err.count("\r[ssp] auvms_stub: t = ") >= 2 and err.endswith("\n")


def test_an_fmu_error_during_the_run_names_component_and_time(stub_ssp):
    with SspSystem(stub_ssp) as system:
        with pytest.raises(SspSimulationError, match=r"component 'plant' \(AuvmsPlant\) failed "
                                                     r"while setting parameters: .*l1"):
            simulate(system, parameters={"plant.l1": -1.0}, stop_time=0.02, progress=False)
        with pytest.raises(SspSimulationError, match=r"component 'controller' \(StubController\) "
                                                     r"failed in the step from t = 0.03 s: "
                                                     r"stand-in failure requested from t = 0.025$"):
            simulate(system, parameters={"controller.fail_from": 0.025}, stop_time=0.05,
                            progress=False)
        # the instances of the failed run were freed: the system runs again
        assert len(simulate(system, stop_time=0.02, progress=False)) == 3


def test_systems_in_threads_load_their_libraries_one_at_a_time(monkeypatch):
    """FMPy loads a library with os.chdir into its binaries folder and back, for the whole
    process: two threads at once (Dask threads) could leave the process in a run's unzip folder,
    deleted with the run (every later os.getcwd() failed)."""
    import threading
    import time
    inside, most = [0], [0]
    counting = threading.Lock()

    class FMU2SlowLoad(FMU2Slave):     # FMPy picks the FMI version by the name
        def __init__(self, **kwargs):
            with counting:
                inside[0] += 1
                most[0] = max(most[0], inside[0])
            time.sleep(0.05)             # the window in which another thread could chdir
            super().__init__(**kwargs)
            with counting:
                inside[0] -= 1

    monkeypatch.setattr(master, "FMU2Slave", FMU2SlowLoad)
    working_dir = Path.cwd()
    errors = []

    def run():
        try:
            with SspSystem(ssp_path("pid", "native")) as system:
                simulate(system, stop_time=0.09)
        except Exception as error:       # reported by the assert below
            errors.append(error)

    threads = [threading.Thread(target=run) for _ in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert most[0] == 1
    assert Path.cwd() == working_dir


# -- the stepping loop in C (orchestration/ssp/stepper.c) ---------------------------------------
def _python_loop(component, name, function):
    """An instrument that changes nothing: an instrumented run steps in Python."""
    return function


def _both_loops(system, **options):
    """The run through the C loop and through the Python loop: results, or the error."""
    outcomes = []
    for instrument in (None, _python_loop):
        try:
            outcomes.append(simulate(system, progress=False, instrument=instrument, **options))
        except SspSimulationError as error:
            outcomes.append(str(error))
    return outcomes


def test_the_build_makes_the_c_loop_the_masters():
    assert stepper.library() is not None
    assert stepper.library().auvms_stepper_digest().decode() == stepper.source_digest()


@pytest.fixture
def fresh_library_lookup():
    """stepper.library() looked up again after the test (it is cached per process)."""
    yield
    stepper.library.cache_clear()


@pytest.mark.parametrize("library", ["stale", "not a library", "missing"])
def test_without_a_current_c_loop_the_master_steps_in_python(library, stub_ssp, tmp_path,
                                                             monkeypatch, fresh_library_lookup):
    with SspSystem(stub_ssp) as system:
        expected = simulate(system, stop_time=0.05, progress=False)
    if library == "stale":      # stepper.c changed since the build
        monkeypatch.setattr(stepper, "source_digest", lambda: "0" * 64)
    else:
        junk = tmp_path / "auvms_stepper.so"
        if library == "not a library":
            junk.write_bytes(b"\x7fELF but not really")
        monkeypatch.setattr(stepper, "LIBRARY", junk)
    stepper.library.cache_clear()
    assert stepper.library() is None
    with SspSystem(stub_ssp) as system:
        assert simulate(system, stop_time=0.05, progress=False).tobytes() == expected.tobytes()


def test_the_c_loop_is_not_built_without_a_compiler(monkeypatch, tmp_path):
    monkeypatch.setattr(stepper, "COMPILER", "no-such-cc")
    monkeypatch.setattr(stepper, "LIBRARY", tmp_path / "auvms_stepper.so")
    assert build.build_stepper() is None and not (tmp_path / "auvms_stepper.so").exists()


@pytest.mark.parametrize("controller, variant, parameter_set, options", [
    ("rsiflc", "native", "paper", {"stop_time": 6.0, "record_inputs": True}),
    ("smc", "native", "initial_error", {"stop_time": 3.0, "output_interval": 7}),
    ("pid", None, "paper", {"stop_time": 0.5, "record_inputs": True, "output_interval": 3}),
])
def test_the_c_loop_gives_the_python_loops_results_bit_for_bit(controller, variant,
                                                               parameter_set, options):
    path = ssp_path(controller, variant)
    with SspSystem(path, ssd_for_parameter_set(path, parameter_set)) as system:
        in_c, in_python = _both_loops(system, parameter_set=parameter_set, **options)
    assert in_c.dtype == in_python.dtype and len(in_c) > 10
    assert in_c.tobytes() == in_python.tobytes()


def test_the_c_loop_applies_a_linear_transformation_as_python_does(unpacked):
    _edit_ssd(unpacked, 'startConnector="thrust_cmd_1" endElement="plant" '
                        'endConnector="thrust_cmd_1"/>',
              'startConnector="thrust_cmd_1" endElement="plant" endConnector="thrust_cmd_1">'
              '<ssc:LinearTransformation factor="0.3" offset="0.1"/></ssd:Connection>')
    with SspSystem(unpacked) as system:
        in_c, in_python = _both_loops(system, stop_time=0.05, record_inputs=True)
    assert in_c.tobytes() == in_python.tobytes()
    assert np.array_equal(in_c["plant.thrust_cmd_1"], 0.3 * in_c["controller.thrust_cmd_1"] + 0.1)


def test_the_c_loop_fails_where_and_as_the_python_loop_does(stub_ssp, tmp_path):
    with SspSystem(stub_ssp) as system:
        in_c, in_python = _both_loops(system, parameters={"controller.fail_from": 0.025},
                                      stop_time=0.05)
    assert in_c == in_python == ("component 'controller' (StubController) failed in the step "
                                 "from t = 0.03 s: stand-in failure requested from t = 0.025")
    # an input refused by fmi2SetReal: an infinite thrust command
    folder = tmp_path / "native"
    with zipfile.ZipFile(ssp_path("pid", "native")) as archive:
        archive.extractall(folder)
    _edit_ssd(folder, 'startConnector="thrust_cmd_1" endElement="plant" '
                      'endConnector="thrust_cmd_1"/>',
              'startConnector="thrust_cmd_1" endElement="plant" endConnector="thrust_cmd_1">'
              '<ssc:LinearTransformation factor="1e308" offset="1e308"/></ssd:Connection>')
    with SspSystem(folder) as system:
        in_c, in_python = _both_loops(system, parameter_set="paper", stop_time=1.0)
    assert in_c == in_python
    assert in_c.startswith("component 'plant' (AuvmsPlant) failed setting inputs at t = ")
