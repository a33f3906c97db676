"""SSP systems (orchestration/ssp/builder.py) and the SSP reader and master
(orchestration/ssp/reader.py, master.py).

The master is exercised on archives written by the builder from the real plant and stand-in
trajectory and controller FMUs (built here, in a temporary folder, with the interface of
docs/interfaces.md), so that the master's tests do not depend on the real controllers; the
real archives are checked too.
"""
from __future__ import annotations

import io
import json
import math
import re
import shutil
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

from auvmslib.interface import CONNECTIONS, CONTROLLERS, PARAMETER_SETS, system_components
from auvmslib.plant import PlantSettings
from orchestration import build
from orchestration.errors import SspBuildError, SspError, SspSimulationError, SspUnsupported
from orchestration.paths import PARAMETER_SET_DIR
from orchestration.ssp import builder
from orchestration.ssp.format import NS, validate_against_schema
from orchestration.ssp.master import simulate, simulate_ssp
from orchestration.ssp.reader import SspSystem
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
        self.start = 0.0
    def setup_experiment(self, start_time, stop_time, tolerance):
        self.start = start_time
    def exit_initialization_mode(self):
        self._publish(self.start)
    def step(self, t, h):
        self._publish(t + h)
    def _publish(self, t):
        v = self.values
        v["xd"], v["vxd"], v["axd"] = 2.5 + 0.05 * t, 0.05, 0.0
        v["yd"], v["vyd"], v["ayd"] = 0.5 + 0.1 * math.sin(t), 0.1 * math.cos(t), -0.1 * math.sin(t)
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
    def exit_initialization_mode(self):
        self._control()
    def step(self, t, h):
        if t >= self.values["fail_from"]:
            self.fail(f"stand-in failure requested from t = {self.values['fail_from']}")
        self._control()
    def _control(self):
        v = self.values
        v["ee_x_m"], v["ee_y_m"] = v["x_m"] + 0.933, v["y_m"] + 0.65
        v["fx_task"] = v["model_scale"] * (v["kp"] * (v["xd"] - v["ee_x_m"]) - 60 * v["u_m"])
        v["fy_task"] = v["model_scale"] * (v["kp"] * (v["yd"] - v["ee_y_m"]) - 60 * v["v_m"])
        for i in (1, 2):
            v[f"thrust_cmd_{i}"] = v["fx_task"] / 2
            v[f"thrust_cmd_{i + 2}"] = v["fy_task"] / 2
            v[f"tau_cmd_{i}"] = -0.5 * v[f"dq{i}_m"]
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


@pytest.fixture
def unpacked(stub_ssp, tmp_path) -> Path:
    """An unpacked copy of the stand-in archive, for tests that edit its files."""
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(stub_ssp) as archive:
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
    assert sorted(n for n, _ in ssds) == sorted(["SystemStructure.ssd",
                                                 *(f"{s}.ssd" for s in PARAMETER_SETS)])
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
    # libcosim reads the file with literal prefixes (boost property_tree, no namespaces).
    assert root.nsmap == {p: NS[p] for p in ("ssd", "ssc", "ssv", "osp")}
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
    assert bindings == [f"resources/plant.{s}.ssv" for s in PARAMETER_SETS]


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


@pytest.mark.parametrize("controller", sorted(CONTROLLERS))
def test_the_real_archives_validate(controller, tmp_path):
    for component in system_components(controller):
        if build.is_stale(component.model.name):
            build.build_fmu(component.model.name)
    target = builder.write_ssp(tmp_path / f"auvms_{controller}.ssp", f"auvms_{controller}", "x",
                               builder.system_fmus(controller))
    with SspSystem(target) as system:
        assert system.parameter_set_names == list(PARAMETER_SETS)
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


def test_parameter_sets_are_chosen_by_name_like_libcosim(stub_ssp):
    with SspSystem(stub_ssp) as system:
        assert system.parameter_set_names == list(PARAMETER_SETS)
        assert system.parameter_values()["plant.current_x"] == 0.0          # first binding
        paper = system.parameter_values("paper")
        assert paper["plant.current_x"] == 0.2 and paper["controller.model_scale"] == 0.8
        assert paper["plant.noise_enabled"] is True and paper["plant.noise_seed"] == 1
        with pytest.raises(SspError, match=r"unknown parameter set 'papr' \(this system has: "
                                           r"'nominal', 'paper', 'paper_no_noise'"):
            simulate(system, parameter_set="papr", stop_time=0.02)
    with SspSystem(stub_ssp, ssd_name="paper.ssd") as variant:
        assert variant.parameter_set_names == ["paper"]
        assert variant.parameter_values()["plant.current_y"] == 0.1


def _short_run(path, **options) -> np.ndarray:
    with SspSystem(path) as system:
        return simulate(system, stop_time=0.02, progress=False, **options)


def test_parameter_sets_and_overrides_reach_the_fmus(stub_ssp, stub_fmus):
    nominal = _short_run(stub_ssp)
    paper = _short_run(stub_ssp, parameter_set="paper")
    override = _short_run(stub_ssp, parameter_set="paper",
                         parameters={"plant.x0": 1.0, "controller.model_scale": 0.5})
    # x0 moves the recorded true state; noise and current change the measurements.
    assert nominal["plant.x"][0] == PlantSettings().x0 and override["plant.x"][0] == 1.0
    assert nominal["plant.x_m"][-1] != paper["plant.x_m"][-1]
    assert override["controller.fx_task"][1] != paper["controller.fx_task"][1]
    # current_x read back from the FMU itself, set exactly as the master sets it
    with SspSystem(stub_ssp) as system:
        values = system.parameter_values("paper")
    description = read_model_description(stub_fmus["plant"])
    reference = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(stub_fmus["plant"]),
                      modelIdentifier="AuvmsPlant", instanceName="readback")
    slave.instantiate()
    slave.setReal([reference["current_x"]], [values["plant.current_x"]])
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
        assert system.parameter_set_names == [*PARAMETER_SETS, "inline"]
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


LIBCOSIM_RUN = """
import json, sys
from fmpy import read_model_description
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
folder, ssd, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
execution = CosimExecution.from_ssp_file(f"{folder}/{ssd}")
observer = CosimObserver.create_last_value()
execution.add_observer(observer)
execution.step(steps)
values = {}
for component, fmu in (("plant", "AuvmsPlant"), ("controller", "StubController")):
    index = execution.slave_index_from_instance_name(component)
    for v in read_model_description(f"{folder}/resources/{fmu}.fmu").modelVariables:
        if v.type == "Real" and v.causality in ("output", "parameter"):
            values[f"{component}.{v.name}"] = observer.last_real_values(index, [v.valueReference])[0]
print(json.dumps(values), flush=True)
"""


def _libcosim_values(folder: Path, ssd: str, steps: int) -> dict[str, float]:
    """Run libcosim (libcosimpy) in a child process: pythonfmu FMUs and two hosts in one
    process do not mix. Its teardown sometimes aborts after the values are printed, so the
    values count, not the exit status."""
    run = subprocess.run([sys.executable, "-c", LIBCOSIM_RUN, str(folder), ssd, str(steps)],
                         capture_output=True, text=True, timeout=120)
    lines = [line for line in run.stdout.splitlines() if line.startswith("{")]
    assert lines, f"libcosim printed no values (exit {run.returncode}): {run.stderr[-2000:]}"
    return json.loads(lines[-1])


@pytest.mark.parametrize("ssd, parameter_set", [("SystemStructure.ssd", None),
                                                ("paper.ssd", "paper")])
def test_libcosim_runs_the_same_parameter_set_as_the_master(unpacked, ssd, parameter_set):
    theirs = _libcosim_values(unpacked, ssd, steps=5)
    with SspSystem(unpacked) as system:
        ours = simulate(system, parameter_set=parameter_set, stop_time=0.05, progress=False)[-1]
        values = system.parameter_values(parameter_set)
    assert theirs["plant.current_x"] == values["plant.current_x"] == \
        (0.2 if parameter_set else 0.0)
    assert theirs["controller.model_scale"] == values["controller.model_scale"]
    outputs = [k for k in theirs if k in ours.dtype.names]
    assert len(outputs) > 40
    # Equal up to rounding: the plant's numpy arithmetic is not reproducible to the last bit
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
    ('source="resources/StubController.fmu"', 'source="resources/StubController.fmu" '
     'type="application/x-ssp-definition"', SspUnsupported,
     "components of type 'application/x-ssp-definition' are not supported"),
])
def test_bad_system_descriptions_name_the_problem(unpacked, old, new, error, message):
    _edit_ssd(unpacked, old, new)
    with pytest.raises(error, match=message):
        SspSystem(unpacked)


def _with_member(archive: bytes, name: str, change) -> bytes:
    """The zip `archive` with member `name` replaced by change(its bytes)."""
    stream = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(archive)) as source, zipfile.ZipFile(stream, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            target.writestr(item, change(data) if item.filename == name else data)
    return stream.getvalue()


def test_an_fmu_bundling_another_version_of_the_library_is_refused(stub_ssp, tmp_path):
    """The FMUs of one process share its modules, and this process runs the checkout's
    library: an FMU that bundles another version of it would silently run this one."""
    other = tmp_path / "other_version.ssp"
    other.write_bytes(_with_member(stub_ssp.read_bytes(), "resources/StubController.fmu",
                                   lambda fmu: _with_member(fmu, "resources/auvmslib/signals.py",
                                                            lambda code: code + b"# v2\n")))
    with pytest.raises(SspError, match=r"component 'controller': resources/StubController.fmu "
                                       r"bundles another version of the model library "
                                       r"\(auvmslib/signals.py differs from .*rebuild the FMU"):
        SspSystem(other)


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
