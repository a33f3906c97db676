"""Reference results: writing, loading, comparing, reporting differences."""
import numpy as np
import pytest

from closed_loop_results import as_structured_array, closed_loop_results
from orchestration.regression import (REFERENCE_COLUMNS, STATISTICAL_METRICS, Difference,
                                      compare_to_reference, default_tolerance, downsample,
                                      format_differences, load_reference,
                                      rounding_sensitivity, write_reference)


@pytest.fixture(scope="module")
def run():
    return closed_loop_results("rsiflc", 3.0)


@pytest.fixture
def reference(tmp_path, run):
    write_reference(run, "short", "rsiflc", tmp_path)
    return tmp_path


def perturbed(results, column, t, delta):
    changed = dict(results)
    changed[column] = results[column].copy()
    changed[column][int(round(t / 0.01))] += delta
    return changed


def test_reference_files_are_small_and_exact(reference, run):
    json_path, csv_path = reference / "short" / "rsiflc.json", reference / "short" / "rsiflc.csv"
    assert json_path.is_file() and csv_path.is_file()
    assert csv_path.stat().st_size < 4000
    assert csv_path.read_text().splitlines()[0] == ",".join(("time",) + REFERENCE_COLUMNS)
    document, table = load_reference("short", "rsiflc", reference)
    np.testing.assert_array_equal(table["time"], [0.0, 1.0, 2.0, 3.0])
    expected = downsample(run)
    for column in expected:
        np.testing.assert_array_equal(table[column], expected[column])   # bit for bit
    assert document["metrics"]["run"]["stop_time"] == 3.0


def test_a_rerun_reproduces_the_reference(reference):
    """Same seed, same steps: a fresh run matches bit for bit, so it passes any tolerance."""
    rerun = closed_loop_results("rsiflc", 3.0)
    assert compare_to_reference(rerun, "short", "rsiflc", reference, rtol=0, atol=0) == []


def test_master_structured_array_is_compared_like_a_mapping(reference, run):
    assert compare_to_reference(as_structured_array(run), "short", "rsiflc", reference, rtol=0, atol=0) == []


def test_a_perturbed_column_fails_naming_column_and_time(reference, run):
    changed = perturbed(run, "plant.ee_x", 2.0, 1e-5)
    differences = compare_to_reference(changed, "short", "rsiflc", reference)
    columns = [d for d in differences if d.time is not None]
    assert len(columns) == 1
    (difference,) = columns
    assert difference.variable == "plant.ee_x" and difference.time == 2.0
    assert difference.reference == run["plant.ee_x"][200]
    assert difference.actual == run["plant.ee_x"][200] + 1e-5
    assert difference.tolerance == pytest.approx(1e-8 + 1e-6 * abs(run["plant.ee_x"][200]))
    # The every-step RMS of the x error moves too; the 0.9 s sampling does not contain 2 s.
    metrics = {d.variable for d in differences if d.time is None}
    assert "metrics.every_step.true.x.rms" in metrics
    assert not any(v.startswith("metrics.every_0.9s") for v in metrics)


def test_changes_within_tolerance_pass_and_tolerances_can_be_overridden(reference, run):
    assert compare_to_reference(perturbed(run, "plant.q1", 1.0, 1e-10), "short", "rsiflc",
                                reference) == []
    big = perturbed(run, "controller.fx_task", 3.0, 1e-3)
    assert [d.variable for d in compare_to_reference(big, "short", "rsiflc", reference)
            if d.time is not None] == ["controller.fx_task"]
    assert compare_to_reference(big, "short", "rsiflc", reference, atol=1e-2) == []


def test_rounding_sensitivity_names_the_column_a_twin_run_leaves(run):
    assert rounding_sensitivity(run, perturbed(run, "plant.q2", 2.0, 1e-12)) is None
    reason = rounding_sensitivity(run, perturbed(run, "plant.q2", 2.0, 1e-4))
    assert "changed plant.q2 by 0.0001 at t = 2 s" in reason and "statistics" in reason


def test_a_statistical_reference_is_compared_on_its_statistics(tmp_path, run):
    """A rounding-sensitive reference (e.g. the chattering nominal SMC) passes a run whose
    trajectory differs, as long as the error and control-input RMS stay within 25 %."""
    write_reference(run, "short", "smc", tmp_path, sensitivity="chatters")
    document, _ = load_reference("short", "smc", tmp_path)
    assert document["comparison"] == {"mode": "statistical", "reason": "chatters"}
    moved = perturbed(run, "plant.ee_x", 2.0, 1e-4)
    assert compare_to_reference(moved, "short", "smc", tmp_path) == []
    worse = dict(run)  # twice the x error
    worse["plant.ee_x"] = run["trajectory.xd"] - 2.0 * (run["trajectory.xd"] - run["plant.ee_x"])
    differences = compare_to_reference(worse, "short", "smc", tmp_path)
    assert [d.variable for d in differences] == [STATISTICAL_METRICS[0]]
    assert differences[0].tolerance == pytest.approx(0.25 * differences[0].reference)


def test_stated_default_tolerances():
    assert (default_tolerance("plant.ee_x").rtol, default_tolerance("plant.ee_x").atol) == \
        (1e-6, 1e-8)
    assert default_tolerance("controller.fy_task").atol == 1e-6
    assert default_tolerance("metrics.every_0.9s.true.x.n").atol == 0.0


def test_mismatched_runs_and_missing_references_are_explained(reference, run, tmp_path):
    shorter = {c: v[:201] for c, v in run.items()}
    with pytest.raises(ValueError, match=r"covers 0..2 s but the reference .* covers 0..3 s"):
        compare_to_reference(shorter, "short", "rsiflc", reference)
    with pytest.raises(FileNotFoundError, match="write_reference"):
        compare_to_reference(run, "short", "pid", reference)
    with pytest.raises(ValueError, match="not finite"):
        compare_to_reference(perturbed(run, "plant.ee_y", 1.5, np.nan), "short", "rsiflc",
                             reference)
    with pytest.raises(ValueError, match="must be letters"):
        write_reference(run, "../escape", "rsiflc", tmp_path)


def test_summary_names_each_difference():
    differences = [Difference("plant.ee_x", 12.0, 2.500123, 2.510123, 2.5e-6),
                   Difference("metrics.every_0.9s.true.x.rms", None, 0.01, 0.02, 1e-8)]
    assert format_differences(differences) == (
        "2 differences beyond tolerance:\n"
        "  plant.ee_x at t=12 s: reference 2.500123, actual 2.510123 (tolerance 2.5e-06)\n"
        "  metrics.every_0.9s.true.x.rms: reference 0.01, actual 0.02 (tolerance 1e-08)")
    assert format_differences([]) == "no differences beyond tolerance"
    many = format_differences(differences * 15, limit=3).splitlines()
    assert many[0] == "30 differences beyond tolerance:" and many[-1] == "  ... and 27 more"
