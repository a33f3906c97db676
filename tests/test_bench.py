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
                       "--skip", "sweep", "--json", path)
    assert result.returncode == 0, result.stderr[-3000:]
    return path, result.stdout


KINDS = {"python", "python-inprocess", "native", "native-libcosim", "native-floor"}
RATIOS = {"python / native", "python / python-inprocess", "native-libcosim / native",
          "native / native-floor"}


def test_benchmark_measures_every_kind_and_writes_json(short_benchmark):
    path, stdout = short_benchmark
    report = json.loads(path.read_text())
    runs = report["runs"]["pid"]
    assert set(runs) == KINDS
    for figures in runs.values():
        assert len(figures["wall_s"]["samples"]) == 2 and figures["wall_s"]["min"] > 0
        assert figures["peak_rss_mb"] > 10
    ratios = report["ratios"]["pid"]
    assert set(ratios) == RATIOS
    samples = {kind: runs[kind]["wall_s"]["samples"] for kind in KINDS}
    assert ratios["python / native"]["best"] == pytest.approx(
        min(samples["python"]) / min(samples["native"]))
    paired = [a / b for a, b in zip(samples["native"], samples["native-floor"])]
    assert ratios["native / native-floor"]["paired"] == pytest.approx(sum(paired) / 2)
    # Every kind computes the same closed loop: the FMUs of both forms, the Python model
    # library and the C host bit for bit; libcosim to round-off (its own exchange order).
    agreement = report["agreement"]["pid"]
    assert {k: v for k, v in agreement.items() if k != "native-libcosim"} == \
        dict.fromkeys(KINDS - {"native-libcosim"}, 0.0)
    assert agreement["native-libcosim"] < 1e-9
    items = [row[0] for row in report["breakdown"]["pid"]]
    assert "plant integration (model)" in items and "FMI doStep plant" in items
    assert "per communication step, pid" in stdout and "FMI and data exchange:" in stdout
    assert "native / native-floor" in stdout


def test_the_sweep_is_timed_in_both_variants(tmp_path):
    """The before/after of whole commands (run.py's is the same code with another command)."""
    path = tmp_path / "bench.json"
    result = run_bench("-c", "pid", "--stop-time", "0.1", "--repeat", "1", "--skip",
                       "libcosim", "--skip", "floor", "--skip", "inprocess", "--skip",
                       "breakdown", "--skip", "run-py", "--sweep-stop-time", "0.9",
                       "--sweep-seeds", "1", "--json", path)
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads(path.read_text())
    assert "run_py" not in report
    sweep = report["sweep"]
    assert sweep["python"]["wall_s"]["min"] > 0 and sweep["native"]["wall_s"]["min"] > 0
    assert sweep["python/native"]["median"] == pytest.approx(
        sweep["python"]["wall_s"]["median"] / sweep["native"]["wall_s"]["median"])
    assert "sweep --preset kc, four controllers, 1 seeds (0.9 s runs" in result.stdout


def test_a_later_run_compares_with_an_earlier_one(short_benchmark, tmp_path):
    earlier, _ = short_benchmark
    result = run_bench("-c", "pid", "--stop-time", "0.1", "--repeat", "1", "--skip", "run-py",
                       "--skip", "sweep", "--skip", "libcosim", "--skip", "breakdown", "--json",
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
