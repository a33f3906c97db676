"""The project's SSP systems with the native FMUs, for the tests: an archive of the pythonfmu
system (build/ssp/auvms_<controller>.ssp) with each FMU replaced by its native form
(build/fmus/native/), and runs of either reduced to what the tests compare (so that worker
processes return little)."""
from __future__ import annotations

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
