"""Metrics (Table IV, eq. 52, Fig. 9 norm), figures and the report writer."""
import csv
import json
import math

import numpy as np
import pytest

from auvmslib.dynamics import end_effector
from auvmslib.parameters import PlantParameters
from closed_loop_results import as_structured_array, closed_loop_results
from orchestration import figures, metrics
from orchestration.metrics import (EVERY_STEP, PAPER_SAMPLING, PAPER_TABLE_IV, Sampling,
                                   control_input_norm, controller_metrics, error_statistics,
                                   measured_error, true_error)
from orchestration.atomic import RESULTS_MARKER, atomic_output_dir
from orchestration.report import CSV_HEADER, write_report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PAPER_TIME = np.arange(18001) * 0.01


def synthetic_results(ex, ey, time=PAPER_TIME, measured_offset=(0.0, 0.0), seed=0):
    """Results whose true error is exactly (ex, ey) on a moving desired path, whose
    controller reports the EE measured with a constant offset (one step late, as the master
    does), and with every column the figures need."""
    rng = np.random.default_rng(seed)
    xd, yd = 2.5 + 0.01 * time, 0.5 + np.sin(time / 20)
    ee_x, ee_y = xd - ex, yd - ey
    results = {"time": time, "trajectory.xd": xd, "trajectory.yd": yd,
               "plant.ee_x": ee_x, "plant.ee_y": ee_y,
               "controller.ee_x_m": np.r_[0.0, ee_x[:-1] + measured_offset[0]],
               "controller.ee_y_m": np.r_[0.0, ee_y[:-1] + measured_offset[1]]}
    for name in ("x", "y", "psi", "u", "v", "r", "q1", "q2"):
        results[f"plant.{name}"] = np.cos(time / 30 + len(name)) + 0.01 * rng.standard_normal(
            len(time))
    for name in metrics.THRUST_COMMANDS + metrics.JOINT_TORQUE_COMMANDS:
        results[name] = 5 * np.sin(time / 7) + rng.standard_normal(len(time))
    return results


@pytest.fixture(scope="module")
def short_runs():
    """3 s of every controller under the paper's uncertain condition (in-process)."""
    return {law: closed_loop_results(law, 3.0) for law in ("rsiflc", "cflc", "smc", "pid")}


# --- statistics on analytic signals ---------------------------------------------------------

def test_constant_error_gives_me_equal_rms_and_l2_sqrt_n():
    c, d = 0.003, -0.002
    ones = np.ones_like(PAPER_TIME)
    m = controller_metrics(synthetic_results(c * ones, d * ones))
    for key, n in (("every_0.9s", 201), ("every_step", 18001)):
        true = m["samplings"][key]["true"]
        assert true["x"]["n"] == true["y"]["n"] == n
        assert true["x"]["me"] == pytest.approx(c, rel=1e-12)
        assert true["x"]["rms"] == pytest.approx(c, rel=1e-12)
        assert true["x"]["l2"] == pytest.approx(c * math.sqrt(n), rel=1e-12)
        assert true["y"]["me"] == pytest.approx(abs(d), rel=1e-12)
        assert true["y"]["l2"] == pytest.approx(abs(d) * math.sqrt(n), rel=1e-12)
        assert true["norm"]["me"] == pytest.approx(math.hypot(c, d), rel=1e-12)


def test_sine_error_rms_is_amplitude_over_sqrt2():
    amplitude = 0.02
    ex = amplitude * np.sin(2 * math.pi * PAPER_TIME / 10.0)      # 18 whole periods
    m = controller_metrics(synthetic_results(ex, np.zeros_like(ex)))
    stats = m["samplings"]["every_step"]["true"]["x"]
    assert stats["rms"] == pytest.approx(amplitude / math.sqrt(2), rel=1e-3)
    assert stats["me"] == pytest.approx(amplitude, rel=1e-3)
    assert m["samplings"]["every_step"]["true"]["y"]["me"] == 0.0


def test_error_statistics_of_known_samples():
    assert error_statistics(np.array([3.0, -4.0])) == {
        "me": 4.0, "rms": pytest.approx(math.sqrt(12.5)), "l2": 5.0, "n": 2}
    with pytest.raises(ValueError, match="no samples"):
        error_statistics(np.array([]))


# --- sampling --------------------------------------------------------------------------------

def test_paper_sampling_takes_201_points_every_0_9_s_on_0_to_180():
    idx = PAPER_SAMPLING.indices(PAPER_TIME)
    assert len(idx) == 201
    np.testing.assert_array_equal(idx, np.arange(0, 18001, 90))
    assert PAPER_TIME[idx[-1]] == pytest.approx(180.0)
    assert len(EVERY_STEP.indices(PAPER_TIME)) == 18001


def test_sampling_tolerates_accumulated_time_and_respects_window():
    drifting = np.cumsum(np.r_[0.0, np.full(18000, 0.01)])       # t += h, as a master might
    assert len(PAPER_SAMPLING.indices(drifting)) == 201
    window = Sampling("late", 0.9, 90.0, 180.0)
    idx = window.indices(PAPER_TIME)
    assert PAPER_TIME[idx[0]] == pytest.approx(90.0) and len(idx) == 101


def test_sampling_rejects_a_period_off_the_grid_and_a_window_past_the_run():
    with pytest.raises(ValueError, match="multiple of the step"):
        Sampling("odd", 0.905).indices(PAPER_TIME)
    with pytest.raises(ValueError, match="run ends at 20 s"):
        Sampling("long", 0.9, 0.0, 180.0).indices(PAPER_TIME[:2001])
    with pytest.raises(ValueError, match="positive"):
        Sampling("zero", 0.0)


# --- measured error alignment -------------------------------------------------------------

def test_measured_error_pairs_controller_output_with_previous_desired():
    """controller.ee_x_m at row k is the EE measured at t_{k-1}: with a constant sensor
    offset the aligned error is exactly minus that offset, although the desired path moves."""
    zero = np.zeros_like(PAPER_TIME)
    results = synthetic_results(zero, zero, measured_offset=(0.004, -0.001))
    error = measured_error(results)
    np.testing.assert_array_equal(error.time, PAPER_TIME[:-1])
    np.testing.assert_allclose(error.x, -0.004, atol=1e-12)
    np.testing.assert_allclose(error.y, 0.001, atol=1e-12)
    unaligned = results["trajectory.yd"][1:] - results["controller.ee_y_m"][1:]
    assert np.max(np.abs(unaligned - 0.001)) > 1e-4    # the lag matters on this path
    stats = controller_metrics(results)["samplings"]["every_0.9s"]["measured"]
    assert stats["x"]["n"] == 200 and stats["last_time"] == pytest.approx(179.1)


def test_measured_error_is_desired_minus_kinematics_of_measured_state(short_runs):
    """In a real loop: controller.ee_x_m[k] is the forward kinematics of the plant's measured
    outputs at row k-1, so measured_error at t_{k-1} uses only quantities of t_{k-1}."""
    results = short_runs["rsiflc"]
    q_m = np.stack([results[f"plant.{n}_m"] for n in ("x", "y", "psi", "q1", "q2")], axis=1)
    fk = np.array([end_effector(PlantParameters(), q) for q in q_m[:-1]])
    error = measured_error(results)
    np.testing.assert_allclose(error.x, results["trajectory.xd"][:-1] - fk[:, 0], atol=1e-12)
    np.testing.assert_allclose(error.y, results["trajectory.yd"][:-1] - fk[:, 1], atol=1e-12)
    # Noise mean 0.01 m on x_m, y_m: the measured and true errors differ by about that.
    true = true_error(results)
    offset = np.mean(error.x - true.x[:-1])
    assert -0.02 < offset < 0.0


# --- control input norm, validation, JSON ----------------------------------------------------

def test_control_input_norm_is_euclidean_over_thrusts_and_torques():
    time = np.array([0.0, 0.01])
    results = {"time": time, **{c: np.zeros(2) for c in metrics.THRUST_COMMANDS +
                                metrics.JOINT_TORQUE_COMMANDS}}
    results["controller.thrust_cmd_3"] = np.array([3.0, 1.0])
    results["controller.tau_cmd_2"] = np.array([4.0, -1.0])
    np.testing.assert_allclose(control_input_norm(results), [5.0, math.sqrt(2)])


def test_diverged_or_incomplete_results_are_rejected_by_name():
    zero = np.zeros_like(PAPER_TIME)
    results = synthetic_results(zero, zero)
    results["plant.ee_y"] = results["plant.ee_y"].copy()
    results["plant.ee_y"][5000:] = np.nan
    with pytest.raises(ValueError, match=r"'plant.ee_y' is not finite from t = 50 s"):
        controller_metrics(results)
    del results["plant.ee_y"]
    with pytest.raises(KeyError, match="plant.ee_y"):
        true_error(results)


def test_metrics_survive_a_json_round_trip(short_runs):
    m = controller_metrics(short_runs["smc"])
    assert json.loads(json.dumps(m, allow_nan=False)) == m
    assert set(m["samplings"]) == {"every_0.9s", "every_step"}
    assert m["run"] == {"start_time": 0.0, "stop_time": 3.0, "step": 0.01, "points": 301}


def test_master_structured_arrays_give_the_same_metrics(short_runs):
    results = short_runs["cflc"]
    assert controller_metrics(as_structured_array(results)) == controller_metrics(results)
    with pytest.raises(TypeError, match="structured array"):
        controller_metrics(np.zeros((3, 2)))


def test_paper_table_is_transcribed_consistently():
    """L2 / RMS = sqrt(N) with N about 200 in every row of the printed table: a
    transcription slip in the constant would break this."""
    for controller, axes in PAPER_TABLE_IV.items():
        for axis, stats in axes.items():
            assert 190 < (stats["l2"] / stats["rms"]) ** 2 < 220, (controller, axis)


# --- report ----------------------------------------------------------------------------------

def test_table_iv_layout(tmp_path, short_runs):
    by_controller = {c: controller_metrics(r) for c, r in short_runs.items()}
    paths = write_report(by_controller, tmp_path, "short", "every 0.9 s", figure_paths=[])
    assert [p.name for p in paths] == ["metrics.json", "table_iv.md", "table_iv.csv",
                                       "report.md", "report.html"]
    with (tmp_path / "table_iv.csv").open(newline="") as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ["sampling", "error", "controller", "x ME", "x RMS", "x L2", "y ME",
                       "y RMS", "y L2"] == list(CSV_HEADER)
    assert [tuple(r[:3]) for r in rows[1:5]] == [("every_0.9s", "true", c)
                                                 for c in ("CFLC", "PID", "SMC", "RSIFLC")]
    assert len(rows) == 1 + 2 * 2 * 4
    rsiflc = by_controller["rsiflc"]["samplings"]["every_0.9s"]["true"]
    assert float(rows[4][3]) == rsiflc["x"]["me"] and float(rows[4][8]) == rsiflc["y"]["l2"]
    markdown = (tmp_path / "report.md").read_text()
    assert "| controller | x ME (m) | x RMS (m) | x L2 (m) | y ME (m) | y RMS (m) | y L2 (m) |" \
        in markdown
    assert "| RSIFLC | 0.00039181 | 0.00087681 | 0.0124 | 0.0002003 | 0.00047376 | 0.0067 |" \
        in markdown
    assert "4 samples, t = 0 .. 2.7 s" in markdown      # measured: 0, 0.9, 1.8, 2.7
    document = json.loads((tmp_path / "metrics.json").read_text())
    assert document["controllers"] == by_controller
    assert list(document["controllers"]) == ["cflc", "pid", "smc", "rsiflc"]


def test_report_links_figures_relative_to_its_folder(tmp_path, short_runs):
    figure = tmp_path / "figures" / "fig09_control_input_norm.png"
    figure.parent.mkdir()
    figure.write_bytes(PNG_SIGNATURE)
    write_report({"pid": controller_metrics(short_runs["pid"])}, tmp_path, "s", "note")
    assert "(figures/fig09_control_input_norm.png)" in (tmp_path / "report.md").read_text()


def test_atomic_output_dir_leaves_nothing_on_failure(tmp_path):
    final = tmp_path / "results"
    with pytest.raises(RuntimeError, match="halfway"):
        with atomic_output_dir(final) as staging:
            (staging / "metrics.json").write_text("{}")
            raise RuntimeError("failed halfway")
    assert list(tmp_path.iterdir()) == []


def test_atomic_output_dir_replaces_previous_results_only_on_success(tmp_path):
    final = tmp_path / "results"
    with atomic_output_dir(final) as staging:
        (staging / "old.txt").write_text("old")
        assert not final.exists()
    with pytest.raises(KeyboardInterrupt):
        with atomic_output_dir(final) as staging:
            (staging / "new.txt").write_text("new")
            raise KeyboardInterrupt
    assert [p.name for p in tmp_path.iterdir()] == ["results"]
    assert sorted(p.name for p in final.iterdir()) == [RESULTS_MARKER, "old.txt"]
    with atomic_output_dir(final) as staging:
        (staging / "new.txt").write_text("new")
    assert [p.name for p in tmp_path.iterdir()] == ["results"]
    assert sorted(p.name for p in final.iterdir()) == [RESULTS_MARKER, "new.txt"]


# --- figures ---------------------------------------------------------------------------------

def test_figures_are_written_as_png(tmp_path, short_runs):
    paths = figures.write_figures(short_runs, tmp_path / "figures")
    assert [p.name for p in paths] == [f"{name}.png" for name in figures.FIGURES]
    assert len(paths) == 6
    for path in paths:
        data = path.read_bytes()
        assert len(data) > 1000 and data.startswith(PNG_SIGNATURE), path
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(
        p.name for p in paths)


def test_figures_of_full_length_runs_draw_thinned_lines(tmp_path):
    """A 180 s run at 0.01 s renders, each time series drawn with at most about
    MAX_PLOT_POINTS points per line (what keeps the figures fast; their time is measured by
    the benchmark, as part of run.py; the x-y path of Fig. 14 is drawn whole)."""
    zero = np.zeros_like(PAPER_TIME)
    runs = {c: synthetic_results(0.001 * np.sin(PAPER_TIME + i), zero, seed=i)
            for i, c in enumerate(("rsiflc", "cflc", "smc", "pid"))}
    paths = figures.write_figures(runs, tmp_path)
    assert len(paths) == 6 and all(p.stat().st_size > 1000 for p in paths)
    for name, make in figures.FIGURES.items():
        if name != "fig14_xy_path":
            lengths = [len(line.get_xdata()) for ax in make(runs).axes for line in ax.get_lines()]
            assert len(lengths) >= 4 and max(lengths) <= figures.MAX_PLOT_POINTS + 2, name


def test_thinning_keeps_extremes_and_order():
    time = np.arange(18001) * 0.01
    values = np.sin(time)
    values[12345] = 7.0
    values[777] = -3.0
    t, v = figures.thin_for_plot(time, values, max_points=3000)
    assert len(t) <= 3000 + 2 and np.all(np.diff(t) > 0)
    assert v.max() == 7.0 and v.min() == -3.0 and t[-1] == time[-1] and t[0] == 0.0


def test_figures_need_results():
    with pytest.raises(ValueError, match="no results to plot"):
        figures.fig9_control_input_norm({})
