"""Robustness studies (`run.py sweep`): value specs, presets, bad input (exit 2 before any
run: typed like `run --set`, studies too large to run refused by their count), local and
Dask execution with identical metrics and no temporary folder left, resume without repeating
finished runs, failed and crashed runs recorded while the study goes on. Short runs (1 s)
only."""
import csv
import gc
import os
import tempfile
import threading
import time
from pathlib import Path

import pytest

from auvmslib.interface import CONTROLLERS
from orchestration import cli, sweep, sweep_exec, workers
from orchestration.atomic import RESULTS_MARKER
from orchestration.errors import UsageError
from orchestration.metrics import METRIC_COLUMNS
from orchestration.paths import ssp_path
from orchestration.sweep import parse_param, parse_seeds, parse_values

STOP = "1"


def sweep_main(capsys, *args):
    """`run.py sweep ARGS` in this process: (exit code, stdout, stderr)."""
    code = cli.main(["sweep", *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def read_rows(folder):
    with open(folder / "runs.csv", newline="") as stream:
        return list(csv.DictReader(stream))


# -- specs -----------------------------------------------------------------------------------
def test_value_specs_lists_linear_and_log_ranges():
    assert parse_values("1,2.5,4", "t") == ((1.0, 2.5, 4.0), False)
    assert parse_values("lin:0.1:1:4", "t") == ((0.1, 0.4, 0.7, 1.0), False)
    values, log = parse_values("log:0.05:80:9", "t")
    assert log and len(values) == 9 and values[0] == 0.05 and values[-1] == 80.0
    assert values[4] == pytest.approx((0.05 * 80) ** 0.5, rel=1e-11)
    assert parse_values("0.05,0.5,5,50", "t")[1]          # a list spanning decades: log axis
    assert parse_values("true,false", "t") == ((True, False), False)
    assert parse_param("controller.Kc=lin:1:3:3").values == (1.0, 2.0, 3.0)
    assert parse_seeds("3") == (1, 2, 3) and parse_seeds("4-6") == (4, 5, 6)
    assert parse_seeds("7,2") == (7, 2)


@pytest.mark.parametrize("spec, fragment", [
    ("lin:1:2:0", "empty range"), ("log:0:1:3", "START and STOP > 0"),
    ("", "no values"), ("lin:1:2", "lin:START:STOP:COUNT"),
    ("1,1", "repeats"), ("lin:1:2:2.5", "not a whole number"), ("lin:1:nan:3", "finite"),
    ("lin:1:2:100001", r"has 100001 values, more than a study may run \(100000\)")])
def test_bad_value_specs(spec, fragment):
    with pytest.raises(UsageError, match=fragment):
        parse_values(spec, "--param controller.Kc")


def test_keys_are_stable_and_cover_every_setting():
    base = sweep.run_key("rsiflc", "build/ssp/auvms_rsiflc.ssp", "paper", 180.0, 0.01,
                         {"controller.Kc": 5.0, "plant.noise_seed": 1})
    assert base == sweep.run_key("rsiflc", "/elsewhere/auvms_rsiflc.ssp", "paper", 180, 0.01,
                                 {"plant.noise_seed": 1, "controller.Kc": 5.0})
    for changed in (("rsiflc", "x/auvms_rsiflc.ssp", "nominal", 180.0, 0.01),
                    ("rsiflc", "x/auvms_rsiflc.ssp", "paper", 20.0, 0.01),
                    ("rsiflc", "x/auvms_rsiflc.ssp", "paper", 180.0, 0.005)):
        assert sweep.run_key(*changed, {"controller.Kc": 5.0, "plant.noise_seed": 1}) != base
    assert sweep.run_key("rsiflc", "auvms_rsiflc.ssp", "paper", 180.0, 0.01,
                         {"controller.Kc": 5.0, "plant.noise_seed": 2}) != base
    assert sweep.run_key("rsiflc", "auvms_rsiflc.ssp", "paper", 180.0, 0.01,
                         {"controller.Kc": 5.0, "plant.noise_seed": 1}, "rebuilt") != base


def test_a_rebuilt_system_is_a_new_system(tmp_path):
    import shutil
    copy = tmp_path / "auvms_rsiflc.ssp"
    shutil.copy(ssp_path("rsiflc"), copy)
    _, before = _study("--ssp", str(copy), "--param", "controller.Kc=5")
    assert before[0].digest == sweep.ssp_digest(ssp_path("rsiflc"))
    with open(copy, "ab") as stream:        # a zip still readable, with other bytes
        stream.write(b"\0")
    _, after = _study("--ssp", str(copy), "--param", "controller.Kc=5")
    assert after[0].key != before[0].key


def _study(*args):
    parsed = cli.make_parser().parse_args(["sweep", *args])
    study = sweep.define_study(parsed)
    return study, sweep.expand(study)


def test_presets_run_counts_and_per_controller_mapping():
    counts = {name: len(_study("--preset", name)[1]) for name in sweep.PRESETS}
    assert counts == {"kc": 33, "gamma": 30, "lambda": 33, "inertia": 33, "montecarlo": 20,
                      "montecarlo-hard": 10, "t-motor": 8, "t-thruster": 6}
    study, specs = _study("--preset", "fig15a", *[x for c in CONTROLLERS
                                                  for x in ("-c", c)])
    assert len(specs) == 132 and study.name == "kc-paper-rsiflc-cflc-smc-pid"
    at_5 = {s.system: dict(s.overrides) for s in specs
            if dict(s.axes)["Kc"] == 5.0 and s.seed == 1}
    assert at_5["rsiflc"] == {"controller.Kc": 5.0, "plant.noise_seed": 1}
    assert at_5["cflc"]["controller.Kc"] == 5.0
    assert (at_5["smc"]["controller.Ks1"], at_5["smc"]["controller.Ks2"]) == (2.0, 3.0)
    assert [at_5["pid"][f"controller.{k}"] for k in ("KP", "KI", "KD")] == [2.5, 3.5, 1.0]
    _, inertia = _study("--preset", "inertia", "-c", "pid", "--seeds", "1")
    assert [dict(s.overrides)["controller.model_scale"] for s in inertia][:3] == [0.8, 0.75, 0.7]
    assert dict(inertia[-1].overrides)["controller.model_scale"] == 0.3
    _, smc = _study("--preset", "lambda", "-c", "smc", "--seeds", "2", "--stop-time", "20")
    assert len(smc) == 22 and {s.stop_time for s in smc} == {20.0}
    assert dict(smc[0].overrides)["controller.sliding_lambda"] == 1.0


@pytest.mark.parametrize("args, fragments", [
    (["--param", "controller.no_such_gain=1,2"], ["parameter override",
                                                   "'no_such_gain' is not a variable"]),
    (["--param", "sonar.range=1,2"], ["'sonar.range': no component of that name"]),
    (["--param", "controller.Kc=lin:1:5:0"], ["empty range"]),
    (["--param", "controller.Kc=1,fast"], ["controller.Kc is a Real: fast is not a number"]),
    (["--param", "controller.Kc=1,nan"], ["controller.Kc is a Real: nan is not a finite"]),
    (["--param", "plant.noise_seed=1.5"], ["plant.noise_seed is an Integer: 1.5 is not a "
                                           "whole number"]),
    (["--param", "plant.noise_seed=1,99999999999"], ["99999999999 is out of range"]),
    (["--param", "controller.Kc=1", "--seeds", "1,99999999999"], ["plant.noise_seed = "
                                                                  "99999999999 is out of range"]),
    (["--param", "controller.Kc=1,2", "--seeds", "99999999999"],
     ["more seeds than a study may run (100000)"]),
    (["--param", "controller.Kc=1,2", "--seeds", "1-50000000"], ["more seeds than a study"]),
    (["--param", "controller.Kc=lin:1:2:50000000"], ["50000000 values, more than a study"]),
    (["--param", "controller.Kc=lin:1:2:1000", "--param", "controller.Gamma=lin:1:2:1000"],
     ["the study has 1000000 runs, more than 100000"]),
    (["--param", "plant.thrust_cmd_1=1,2"], ["the input is fed by controller.thrust_cmd_1"]),
    (["--param", "controller.Kc=1", "--stop-time", "0.5"], ["need a run of at least 0.9 s"]),
    (["--param", "controller.ee_x_m=1,2"], ["not a parameter"]),
    (["--preset", "gamma", "-c", "smc"], ["no disturbance estimator"]),
    (["--preset", "lambda", "-c", "pid"], ["PID has no separate error-dynamics slope"]),
    (["--preset", "fig17"], ["unknown preset"]),
    (["--param", "controller.Kc=1", "--seeds", "0"], ["number of seeds"]),
    ([], ["nothing to sweep"]),
    (["--param", "controller.Kc=1", "--metric", "speed"], ["unknown"]),
    (["--param", "controller.Kc=1", "--step", "0.07"], ["whole number of steps"]),
    (["--param", "controller.Kc=1", "--stop-time", "1e9"], ["more than the 1 GiB"]),
    (["--param", "controller.Kc=1", "--scheduler", "tcp://127.0.0.1:1", "-j", "2"],
     ["apply to local execution"]),
])
def test_bad_input_is_one_line_exit_2_before_any_run(tmp_path, capsys, args, fragments):
    out = tmp_path / "study"
    if "--stop-time" not in args:
        args = [*args, "--stop-time", STOP]
    code, stdout, stderr = sweep_main(capsys, *args, "-o", out, "-q")
    lines = [line for line in stderr.splitlines() if not line.startswith("[")]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), stderr
    assert all(f in lines[0] for f in fragments), lines[0]
    assert not out.exists()


# -- execution -------------------------------------------------------------------------------
METRICS = list(METRIC_COLUMNS)


def test_local_and_dask_executions_give_identical_metrics(tmp_path, monkeypatch):
    """...and neither leaves a temporary folder (5.4: each worker used to leave one per
    system)."""
    from distributed import LocalCluster
    temp = tmp_path / "tmp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    monkeypatch.setenv("TMPDIR", str(temp))
    args = ["--param", "controller.Kc=2,20", "--seeds", "2", "--stop-time", STOP, "-q"]
    results = {}
    study, specs = _study(*args, "-o", str(tmp_path / "local"))
    assert sweep_exec.run_study(study, specs, jobs=2, quiet=True).executed == 4
    working_dir = Path.cwd()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        study, specs = _study(*args, "-o", str(tmp_path / "dask"))
        done = sweep_exec.run_study(study, specs, scheduler=cluster.scheduler_address,
                                    quiet=True)
        assert (done.executed, done.failed) == (4, 0)
    assert Path.cwd() == working_dir    # two threads loading FMUs left it in a deleted folder
    for where in ("local", "dask"):
        rows = read_rows(tmp_path / where)
        assert len(rows) == 4 and {r["status"] for r in rows} == {"ok"}
        results[where] = {r["key"]: [r[m] for m in METRICS] for r in rows}
    assert results["local"] == results["dask"]          # the same digits, hence bit for bit
    noisy = {tuple(v) for v in results["local"].values()}
    assert len(noisy) == 4                               # seeds and gains do change the runs
    gc.collect()                # the Dask threads' systems, as at the end of a worker process
    assert [p.name for p in temp.iterdir() if p.name != "dask-scratch-space"] == []


def test_resume_repeats_no_finished_run(tmp_path, capsys):
    out = tmp_path / "study"
    args = ["--param", "controller.Kc=1,3", "--param", "controller.Gamma=2", "--seeds", "2",
            "--stop-time", STOP, "-o", out, "-j", "2", "-q"]
    code, stdout, _ = sweep_main(capsys, *args)
    assert code == 0 and "4 runs executed (0 failed), 0 skipped" in stdout
    first = read_rows(out)
    assert len(first) == 4
    # An interruption: the last two rows never made it, and a torn half row did.
    lines = (out / "runs.csv").read_text().splitlines(keepends=True)
    (out / "runs.csv").write_text("".join(lines[:3]) + lines[3][:25])
    code, stdout, _ = sweep_main(capsys, *args)
    assert code == 0 and "2 runs executed (0 failed), 2 skipped as already done" in stdout
    second = read_rows(out)
    assert len(second) == 4 and {r["key"] for r in second} == {r["key"] for r in first}
    kept = {r["key"]: r["finished_utc"] for r in first[:2]}
    assert all(r["finished_utc"] == kept[r["key"]] for r in second if r["key"] in kept)
    rerun = {r["key"]: r for r in second[2:]}
    for row in first[2:]:                                # rerun runs give the same numbers
        assert [rerun[row["key"]][m] for m in METRICS] == [row[m] for m in METRICS]
    code, stdout, _ = sweep_main(capsys, *args)
    assert code == 0 and "0 runs executed (0 failed), 4 skipped" in stdout
    assert len(read_rows(out)) == 4
    summary = (out / "summary.md").read_text()
    assert "| 1 |" in summary and "| 3 |" in summary and "ok 4, failed 0" in summary
    assert (out / "fig_sweep_true_norm_l2.png").stat().st_size > 10_000


def test_a_failing_run_is_recorded_and_the_study_goes_on(tmp_path, capsys):
    out = tmp_path / "study"
    args = ["--param", "controller.Kc=-1,5", "--stop-time", STOP, "-o", out, "-j", "2", "-q"]
    code, stdout, _ = sweep_main(capsys, *args)
    assert code == 0 and "2 runs executed (1 failed)" in stdout
    rows = {r["axis:controller.Kc"]: r for r in read_rows(out)}
    assert rows["-1.0"]["status"] == "failed" and rows["-1.0"]["true_norm_l2"] == ""
    assert "Kc = -1.0 refused" in rows["-1.0"]["error"]
    assert rows["5.0"]["status"] == "ok" and float(rows["5.0"]["true_norm_l2"]) > 0
    assert "Failed runs (1)" in (out / "summary.md").read_text()
    code, stdout, _ = sweep_main(capsys, *args)           # failed runs count as finished
    assert "0 runs executed" in stdout
    code, stdout, _ = sweep_main(capsys, *args, "--retry-failed")
    assert "1 runs executed (1 failed), 1 skipped" in stdout


def test_a_crashed_worker_fails_only_its_run(tmp_path):
    study, specs = _study("--param", "controller.Kc=5", "--stop-time", "60",
                          "-o", str(tmp_path))
    long_run = specs[0].as_dict()
    worker = workers.Worker(timeout=None)
    try:
        def crash():
            while worker.process is None:
                time.sleep(0.05)
            time.sleep(1.0)
            os.kill(worker.process.pid, 9)
        killer = threading.Thread(target=crash)
        killer.start()
        with pytest.raises(workers.WorkerError, match=r"died after [\d.]+ s \(signal SIGKILL\)"):
            worker.call(sweep_exec.execute_run, long_run)
        killer.join()
        short = dict(long_run, stop_time=0.9)
        assert worker.call(sweep_exec.execute_run, short)["status"] == "ok"   # a new worker
    finally:
        worker.stop()
    timed = workers.Worker(timeout=0.5)
    try:
        with pytest.raises(workers.WorkerError, match="timed out after 0.5 s"):
            timed.call(sweep_exec.execute_run, long_run)
        assert timed.process is None            # stopped, and reaped
    finally:
        timed.stop()
    record = sweep_exec.failed_record(long_run, sweep_exec._described(
        workers.WorkerError("timed out after 0.5 s (the worker process was stopped)")))
    assert record["error"] == "timed out after 0.5 s (the worker process was stopped)"


def test_progress_line_counts_and_time_left():
    progress = sweep_exec.Progress(10, quiet=True)
    progress.update(4, 2, 1)
    line = progress.line(progress.started + 8.0)
    assert "4/10 done, 2 running, 1 failed, 12 s left" in line


def test_sweep_help_documents_the_options(capsys):
    with pytest.raises(SystemExit):
        cli.make_parser().parse_args(["sweep", "--help"])
    text = capsys.readouterr().out
    for option in ("--preset", "--param", "--seeds", "--scheduler", "--jobs", "--retry-failed",
                   "--stop-time", "lin:START:STOP:COUNT"):
        assert option in text
    assert ssp_path("rsiflc").exists()


def test_a_study_folder_runs_one_sweep_at_a_time(tmp_path, capsys):
    out = tmp_path / "study"
    out.mkdir()
    held = sweep_exec._lock(out)
    try:
        code, _, stderr = sweep_main(capsys, "--param", "controller.Kc=1", "--stop-time", STOP,
                                     "-o", out, "-q")
    finally:
        held.close()
    assert code == 2 and "in use by another sweep" in stderr
    assert not (out / "runs.csv").exists()


@pytest.mark.parametrize("foreign, fragment", [
    ("notes.txt", "is not a study folder (it holds notes.txt)"),
    (RESULTS_MARKER, "is a results folder of run"),
])
def test_a_study_folder_is_never_a_users_folder(tmp_path, capsys, foreign, fragment):
    """A sweep writes summary.md, runs.csv and figures into its folder: a folder that is not
    a study's is refused (item 1 for sweeps), a study's own one resumes."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / foreign).write_text("mine")
    code, _, stderr = sweep_main(capsys, "--param", "controller.Kc=1", "--stop-time", STOP,
                                 "-o", out, "-q")
    assert code == 2 and fragment in stderr and len(stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in out.iterdir()) == [foreign]


def test_partial_files_of_a_killed_sweep_go_at_the_next_start(tmp_path, capsys):
    out = tmp_path / "study"
    args = ["--param", "controller.Kc=1", "--stop-time", STOP, "-o", out, "-j", "1", "-q"]
    assert sweep_main(capsys, *args)[0] == 0
    torn = out / ".summary.md.partial-0123456789ab"
    torn.write_text("half")
    assert sweep_main(capsys, *args)[0] == 0
    assert not torn.exists()
