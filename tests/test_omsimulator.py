"""OMSimulator (OpenModelica's FMI/SSP engine) runs the project's archives as they are, in its
command line and its Python API, and agrees with our master.

Where it is installed: OMSIMULATOR_HOME = its install prefix (bin/OMSimulator and the Python
package under lib/), or OMSIMULATOR = its executable, or OMSimulator on PATH; else every test
here is skipped with that reason (CI has no OMSimulator). A variable that names no
OMSimulator fails the tests instead.

Each case runs 20 s of the paper or nominal scenario of one controller's archive, unmodified
(on the pythonfmu FMUs, and on the native FMUs where build/ssp/auvms_<c>_native.ssp is built):
- command line: `OMSimulator --stopTime=20 --resultFile=r.mat auvms_<c>.ssp` runs
  SystemStructure.ssd, which binds the paper set (the command line cannot choose a variant);
  MAT result, full precision;
- Python API: SSP(archive), the default variant (SystemStructure.ssd, paper) or
  activeVariantName = "auvms_<c>_nominal" / "auvms_<c>_paper" (nominal.ssd, paper.ssd),
  setFixedStepSize(0.01) (the API ignores the archive's step), CSV result (%.12g).
Compared with our master on <set>.ssd: every output of every component at every step
(2001 times, 49 outputs: a component OMSimulator dropped would be missing), within
|ours - theirs| <= ATOL + RTOL |ours|.

Tolerance: the engines exchange the same values at the same communication points, but they
are not bit-identical: 1-2 ulp differences appear in the plant's outputs from t = 0.03 s (in
libcosim too), and the closed loop carries them on. Measured over the 16 cases (README,
"OMSimulator"): at most 3.7e-11 in the MAT results, 5.1e-11 in the CSV, whose 12 significant
digits add up to 5e-13 of the value; at most 0.5 % of ATOL + RTOL |value| with RTOL = ATOL =
1e-9. A wrong parameter set differs by more than 1e-4 (checked in every case), the Python
API's default step (1e-3 s) by 1.4 N.
"""
from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from auvmslib.interface import CONTROLLERS, DEFAULT_PARAMETER_SET, PAPER_PARAMETER_SETS
from orchestration.paths import ssp_path, system_name
from orchestration.ssp.format import ssd_for_parameter_set
from orchestration.ssp.master import simulate
from orchestration.ssp.reader import SspSystem

STOP_TIME = 20.0
STEP = 0.01
ATOL = RTOL = 1e-9
RUN_TIMEOUT_S = 600

# OMSimulator's Python API, in a child process (pythonfmu FMUs and two FMI hosts do not mix
# in one process): what a user writes, then the names of the result file's columns.
PYTHON_API_RUN = """
import sys
from OMSimulator import SSP
archive, variant, result, stop, step = sys.argv[1:6]
model = SSP(archive)
if variant:
    model.activeVariantName = variant
print("variant:", model.activeVariantName, flush=True)
instance = model.instantiate()
instance.setResultFile(result)
instance.setStopTime(float(stop))
instance.setFixedStepSize(float(step))
instance.initialize()
instance.simulate()
instance.terminate()
instance.delete()
"""


# -- the installation ------------------------------------------------------------------------
@dataclass(frozen=True)
class Installation:
    executable: Path
    python_path: Path | None    # the folder holding the OMSimulator package, if installed


def _python_package_dir(prefix: Path) -> Path | None:
    found = sorted(prefix.glob("lib*/**/OMSimulator/capi.py"))
    return found[0].parent.parent if found else None


def find_omsimulator() -> Installation | str:
    """The installation the environment names, else a reason why there is none (str).
    Raises pytest's failure for a variable that names no OMSimulator."""
    home, executable = os.environ.get("OMSIMULATOR_HOME"), os.environ.get("OMSIMULATOR")
    if home:
        candidate = Path(home) / "bin" / "OMSimulator"
        if not candidate.is_file():
            pytest.fail(f"OMSIMULATOR_HOME={home}: no bin/OMSimulator there (give the "
                        "install prefix of OMSimulator, or unset it)")
    elif executable:
        candidate = Path(executable)
        if not candidate.is_file():
            pytest.fail(f"OMSIMULATOR={executable}: no such file (give the OMSimulator "
                        "executable, or unset it)")
    elif shutil.which("OMSimulator"):
        candidate = Path(shutil.which("OMSimulator"))
    else:
        return ("OMSimulator is not installed: set OMSIMULATOR_HOME to its install prefix "
                "(README, 'OMSimulator')")
    candidate = candidate.resolve()
    return Installation(candidate, _python_package_dir(candidate.parent.parent))


@pytest.fixture(scope="module")
def omsimulator() -> Installation:
    found = find_omsimulator()
    if isinstance(found, str):
        pytest.skip(found)
    return found


@pytest.fixture(scope="module")
def oms_python(omsimulator) -> Path:
    if omsimulator.python_path is None:
        pytest.skip(f"OMSimulator's Python package is not installed beside "
                    f"{omsimulator.executable} (lib*/.../OMSimulator/)")
    return omsimulator.python_path


# -- running ---------------------------------------------------------------------------------
def _run(command: list[str], cwd: Path, env: dict | None = None) -> tuple[str, float]:
    """Output of a command that must succeed and report no error; and its wall time."""
    started = time.perf_counter()
    run = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True,
                         timeout=RUN_TIMEOUT_S)
    elapsed = time.perf_counter() - started
    output = run.stdout + run.stderr
    errors = [line for line in output.splitlines() if line.lower().startswith("error")]
    assert run.returncode == 0 and not errors, \
        f"{command[0]} exit {run.returncode}:\n{output[-3000:]}"
    return output, elapsed


def _child_env(work: Path, **extra) -> dict:
    """A child's environment whose temporary folders go into `work` (OMSimulator's Python API
    leaves one empty mkdtemp folder per instantiate() and per FMU)."""
    temp = work / "tmp"
    temp.mkdir(parents=True, exist_ok=True)
    return {**os.environ, "TMPDIR": str(temp), **extra}


def run_command_line(installation: Installation, archive: Path, work: Path,
                     result_name: str = "result.mat") -> tuple[Path, float]:
    """`OMSimulator --stopTime=20 --resultFile=<result> <archive>` in `work`."""
    work.mkdir(parents=True, exist_ok=True)
    _, elapsed = _run([str(installation.executable), f"--stopTime={STOP_TIME}",
                       f"--resultFile={result_name}", str(archive)], work, _child_env(work))
    return work / result_name, elapsed


def run_python_api(python_path: Path, archive: Path, variant: str | None, work: Path,
                   result_name: str = "result.csv") -> tuple[Path, float, str]:
    """The archive through OMSimulator's Python API (variant None: its default); the result,
    the wall time and the variant it ran."""
    work.mkdir(parents=True, exist_ok=True)
    env = _child_env(work, PYTHONPATH=str(python_path))
    output, elapsed = _run([sys.executable, "-c", PYTHON_API_RUN, str(archive), variant or "",
                            result_name, str(STOP_TIME), str(STEP)], work, env)
    ran = next(line.split(": ", 1)[1] for line in output.splitlines()
               if line.startswith("variant: "))
    return work / result_name, elapsed, ran


# -- reading OMSimulator's results -----------------------------------------------------------
def read_csv_result(path: Path) -> dict[str, np.ndarray]:
    """OMSimulator's CSV: a quoted header, ', ' separators, %.12g values."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    data = np.array([[float(x) for x in row] for row in rows[1:] if row])
    return {name: data[:, i] for i, name in enumerate(rows[0])}


def read_mat_result(path: Path) -> dict[str, np.ndarray]:
    """OMSimulator's MAT v4 result (OpenModelica's transposed layout): 'name' holds the names
    as columns of characters, 'dataInfo' per name its matrix (1 = data_1, constants; 2 =
    data_2, one row per signal; 0 = time, in data_2) and its 1-based row, negative for a
    negated alias."""
    from scipy.io import loadmat
    mat = loadmat(str(path), chars_as_strings=False)
    names = ["".join(column).strip() for column in mat["name"].T]
    info, constants, signals = mat["dataInfo"], mat["data_1"], mat["data_2"]
    columns = {}
    for i, name in enumerate(names):
        matrix, row = int(info[0, i]), int(info[1, i])
        values = constants[abs(row) - 1, :1] if matrix == 1 else signals[abs(row) - 1, :]
        columns[name] = np.sign(row) * np.broadcast_to(values, signals.shape[1:])
    return columns


def read_result(path: Path) -> dict[str, np.ndarray]:
    return read_mat_result(path) if path.suffix == ".mat" else read_csv_result(path)


def at_communication_points(columns: dict[str, np.ndarray], prefix: str,
                            n_steps: int) -> dict[str, np.ndarray]:
    """'component.variable' -> values at t = k h, k = 0..n_steps, from a result whose signal
    names begin with `prefix` (OMSimulator writes a time more than once, before and after
    the inputs are set: the last row of a time holds the values after the step)."""
    time_ = columns["time"]
    steps = np.rint(time_ / STEP).astype(int)
    assert np.allclose(time_, steps * STEP, rtol=0, atol=1e-9), "off-grid times"
    last = {k: i for i, k in enumerate(steps)}
    assert sorted(last) == list(range(n_steps + 1)), \
        f"times {min(last)}..{max(last)} x {STEP}, {len(last)} of {n_steps + 1}"
    rows = np.array([last[k] for k in range(n_steps + 1)])
    return {name[len(prefix):]: values[rows] for name, values in columns.items()
            if name.startswith(prefix)}


def largest_difference(ours: np.ndarray, theirs: dict[str, np.ndarray]) -> dict:
    """Every output of ours against theirs: the largest absolute difference, the largest one
    relative to the output's largest |value|, and the worst ratio to the tolerance, with
    where it is."""
    outputs = [n for n in ours.dtype.names if n != "time"]
    missing = [n for n in outputs if n not in theirs]
    assert not missing, f"outputs missing in OMSimulator's result: {missing}"
    worst = {"abs": 0.0, "rel": 0.0, "ratio": 0.0, "where": None, "outputs": len(outputs)}
    for name in outputs:
        a, b = ours[name], theirs[name]
        difference = np.abs(a - b)
        ratio = difference / (ATOL + RTOL * np.abs(a))
        k = int(np.argmax(ratio))
        worst["abs"] = max(worst["abs"], float(difference.max()))
        scale = float(np.max(np.abs(a)))
        worst["rel"] = max(worst["rel"], float(difference.max()) / scale if scale else 0.0)
        if ratio[k] >= worst["ratio"]:
            worst.update(ratio=float(ratio[k]), where=(name, float(ours["time"][k]),
                                                       float(a[k]), float(b[k])))
    return worst


# -- our master, the reference ---------------------------------------------------------------
@pytest.fixture(scope="module")
def master_results():
    """result(archive, set): our master's 20 s run of the archive's <set>.ssd, computed on
    first use."""
    cache = {}

    def result(archive: Path, parameter_set: str) -> np.ndarray:
        if (archive, parameter_set) not in cache:
            with SspSystem(archive, ssd_for_parameter_set(archive, parameter_set)) as system:
                cache[archive, parameter_set] = simulate(
                    system, parameter_set=parameter_set, stop_time=STOP_TIME,
                    step_size=STEP, progress=False)
        return cache[archive, parameter_set]
    return result


def _assert_agrees(master_results, archive: Path, parameter_set: str, result: Path,
                   prefix: str) -> dict:
    """OMSimulator's result agrees with our master's run of `parameter_set`, and not with
    that of any other set (so the comparison can tell the sets apart)."""
    n_steps = round(STOP_TIME / STEP)
    theirs = at_communication_points(read_result(result), prefix, n_steps)
    worst = largest_difference(master_results(archive, parameter_set), theirs)
    assert worst["ratio"] <= 1.0, \
        f"{result.name}: {worst['where']} differs beyond {ATOL} + {RTOL} |value| ({worst})"
    for other in PAPER_PARAMETER_SETS:
        if other != parameter_set:
            assert largest_difference(master_results(archive, other), theirs)["abs"] > 1e-4
    # The figure of the README's table (pytest -s shows it).
    print(f"\n[oms] {result.name} {archive.name} {parameter_set}: largest difference "
          f"{worst['abs']:.2g} at {worst['where']}")
    return worst


# -- the cases -------------------------------------------------------------------------------
FMU_FORMS = pytest.mark.parametrize("fmus", [None, "native"], ids=["pythonfmu", "native"])


def _archive(controller: str, fmus: str | None) -> Path:
    """The project's archive of `controller` on the pythonfmu or the native FMUs."""
    archive = ssp_path(controller, fmus)
    if not archive.is_file():
        pytest.skip(f"{archive.name} is not built ({fmus} FMUs not built)")
    return archive


@FMU_FORMS
@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_the_command_line_runs_the_archive_and_agrees_with_our_master(
        omsimulator, master_results, tmp_path, controller, fmus):
    archive = _archive(controller, fmus)
    result, _ = run_command_line(omsimulator, archive, tmp_path)
    name = system_name(controller, fmus)
    # It runs SystemStructure.ssd, which binds the default set. It names a signal
    # model.system.component.variable, the model after the system.
    _assert_agrees(master_results, archive, DEFAULT_PARAMETER_SET, result, f"{name}.{name}.")
    assert not any((tmp_path / "tmp").iterdir())


@FMU_FORMS
# The paper's sets; the others differ in values only.
@pytest.mark.parametrize("parameter_set", [None, *PAPER_PARAMETER_SETS])
@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_the_python_api_runs_each_variant_and_agrees_with_our_master(
        oms_python, master_results, tmp_path, controller, parameter_set, fmus):
    archive = _archive(controller, fmus)
    name = system_name(controller, fmus)
    # Variants are named after their system descriptions: SystemStructure.ssd (the default)
    # <system>, <set>.ssd <system>_<set>.
    variant = None if parameter_set is None else f"{name}_{parameter_set}"
    result, _, ran = run_python_api(oms_python, archive, variant, tmp_path)
    assert ran == (variant or name)
    # It names a signal system.component.variable.
    _assert_agrees(master_results, archive, parameter_set or DEFAULT_PARAMETER_SET, result,
                   f"{name}.")
