"""The paper's Figs. 9-14 for several controllers overlaid, as PNG files, and the figures of
the conditions report (conditions side by side, the PID's stability, convergence, the
robustness studies).

Each `figN_*` function takes {controller: results} (results as in orchestration.metrics: a
mapping column -> 1-D array with "time", or the master's structured array) and returns a
matplotlib Figure; `write_figures` saves all of them. Figures are built with the
object-oriented API on the Agg canvas (no pyplot state, no display needed). Long runs are
thinned for drawing only, keeping each interval's minimum and maximum so that spikes stay
visible; the metrics never see this.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import FuncFormatter

from auvmslib.interface import PLANT_COMPONENT, colour, column, label

from orchestration.metrics import (DESIRED_COLUMNS, TRUE_EE_COLUMNS, Results, control_input_norm,
                                   paper_order, paper_sampled, true_error)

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
    if legend:  # below the axes: dense time series leave no free corner for it
        handles, labels = ax.get_legend_handles_labels()
        ax.figure.legend(handles, labels, loc="outside lower center", ncols=len(labels),
                         fontsize="small")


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
    figure, axes = _new_figure(6, "Fig. 11 Vehicle motion in the horizontal plane", 1.9)
    panels = (("x", "x (m)"), ("y", "y (m)"), ("psi", "psi (rad)"),
              ("u", "surge u (m/s)"), ("v", "sway v (m/s)"), ("r", "r (rad/s)"))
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


# -- the figures of the conditions report (orchestration/report.py) --------------------------
MINOR_LABEL_DECADES = 3.5


def log_axis_plain(ax) -> None:
    """A log y axis with plain tick labels (0.001, not 10^-3); the minor ticks at 2 and 5 x a
    power of ten are labelled too while the axis spans at most MINOR_LABEL_DECADES decades
    (more would overlap)."""
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))

    def minor(value: float, _) -> str:
        low, high = ax.get_ylim()
        if low <= 0 or math.log10(high / low) > MINOR_LABEL_DECADES:
            return ""
        mantissa = round(value / 10 ** math.floor(math.log10(value) + 1e-9), 6)
        return f"{value:g}" if mantissa in (2.0, 5.0) else ""
    ax.yaxis.set_minor_formatter(FuncFormatter(minor))


def fig_conditions(statistics: Mapping[str, Mapping[str, Mapping]], titles: Mapping[str, str],
                   paper_norm_rms: Mapping[str, float], floor: float) -> Figure:
    """Table IV's RMS per condition, as the norm: bars per controller, true and measured
    error (two panels, log scale), the paper's values as markers, the bias floor as a line."""
    conditions = list(statistics)
    controllers = paper_order(dict.fromkeys(c for s in statistics.values() for c in s))
    figure = Figure(figsize=(11.0, 7.4), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, 1, sharex=True)
    figure.suptitle("Task-space error norm, RMS every 0.9 s, per condition")
    width = 0.8 / len(controllers)
    for ax, kind in zip(axes, ("true", "measured")):
        for i, controller in enumerate(controllers):
            values = [paper_sampled(statistics[c][controller]["metrics"], kind, "norm")
                      if controller in statistics[c] else np.nan for c in conditions]
            ax.bar(np.arange(len(conditions)) + (i - (len(controllers) - 1) / 2) * width,
                   values, width, label=label(controller), color=colour(controller))
        for i, controller in enumerate(controllers):
            if controller in paper_norm_rms:
                x = np.arange(len(conditions)) + (i - (len(controllers) - 1) / 2) * width
                ax.plot(x, [paper_norm_rms[controller]] * len(conditions), "k_",
                        markersize=9, markeredgewidth=2,
                        label="paper's Table IV" if i == 0 else None)
        if kind == "true":
            ax.axhline(floor, color="grey", linestyle="--", linewidth=1.0,
                       label=f"bias floor {floor / 2 ** 0.5:g} sqrt(2) = {floor:.4f} m")
        log_axis_plain(ax)
        ax.set_ylabel(f"RMS of ||e|| (m), {kind} end effector")
        ax.grid(True, axis="y", which="both", alpha=0.3)
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    axes[-1].set_xticks(np.arange(len(conditions)),
                        [titles.get(c, c) for c in conditions], fontsize="small")
    return figure


def fig_task_inertia(time: Sequence[float], eigenvalues: Sequence[Sequence[float]],
                     limits: Mapping[str, float], run_label: str) -> Figure:
    """The task inertia's eigenvalues along the path against each PID's Routh-Hurwitz limit
    KP KD / KI (a direction is stable iff its eigenvalue is below the limit)."""
    figure = Figure(figsize=(9.0, 5.0), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    ax = figure.subplots()
    values = np.asarray(eigenvalues, float)
    for j, name in enumerate(("light direction", "heavy direction")):
        ax.plot(time, values[:, j], color="k", linestyle="-" if j else ":",
                label=f"task inertia, {name}")
    for key, limit in limits.items():
        ax.axhline(limit, color=colour(key), linewidth=1.5,
                   label=f"{label(key)}: KP KD / KI = {limit:.3g} kg")
    log_axis_plain(ax)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("kg")
    ax.set_title(f"PID stability along the path ({run_label}): stable iff the task inertia "
                 "is below KP KD / KI", fontsize="medium")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize="small")
    return figure


def fig_pid_poles(analysis: Mapping) -> Figure:
    """Left: the poles of the PID loops in the s-plane (per axis at the rest pose's two task
    inertias, and the sampled loop with the plant's lags); right: the tuning scan, the
    smallest damping ratio of the sampled loop against the triple pole placed."""
    figure = Figure(figsize=(12.0, 4.8), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    poles_ax, scan_ax = figure.subplots(1, 2, width_ratios=(1.4, 1.0))
    for key, data in analysis["pid"].items():
        axis = np.array([p for poles in data["axis_poles"] for p in poles])
        sampled = np.array(data["sampled_poles"])
        poles_ax.plot(axis[:, 0], axis[:, 1], "o", color=colour(key), markersize=7,
                      label=f"{label(key)}: per axis (Routh), rest pose")
        poles_ax.plot(sampled[:, 0], sampled[:, 1], "x", color=colour(key), markersize=7,
                      label=f"{label(key)}: sampled loop with lags (80 % model)")
    poles_ax.axvline(0.0, color="grey", linewidth=1.0)
    poles_ax.set_xlim(-12.0, 1.0)
    poles_ax.set_ylim(-3.0, 3.0)
    poles_ax.set_xlabel("real part (1/s)")
    poles_ax.set_ylabel("imaginary part (rad/s)")
    poles_ax.set_title("poles of the closed task loop (right of 0: unstable)",
                       fontsize="medium")
    poles_ax.grid(True, alpha=0.3)
    poles_ax.legend(loc="lower left", fontsize="x-small")
    scan = analysis["tuning_scan"]
    poles = [float(p) for p in scan]
    damping = [scan[p]["damping"] for p in scan]
    scan_ax.plot(poles, damping, "o-", color=colour("pid_tuned"))
    scan_ax.axhline(analysis["tuned_pid_min_damping"], color="grey", linestyle="--",
                    label=f"required damping {analysis['tuned_pid_min_damping']:g}")
    scan_ax.axhline(0.0, color="k", linewidth=0.8)
    scan_ax.axvline(analysis["tuned_pid_pole"], color=colour("pid_tuned"), linestyle=":",
                    label=f"chosen pole {analysis['tuned_pid_pole']:g} 1/s")
    scan_ax.set_xlabel("triple pole at -p (1/s) on the geometric-mean inertia")
    scan_ax.set_ylabel("smallest damping ratio, sampled loop")
    scan_ax.set_title("tuning: the largest p that keeps the damping", fontsize="medium")
    scan_ax.grid(True, alpha=0.3)
    scan_ax.legend(loc="upper right", fontsize="small")
    return figure


def fig_convergence(results_by_controller: ResultsByController, window: float,
                    converged: float) -> Figure:
    """The true error norm over the first `window` s of a run that starts off the path."""
    figure, (ax,) = _new_figure(1, "Convergence from an initial end-effector error "
                                   "(true error norm)", 3.8)
    def norm(results):
        error = true_error(results)
        inside = error.time <= error.time[0] + window + 1e-9
        return error.time[inside], np.maximum(error.norm[inside], 1e-9)
    _plot_series(ax, results_by_controller, norm, "||e|| (m)", legend=False)
    ax.axhline(converged, color="grey", linestyle="--", linewidth=1.0,
               label=f"{converged * 1000:g} mm")
    log_axis_plain(ax)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    return figure


def fig_monte_carlo(values: Mapping[str, Mapping[str, Sequence[float]]],
                    reference: Mapping[str, float], metric_label: str) -> Figure:
    """One strip per controller and study: the metric of every model seed, its median (bar),
    and the value with the paper's uniform 80 % model (reference, diamond)."""
    studies = list(values)
    controllers = paper_order(dict.fromkeys(c for v in values.values() for c in v))
    figure = Figure(figsize=(10.0, 4.8), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    ax = figure.subplots()
    width = 0.8 / max(1, len(studies))
    rng = np.random.default_rng(0)  # horizontal jitter of the dots only
    for j, study in enumerate(studies):
        for i, controller in enumerate(controllers):
            points = np.asarray(values[study].get(controller, []), float)
            if not points.size:
                continue
            x = i + (j - (len(studies) - 1) / 2) * width
            ax.plot(x + rng.uniform(-0.25, 0.25, points.size) * width, points,
                    "o" if j == 0 else "s", color=colour(controller), alpha=0.6, markersize=4,
                    label=study if i == 0 else None,
                    markerfacecolor=colour(controller) if j == 0 else "none")
            ax.plot([x - 0.4 * width, x + 0.4 * width], [np.median(points)] * 2, "k-",
                    linewidth=2)
    for i, controller in enumerate(controllers):
        if controller in reference:
            ax.plot(i, reference[controller], "D", color="k", markerfacecolor="none",
                    markersize=7, label="uniform 80 % model (b)" if i == 0 else None)
    log_axis_plain(ax)
    ax.set_xticks(range(len(controllers)), [label(c) for c in controllers])
    ax.set_ylabel(metric_label)
    ax.set_title("Random model errors: every model seed (dots), median (bar)",
                 fontsize="medium")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    return figure


def fig_lag_sweeps(curves: Mapping[str, Mapping[str, tuple[Sequence[float], Sequence[float]]]],
                   linear_limits: Mapping[str, Mapping[str, float]], metric_label: str
                   ) -> Figure:
    """The metric against each lag (one panel per lag: {lag: {controller: (x, y)}}), with
    the linear stability limits at rest as vertical lines ({lag: {controller: value}})."""
    figure = Figure(figsize=(11.0, 4.6), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, len(curves), sharey=True, squeeze=False)[0]
    for ax, (lag, lines) in zip(axes, curves.items()):
        for controller in paper_order(lines):
            x, y = lines[controller]
            ax.plot(x, y, "o-", color=colour(controller), label=label(controller),
                    markersize=4)
        for controller, limit in linear_limits.get(lag, {}).items():
            if limit and limit <= max(max(x) for x, _ in lines.values()):  # 0: no range
                ax.axvline(limit, color=colour(controller), linestyle="--", linewidth=1.0)
        ax.set_xlabel(f"{lag} (s)")
        ax.grid(True, which="both", alpha=0.3)
    log_axis_plain(axes[0])
    axes[0].set_ylabel(metric_label)
    handles = {}
    for ax in axes:   # every controller once, whichever panel it is in
        for handle, text in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(text, handle)
    axes[-1].legend(handles.values(), handles.keys(), loc="upper left",
                    bbox_to_anchor=(1.01, 1.0), fontsize="small")
    figure.suptitle("Where each controller's range ends: the actuator lags (dashed: linear "
                    "stability limit at rest)", fontsize="medium")
    return figure
