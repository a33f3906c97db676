"""Instances do not share state: all six FMUs and several instances of one in one process
(one interpreter, one module cache) give what each gives alone, in the C host and through
FMPy; fmi2Reset returns an instance to its initial state. Builds do not share modules: two
builds of an FMU in one process (FMPy, the SSP master) each run their own bundled code, under
the names of their build (orchestration/build.py)."""
import ast
import importlib.util
import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from cosim_helpers import NON_DEFAULT_PARAMETERS, PLANT_STARTS, CoSimulation, Instance, \
    closed_loop, driven_run, merged, run_c_host, run_fmpy
from fmu_helpers import RecordedFmu
from auvmslib.interface import CONTROLLERS as REGISTRY, MODELS
from orchestration.build import BUNDLED_PACKAGES, FMU_SOURCES, build_fmu_from
from orchestration.errors import SspSimulationError
from orchestration.paths import fmu_path
from orchestration.ssp import builder
from orchestration.ssp.master import simulate
from orchestration.ssp.reader import SspSystem

CONTROLLERS = tuple(c.model.name for c in REGISTRY.values())
STEPS = 300


def loops() -> list[CoSimulation]:
    """One closed loop per controller, each plant with sensor noise of its own seed."""
    return [closed_loop(model, prefix=f"{model}.", steps=STEPS,
                        plant_starts={"noise_enabled": True, "noise_pos_std": 0.002,
                                      "noise_seed": seed})
            for seed, model in enumerate(CONTROLLERS, start=1)]


def assert_columns_equal(together, alone):
    for name, values in alone.columns.items():
        np.testing.assert_array_equal(together.columns[name], values, err_msg=name)


def test_four_closed_loops_in_one_c_host_equal_each_alone(c_host, tmp_path):
    together = run_c_host(c_host, merged(*loops()), tmp_path)  # 12 instances, all six FMUs
    for loop in loops():
        assert_columns_equal(together, run_c_host(c_host, loop, tmp_path))


def test_two_plants_in_one_python_process_equal_each_alone():
    def plant(name, seed, thrust):
        return CoSimulation([Instance(name, "AuvmsPlant",
                                      {**PLANT_STARTS, "noise_seed": seed,
                                       "thrust_cmd_1": thrust})],
                            recorded=[(name, "x_m"), (name, "psi_m"), (name, "q1")], steps=STEPS)
    first, second = plant("first", 1, 6.0), plant("second", 2, -3.0)
    together = run_fmpy(merged(first, second))
    assert not np.array_equal(together.columns["first.x_m"], together.columns["second.x_m"])
    for alone in (first, second):
        assert_columns_equal(together, run_fmpy(alone))


@pytest.mark.parametrize("model", sorted(MODELS))
def test_reset_returns_an_instance_to_its_initial_state(model):
    steps = 200
    with RecordedFmu(fmu_path(model)) as fmu:
        fmu.initialize(**NON_DEFAULT_PARAMETERS[model])
        first = driven_run(fmu, 0, steps)
        fmu.fmu.reset()
        fmu.initialize(**NON_DEFAULT_PARAMETERS[model])
        assert np.array_equal(driven_run(fmu, 0, steps), first)
        fmu.fmu.reset()  # also the parameters return to their start values
        fmu.initialize()
        after_reset = driven_run(fmu, 0, steps)
    with RecordedFmu(fmu_path(model), instance_name="fresh") as fresh:
        fresh.initialize()
        assert np.array_equal(driven_run(fresh, 0, steps), after_reset)
    assert not np.array_equal(after_reset, first)


# -- each build's modules its own (issue 13 item 3) ----------------------------------------
# Three builds of the plant from copies of the sources: the same sources, a modified library
# (kinetic energy + 1000 J, which feeds nothing back), and one whose model module fails when
# imported inside an FMU (the build itself imports it under its plain name).
MODIFIED = ("    def kinetic_energy(self) -> float:\n        return ",
            "    def kinetic_energy(self) -> float:\n        return 1000.0 + ")
BROKEN = 'if __name__.startswith("auvmslib_b"):\n    raise ImportError("this build of the ' \
         'plant is broken")\n'


def build_plant_from_copy(folder: Path, change=None) -> Path:
    sources = folder / "sources"
    for package in BUNDLED_PACKAGES:
        shutil.copytree(package, sources / package.name,
                        ignore=shutil.ignore_patterns("__pycache__"))
    script = sources / "AuvmsPlant.py"
    shutil.copy(FMU_SOURCES["AuvmsPlant"], script)
    if change:
        plant = sources / "auvmslib" / "plant.py"
        plant.write_text(change(plant.read_text()))
    return build_fmu_from(script, [sources / p.name for p in BUNDLED_PACKAGES], folder)


@pytest.fixture(scope="module")
def plant_builds(tmp_path_factory) -> dict[str, Path]:
    def modified(text):
        assert text.count(MODIFIED[0]) == 1
        return text.replace(*MODIFIED)

    def broken(text):
        return text.replace("from . import noise\n", BROKEN + "from . import noise\n", 1)
    return {"original": fmu_path("AuvmsPlant"),
            "same sources": build_plant_from_copy(tmp_path_factory.mktemp("same")),
            "modified": build_plant_from_copy(tmp_path_factory.mktemp("modified"), modified),
            "broken": build_plant_from_copy(tmp_path_factory.mktemp("broken"), broken)}


ONE_PROCESS_SCRIPT = """
import json, sys
sys.path[:0] = {paths!r}
from fmu_helpers import InstantiationFailed, RecordedFmu
results = []
for index, path in enumerate({fmus!r}):
    try:
        with RecordedFmu(path, instance_name=f"fmu{{index}}") as fmu:
            fmu.initialize()
            fmu.set(thrust_cmd_1=10.0) if "thrust_cmd_1" in fmu.variables else None
            fmu.fmu.doStep(0.0, 0.01)
            name = "kinetic_energy" if "kinetic_energy" in fmu.variables else "xd"
            results.append(fmu.get(name)[0])
    except InstantiationFailed as failure:
        results.append(" | ".join(m.text for m in failure.messages))
print(json.dumps(results))
"""


def in_one_process(*fmus: Path) -> list:
    """What each FMU gives when all are run one after the other in one fresh process."""
    root = Path(__file__).resolve().parent.parent
    script = ONE_PROCESS_SCRIPT.format(paths=[str(root / "tests")], fmus=[str(f) for f in fmus])
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout)


def test_two_builds_in_one_process_each_give_what_they_give_alone(plant_builds):
    original, modified = plant_builds["original"], plant_builds["modified"]
    alone = {"original": in_one_process(original)[0], "modified": in_one_process(modified)[0]}
    assert alone["modified"] == pytest.approx(1000.0 + alone["original"], rel=1e-15)
    assert in_one_process(original, modified, original) == \
        [alone["original"], alone["modified"], alone["original"]]
    assert in_one_process(modified, original, modified) == \
        [alone["modified"], alone["original"], alone["modified"]]


def test_a_build_whose_module_fails_at_import_fails_at_instantiate(plant_builds):
    trajectory = fmu_path("TaskTrajectory")
    for results in (in_one_process(plant_builds["broken"]),
                    in_one_process(trajectory, plant_builds["original"], plant_builds["broken"])):
        message = results[-1]
        assert "fmi2Instantiate: the FMU's Python code failed to load" in message, message
        assert "ImportError('this build of the plant is broken')" in message, message
        assert all(isinstance(value, float) for value in results[:-1])


def test_the_same_sources_give_the_same_build(plant_builds):
    """The module names and the GUID follow from the bundle: a rebuild of the same sources
    is the same build (its states and GUID fit), another bundle another one."""
    def identity(fmu):
        with zipfile.ZipFile(fmu) as archive:
            return (archive.read("resources/slavemodule.txt"), archive.read("resources/guid.txt"),
                    read_model_description(str(fmu)).guid)
    assert identity(plant_builds["same sources"]) == identity(plant_builds["original"])
    assert identity(plant_builds["modified"])[0] != identity(plant_builds["original"])[0]
    module, guid, description_guid = identity(plant_builds["modified"])
    assert guid.decode().strip() == description_guid


def test_two_builds_in_one_ssp_master_process(plant_builds, tmp_path):
    fmus = builder.system_fmus("rsiflc")
    systems = {name: builder.write_ssp(tmp_path / f"{name}.ssp", f"auvms_{name}", "x",
                                       {**fmus, "plant": plant_builds[name]})
               for name in ("original", "modified", "broken")}
    runs = {}
    for name in ("original", "modified", "original", "modified"):
        with SspSystem(systems[name]) as system:
            run = simulate(system, parameter_set="paper", stop_time=0.5, progress=False)
        if name in runs:
            assert np.array_equal(run, runs[name])  # the same as its first run
        runs[name] = run
    original, modified = runs["original"], runs["modified"]
    for column in original.dtype.names:
        expected = original[column] + (1000.0 if column == "plant.kinetic_energy" else 0.0)
        np.testing.assert_array_equal(modified[column], expected, err_msg=column)
    with SspSystem(systems["broken"]) as system:
        with pytest.raises(SspSimulationError, match=r"component 'plant' \(AuvmsPlant\) failed "
                                                     r"to instantiate: .*this build of the "
                                                     r"plant is broken"):
            simulate(system, stop_time=0.1, progress=False)


def test_every_fmu_bundles_only_build_unique_modules():
    for model in sorted(MODELS):
        with zipfile.ZipFile(fmu_path(model)) as archive:
            module = archive.read("resources/slavemodule.txt").decode().strip()
            digest = module.rpartition("_b")[2]
            assert module == f"{model}_b{digest}" and len(digest) == 12
            assert read_model_description(str(fmu_path(model))).coSimulation.modelIdentifier \
                == model
            tops = {name.split("/")[1] for name in archive.namelist()
                    if name.startswith("resources/") and name.endswith(".py")}
            assert tops == {f"{module}.py", f"auvmslib_b{digest}", f"auvmsfmi_b{digest}",
                            f"pythonfmu_b{digest}"}
            plain = ("auvmslib", "auvmsfmi", "pythonfmu", model)
            for name in archive.namelist():
                if name.startswith("resources/") and name.endswith(".py"):
                    # its bytecode ships beside it, valid by the source's hash (PEP 552)
                    folder, _, file = name.rpartition("/")
                    pyc = archive.read(f"{folder}/__pycache__/{file[:-3]}."
                                       f"{sys.implementation.cache_tag}.pyc")
                    assert pyc[:4] == importlib.util.MAGIC_NUMBER and pyc[4] == 0b11
                    assert pyc[8:16] == importlib.util.source_hash(archive.read(name)), name
                    for node in ast.walk(ast.parse(archive.read(name))):
                        if isinstance(node, ast.Import):
                            imported = [a.name for a in node.names]
                        elif isinstance(node, ast.ImportFrom) and node.level == 0:
                            imported = [node.module]
                        else:
                            continue
                        assert not [i for i in imported if i.split(".")[0] in plain], \
                            (name, node.lineno, imported)


def test_instantiating_leaves_sys_path_as_it_was():
    before = list(sys.path)
    for k in range(20):
        with RecordedFmu(fmu_path("TaskTrajectory"), instance_name=f"path{k}") as trajectory:
            trajectory.initialize()
    assert sys.path == before
