"""The project's SSP systems with the native FMUs, for the tests: an archive of the pythonfmu
system (build/ssp/auvms_<controller>.ssp) with each FMU replaced by its native form
(build/fmus/native/), and runs of either reduced to what the tests compare (so that worker
processes return little)."""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np

from auvmslib.interface import MODELS
from orchestration.metrics import controller_metrics
from orchestration.native_build import native_fmu_path
from orchestration.paths import ssp_path
from orchestration.runs import simulate_system

COMPARED = ("plant.ee_x", "plant.ee_y", "plant.x", "plant.y", "plant.psi", "plant.q1",
            "plant.q2", "controller.fx_task", "controller.fy_task")


def native_archive(controller: str, folder: Path) -> Path:
    """folder/auvms_<controller>_native.ssp: the system's archive with native FMUs."""
    source, target = ssp_path(controller), Path(folder) / f"auvms_{controller}_native.ssp"
    replaced = {f"resources/{name}.fmu": native_fmu_path(name) for name in MODELS}
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(target, "w") as copy:
        for entry in original.infolist():
            data = replaced[entry.filename].read_bytes() if entry.filename in replaced \
                else original.read(entry)
            copy.writestr(entry, data)
    return target


# libcosim in a child process (two FMU hosts in one process would share pythonfmu's
# interpreter): run an unpacked archive's description, print the plant's last outputs.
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
index = execution.slave_index_from_instance_name("plant")
values = {}
for v in read_model_description(f"{folder}/resources/AuvmsPlant.fmu").modelVariables:
    if v.type == "Real" and v.causality == "output":
        values["plant." + v.name] = observer.last_real_values(index, [v.valueReference])[0]
print(json.dumps(values), flush=True)
"""


def libcosim_plant_outputs(folder: Path, ssd: str, steps: int) -> dict[str, float]:
    """The plant's outputs after `steps` communication steps of libcosim on the unpacked
    archive `folder` (its description `ssd`)."""
    run = subprocess.run([sys.executable, "-c", LIBCOSIM_RUN, str(folder), ssd, str(steps)],
                         capture_output=True, text=True, timeout=300)
    lines = [line for line in run.stdout.splitlines() if line.startswith("{")]
    assert lines, f"libcosim printed no values (exit {run.returncode}): {run.stderr[-2000:]}"
    return json.loads(lines[-1])


def compared_run(ssp: Path, scenario: str, stop_time: float) -> dict:
    """One run of the system: the COMPARED columns and the run's metrics."""
    result = simulate_system(ssp, scenario, {}, stop_time)
    return {"columns": {name: np.asarray(result[name]) for name in ("time", *COMPARED)},
            "metrics": controller_metrics(result)}


def metric(metrics: dict, name: str) -> float:
    """A metric by the regression's name, e.g. metrics.every_step.true.norm.rms or
    metrics.control_input_norm.rms (orchestration.regression)."""
    parts = name.split(".")[1:]
    node = metrics["control_input_norm"] if parts[0] == "control_input_norm" \
        else metrics["samplings"][parts[0]]
    for part in parts[1:]:
        node = node[part]
    return float(node)
