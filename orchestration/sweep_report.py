"""A study's results: the aggregate over seeds of every point (summary.csv), the figure like
the paper's Figs. 15 and 16 (the chosen metric against the swept value, mean +- standard
deviation over the seeds as error bars and the min-max range shaded, one line per controller,
log x-axis for log-spaced values) and summary.md (the study, the figure's data as a table,
the comparison with the paper's claim for the presets, the failed runs).

Only the runs of the current study count (runs.csv may hold rows of other stop times or
values, which are kept but not shown). Files are written atomically.
"""
from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from auvmslib.interface import colour, label

from orchestration.atomic import write_atomic, write_text_atomic
from orchestration.figures import DPI, log_axis_plain
from orchestration.metrics import METRIC_COLUMNS
from orchestration.sweep_exec import STATUS_FAILED, STATUS_OK

METRIC_LABELS = {
    "true_norm_l2": "L2 norm of ||e|| (m), true end effector, every 0.9 s",
    "true_norm_rms": "RMS of ||e|| (m), true end effector, every 0.9 s",
    "true_norm_me": "max ||e|| (m), true end effector",
    "true_x_l2": "L2 norm of e_x (m)", "true_y_l2": "L2 norm of e_y (m)",
    "true_x_me": "max |e_x| (m)", "true_y_me": "max |e_y| (m)",
    "measured_norm_l2": "L2 norm of ||e|| (m), measured end effector, every 0.9 s",
    "measured_norm_rms": "RMS of ||e|| (m), measured end effector, every 0.9 s",
    "true_norm_rms_every_step": "RMS of ||e|| (m), true end effector, every step",
    "tau_norm_rms": "RMS of ||tau|| (N, N.m)", "tau_norm_max": "max ||tau|| (N, N.m)",
}
# A claim of "flat" / "almost the same" holds here when the largest mean error over the
# claimed range is at most this many times the smallest.
FLAT_RATIO = 1.5


def x_axis(study):
    """The axis drawn along x: the preset's, else the first with several values."""
    if study.preset is not None:
        return study.preset.axis
    return next((a for a in study.axes if len(a.values) > 1), study.axes[0])


def _line_label(system: str, others: tuple) -> str:
    return label(system) + "".join(f", {name.split('.')[-1]}={value:g}"
                                   if not isinstance(value, bool) else f", {name}={value}"
                                   for name, value in others)


def aggregate(study, specs, table, metric: str) -> list[dict]:
    """One entry per (system, point): the statistics over the seeds of `metric` and the
    means of every metric, in the study's order."""
    xa = x_axis(study)
    groups: dict[tuple, dict] = {}
    for spec in specs:
        axes = dict(spec.axes)
        varied = {a.name for a in study.axes if len(a.values) > 1}
        others = tuple((n, v) for n, v in spec.axes if n != xa.name and n in varied)
        group = groups.setdefault((spec.system, others, axes[xa.name]), {
            "system": spec.system, "others": others, "x": axes[xa.name], "axes": axes,
            "runs": 0, "ok": 0, "failed": 0, "values": {m: [] for m in METRIC_COLUMNS},
            "errors": []})
        group["runs"] += 1
        row = table.rows.get(spec.key)
        if row is None:
            continue
        if row.get("status") == STATUS_OK:
            group["ok"] += 1
            for m in METRIC_COLUMNS:
                try:
                    group["values"][m].append(float(row[m]))
                except (KeyError, ValueError):
                    pass
        elif row.get("status") == STATUS_FAILED:
            group["failed"] += 1
            group["errors"].append((spec, row.get("error", "")))
    entries = []
    for group in groups.values():
        values = np.array(group["values"][metric], dtype=float)
        stats = {"mean": float(values.mean()) if values.size else math.nan,
                 "std": float(values.std(ddof=1)) if values.size > 1 else
                 (0.0 if values.size else math.nan),
                 "min": float(values.min()) if values.size else math.nan,
                 "max": float(values.max()) if values.size else math.nan}
        means = {m: float(np.mean(v)) if v else math.nan for m, v in group["values"].items()}
        entries.append({**group, "stats": stats, "means": means})
    return entries


def _lines(entries) -> dict[tuple, list[dict]]:
    lines: dict[tuple, list[dict]] = {}
    for entry in entries:
        lines.setdefault((entry["system"], entry["others"]), []).append(entry)
    return lines


def figure(study, entries, metric: str) -> Figure:
    xa = x_axis(study)
    fig = Figure(figsize=(8.0, 4.6), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    title = study.preset.figure if study.preset else f"{metric} against {xa.name}"
    seeds = len(study.seeds) if study.seeds else 1
    fig.suptitle(f"{title}\nscenario '{study.scenario}', {seeds} seed(s) per point, "
                 f"mean +- std (bars), min-max (band)", fontsize="medium")
    positive = []
    for (system, others), line in _lines(entries).items():
        line = sorted(line, key=lambda e: e["x"])
        x = np.array([float(e["x"]) for e in line])
        mean = np.array([e["stats"]["mean"] for e in line])
        std = np.array([e["stats"]["std"] for e in line])
        low = np.array([e["stats"]["min"] for e in line])
        high = np.array([e["stats"]["max"] for e in line])
        drawn = ax.errorbar(x, mean, yerr=std, marker="o", markersize=4, capsize=3,
                            linewidth=1.2, color=None if others else colour(system),
                            label=_line_label(system, others))
        ax.fill_between(x, low, high, alpha=0.15, color=drawn[0].get_color(), linewidth=0)
        failed = [float(e["x"]) for e in line if e["failed"]]
        if failed:
            ax.plot(failed, [np.nanmin(mean) if np.isfinite(mean).any() else 1.0] *
                    len(failed), "x", color=drawn[0].get_color(), markersize=8,
                    label=f"{_line_label(system, others)}: failed run(s)")
        positive.extend(v for v in mean if np.isfinite(v) and v > 0)
    if xa.log:
        ax.set_xscale("log")
    if positive and max(positive) / min(positive) > 20:
        log_axis_plain(ax)
    ax.set_xlabel(xa.label)
    ax.set_ylabel(METRIC_LABELS.get(metric, metric))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return fig


def _g(value: float) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.4g}"


def data_table(study, entries, metric: str) -> str:
    """The figure's data: one row per swept value, one column per line."""
    xa = x_axis(study)
    lines = _lines(entries)
    labels = [_line_label(s, o) for s, o in lines]
    xs = sorted({e["x"] for e in entries}, key=float)
    out = [f"| {xa.name} | " + " | ".join(f"{line_label}: mean +- std [min, max] (ok/runs)"
                                          for line_label in labels) + " |",
           "|---" * (len(labels) + 1) + "|"]
    for x in xs:
        cells = []
        for line in lines.values():
            entry = next((e for e in line if e["x"] == x), None)
            if entry is None:
                cells.append("")
                continue
            s = entry["stats"]
            cells.append(f"{_g(s['mean'])} +- {_g(s['std'])} [{_g(s['min'])}, "
                         f"{_g(s['max'])}] ({entry['ok']}/{entry['runs']})")
        out.append(f"| {x:g} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def flat_span(line: list[dict]) -> tuple[float, float] | None:
    """The widest run of consecutive swept values, around the best mean, whose means are all
    within FLAT_RATIO x the best."""
    points = sorted(((float(e["x"]), e["stats"]["mean"]) for e in line), key=lambda p: p[0])
    finite = [i for i, (_, v) in enumerate(points) if math.isfinite(v)]
    if not finite:
        return None
    best = min(finite, key=lambda i: points[i][1])
    limit = FLAT_RATIO * points[best][1]
    low = high = best
    while low > 0 and math.isfinite(points[low - 1][1]) and points[low - 1][1] <= limit:
        low -= 1
    while high < len(points) - 1 and math.isfinite(points[high + 1][1]) and \
            points[high + 1][1] <= limit:
        high += 1
    return points[low][0], points[high][0]


def claim_check(study, entries) -> list[str]:
    """Sentences comparing each line with the preset's claim."""
    if study.preset is None:
        return []
    lo, hi = study.preset.claim_range
    name = study.preset.axis.name
    out = [f"Paper: {study.preset.claim}. Test here: the mean error over {name} in "
           f"[{lo:g}, {hi:g}] counts as flat when max/min <= {FLAT_RATIO}."]
    for (system, others), line in _lines(entries).items():
        line_label = _line_label(system, others)
        inside = [e["stats"]["mean"] for e in line if lo <= float(e["x"]) <= hi]
        inside = [v for v in inside if math.isfinite(v)]
        failed = sum(e["failed"] for e in line)
        if not inside:
            out.append(f"- {line_label}: no successful run in the claimed range.")
            continue
        ratio = max(inside) / min(inside) if min(inside) > 0 else math.inf
        verdict = "flat: agrees with the paper" if ratio <= FLAT_RATIO else \
            "not flat: differs from the paper's claim"
        text = (f"- {line_label}: mean from {_g(min(inside))} to {_g(max(inside))} over the range, "
                f"max/min = {_g(ratio)} ({verdict})")
        span = flat_span(line)
        if span and ratio > FLAT_RATIO:
            text += (f"; within {FLAT_RATIO} x its best for {name} from {span[0]:g} to "
                     f"{span[1]:g}")
        beyond = [(float(e["x"]), e["stats"]["mean"]) for e in line if float(e["x"]) > hi
                  and math.isfinite(e["stats"]["mean"])]
        if beyond and "beyond" in study.preset.claim:
            worst = max(v for _, v in beyond)
            grows = worst > max(inside)
            text += (f"; above {hi:g}: up to {_g(worst)} ({'grows, as the paper says' if grows else 'does not grow, unlike the paper'})")
        if failed:
            text += f"; {failed} failed run(s)"
        out.append(text + ".")
    return out


def summary_csv(study, entries, metric: str) -> str:
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    axis_names = [a.name for a in study.axes]
    writer.writerow(["system", *(f"axis:{n}" for n in axis_names), "runs", "ok", "failed",
                     f"{metric}_mean", f"{metric}_std", f"{metric}_min", f"{metric}_max",
                     *(f"{m}_mean" for m in METRIC_COLUMNS)])
    for e in entries:
        writer.writerow([e["system"], *(repr(e["axes"][n]) for n in axis_names), e["runs"],
                         e["ok"], e["failed"], *(repr(e["stats"][k]) for k in
                                                 ("mean", "std", "min", "max")),
                         *(repr(e["means"][m]) for m in METRIC_COLUMNS)])
    return stream.getvalue()


def summary_markdown(study, specs, table, entries, metric: str, figure_name: str) -> str:
    total = len(specs)
    ok = sum(e["ok"] for e in entries)
    failed = sum(e["failed"] for e in entries)
    seeds = ", ".join(map(str, study.seeds)) if study.seeds else "none (no plant.noise_seed)"
    stop, step = specs[0].stop_time, specs[0].step
    points = len(study.points())
    parts = [f"# Sweep '{study.name}'\n",
             f"- scenario (parameter set): `{study.scenario}`",
             f"- systems: {', '.join(f'{n} ({Path(p).name})' for n, p in study.systems.items())}",
             f"- stop time {stop:g} s, step {step:g} s",
             *(f"- axis `{a.name}`: {', '.join(f'{v:g}' if not isinstance(v, bool) else str(v) for v in a.values)}"
               for a in study.axes),
             f"- noise seeds (plant.noise_seed): {seeds}",
             f"- fixed overrides: {study.fixed or 'none'}",
             f"- runs: {len(study.systems)} systems x {points} points x "
             f"{len(study.seeds or (None,))} seeds = {total}; ok {ok}, failed {failed}, "
             f"not run {total - ok - failed}",
             f"- metric: `{metric}` = {METRIC_LABELS.get(metric, metric)}\n"]
    if study.preset is not None:
        mapping = []
        for system in study.systems:
            example = study.preset.mapping[system](study.preset.axis.values[0])
            mapping.append(f"{system}: " + ", ".join(f"{p}" for p in example))
        parts.append(f"Preset `{study.preset.name}` sets: " + "; ".join(mapping) + ".\n")
    parts += [f"## {study.preset.figure if study.preset else 'Error norm against ' + x_axis(study).name}\n",
              f"![figure]({figure_name})\n", data_table(study, entries, metric) + "\n"]
    check = claim_check(study, entries)
    if check:
        parts += ["## Against the paper's claim\n", "\n".join(check) + "\n"]
    failures = [(spec, error) for e in entries for spec, error in e["errors"]]
    if failures:
        parts.append(f"## Failed runs ({len(failures)})\n")
        parts += [f"- `{spec.key}` {spec.system} {dict(spec.overrides)}: {error}"
                  for spec, error in failures[:30]]
        if len(failures) > 30:
            parts.append(f"- ... and {len(failures) - 30} more (runs.csv)")
        parts.append("")
    parts.append("Every run (parameters, seed, all metrics, wall time, status) is in runs.csv; "
                 "the aggregate of every metric in summary.csv.\n")
    return "\n".join(parts)


def write_report(study, specs: Sequence, table, folder: Path, metric: str) -> list[Path]:
    entries = aggregate(study, specs, table, metric)
    name = f"fig_{study.preset.name if study.preset else 'sweep'}_{metric}.png"
    drawn = figure(study, entries, metric)
    written = [write_atomic(Path(folder) / name, lambda path: drawn.savefig(path, format="png"))]
    written.append(write_text_atomic(Path(folder) / "summary.csv",
                                     summary_csv(study, entries, metric)))
    written.append(write_text_atomic(Path(folder) / "summary.md",
                                     summary_markdown(study, specs, table, entries, metric,
                                                      name)))
    return written
