"""`python orchestration/run.py`: results, regression check, and one-line errors (exit 2)."""
import csv
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from orchestration.paths import PROJECT_ROOT
from orchestration.paths import ssp_path

RUN = [sys.executable, str(PROJECT_ROOT / "orchestration" / "run.py")]


def run_cli(*args, cwd=PROJECT_ROOT):
    env = dict(os.environ, AUVMS_USE_CURRENT_PYTHON="1")
    return subprocess.run([*RUN, *map(str, args)], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=300)


def assert_one_line_error(result, *fragments):
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if not line.startswith("[")]
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[0]


def test_short_run_writes_results_tables_and_figures(tmp_path):
    out = tmp_path / "results"
    result = run_cli("-c", "rsiflc", "-c", "pid", "-s", "paper", "--stop-time", "2", "-o", out,
                     "-q")
    assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["rsiflc.csv", "pid.csv", "metrics.json", "table_iv.md",
                            "table_iv.csv", "report.md", "report.html"] +
                           [f"fig{n:02d}_{s}.png" for n, s in
                            ((9, "control_input_norm"), (10, "task_error_norm"),
                             (11, "vehicle_motion"), (12, "joint_angles"), (13, "task_errors"),
                             (14, "xy_path"))])
    with open(out / "rsiflc.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "time" and "plant.ee_x" in rows[0] and "controller.fx_task" in rows[0]
    assert len(rows) == 1 + 201 and float(rows[-1][0]) == pytest.approx(2.0)
    assert "Table IV" in (out / "report.md").read_text()


def test_runs_in_worker_processes_equal_runs_in_one_process(tmp_path):
    """-j 2 runs the controllers in two processes at once; the CSVs are byte for byte those
    of -j 1, and a failing run still leaves no results."""
    for jobs in (1, 2):
        result = run_cli("-c", "smc", "-c", "cflc", "-s", "paper", "--stop-time", "0.5", "-j",
                         jobs, "-o", tmp_path / f"j{jobs}", "-q")
        assert result.returncode == 0, result.stderr
    for name in ("smc.csv", "cflc.csv", "metrics.json"):
        assert (tmp_path / "j1" / name).read_bytes() == (tmp_path / "j2" / name).read_bytes()
    failing = run_cli("-c", "smc", "-c", "cflc", "--stop-time", "0.5", "-j", 2,
                      "--set", "plant.m_v=-1", "-o", tmp_path / "failed", "-q")
    assert_one_line_error(failing, "m_v")
    assert not (tmp_path / "failed").exists()


def test_regression_check_passes_on_the_stored_references():
    result = run_cli("regress", "-c", "rsiflc", "-s", "paper", "-q")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "paper/rsiflc: ok" in result.stdout


def test_update_classifies_rounding_sensitive_references(tmp_path):
    """--update runs a twin with a 1e-12 change of the initial position: the chattering nominal
    SMC amplifies it beyond the tolerances and is stored for statistical comparison, the
    RSIFLC is not; both then pass the check."""
    common = ("-s", "nominal", "--stop-time", "2", "--references", tmp_path, "-q")
    update = run_cli("regress", "--update", "-c", "smc", "-c", "rsiflc", *common)
    assert update.returncode == 0, update.stderr
    assert "nominal/smc: compared statistically: a relative perturbation" in update.stdout
    assert "nominal/rsiflc: compared statistically" not in update.stdout
    modes = {name: json.loads((tmp_path / "nominal" / f"{name}.json").read_text())
             ["comparison"]["mode"] for name in ("smc", "rsiflc")}
    assert modes == {"smc": "statistical", "rsiflc": "pointwise"}
    check = run_cli("regress", "-c", "smc", "-c", "rsiflc", *common)
    assert check.returncode == 0 and check.stdout.count(": ok") == 2, check.stdout


def test_regression_check_fails_naming_the_variable_when_a_parameter_changes():
    result = run_cli("regress", "-c", "smc", "-s", "paper", "--set", "plant.m_v=170", "-q")
    assert result.returncode == 1
    assert "paper/smc:" in result.stdout and "differences" in result.stdout
    assert "plant.ee_x at t=" in result.stdout or "plant.x at t=" in result.stdout


@pytest.mark.parametrize("args, fragments", [
    (["-c", "lqr"], ["invalid choice: 'lqr'"]),
    (["-s", "stormy"], ["invalid choice: 'stormy'"]),
    (["--stop-time", "-3"], ["must be a finite number > 0"]),
    (["-j", "0"], ["'0' is not a whole number >= 1"]),
    (["--ssp", "no/such/system.ssp"], ["no such SSP file"]),
    (["-c", "rsiflc", "--stop-time", "0.1", "--set", "plant.no_such_parameter=1"],
     ["no_such_parameter"]),
    (["-c", "rsiflc", "--stop-time", "0.1", "--set", "plant.m_v=-1"], ["m_v", "-1"]),
])
def test_bad_requests_stop_with_one_line_and_exit_code_2(tmp_path, args, fragments):
    assert_one_line_error(run_cli(*args, "-o", tmp_path / "out", "-q"), *fragments)
    assert not (tmp_path / "out").exists()


def _edited_copy(tmp_path, edit) -> Path:
    """A copy of the RSIFLC system whose system descriptions (.ssd) went through `edit`."""
    source = ssp_path("rsiflc")
    target = tmp_path / "edited.ssp"
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename.endswith(".ssd"):
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return target


@pytest.mark.parametrize("edit, fragments", [
    (lambda ssd: ssd.replace('endConnector="x_m"', 'endConnector="x_measured"', 1),
     ["x_measured"]),
    (lambda ssd: ssd.replace("<ssd:Elements>", "<ssd:Elements><ssd:Bogus/>", 1), ["schema"]),
])
def test_broken_systems_stop_with_one_line_and_exit_code_2(tmp_path, edit, fragments):
    broken = _edited_copy(tmp_path, edit)
    assert_one_line_error(run_cli("--ssp", broken, "--stop-time", "0.1", "-o", tmp_path / "o",
                                  "-q"), *fragments)


def test_corrupt_archive_and_failed_run_leave_previous_results_untouched(tmp_path):
    corrupt = tmp_path / "corrupt.ssp"
    corrupt.write_bytes(b"PK\x03\x04 this is not a zip archive")
    out = tmp_path / "results"
    out.mkdir()
    (out / "previous.txt").write_text("from an earlier run")
    good = ssp_path("pid")
    result = run_cli("--ssp", good, "--ssp", corrupt, "--stop-time", "0.5", "-o", out, "-q")
    assert_one_line_error(result, "corrupt.ssp")
    assert sorted(p.name for p in out.iterdir()) == ["previous.txt"]
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_help_documents_the_options():
    result = run_cli("run", "--help")
    assert result.returncode == 0
    for option in ("--controller", "--scenario", "--ssp", "--stop-time", "--step", "--output",
                   "--set"):
        assert option in result.stdout
