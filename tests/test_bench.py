"""The benchmark script runs every measurement, writes comparable JSON and explains bad input.
(Its figures are timings, printed, not asserted: speed targets live in the benchmark.)"""
import json
import subprocess
import sys

import pytest

from orchestration.paths import PROJECT_ROOT

BENCH = [sys.executable, str(PROJECT_ROOT / "orchestration" / "bench.py")]


def run_bench(*args):
    return subprocess.run([*BENCH, *map(str, args)], capture_output=True, text=True,
                          cwd=PROJECT_ROOT, timeout=600)


@pytest.fixture(scope="module")
def short_benchmark(tmp_path_factory):
    path = tmp_path_factory.mktemp("bench") / "bench.json"
    result = run_bench("-c", "pid", "--stop-time", "0.3", "--repeat", "2", "--skip", "run-py",
                       "--json", path)
    assert result.returncode == 0, result.stderr[-3000:]
    return path, result.stdout


def test_benchmark_measures_every_kind_and_writes_json(short_benchmark):
    path, stdout = short_benchmark
    report = json.loads(path.read_text())
    runs = report["runs"]["pid"]
    assert set(runs) == {"cosim", "inprocess", "libcosim"}
    for figures in runs.values():
        assert len(figures["wall_s"]["samples"]) == 2 and figures["wall_s"]["min"] > 0
        assert figures["peak_rss_mb"] > 10
    assert set(report["ratios"]["pid"]) == {"cosim/inprocess", "cosim/inprocess paired",
                                           "cosim/inprocess best", "cosim x real time",
                                           "libcosim/cosim"}
    assert report["ratios"]["pid"]["cosim/inprocess best"] == pytest.approx(
        runs["cosim"]["wall_s"]["min"] / runs["inprocess"]["wall_s"]["min"])
    paired = [c / i for c, i in zip(runs["cosim"]["wall_s"]["samples"],
                                    runs["inprocess"]["wall_s"]["samples"])]
    assert report["ratios"]["pid"]["cosim/inprocess paired"] == pytest.approx(
        sum(paired) / 2)  # the median of two
    # The in-process floor is the co-simulation's computation without FMI: bit for bit.
    assert report["agreement"]["pid"]["max_abs_difference_m"] == 0.0
    items = [row[0] for row in report["breakdown"]["pid"]]
    assert "plant integration (model)" in items and "FMI doStep plant" in items
    assert "per communication step, pid" in stdout and "FMI and data exchange:" in stdout


def test_a_later_run_compares_with_an_earlier_one(short_benchmark, tmp_path):
    earlier, _ = short_benchmark
    result = run_bench("-c", "pid", "--stop-time", "0.1", "--repeat", "1", "--skip", "run-py",
                       "--skip", "libcosim", "--skip", "breakdown", "--json",
                       tmp_path / "later.json", "--compare", earlier)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "compared with" in result.stdout and "x faster" in result.stdout


def test_an_unreadable_comparison_file_is_one_line_and_exit_2(tmp_path):
    missing = tmp_path / "none.json"
    result = run_bench("--compare", missing, "--json", tmp_path / "out.json")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"error: cannot read --compare file {missing}: [Errno 2] No such file or directory: "
        f"'{missing}'"]
    assert not (tmp_path / "out.json").exists()
