"""The report of the paper's claims: the statistics of a run, the claims' rules, the two
renderings of a report, the studies it reads, and `run` with several conditions end to
end."""
from __future__ import annotations

import base64
import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from closed_loop_results import closed_loop_results
from orchestration import claims, conditions, report
from orchestration.claims import (NOT, NOT_TESTED, PARTLY, REPRODUCED, Evidence, StudyResults,
                                  flat_up_to, range_end, run_statistics)
from orchestration.paths import PROJECT_ROOT

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def short_statistics():
    return {law: run_statistics(closed_loop_results(law, 3.0)) for law in ("rsiflc", "pid")}


def test_run_statistics_describe_the_run(short_statistics):
    stats = short_statistics["rsiflc"]
    json.dumps(stats, allow_nan=False)
    assert stats["metrics"]["run"]["stop_time"] == 3.0
    assert stats["effort"]["thrust_variation"] > 0 and 0 <= stats["effort"]["at_limit_share"] <= 1
    assert stats["joints"]["q1_min_deg"] <= 30.0 <= stats["joints"]["q1_max_deg"] + 1e-9
    # under the paper's noise the measured end effector is off by the bias (+0.01 m in x, y)
    # and the white part (std 0.01 m): 4 samples here
    delta = stats["true_minus_measured"]
    assert 0 < delta["x_mean"] < 0.03 and delta["x_rms"] > 0.01
    assert len(stats["path"]["time"]) == len(stats["path"]["task_inertia"]) == 4
    light, heavy = stats["path"]["task_inertia"][0]
    assert light == pytest.approx(1.344, abs=0.01) and heavy == pytest.approx(6.096, abs=0.05)
    assert stats["convergence"]["window"] == pytest.approx(3.0)


def test_settling_times_need_the_error_to_stay_below():
    time = np.arange(0, 10.01, 0.01)
    norm = np.where(time < 2.0, 1.0, 0.01)
    assert claims._settling_time(time, norm, 0.1) == pytest.approx(2.0)
    norm[-50:] = 1.0   # above again at the end
    assert claims._settling_time(time, norm, 0.1) is None
    norm[-50:] = 0.01
    norm[-150] = 1.0   # settles only 1.49 s before the end: counts (>= 1 s)
    assert claims._settling_time(time, norm, 0.1) == pytest.approx(time[-149])
    norm[-60] = 1.0    # 0.59 s before the end: too short to call settled
    assert claims._settling_time(time, norm, 0.1) is None
    assert claims._settling_time(time, np.zeros_like(time), 0.1) == 0.0


def test_range_ends_and_flat_spans():
    x, y = [0.0, 0.05, 0.1, 0.2], [1.0, 1.1, 2.5, 9.0]
    assert range_end(x, y) == 0.1 and range_end(x, [1.0, 1.0, 1.0, 1.0]) is None
    assert flat_up_to([0.1, 1, 5, 10, 80], [1.0, 1.0, 1.0, 1.4, 9.0], 5.0) == (0.1, 10)
    assert flat_up_to([0.1, 1, 5], [3.0, 1.0, 1.0], 5.0) == (1, 5)


def _evidence(rsiflc_x: float, cflc_x: float, analysis=None, studies=None) -> Evidence:
    def stats(x):
        axis = {"me": 2 * x, "rms": x, "l2": 14 * x, "n": 201}
        error = {"x": axis, "y": axis, "norm": {**axis, "rms": x * 2 ** 0.5}}
        return {"metrics": {"samplings": {"every_0.9s": {"true": error, "measured": error}}}}
    conditions = {c: {"rsiflc": stats(rsiflc_x), "cflc": stats(cflc_x), "smc": stats(0.004),
                      "pid": stats(0.2)} for c in ("paper", "paper_no_noise")}
    return Evidence(conditions, analysis, studies or {}, 0.01, 0.01)


def test_the_ranking_claim_follows_the_numbers():
    ours, verdict, reason = claims._table_iv_ranking(_evidence(0.001, 0.003))
    assert verdict == REPRODUCED and "RSIFLC 0.001 < CFLC 0.003" in ours
    assert claims._table_iv_ranking(_evidence(0.005, 0.003))[1] == NOT
    empty = Evidence({}, None, {}, 0.01, 0.01)
    assert claims._table_iv_ranking(empty)[1] == NOT_TESTED
    found = claims.claims(empty)       # every rule copes with no evidence at all
    assert len(found) == len(claims.CLAIMS) and {c.verdict for c in found} == {NOT_TESTED}


def test_gain_claims_name_what_ends_the_range():
    limits = {"Kc": 14.0, "Gamma": 8.4, "Lambda": 8.6, "model_error": 57.0}
    analysis = {"rsiflc_limits": {"default_lags": limits,
                                  "no_motor_lag": {**limits, "Kc": 78.0, "model_error": 78.0},
                                  "no_lags": {**limits, "Kc": 114.0, "model_error": 80.0}}}
    ours, verdict, reason = claims._inertia_claim(_evidence(0.001, 0.003, analysis))
    assert verdict == PARTLY and "joint-motor lag alone" in reason and "57 %" in ours
    kc = claims._gain_claim("Kc", "report-kc", 5.0, 80.0, "x")(_evidence(0.001, 0.003, analysis))
    assert kc[1] == PARTLY and "the lags together" in kc[2]
    gamma = claims._gain_claim("Gamma", "report-gamma", 2.0, 50.0, "x")(
        _evidence(0.001, 0.003, analysis))
    assert gamma[1] == NOT      # no lag-free limit reaches 50 in this made-up analysis
    study = StudyResults({"rsiflc": {1.0: 0.001, 5.0: 0.001, 20.0: 0.0012, 80.0: 0.1}}, 4, 0,
                         1.0, "Kc")
    with_sweep = claims._gain_claim("Kc", "report-kc", 5.0, 80.0, "x")(
        _evidence(0.001, 0.003, analysis, {"report-kc": study}))
    assert "for 1-20" in with_sweep[0]


def test_monte_carlo_claim_needs_its_study():
    assert claims._monte_carlo(_evidence(0.001, 0.003))[1] == NOT_TESTED
    values = {"rsiflc": {1.0: 0.00100, 2.0: 0.00101}, "smc": {1.0: 0.006, 2.0: 0.008}}
    study = StudyResults(values, 4, 0, 10.0, "model_seed")
    ours, verdict, _ = claims._monte_carlo(_evidence(0.001, 0.003,
                                                     studies={"report-montecarlo": study}))
    assert verdict == REPRODUCED and "SMC 0.007 / 0.008" in ours


def test_a_document_renders_as_markdown_and_as_one_self_contained_page(tmp_path):
    figure = tmp_path / "figs" / "a.png"
    figure.parent.mkdir()
    figure.write_bytes(PNG + b"data")
    document = report.Document()
    document.h(1, "Title <x>")
    document.p("text with `code & <tag>` and **bold** and [a link](other.html)")
    document.table(("claim", "verdict"), [("one | two", "partly"), ("three", "not tested")])
    document.figure(figure, "caption")
    document.items(["item"])
    markdown = report.render_markdown(document, tmp_path)
    assert "# Title <x>" in markdown and "| one \\| two | partly |" in markdown
    assert "![caption](figs/a.png)" in markdown
    page = report.render_html(document, "t")
    assert "<code>code &amp; &lt;tag&gt;</code>" in page and "<strong>bold</strong>" in page
    assert '<a href="other.html">a link</a>' in page and "Title &lt;x&gt;" in page
    assert '<td class="verdict-partly">partly</td>' in page
    assert '<td class="verdict-not-tested">not tested</td>' in page
    encoded = base64.b64encode(PNG + b"data").decode()
    assert f'src="data:image/png;base64,{encoded}"' in page and "figs/a.png" not in page


def test_a_study_is_read_from_its_runs_csv(tmp_path):
    folder = tmp_path / "report-kc"
    folder.mkdir()
    assert report.read_study(folder) is None
    header = ["key", "system", "stop_time", "axis:Kc", "status", "wall_time_s",
              claims.STUDY_METRIC]
    rows = [["a", "rsiflc", "180.0", "5.0", "ok", "3.0", "0.001"],
            ["b", "rsiflc", "180.0", "80.0", "failed", "1.0", ""],
            ["c", "rsiflc", "20.0", "5.0", "ok", "0.5", "0.5"],     # a shorter study: left out
            ["d", "pid_tuned", "180.0", "5.0", "ok", "3.0", "0.002"]]
    with (folder / "runs.csv").open("w", newline="") as stream:
        csv.writer(stream).writerows([header, *rows])
    found = report.read_study(folder)
    assert found.values == {"rsiflc": {5.0: 0.001}, "pid_tuned": {5.0: 0.002}}
    assert (found.runs, found.failed, found.wall_time, found.axis) == (3, 1, 7.0, "Kc")
    assert report.read_studies(tmp_path) == {"report-kc": found}


def test_a_retried_run_of_a_study_counts_once_as_its_latest_row(tmp_path):
    folder = tmp_path / "report-kc"
    folder.mkdir()
    header = ["key", "system", "stop_time", "axis:Kc", "status", "wall_time_s",
              claims.STUDY_METRIC]
    rows = [["a", "rsiflc", "180.0", "5.0", "failed", "1.0", ""],
            ["a", "rsiflc", "180.0", "5.0", "ok", "3.0", "0.001"]]   # --retry-failed
    with (folder / "runs.csv").open("w", newline="") as stream:
        csv.writer(stream).writerows([header, *rows])
    found = report.read_study(folder)
    assert found.values == {"rsiflc": {5.0: 0.001}}
    assert (found.runs, found.failed, found.wall_time) == (1, 0, 3.0)


def test_run_writes_the_conditions_side_by_side_with_the_claims(tmp_path):
    """Two conditions, two systems, 2 s: a folder per condition, the report in both forms
    with every figure inside the page, conditions.json, and the claims table."""
    out = tmp_path / "out"
    env = dict(os.environ, AUVMS_USE_CURRENT_PYTHON="1")
    result = subprocess.run(
        [sys.executable, str(PROJECT_ROOT / "orchestration" / "run.py"), "-c", "rsiflc",
         "-c", "pid_tuned", "-s", "paper", "-s", "initial_error", "--stop-time", "2",
         "--random-estimates", "3", "-o", str(out), "-q"], capture_output=True, text=True,
        env=env, timeout=900)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == str(out / "report.md")
    names = {p.name for p in out.iterdir()}
    assert {"report.md", "report.html", "conditions.json", "paper", "initial_error",
            "fig_conditions.png", "fig_pid_poles.png", "fig_convergence.png"} <= names
    assert {"rsiflc.csv", "pid_tuned.csv", "report.md", "fig11_vehicle_motion.png"} <= \
        {p.name for p in (out / "paper").iterdir()}
    data = json.loads((out / "conditions.json").read_text())
    assert set(data["conditions"]) == {"paper", "initial_error"}
    assert data["linear_analysis"]["pid"]["pid"]["routh_stable"] == [False, False]
    markdown = (out / "report.md").read_text()
    assert "| # | claim | where | ours | verdict | reason |" in markdown
    assert "### (e) initial end-effector error, no noise (`initial_error`, 2 s)" in markdown
    # the runs' CSVs for the conditions the report draws on only
    assert (out / "initial_error" / "rsiflc.csv").exists()
    page = (out / "report.html").read_text()
    pictures = [f for f in markdown.split("](") if f.split(")")[0].endswith(".png")]
    assert page.count("data:image/png;base64,") == len(pictures) > 5
    assert "<img" in page and 'src="fig' not in page
    # the random initial estimates reach the RSIFLC only (the PID has no estimator)
    assert data["overrides"]["paper/rsiflc"]["controller.upsilon0_x"] == \
        conditions.random_initial_estimates(3)["controller.upsilon0_x"]
    assert "controller.upsilon0_x" not in data["overrides"]["paper/pid_tuned"]
    assert "random initial estimates" in markdown
    # initial error: the end effector starts 0.05 m off in x and y
    assert data["conditions"]["initial_error"]["systems"]["rsiflc"]["convergence"]["e0"] == \
        pytest.approx(0.05 * 2 ** 0.5, rel=1e-9)


@pytest.mark.parametrize("args, fragment", [
    (["--initial-error", "0.1"], "'0.1' is not EX,EY"),
    (["--initial-error", "0.1,nan"], "'0.1,nan' is not EX,EY"),
    (["--model-seed", "-2"], "'-2' is not a whole number >= 0"),
    (["-s", "paper", "-s", "windy"], "invalid choice: 'windy'"),
])
def test_bad_scenario_options_stop_with_one_line(tmp_path, args, fragment):
    env = dict(os.environ, AUVMS_USE_CURRENT_PYTHON="1")
    result = subprocess.run([sys.executable, str(PROJECT_ROOT / "orchestration" / "run.py"),
                             *args, "-o", str(tmp_path / "out"), "-q"], capture_output=True,
                            text=True, env=env, timeout=300)
    lines = [line for line in result.stderr.splitlines() if not line.startswith("[")]
    assert result.returncode == 2 and len(lines) == 1 and fragment in lines[0], result.stderr
    assert not (tmp_path / "out").exists()
