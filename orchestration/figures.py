"""The paper's Figs. 9-14 for several controllers overlaid, as PNG files.

Each `figN_*` function takes {controller: results} (results as in orchestration.metrics: a
mapping column -> 1-D array with "time", or the master's structured array) and returns a
matplotlib Figure; `write_figures` saves all of them. Figures are built with the
object-oriented API on the Agg canvas (no pyplot state, no display needed). Long runs are
thinned for drawing only, keeping each interval's minimum and maximum so that spikes stay
visible; the metrics never see this.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from auvmslib.interface import PLANT_COMPONENT, colour, column, label

from orchestration.metrics import (DESIRED_COLUMNS, TRUE_EE_COLUMNS, Results, control_input_norm,
                                   paper_order, true_error)

ResultsByController = Mapping[str, Results]

# Points per drawn line; about twice the pixel width of a panel.
MAX_PLOT_POINTS = 3000
DPI = 100


def _ordered(results_by_controller: ResultsByController) -> list[str]:
    """Paper order (metrics.paper_order), so that RSIFLC is drawn on top."""
    if not results_by_controller:
        raise ValueError("no results to plot: pass {controller name: results}")
    return paper_order(results_by_controller)


def thin_for_plot(time: np.ndarray, values: np.ndarray,
                  max_points: int = MAX_PLOT_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most about `max_points` points of (time, values): every interval of the series
    contributes its first point, its minimum and its maximum, in time order."""
    n = len(time)
    if n <= max_points:
        return time, values
    width = int(np.ceil(3 * n / max_points))
    starts = np.arange(0, n, width)
    blocks = np.split(np.arange(n), starts[1:])
    keep = set(starts.tolist())
    for block in blocks:
        chunk = values[block]
        keep.add(int(block[np.argmin(chunk)]))
        keep.add(int(block[np.argmax(chunk)]))
    keep.add(n - 1)
    idx = np.array(sorted(keep))
    return time[idx], values[idx]


def _plot_series(ax, results_by_controller: ResultsByController,
                 signal: Callable[[Results], tuple[np.ndarray, np.ndarray]], ylabel: str,
                 legend: bool = True) -> None:
    for controller in _ordered(results_by_controller):
        time, values = signal(results_by_controller[controller])
        ax.plot(*thin_for_plot(time, values), label=label(controller),
                color=colour(controller), linewidth=1.0)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(loc="best", fontsize="small")


def _column_signal(name: str, scale: float = 1.0):
    return lambda results: (np.asarray(results["time"]), scale * np.asarray(results[name]))


def _new_figure(rows: int, title: str, height_per_row: float = 2.4) -> tuple[Figure, list]:
    figure = Figure(figsize=(8.0, 0.8 + height_per_row * rows), dpi=DPI,
                    layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    figure.suptitle(title)
    axes[-1].set_xlabel("time (s)")
    return figure, list(axes)


def fig9_control_input_norm(results_by_controller: ResultsByController) -> Figure:
    figure, (ax,) = _new_figure(1, "Fig. 9 Norm of the control inputs "
                                   "(thruster and joint commands)", 3.5)
    _plot_series(ax, results_by_controller,
                 lambda r: (np.asarray(r["time"]), control_input_norm(r)), "||tau|| (N, N.m)")
    return figure


def fig10_task_error_norm(results_by_controller: ResultsByController) -> Figure:
    figure, (ax,) = _new_figure(1, "Fig. 10 Norm of the task-space error (true end effector)",
                                3.5)

    def norm(results):
        error = true_error(results)
        return error.time, error.norm
    _plot_series(ax, results_by_controller, norm, "||e|| (m)")
    # Errors of different controllers differ by decades: a linear axis hides all but one.
    ax.set_yscale("log")
    return figure


def fig11_vehicle_motion(results_by_controller: ResultsByController) -> Figure:
    figure, axes = _new_figure(4, "Fig. 11 Vehicle motion in the horizontal plane")
    panels = (("x", "x (m)"), ("y", "y (m)"), ("psi", "psi (rad)"), ("r", "r (rad/s)"))
    for i, (ax, (name, ylabel)) in enumerate(zip(axes, panels)):
        _plot_series(ax, results_by_controller, _column_signal(column(PLANT_COMPONENT, name)),
                     ylabel, legend=i == 0)
    return figure


def fig12_joint_angles(results_by_controller: ResultsByController) -> Figure:
    figure, axes = _new_figure(2, "Fig. 12 Joint angles")
    for i, (ax, name) in enumerate(zip(axes, ("q1", "q2"))):
        _plot_series(ax, results_by_controller, _column_signal(column(PLANT_COMPONENT, name)),
                     f"{name} (rad)", legend=i == 0)
    return figure


def fig13_task_errors(results_by_controller: ResultsByController) -> Figure:
    figure, axes = _new_figure(2, "Fig. 13 Task-space errors (true end effector)")
    for i, (ax, axis) in enumerate(zip(axes, ("x", "y"))):
        def component(results, axis=axis):
            error = true_error(results)
            return error.time, getattr(error, axis)
        _plot_series(ax, results_by_controller, component, f"e{axis} (m)", legend=i == 0)
    return figure


def _zoom_window(results_by_controller: ResultsByController
                 ) -> tuple[float, float, float, float]:
    """(time, x, y, half-width) of the zoom panel: the desired point at the largest true
    error (after the first 5 % of the run, the start-up transient) of the typical controller,
    the one with the lower-median largest error; one controller that loses the path must not
    blow the zoom up to the whole path."""
    worst = []
    for results in results_by_controller.values():
        error = true_error(results)
        settled = np.flatnonzero(error.time >= error.time[0] + 0.05 * (error.time[-1] -
                                                                        error.time[0]))
        k = int(settled[np.argmax(error.norm[settled])])
        worst.append((float(error.norm[k]), k, results))
    norm, k, results = sorted(worst, key=lambda w: w[0])[(len(worst) - 1) // 2]
    return (float(results["time"][k]), float(results[DESIRED_COLUMNS["x"]][k]),
            float(results[DESIRED_COLUMNS["y"]][k]), max(3.0 * norm, 0.01))


def fig14_xy_path(results_by_controller: ResultsByController) -> Figure:
    figure = Figure(figsize=(12.0, 6.0), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    whole, zoom = figure.subplots(1, 2)
    figure.suptitle("Fig. 14 End-effector path in the x-y plane")
    t_zoom, x_zoom, y_zoom, half = _zoom_window(results_by_controller)
    first = results_by_controller[_ordered(results_by_controller)[0]]
    for ax in (whole, zoom):
        ax.plot(first[DESIRED_COLUMNS["x"]], first[DESIRED_COLUMNS["y"]], "k--", linewidth=1.0,
                label="desired")
        for controller in _ordered(results_by_controller):
            results = results_by_controller[controller]
            ax.plot(results[TRUE_EE_COLUMNS["x"]], results[TRUE_EE_COLUMNS["y"]],
                    label=label(controller), color=colour(controller), linewidth=1.0)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(True, alpha=0.3)
    whole.set_aspect("equal", adjustable="datalim")
    zoom.set_aspect("equal", adjustable="box")
    whole.legend(loc="best", fontsize="small")
    whole.add_patch(_rectangle(x_zoom, y_zoom, half))
    whole.set_title("whole path")
    zoom.set_xlim(x_zoom - half, x_zoom + half)
    zoom.set_ylim(y_zoom - half, y_zoom + half)
    zoom.set_title(f"zoom near the desired point at t = {t_zoom:.1f} s")
    return figure


def _rectangle(x: float, y: float, half: float) -> Rectangle:
    return Rectangle((x - half, y - half), 2 * half, 2 * half, fill=False, color="grey",
                     linewidth=0.8)


FIGURES = {
    "fig09_control_input_norm": fig9_control_input_norm,
    "fig10_task_error_norm": fig10_task_error_norm,
    "fig11_vehicle_motion": fig11_vehicle_motion,
    "fig12_joint_angles": fig12_joint_angles,
    "fig13_task_errors": fig13_task_errors,
    "fig14_xy_path": fig14_xy_path,
}


def write_figures(results_by_controller: ResultsByController, out_dir: Path) -> list[Path]:
    """Write every figure as out_dir/<name>.png; returns the paths in figure order."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, make in FIGURES.items():
        path = out_dir / f"{name}.png"
        make(results_by_controller).savefig(path, format="png")
        paths.append(path)
    return paths
