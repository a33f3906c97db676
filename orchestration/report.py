"""Result files of a scenario run: metrics.json, the Table IV tables (table_iv.md,
table_iv.csv) and report.md beside the paper's Table IV, each written atomically.
"""
from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from auvmslib.interface import label

from orchestration.atomic import write_text_atomic
from orchestration.metrics import (AXES, ERROR_KINDS, PAPER_SAMPLING, STATISTIC_LABELS,
                                   STATISTICS, TABLE_IV_CONTROLLERS, paper_order,
                                   paper_table_iv_row, table_iv_row)

TABLE_IV_COLUMNS = tuple(f"{axis} {STATISTIC_LABELS[stat]}" for axis in AXES
                         for stat in STATISTICS)
CSV_HEADER = ("sampling", "error", "controller") + TABLE_IV_COLUMNS
ERROR_TITLES = {"true": "true end-effector error (trajectory - plant.ee)",
                "measured": "measured end-effector error (trajectory - controller.ee_m, "
                            "aligned with the measurement instant)"}


def _controllers(metrics_by_controller: Mapping[str, Mapping]) -> list[str]:
    """The controllers in the paper's order (metrics.paper_order)."""
    if not metrics_by_controller:
        raise ValueError("no metrics to report: pass {controller name: controller_metrics(...)}")
    return paper_order(metrics_by_controller)


def _sampling_keys(metrics_by_controller: Mapping[str, Mapping]) -> list[str]:
    """Sampling keys every controller has, in the order of the first controller's."""
    first, *rest = metrics_by_controller.values()
    keys = [k for k in first["samplings"] if all(k in m["samplings"] for m in rest)]
    if not keys:
        raise ValueError("the controllers' metrics share no sampling: compute them with the "
                         "same samplings")
    return keys


def _number(value: float) -> str:
    return f"{value:.5g}"


def table_iv_csv(metrics_by_controller: Mapping[str, Mapping]) -> str:
    """Every sampling and error kind, one row per controller, columns CSV_HEADER; numbers
    in full precision."""
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(CSV_HEADER)
    for key in _sampling_keys(metrics_by_controller):
        for kind in ERROR_KINDS:
            for controller in _controllers(metrics_by_controller):
                row = table_iv_row(metrics_by_controller[controller], key, kind)
                writer.writerow([key, kind, label(controller)]
                                + [repr(v) for v in row])
    return stream.getvalue()


def _markdown_table(rows: Sequence[tuple[str, Sequence[float]]]) -> str:
    lines = ["| controller | " + " | ".join(f"{c} (m)" for c in TABLE_IV_COLUMNS) + " |",
             "|---" * (len(TABLE_IV_COLUMNS) + 1) + "|"]
    lines += [f"| {label} | " + " | ".join(_number(v) for v in values) + " |"
              for label, values in rows]
    return "\n".join(lines)


def _our_table(metrics_by_controller: Mapping[str, Mapping], key: str, kind: str) -> str:
    return _markdown_table([(label(c),
                             table_iv_row(metrics_by_controller[c], key, kind))
                            for c in _controllers(metrics_by_controller)])


def paper_table() -> str:
    return _markdown_table([(label(c), paper_table_iv_row(c))
                            for c in TABLE_IV_CONTROLLERS])


def _describe(metrics_by_controller: Mapping[str, Mapping], key: str, kind: str) -> str:
    stats = next(iter(metrics_by_controller.values()))["samplings"][key]
    own = stats[kind]
    return (f"{stats['description']}: {own['x']['n']} samples, "
            f"t = {own['first_time']:g} .. {own['last_time']:g} s")


def table_iv_markdown(metrics_by_controller: Mapping[str, Mapping]) -> str:
    sections = ["# Table IV: task-space tracking errors along x and y\n",
                "ME = max |e|, RMS = sqrt(mean e^2), L2 = sqrt(sum e^2) of the sampled "
                "errors e = desired - actual end-effector position.\n"]
    for key in _sampling_keys(metrics_by_controller):
        for kind in ERROR_KINDS:
            sections.append(f"## {ERROR_TITLES[kind].capitalize()}, sampling '{key}'\n\n"
                            f"Sampling: {_describe(metrics_by_controller, key, kind)}.\n\n"
                            f"{_our_table(metrics_by_controller, key, kind)}\n")
    return "\n".join(sections)


def provenance_lines(provenance: Mapping | None) -> list[str]:
    """The FMUs a run used (orchestration.systems.Selection.provenance) as list items."""
    if not provenance:
        return []
    if "variant" not in provenance:
        return [f"- system '{name}': {path}" for name, path in provenance["systems"].items()]
    lines = [f"- variant: {provenance['variant']} (the FMUs of {provenance['fmus']}/)"]
    lines += [f"- {option}: model {about['model']}, GUID {about['guid']}"
              for option, about in provenance.get("swapped", {}).items()]
    lines += [f"- note: {note}" for note in provenance.get("notes", [])]
    return lines


def report_markdown(metrics_by_controller: Mapping[str, Mapping], scenario_name: str,
                    sampling_note: str, key: str, figure_links: Sequence[str],
                    provenance: Mapping | None = None) -> str:
    parts = [f"# Scenario '{scenario_name}': tracking results\n",
             f"Sampling: {sampling_note}\n"]
    if provenance:
        parts += ["FMUs:\n", "\n".join(provenance_lines(provenance)) + "\n"]
    parts += ["## Paper's Table IV (m), as printed\n", paper_table() + "\n"]
    for kind in ERROR_KINDS:
        parts += [f"## Ours: {ERROR_TITLES[kind]}\n",
                  f"Sampling: {_describe(metrics_by_controller, key, kind)}.\n",
                  _our_table(metrics_by_controller, key, kind) + "\n"]
    parts.append("Every sampling (including every communication point) is in table_iv.md, "
                 "table_iv.csv and metrics.json.\n")
    if figure_links:
        parts += ["## Figures\n", "\n".join(f"- [{Path(link).stem}]({link})"
                                            for link in figure_links) + "\n"]
    return "\n".join(parts)


def write_report(metrics_by_controller: Mapping[str, Mapping], out_dir: Path,
                 scenario_name: str, sampling_note: str, *,
                 figure_paths: Sequence[Path] | None = None,
                 sampling_key: str = PAPER_SAMPLING.key,
                 provenance: Mapping | None = None) -> list[Path]:
    """Write metrics.json, table_iv.md, table_iv.csv and report.md into out_dir; returns
    their paths. report.md shows the `sampling_key` sampling beside the paper's table and
    links `figure_paths` (default: the PNG files already under out_dir); `provenance` (the
    FMUs the runs used) goes into metrics.json ("fmus") and report.md."""
    out_dir = Path(out_dir)
    if sampling_key not in _sampling_keys(metrics_by_controller):
        raise KeyError(f"metrics have no sampling '{sampling_key}' for every controller "
                       f"(shared: {_sampling_keys(metrics_by_controller)})")
    if figure_paths is None:
        figure_paths = sorted(out_dir.rglob("*.png"))
    links = [os.path.relpath(Path(p).resolve(), out_dir.resolve()) for p in figure_paths]
    document = {"scenario": scenario_name, "sampling_note": sampling_note,
                **({"fmus": dict(provenance)} if provenance else {}),
                "controllers": {c: metrics_by_controller[c]
                                for c in _controllers(metrics_by_controller)}}
    contents = {
        "metrics.json": json.dumps(document, indent=2, allow_nan=False) + "\n",
        "table_iv.md": table_iv_markdown(metrics_by_controller),
        "table_iv.csv": table_iv_csv(metrics_by_controller),
        "report.md": report_markdown(metrics_by_controller, scenario_name, sampling_note,
                                     sampling_key, links, provenance),
    }
    return [write_text_atomic(out_dir / name, text) for name, text in contents.items()]
