"""The FMUs a command runs (orchestration/systems.py): `--variant native|python` in run,
regress and sweep, and `--fmu component=FILE`, a user's FMU in place of a component, checked
against the component's contract first (one line per variable, exit code 2) and then run,
compared and reported like the project's own. Every command runs with its own temp folder,
which it must leave empty, and the user's file is never changed."""
import csv
import hashlib
import json
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from auvmslib.interface import CONFIGURATIONS, PAPER_PARAMETER_SETS
from cli_helpers import main_in_process
from orchestration.native_build import native_fmu_path
from orchestration.paths import fmu_path

NATIVE_PID = native_fmu_path("PidController")
NATIVE_PLANT = native_fmu_path("AuvmsPlant")
CONTRACT = "(docs/interfaces.md)"


def _digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _rows(path: Path) -> list[list[str]]:
    with open(path, newline="") as stream:
        return list(csv.reader(stream))


def edited_fmu(source: Path, target: Path, edit) -> Path:
    """A copy of the FMU `source` whose modelDescription.xml is changed by edit(variables),
    variables: name -> ScalarVariable element."""
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(target, "w") as copy:
        for info in original.infolist():
            data = original.read(info)
            if info.filename == "modelDescription.xml":
                root = etree.fromstring(data)
                edit({v.get("name"): v for v in root.iter("ScalarVariable")})
                data = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
            copy.writestr(info, data)
    return target


def rename(name, new):
    def edit(variables):
        variables[name].set("name", new)
    return edit


def set_unit(name, unit):
    def edit(variables):
        variables[name].find("Real").set("unit", unit)
    return edit


def make_local(name):
    def edit(variables):
        variables[name].set("causality", "local")
        variables[name].find("Real").attrib.pop("start", None)
    return edit


def every(*edits):
    def edit(variables):
        for one in edits:
            one(variables)
    return edit


def cli(capsys, monkeypatch, tmp_path, *args):
    result = main_in_process(capsys, monkeypatch, tmp_path / "tmp", *args)
    assert list((tmp_path / "tmp").iterdir()) == [], "the command left a temporary folder"
    return result


def test_a_native_controller_swapped_into_a_python_run_matches_the_stock_one(
        tmp_path, capsys, monkeypatch):
    """The native PID FMU given as the controller of the pythonfmu systems is a system of its
    own, named after its model; it gives the stock PID's run bit for bit (the two forms are
    bit-identical), appears in the tables and the report, and its file is only read."""
    before = _digest(NATIVE_PID)
    out = tmp_path / "out"
    result = cli(capsys, monkeypatch, tmp_path, "-c", "pid", "-s", "paper", "--variant",
                 "python", "--fmu", f"controller={NATIVE_PID}", "--stop-time", "2", "-j", "1",
                 "-o", out, "-q")
    assert result.returncode == 0, result.stderr
    assert _digest(NATIVE_PID) == before
    stock, swapped = _rows(out / "pid.csv"), _rows(out / "PidController.csv")
    assert len(stock) == 202 and stock == swapped
    labels = {row[2] for row in _rows(out / "table_iv.csv")[1:]}
    assert labels == {"PID", "PidController"}
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["fmus"]["variant"] == "python"
    assert list(metrics["fmus"]["swapped"]) == [f"--fmu controller={NATIVE_PID}"]
    assert set(metrics["controllers"]) == {"pid", "PidController"}
    report = (out / "report.md").read_text()
    assert "- variant: python (the FMUs of build/fmus/)" in report
    assert f"- --fmu controller={NATIVE_PID}: model PidController, GUID {{" in report


def test_the_variants_give_the_same_run_and_say_which_ran(tmp_path, capsys, monkeypatch):
    outputs = {}
    for variant in ("native", "python"):
        outputs[variant] = out = tmp_path / variant
        result = cli(capsys, monkeypatch, tmp_path, "-c", "rsiflc", "-s", "paper", "--variant",
                     variant, "--stop-time", "1", "-o", out, "-q")
        assert result.returncode == 0, result.stderr
        assert json.loads((out / "metrics.json").read_text())["fmus"]["variant"] == variant
    assert _rows(outputs["native"] / "rsiflc.csv") == _rows(outputs["python"] / "rsiflc.csv")
    assert "- variant: native (the FMUs of build/fmus/native/)" in \
        (outputs["native"] / "report.md").read_text()


@pytest.mark.parametrize("variant", ["native", "python"])
def test_both_variants_pass_the_regression_check(tmp_path, capsys, monkeypatch, variant):
    """The references hold for either form, the chattering nominal SMC statistically: every
    system (CONFIGURATIONS) in both referenced sets."""
    result = cli(capsys, monkeypatch, tmp_path, "regress", "--variant", variant, "-q")
    assert result.returncode == 0, result.stdout
    assert result.stdout.count(": ok") == len(CONFIGURATIONS) * len(PAPER_PARAMETER_SETS)
    assert result.stdout.splitlines()[0].startswith(
        f"regress: the {'native C' if variant == 'native' else 'pythonfmu'} FMUs")


def test_a_swapped_plant_is_checked_by_the_regression_references(tmp_path, capsys, monkeypatch):
    """The native plant in the pythonfmu systems passes the references of the stock systems."""
    result = cli(capsys, monkeypatch, tmp_path, "regress", "--variant", "python", "-c", "pid",
                 "-s", "paper", "--fmu", f"plant={NATIVE_PLANT}", "-q")
    assert result.returncode == 0, result.stdout
    assert "paper/pid: ok" in result.stdout and f"--fmu plant={NATIVE_PLANT}" in result.stdout


def test_a_swapped_controller_is_swept_like_the_others(tmp_path, capsys, monkeypatch):
    study = tmp_path / "study"
    result = cli(capsys, monkeypatch, tmp_path, "sweep", "--variant", "python", "--fmu",
                 f"controller={NATIVE_PID}", "--param", "controller.KP=2.5,5", "--seeds", "1",
                 "--stop-time", "1", "-j", "1", "-o", study, "-q")
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader(open(study / "runs.csv", newline="")))
    assert [(r["system"], r["status"]) for r in rows] == [("PidController", "ok")] * 2
    assert "PidController (auvms_PidController.ssp)" in (study / "summary.md").read_text()


@pytest.mark.parametrize("variant, archive", [("native", "auvms_rsiflc_native.ssp"),
                                              ("python", "auvms_rsiflc.ssp")])
def test_a_sweep_runs_the_chosen_variant(tmp_path, capsys, monkeypatch, variant, archive):
    study = tmp_path / "study"
    result = cli(capsys, monkeypatch, tmp_path, "sweep", "--variant", variant, "--param",
                 "controller.Kc=1,2", "--seeds", "1", "--stop-time", "1", "-j", "1", "-o",
                 study, "-q")
    assert result.returncode == 0, result.stderr
    assert f"rsiflc ({archive})" in (study / "summary.md").read_text()


def test_parameters_a_user_fmu_lacks_are_left_out_and_said(tmp_path, capsys, monkeypatch):
    """The paper set's controller.model_scale = 0.8 does not apply to a controller without
    that parameter: the run goes on, and says so."""
    mine = edited_fmu(NATIVE_PID, tmp_path / "Mine.fmu", rename("model_scale", "scale"))
    out = tmp_path / "out"
    result = cli(capsys, monkeypatch, tmp_path, "--fmu", f"controller={mine}", "-s", "paper",
                 "--stop-time", "1", "-o", out)
    assert result.returncode == 0, result.stderr
    note = ("system 'PidController': the controller's FMU has no parameter model_scale of the "
            "'paper' set; left out")
    assert f"[run] note: {note}" in result.stderr
    assert f"- note: {note}" in (out / "report.md").read_text()
    assert sorted(p.name for p in out.glob("*.csv")) == ["PidController.csv", "table_iv.csv"]


CONTRACT_CASES = {
    "renamed output": (NATIVE_PID, "controller", rename("fx_task", "f_x"),
                       ["output 'fx_task' (Real, unit 'N') is missing; the controller's "
                        "contract needs it"]),
    "wrong unit": (NATIVE_PID, "controller", set_unit("thrust_cmd_1", "N.m"),
                   ["output 'thrust_cmd_1' has unit 'N.m'; the controller's contract says "
                    "unit 'N'"]),
    "wrong causality": (NATIVE_PID, "controller", make_local("xd"),
                        ["'xd' has causality 'local'; the controller's contract says input "
                         "(Real, unit 'm')"]),
    "three at once": (NATIVE_PID, "controller",
                      every(rename("fx_task", "f_x"), set_unit("thrust_cmd_1", "N.m"),
                            make_local("xd")),
                      ["'xd' has causality 'local'; the controller's contract says input "
                       "(Real, unit 'm')",
                       "output 'thrust_cmd_1' has unit 'N.m'; the controller's contract says "
                       "unit 'N'",
                       "output 'fx_task' (Real, unit 'N') is missing; the controller's "
                       "contract needs it"]),
    "plant": (fmu_path("AuvmsPlant"), "plant", set_unit("ee_x", "rad"),
              ["output 'ee_x' has unit 'rad'; the plant's contract says unit 'm'"]),
    "trajectory": (native_fmu_path("TaskTrajectory"), "trajectory", rename("ayd", "a_y"),
                   ["output 'ayd' (Real, unit 'm/s2') is missing; the trajectory's contract "
                    "needs it"]),
}


@pytest.mark.parametrize("case", CONTRACT_CASES)
def test_an_fmu_that_breaks_the_contract_is_refused_line_by_line(tmp_path, capsys,
                                                                 monkeypatch, case):
    source, component, edit, lines = CONTRACT_CASES[case]
    broken = edited_fmu(source, tmp_path / "Broken.fmu", edit)
    before = _digest(broken)
    result = cli(capsys, monkeypatch, tmp_path, "--fmu", f"{component}={broken}", "-o",
                 tmp_path / "out", "-q")
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"error: --fmu {component}={broken}: {line} {CONTRACT}" for line in lines]
    assert not (tmp_path / "out").exists() and _digest(broken) == before


def _not_a_zip(tmp_path):
    (tmp_path / "notes.fmu").write_text("not an FMU")
    return tmp_path / "notes.fmu", "not a readable FMU (zip): File is not a zip file"


def _no_description(tmp_path):
    with zipfile.ZipFile(tmp_path / "empty.fmu", "w") as archive:
        archive.writestr("readme.txt", "nothing")
    return tmp_path / "empty.fmu", "not an FMU (no modelDescription.xml in the archive)"


def _folder(tmp_path):
    (tmp_path / "folder.fmu").mkdir()
    return tmp_path / "folder.fmu", "not a file"


def _missing(tmp_path):
    return tmp_path / "none.fmu", "no such file"


@pytest.mark.parametrize("make", [_not_a_zip, _no_description, _folder, _missing])
def test_a_file_that_is_not_an_fmu_is_one_line(tmp_path, capsys, monkeypatch, make):
    path, message = make(tmp_path)
    result = cli(capsys, monkeypatch, tmp_path, "--fmu", f"controller={path}", "-o",
                 tmp_path / "out", "-q")
    assert result.returncode == 2
    assert result.stderr.splitlines() == [f"error: --fmu controller={path}: {message}"]


@pytest.mark.parametrize("args, message", [
    (["--fmu", "arm=x.fmu"], "argument --fmu: 'arm' is not a component of the systems "
                             "(components: trajectory, controller, plant) (see --help)"),
    (["--fmu", "plant"], "argument --fmu: 'plant' is not of the form component=FILE.fmu "
                         "(see --help)"),
    (["--variant", "fortran"], "argument --variant: invalid choice: 'fortran' (choose from "
                               "'native', 'python') (see --help)"),
    (["--fmu", f"plant={NATIVE_PLANT}", "--fmu", f"plant={NATIVE_PLANT}"],
     f"--fmu plant= is given twice ({NATIVE_PLANT}, {NATIVE_PLANT})"),
    (["--fmu", f"controller={NATIVE_PID}", "--fmu", f"controller={NATIVE_PID}"],
     f"--fmu controller={NATIVE_PID}: two systems would be named PidController (results are "
     "named after a controller's model name): rename the file or leave out the other"),
    (["--ssp", "x.ssp", "--variant", "python"], "--variant chooses the project's FMUs; an "
                                                "--ssp system brings its own: give one or the "
                                                "other"),
    (["--ssp", "x.ssp", "--fmu", f"plant={NATIVE_PLANT}"],
     "--fmu swaps a component of the project's systems; an --ssp system is the user's own: "
     "give one or the other"),
])
def test_impossible_choices_of_fmus_are_one_line(tmp_path, capsys, monkeypatch, args, message):
    result = cli(capsys, monkeypatch, tmp_path, *args, "-o", tmp_path / "out", "-q")
    assert result.returncode == 2
    assert result.stderr.splitlines() == [f"error: {message}"]
