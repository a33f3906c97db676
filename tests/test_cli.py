"""`python orchestration/run.py`: results, regression check, and one-line errors (exit 2):
bad requests, an output folder that is not the tool's (issue 13 item 1), checks before the
simulation (item 6), values typed by their FMU variable (item 7) and the smaller cases of
item 9. Every command runs with its own temp folder, which it must leave empty."""
import csv
import json
import shutil
import zipfile
from pathlib import Path

import pytest

from cli_helpers import (PLANT_SOURCE, assert_one_line_error, crafted_ssp, fmu_entry,
                         main_in_process, rezip, run_cli, tree)
from orchestration import runs
from orchestration.atomic import RESULTS_MARKER
from orchestration.paths import PROJECT_ROOT, fmu_path, ssp_path

FIGURES = [f"fig{n:02d}_{s}.png" for n, s in
           ((9, "control_input_norm"), (10, "task_error_norm"), (11, "vehicle_motion"),
            (12, "joint_angles"), (13, "task_errors"), (14, "xy_path"))]
# A run that would take minutes: refused requests come back within run_cli's timeout only
# if they were refused before simulating.
LONG = ("--stop-time", "3600")
QUICK = 60


def test_short_run_writes_results_tables_and_figures(tmp_path):
    out = tmp_path / "results"
    result = run_cli("-c", "rsiflc", "-c", "pid", "-s", "paper", "--stop-time", "2", "-o", out,
                     "-q", temp=tmp_path / "tmp")
    assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in out.iterdir())
    written = ["rsiflc.csv", "pid.csv", "metrics.json", "table_iv.md", "table_iv.csv",
               "report.md", "report.html"] + FIGURES
    assert names == sorted([RESULTS_MARKER] + written)
    assert sorted(json.loads((out / RESULTS_MARKER).read_text())["files"]) == sorted(written)
    assert list((tmp_path / "tmp").iterdir()) == []
    with open(out / "rsiflc.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "time" and "plant.ee_x" in rows[0] and "controller.fx_task" in rows[0]
    assert len(rows) == 1 + 201 and float(rows[-1][0]) == pytest.approx(2.0)
    assert "Table IV" in (out / "report.md").read_text()


def test_runs_in_worker_processes_equal_runs_in_one_process(tmp_path):
    """-j 2 runs the controllers in two processes at once; the CSVs are byte for byte those
    of -j 1, and a failing run still leaves no results."""
    for jobs in (1, 2):
        result = run_cli("-c", "smc", "-c", "cflc", "-s", "paper", "--stop-time", "0.9", "-j",
                         jobs, "-o", tmp_path / f"j{jobs}", "-q", temp=tmp_path / "tmp")
        assert result.returncode == 0, result.stderr
    for name in ("smc.csv", "cflc.csv", "metrics.json"):
        assert (tmp_path / "j1" / name).read_bytes() == (tmp_path / "j2" / name).read_bytes()
    failing = run_cli("-c", "smc", "-c", "cflc", "-s", "paper", "--stop-time", "0.9", "-j", 2,
                      "--set", "plant.m_v=-1", "-o", tmp_path / "failed", "-q",
                      temp=tmp_path / "tmp")
    assert_one_line_error(failing, "m_v")
    assert not (tmp_path / "failed").exists()
    assert list((tmp_path / "tmp").iterdir()) == []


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
    (["-c", "rsiflc", "--stop-time", "0.9", "--set", "plant.no_such_parameter=1"],
     ["no_such_parameter"]),
    (["-c", "rsiflc", "--stop-time", "0.9", "--set", "plant.m_v=-1"], ["m_v", "-1"]),
])
def test_bad_requests_stop_with_one_line_and_exit_code_2(tmp_path, capsys, monkeypatch, args,
                                                        fragments):
    assert_one_line_error(main_in_process(capsys, monkeypatch, tmp_path / "t", *args, "-o",
                                          tmp_path / "out", "-q"), *fragments)
    assert not (tmp_path / "out").exists()
    assert list((tmp_path / "t").iterdir()) == []


@pytest.mark.parametrize("edit, fragments", [
    (lambda ssd: ssd.replace('endConnector="x_m"', 'endConnector="x_measured"', 1),
     ["x_measured"]),
    (lambda ssd: ssd.replace("<ssd:Elements>", "<ssd:Elements><ssd:Bogus/>", 1), ["schema"]),
])
def test_broken_systems_stop_with_one_line_and_exit_code_2(tmp_path, capsys, monkeypatch, edit,
                                                           fragments):
    broken = crafted_ssp(tmp_path / "edited.ssp", ssd=edit)
    assert_one_line_error(main_in_process(capsys, monkeypatch, tmp_path / "t", "--ssp", broken,
                                          "--stop-time", "0.9", "-o", tmp_path / "o", "-q"),
                          *fragments)


def test_corrupt_archive_and_failed_run_leave_previous_results_untouched(tmp_path,
                                                                        previous_results):
    corrupt = tmp_path / "corrupt.ssp"
    corrupt.write_bytes(b"PK\x03\x04 this is not a zip archive")
    out = previous_results
    before = tree(out.parent)
    good = ssp_path("pid")
    result = run_cli("--ssp", good, "--ssp", corrupt, "--stop-time", "0.9", "-o", out, "-q")
    assert_one_line_error(result, "corrupt.ssp")
    failing = run_cli("-c", "pid", "-s", "paper", "--stop-time", "0.9", "--set",
                      "controller.KP=-1", "-o", out, "-q")
    assert_one_line_error(failing, "KP")
    assert tree(out.parent) == before


def test_help_documents_the_options():
    result = run_cli("run", "--help")
    assert result.returncode == 0
    for option in ("--controller", "--scenario", "--ssp", "--stop-time", "--step", "--output",
                   "--set", "--allow-external-sources"):
        assert option in result.stdout
    assert "default: all five" in " ".join(result.stdout.split())
    sweep_help = " ".join(run_cli("sweep", "--help").stdout.split())      # item 9.5
    assert "controller to run (repeatable; default: rsiflc;" in sweep_help
    assert "all five" not in sweep_help


# -- item 1: the output folder -------------------------------------------------------------------
@pytest.fixture(scope="module")
def written_results(tmp_path_factory) -> Path:
    """A results folder that run.py wrote into an empty folder that existed (1.7: a name with
    spaces and non-ASCII letters)."""
    out = tmp_path_factory.mktemp("written") / "résultats ü" / "run 1"
    out.mkdir(parents=True)
    result = run_cli("-c", "rsiflc", "-s", "paper", "--stop-time", "0.9", "-o", out, "-q")
    assert result.returncode == 0, result.stderr
    return out


@pytest.fixture
def previous_results(written_results, tmp_path) -> Path:
    """A copy of written_results, to be replaced or kept."""
    out = tmp_path / written_results.parent.name / written_results.name
    shutil.copytree(written_results, out)
    return out


@pytest.mark.parametrize("case", ["foreign files", "a file", "the input folder",
                                  "inside the input folder", "the input archive",
                                  "a symbolic link", "the current folder", "a parent",
                                  "holds the input", "results plus a foreign file"])
def test_an_output_that_is_not_a_results_folder_is_refused_before_simulating(
        tmp_path, capsys, monkeypatch, written_results, case):
    """1.1-1.6: refused with one line before anything is simulated, and every byte of what
    was there is as it was."""
    cwd, ssp = PROJECT_ROOT, ["-c", "rsiflc"]
    unpacked = tmp_path / "victim"
    with zipfile.ZipFile(ssp_path("rsiflc")) as archive:
        archive.extractall(unpacked)
    if case == "foreign files":
        out = tmp_path / "D"
        (out / "sub").mkdir(parents=True)
        (out / "thesis.tex").write_text("x")
        fragments = ["is not a results folder of run.py", "sub/", "thesis.tex"]
    elif case == "a file":
        out = tmp_path / "F.txt"
        out.write_text("precious")
        fragments = ["is a file, not a folder"]
    elif case == "the input folder":
        out, ssp = unpacked, ["--ssp", unpacked]
        fragments = ["is the input"]
    elif case == "inside the input folder":
        out, ssp = unpacked / "resources", ["--ssp", unpacked]
        fragments = ["is inside the input"]
    elif case == "the input archive":
        out = tmp_path / "victim2.ssp"
        out.write_bytes(ssp_path("rsiflc").read_bytes())
        ssp = ["--ssp", out]
        fragments = ["is the input"]
    elif case == "a symbolic link":
        (tmp_path / "real").mkdir()
        out = tmp_path / "link"
        out.symlink_to(tmp_path / "real")
        fragments = ["is a symbolic link"]
    elif case == "the current folder":
        out, cwd = Path("."), tmp_path
        fragments = ["the current folder or one of its parents"]
    elif case == "a parent":
        (tmp_path / "deep").mkdir()
        out, cwd = Path(".."), tmp_path / "deep"
        fragments = ["the current folder or one of its parents"]
    elif case == "holds the input":
        out, ssp = tmp_path, ["--ssp", unpacked]
        fragments = ["holds the input"]
    else:
        out = tmp_path / "results"
        shutil.copytree(written_results, out)
        (out / "notes.txt").write_text("mine")
        fragments = ["holds files that run.py did not write (notes.txt)"]
    before = tree(tmp_path)
    monkeypatch.chdir(cwd)
    monkeypatch.setattr(runs, "simulate_all", _never)
    result = main_in_process(capsys, monkeypatch, tmp_path.parent / f"{tmp_path.name}-t", *ssp,
                             *LONG, "-o", out, "-q")
    assert_one_line_error(result, *fragments)
    assert tree(tmp_path) == before


def _never(*args, **kwargs):
    raise AssertionError("simulated although the request is refused")


def test_the_command_refuses_a_foreign_folder_in_seconds(tmp_path):
    """1.1 through the command: a one-hour run is asked for, the refusal comes within
    run_cli's timeout, and the folder is as it was."""
    out = tmp_path / "D"
    (out / "sub").mkdir(parents=True)
    (out / "thesis.tex").write_text("x")
    before = tree(tmp_path)
    assert_one_line_error(run_cli("-c", "rsiflc", *LONG, "-o", out, "-q", timeout=QUICK),
                          f"{out} exists and is not a results folder of run.py (it holds sub/, "
                          "thesis.tex): choose another output folder or remove it")
    assert tree(tmp_path) == before


def test_a_results_folder_of_run_is_replaced_and_recognized(previous_results):
    out = previous_results
    assert "rsiflc.csv" in tree(out)
    again = run_cli("-c", "pid", "-s", "paper", "--stop-time", "0.9", "-o", out, "-q")
    assert again.returncode == 0, again.stderr
    assert "pid.csv" in tree(out) and "rsiflc.csv" not in tree(out)
    assert [p.name for p in out.parent.iterdir()] == [out.name]        # nothing beside it


# -- item 6: checks before simulating, one line instead of a traceback ---------------------------
@pytest.mark.parametrize("args, fragments", [
    (["--stop-time", "1e9"], ["1e+11 steps", "TiB of memory", "more than the 1 GiB"]),
    (["--stop-time", "1", "--step", "1e-300"], ["1e+300 steps", "more than the 1 GiB"]),
    (["--stop-time", "1e308", "--step", "1e-300"], ["more steps than a float can count"]),
    (["--stop-time", "0.01"], ["--stop-time 0.01: the metrics sample every 0.9 s and need a "
                               "run of at least 0.9 s"]),
    (["--stop-time", "1.8", "--step", "0.04"], ["--step 0.04: the metrics sample every 0.9 s",
                                                "whole number of steps"]),
    (["--stop-time", "0"], ["0 must be a finite number > 0"]),
    (["--stop-time", "-1"], ["-1 must be a finite number > 0"]),
    (["--stop-time", "nan"], ["nan must be a finite number > 0"]),
    (["--stop-time", "inf"], ["inf must be a finite number > 0"]),
    (["--step", "0"], ["0 must be a finite number > 0"]),
    (["--step", "5", "--stop-time", "1"], ["step 5 s is longer than the run (1 s"]),
])
def test_impossible_times_are_refused_before_simulating(tmp_path, capsys, monkeypatch, args,
                                                        fragments):
    result = main_in_process(capsys, monkeypatch, tmp_path / "t", "-c", "rsiflc", *args, "-o",
                             tmp_path / "out", "-q")
    assert_one_line_error(result, *fragments)
    assert not (tmp_path / "out").exists() and list((tmp_path / "t").iterdir()) == []


def test_an_impossible_run_is_refused_in_seconds_by_the_command(tmp_path):
    """6.1 through the command itself: no traceback, no memory error, no temp folder."""
    result = run_cli("-c", "rsiflc", "--stop-time", "1e9", "-o", tmp_path / "out", "-q",
                     timeout=QUICK, temp=tmp_path / "t")
    assert_one_line_error(result, "1e+11 steps", "more than the 1 GiB")
    assert list((tmp_path / "t").iterdir()) == []


@pytest.mark.parametrize("plant, fragments", [
    (fmu_entry("binaries/linux64/AuvmsPlant.so", lambda data: b"\x7fELF garbage" * 100),
     ["component 'plant' (resources/AuvmsPlant.fmu): cannot load "
      "binaries/linux64/AuvmsPlant.so"]),
    (fmu_entry("binaries/linux64/AuvmsPlant.so"),
     ["component 'plant': resources/AuvmsPlant.fmu has no binaries/linux64/AuvmsPlant.so "
      "(platforms present: linux64)"]),
    (lambda data: rezip(data, extra=[("/tmp/ABSOLUTE_ENTRY_WRITTEN.txt", b"x")]),
     ["resources/AuvmsPlant.fmu: entry '/tmp/ABSOLUTE_ENTRY_WRITTEN.txt' is an absolute path"]),
    (lambda data: rezip(data, extra=[("resources/../../escaped.txt", b"x")]),
     ["entry 'resources/../../escaped.txt'", "leaves the archive"]),
    (lambda data: b"not a zip at all", ["resources/AuvmsPlant.fmu: not a readable FMU (zip)"]),
    (fmu_entry("binaries/linux64/AuvmsPlant_pythonfmu.so", lambda data: b"\x7fELF junk" * 99),
     ["component 'plant' (AuvmsPlant) failed to instantiate"]),                  # 6.4 holds
])
def test_a_broken_fmu_is_one_line(tmp_path, capsys, monkeypatch, plant, fragments):
    """6.3, 6.5, 6.6: a corrupt or missing binary, an entry outside the FMU: one line naming
    component, file and reason; nothing written outside."""
    broken = crafted_ssp(tmp_path / "broken.ssp", plant=plant)
    result = main_in_process(capsys, monkeypatch, tmp_path / "t", "--ssp", broken,
                             "--stop-time", "0.9", "-o", tmp_path / "out", "-q")
    assert_one_line_error(result, *fragments)
    assert not Path("/tmp/ABSOLUTE_ENTRY_WRITTEN.txt").exists()
    assert not (tmp_path / "escaped.txt").exists()
    assert list((tmp_path / "t").iterdir()) == []


def test_external_sources_are_refused_unless_allowed(tmp_path, capsys, monkeypatch):
    """4.1 through the command line, and its opt-in."""
    outside = tmp_path / "outside"
    outside.mkdir()
    shutil.copy(fmu_path("AuvmsPlant"), outside)
    crafted = crafted_ssp(tmp_path / "outside_abs.ssp", ssd=lambda text: text.replace(
        PLANT_SOURCE, f'source="{outside}/AuvmsPlant.fmu"'))
    common = ("--ssp", crafted, "--stop-time", "0.9", "-q", "-o", tmp_path / "out")
    assert_one_line_error(main_in_process(capsys, monkeypatch, tmp_path / "t", *common),
                          f"component 'plant': source '{outside}/AuvmsPlant.fmu' is outside "
                          f"the SSP {crafted} (sources must be inside the archive or folder; "
                          "--allow-external-sources permits it)")
    allowed = main_in_process(capsys, monkeypatch, tmp_path / "t", *common,
                              "--allow-external-sources")
    assert allowed.returncode == 0, allowed.stderr
    assert (tmp_path / "out" / "outside_abs.csv").is_file()


# -- item 7: one parser for every value, typed by the FMU variable -------------------------------
VALUE_CASES = [
    ("plant.noise_seed=1.5", "plant.noise_seed is an Integer: 1.5 is not a whole number"),
    ("plant.noise_seed=99999999999",
     "plant.noise_seed = 99999999999 is out of range 0..2147483647"),
    ("plant.noise_seed=true", "plant.noise_seed is an Integer: true is not a number"),
    ("plant.m_v=true", "plant.m_v is a Real: true is not a number"),
    ("plant.m_v=1e400", "plant.m_v is a Real: 1e400 is not a finite number"),
    ("plant.m_v=0x10", "plant.m_v is a Real: 0x10 is not a number"),
    ("plant.noise_enabled=0.5",
     "plant.noise_enabled is a Boolean: give true or false (or 1/0), not 0.5"),
    ("plant.noise_enabled=2", "plant.noise_enabled is a Boolean: give true or false (or 1/0), "
                              "not 2"),
    ("plant.x=3", "parameter override 'plant.x': not a parameter or input (causality output)"),
    ("plant.thrust_cmd_1=50", "parameter override 'plant.thrust_cmd_1': the input is fed by "
                              "controller.thrust_cmd_1"),
    ("plant.nosuch=1", "'nosuch' is not a variable of component 'plant'"),
]


@pytest.mark.parametrize("assignment, message", VALUE_CASES)
def test_run_and_sweep_refuse_a_value_alike(tmp_path, capsys, monkeypatch, assignment,
                                            message):
    """7.1-7.4, 7.6, 7.7, 7.9: `run --set`, `sweep --set` and `sweep --param` give the same
    line, exit 2, before any run."""
    common = ("--stop-time", "0.9", "-q")

    def line(*args):
        return assert_one_line_error(main_in_process(capsys, monkeypatch, tmp_path / "t", *args))
    lines = {
        "run --set": line("-c", "rsiflc", *common, "--set", assignment, "-o", tmp_path / "r"),
        "sweep --set": line("sweep", "--param", "controller.Kc=1,2", "--set", assignment,
                            *common, "-o", tmp_path / "s"),
        "sweep --param": line("sweep", "--param", assignment, *common, "-o", tmp_path / "s"),
    }
    assert set(lines.values()) == {lines["run --set"]}, lines
    assert message in lines["run --set"]
    assert not (tmp_path / "r").exists() and not (tmp_path / "s").exists()


def test_the_command_refuses_a_mistyped_value(tmp_path):
    """7.1 through the command itself (the table above runs in this process)."""
    assert_one_line_error(run_cli("-c", "rsiflc", "--stop-time", "0.9", "--set",
                                  "plant.noise_seed=1.5", "-o", tmp_path / "r", "-q",
                                  timeout=QUICK),
                          "plant.noise_seed is an Integer: 1.5 is not a whole number")


def test_a_parameter_set_twice_is_refused(tmp_path, capsys, monkeypatch):
    """7.8"""
    for command in (["-c", "rsiflc"], ["sweep", "--dry-run", "--param", "controller.Gamma=1"]):
        result = main_in_process(capsys, monkeypatch, tmp_path / "t", *command, "--set",
                                 "controller.Kc=1", "--set", "controller.Kc=5",
                                 "--stop-time", "0.9", "-q", "-o", tmp_path / "o")
        assert_one_line_error(result, "--set controller.Kc is given twice (1 and 5)")


# -- item 9: the smaller cases -------------------------------------------------------------------
def test_systems_are_named_unambiguously(tmp_path, capsys, monkeypatch):
    """9.3: two --ssp files of one name; 9.4: -c with --ssp."""
    for folder, controller in (("a", "rsiflc"), ("b", "pid")):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "auvms_rsiflc.ssp").write_bytes(ssp_path(controller).read_bytes())
    a, b = tmp_path / "a" / "auvms_rsiflc.ssp", tmp_path / "b" / "auvms_rsiflc.ssp"

    def refused(*args, fragments):
        assert_one_line_error(main_in_process(capsys, monkeypatch, tmp_path / "t", *args,
                                              "--stop-time", "0.9", "-q", "-o", tmp_path / "o"),
                              *fragments)
    for command in ([], ["sweep", "--dry-run", "--param", "controller.Kc=1"]):
        refused(*command, "--ssp", a, "--ssp", b,
                fragments=[f"two systems are named auvms_rsiflc ({a}, {b})", "rename one"])
        refused(*command, "--ssp", a, "--ssp", a, fragments=["is given twice"])
        refused(*command, "-c", "pid", "--ssp", a,
                fragments=["give either -c controllers or --ssp systems, not both"])
    assert_one_line_error(run_cli("-c", "pid", "--ssp", a, "-q", timeout=QUICK),
                          "give either -c controllers or --ssp systems, not both")
    assert not (tmp_path / "o").exists()


def test_a_divergence_reads_as_the_fmu_says_it(tmp_path):
    """9.2: the master passes the FMU's own message on, whole, after naming component and
    time (the wording of the plant's message is the plant's)."""
    result = run_cli("-c", "rsiflc", "-s", "paper", "--stop-time", "0.9", "--set",
                     "plant.dist_tau1=1e307",
                     "-o", tmp_path / "o", "-q", timeout=QUICK)
    line = assert_one_line_error(result, "error: component 'plant' (AuvmsPlant) failed in the "
                                         "step from t = 0.0 s: ")
    assert "Fatal" not in line and "Traceback" not in line and "PyObject" not in line


def test_an_internal_error_is_one_line_with_exit_code_70(monkeypatch, capsys):
    """Anything the code did not foresee is still one line, and says it is a bug."""
    from orchestration import cli

    def broken(args):
        raise ZeroDivisionError("a bug")
    monkeypatch.setitem(cli.COMMANDS, "run", broken)
    monkeypatch.delenv("AUVMS_DEBUG", raising=False)
    assert cli.main(["run", "-q"]) == 70
    error = capsys.readouterr().err.strip()
    assert error == ("error: internal error: ZeroDivisionError: a bug (AUVMS_DEBUG=1 shows the "
                     "traceback; please report it)")
