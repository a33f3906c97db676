"""The pythonfmu FMUs away from the checkout that built them (issue 15, item 5): when the
recorded interpreter is gone (a moved checkout, an FMU given to a colleague) the FMU's binary
finds another Python of the same version (AUVMS_FMU_PYTHON, then python3.X on PATH) and says
what it tried when it finds none; the FMUs need no numpy at run time (in a Python host whose
numpy cannot be imported, and in a C host on a Python without numpy); and in a C host Ctrl-C
still ends the host (the interpreter's start does not keep the host's SIGINT)."""
from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from fmpy import read_model_description

from orchestration.bench import compile_c_host
from fmu_helpers import RecordedFmu, extracted
from auvmslib.interface import MODELS
from orchestration.build import compile_shim, python_runtime
from orchestration.paths import fmu_path

SPEC_HOST = Path(__file__).resolve().parent / "native" / "fmi_spec_host.c"
VERSION = python_runtime()["version"]
STEPS = 100


@pytest.fixture(scope="module")
def spec_host(tmp_path_factory) -> Path:
    return compile_c_host(tmp_path_factory.mktemp("spec-host"), SPEC_HOST)


def plant_script(directory: Path, steps: int = STEPS) -> str:
    """A run of the plant for the C host tests/native/fmi_spec_host.c (script format:
    tests/test_fmi_spec.py): a thrust command, `steps` steps, then x, y, psi."""
    description = read_model_description(str(directory))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    return "\n".join([
        f"load {directory} AuvmsPlant", "case run",
        f"instantiate plant 1 {description.guid} {(directory / 'resources').as_uri()} ok 0",
        "setupExperiment 0 0 0 0 0", "enterInitializationMode",
        f"setReal 1 {vr['thrust_cmd_1']} 10.0", "exitInitializationMode",
        f"steps {steps} 0 0.01", f"getReal 3 {vr['x']},{vr['y']},{vr['psi']} buf", ""])


def fmpy_plant_run() -> list[float]:
    with RecordedFmu(fmu_path("AuvmsPlant"), instance_name="reference") as plant:
        plant.fmu.setupExperiment(startTime=0.0)
        plant.fmu.enterInitializationMode()
        plant.set(thrust_cmd_1=10.0)
        plant.fmu.exitInitializationMode()
        for k in range(STEPS):
            plant.fmu.doStep(k * 0.01, 0.01)
        return plant.get("x", "y", "psi")


def run_host(host: Path, script: str, folder: Path, environment: dict,
             timeout: float = 120) -> subprocess.CompletedProcess:
    path = folder / "script.txt"
    path.write_text(script, encoding="utf-8")
    return subprocess.run([str(host), str(path)], capture_output=True, text=True,
                          timeout=timeout, env=environment)


def outcome(process: subprocess.CompletedProcess) -> tuple[list[str], list[str]]:
    """The result lines (after `call`) and the log messages of a host's run."""
    calls = [line.split()[1:-1] for line in process.stdout.splitlines()
             if line.startswith("call ")]
    logs = [line.split(" ", 2)[2] for line in process.stdout.splitlines()
            if line.startswith("log ")]
    return calls, logs


@pytest.fixture(scope="module")
def moved_plant(tmp_path_factory) -> Path:
    """The plant as it is after its checkout moved: its binary records a Python that is not
    on this machine."""
    copy = tmp_path_factory.mktemp("moved") / "AuvmsPlant"
    shutil.copytree(extracted(fmu_path("AuvmsPlant")), copy)
    compile_shim(copy / "binaries" / "linux64" / "AuvmsPlant.so",
                 {**python_runtime(), "program": "/nonexistent/.venv/bin/python",
                  "libpython": f"/nonexistent/lib/libpython{VERSION}.so.1.0"})
    return copy


def python_on_path(path: str) -> str | None:
    """python3.X of PATH `path` if its libpython is where the FMU looks for it."""
    program = shutil.which(f"python{VERSION}", path=path)
    if program is None:
        return None
    prefix = Path(program).resolve().parent.parent
    library = Path(python_runtime()["libpython"]).name
    candidates = [prefix / "lib" / python_runtime()["multiarch"] / library,
                  prefix / "lib" / library, prefix / "lib64" / library]
    return program if any(c.exists() for c in candidates) else None


def test_an_fmu_whose_python_is_gone_runs_on_python3_x_from_path(spec_host, moved_plant,
                                                                 tmp_path):
    if python_on_path("/usr/bin:/bin") is None:
        pytest.skip(f"no python{VERSION} with its shared libpython in /usr/bin or /bin")
    process = run_host(spec_host, plant_script(moved_plant), tmp_path,
                       {"PATH": "/usr/bin:/bin"})
    calls, logs = outcome(process)
    assert process.returncode == 0 and logs == [], process.stdout + process.stderr
    assert calls[0] == ["0"] and all(call[0] == "0" for call in calls), calls
    assert [float(v) for v in calls[-1][1:]] == fmpy_plant_run()  # the same plant, bit for bit


def test_auvms_fmu_python_names_the_interpreter(spec_host, moved_plant, tmp_path):
    process = run_host(spec_host, plant_script(moved_plant), tmp_path,
                       {"PATH": "/nonexistent", "AUVMS_FMU_PYTHON": sys.executable})
    calls, logs = outcome(process)
    assert process.returncode == 0 and logs == [], process.stdout + process.stderr
    assert [float(v) for v in calls[-1][1:]] == fmpy_plant_run()


@pytest.mark.parametrize("environment, tried", [
    ({"PATH": "/nonexistent"},
     [f"AUVMS_FMU_PYTHON (not set), python{VERSION} on PATH (/nonexistent: none)"]),
    ({"PATH": "/nonexistent", "AUVMS_FMU_PYTHON": f"/elsewhere/python{VERSION}"},
     [f"AUVMS_FMU_PYTHON (/elsewhere/python{VERSION}: not found)"]),
])
def test_without_a_python_the_refusal_says_what_was_tried(spec_host, moved_plant, tmp_path,
                                                          environment, tried):
    process = run_host(spec_host, plant_script(moved_plant), tmp_path, environment)
    calls, logs = outcome(process)
    assert process.returncode == 0, process.stderr  # the host's own end: no crash, no abort
    assert calls[0] == ["-1"] and len(logs) == 1, process.stdout
    message = logs[0]
    for fragment in (f"the FMU needs Python {VERSION} with its shared library and found none",
                     "the Python that built it (/nonexistent/.venv/bin/python: not found)",
                     *tried, "Set AUVMS_FMU_PYTHON", "rebuild the FMUs on this machine"):
        assert fragment in message, (fragment, message)


NUMPY_FREE_SCRIPT = textwrap.dedent("""
    import sys
    sys.modules["numpy"] = None  # every import of numpy (or of a submodule) fails
    import ctypes, json
    from ctypes import CFUNCTYPE, POINTER, Structure, c_char_p, c_double, c_int, c_size_t, \\
        c_uint, c_void_p

    Logger = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
    messages = []
    logger = Logger(lambda env, name, status, category, text: messages.append(text.decode()))

    class Callbacks(Structure):
        _fields_ = [("logger", Logger), ("allocateMemory", c_void_p),
                    ("freeMemory", c_void_p), ("stepFinished", c_void_p),
                    ("componentEnvironment", c_void_p)]

    callbacks = Callbacks(logger, None, None, None, None)
    results = {}
    for model, folder, guid, inputs, outputs in json.loads(sys.argv[1]):
        fmu = ctypes.CDLL(f"{folder}/binaries/linux64/{model}.so")
        fmu.fmi2Instantiate.restype = c_void_p
        fmu.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p,
                                        POINTER(Callbacks), c_int, c_int]
        fmu.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, c_int]
        for name in ("fmi2GetReal", "fmi2SetReal"):
            getattr(fmu, name).argtypes = [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]
        fmu.fmi2SetupExperiment.argtypes = [c_void_p, c_int, c_double, c_double, c_int, c_double]
        for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode"):
            getattr(fmu, name).argtypes = [c_void_p]
        fmu.fmi2FreeInstance.argtypes = [c_void_p]
        c = fmu.fmi2Instantiate(model.encode(), 1, guid.encode(),
                                f"file://{folder}/resources".encode(), ctypes.byref(callbacks),
                                0, 0)
        assert c, messages
        statuses = [fmu.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
                    fmu.fmi2EnterInitializationMode(c)]
        vrs = (c_uint * len(inputs))(*inputs)
        statuses.append(fmu.fmi2SetReal(c, vrs, len(inputs), (c_double * len(inputs))(
            *[0.1 * (i + 1) for i in range(len(inputs))])))
        statuses.append(fmu.fmi2ExitInitializationMode(c))
        for k in range(100):
            statuses.append(fmu.fmi2DoStep(c, k * 0.01, 0.01, 1))
        values = (c_double * len(outputs))()
        statuses.append(fmu.fmi2GetReal(c, (c_uint * len(outputs))(*outputs), len(outputs),
                                        values))
        fmu.fmi2FreeInstance(c)
        results[model] = {"statuses": sorted(set(statuses)), "outputs": list(values)}
    results["numpy"] = [name for name in sys.modules if name.split(".")[0] == "numpy"
                        and sys.modules[name] is not None]
    results["messages"] = messages
    print(json.dumps(results))
""")


def test_the_fmus_run_in_a_python_host_where_numpy_cannot_be_imported():
    """The FMU's Python runs in the host's interpreter: there every import of numpy fails."""
    plan, expected = [], {}
    for model in sorted(MODELS):
        folder = extracted(fmu_path(model))
        description = read_model_description(str(folder))
        inputs = [v for v in description.modelVariables if v.causality == "input"]
        outputs = [v for v in description.modelVariables if v.causality == "output"]
        plan.append([model, str(folder), description.guid, [v.valueReference for v in inputs],
                     [v.valueReference for v in outputs]])
        with RecordedFmu(fmu_path(model), instance_name=f"numpy-{model}") as fmu:
            fmu.fmu.setupExperiment(startTime=0.0)
            fmu.fmu.enterInitializationMode()
            fmu.set(**{v.name: 0.1 * (i + 1) for i, v in enumerate(inputs)})
            fmu.fmu.exitInitializationMode()
            for k in range(100):
                fmu.fmu.doStep(k * 0.01, 0.01)
            expected[model] = fmu.get(*(v.name for v in outputs))
    result = subprocess.run([sys.executable, "-I", "-c", NUMPY_FREE_SCRIPT, json.dumps(plan)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    results = json.loads(result.stdout)
    assert results.pop("numpy") == [] and results.pop("messages") == []
    for model, run in results.items():
        assert run["statuses"] == [0], model
        assert run["outputs"] == expected[model], model  # bit for bit FMPy's with numpy


def test_ctrl_c_ends_a_c_host_running_an_fmu(spec_host, tmp_path):
    """Python's start installs its SIGINT handler, which would keep a C host from ending on
    Ctrl-C; the FMU's binary gives the host its own disposition back."""
    directory = extracted(fmu_path("AuvmsPlant"))
    script = plant_script(directory, steps=10**8)  # hours: only a signal ends it
    path = tmp_path / "script.txt"
    path.write_text(script, encoding="utf-8")
    process = subprocess.Popen([str(spec_host), str(path)], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True,
                               env={"PATH": "/usr/bin:/bin"})
    try:
        lines = []
        while len(lines) < 6:  # instantiate ... exitInitializationMode returned: it steps
            lines.append(process.stdout.readline())
        time.sleep(0.5)
        process.send_signal(signal.SIGINT)
        process.wait(timeout=20)
    finally:
        process.kill()
        process.wait()
    assert process.returncode == -signal.SIGINT, (process.returncode, lines)
