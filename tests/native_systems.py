"""Runs of the project's SSP systems for the tests (build/ssp/auvms_<controller>.ssp and its
native twin auvms_<controller>_native.ssp), reduced to what the tests compare (so that worker
processes return little), and the tests' one libcosim runner."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from orchestration.metrics import controller_metrics
from orchestration.runs import simulate_system

COMPARED = ("plant.ee_x", "plant.ee_y", "plant.x", "plant.y", "plant.psi", "plant.q1",
            "plant.q2", "controller.fx_task", "controller.fy_task")


# libcosim in a child process (two FMU hosts in one process would share pythonfmu's
# interpreter): run an unpacked archive's description, print the last values of the given
# components' Real variables of the given causalities.
LIBCOSIM_RUN = """
import json, sys
from fmpy import read_model_description
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
folder, ssd, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
components, causalities = json.loads(sys.argv[4]), json.loads(sys.argv[5])
execution = CosimExecution.from_ssp_file(f"{folder}/{ssd}")
observer = CosimObserver.create_last_value()
execution.add_observer(observer)
execution.step(steps)
values = {}
for component, fmu in components.items():
    index = execution.slave_index_from_instance_name(component)
    for v in read_model_description(f"{folder}/resources/{fmu}.fmu").modelVariables:
        if v.type == "Real" and v.causality in causalities:
            values[f"{component}.{v.name}"] = observer.last_real_values(index, [v.valueReference])[0]
print(json.dumps(values), flush=True)
"""


def libcosim_values(folder: Path, ssd: str, steps: int,
                    components: dict[str, str] | None = None,
                    causalities: tuple[str, ...] = ("output",)) -> dict[str, float]:
    """'component.variable' -> value after `steps` communication steps of libcosim on the
    unpacked archive `folder` (its description `ssd`), for the Real variables of
    `causalities` of `components` (instance name -> FMU model name; default the plant).
    Its teardown sometimes aborts after the values are printed, so the values count, not
    the exit status."""
    components = components or {"plant": "AuvmsPlant"}
    run = subprocess.run([sys.executable, "-c", LIBCOSIM_RUN, str(folder), ssd, str(steps),
                          json.dumps(components), json.dumps(list(causalities))],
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
