"""Result files of a run: metrics.json, the Table IV tables (table_iv.md, table_iv.csv),
report.md beside the paper's Table IV and report.html (the same page with the figures
inside), each written atomically; for several conditions, the report of the paper's claims
(write_conditions_report): the conditions side by side, the claims table, the PID's
stability, the lag-limited ranges and the robustness studies.

A report is built once as a Document and rendered twice: Markdown (figures linked) and one
self-contained HTML page (figures embedded as data URIs).
"""
from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from auvmslib.interface import (INITIAL_ERROR, PAPER_NO_NOISE, PAPER_SCENARIO, PID_TUNED,
                                label)
from auvmslib.controllers import RsiflcSettings
from auvmslib.parameters import PlantParameters

from orchestration.atomic import write_text_atomic
from orchestration.claims import (CONVERGED, CONVERGENCE_WINDOW, NOT, NOT_TESTED, PARTLY,
                                  RANGE_END_RATIO, REPRODUCED, STUDIES, STUDY_METRIC,
                                  Evidence, StudyResults, claims, fmt, lag_text,
                                  range_end)
from orchestration.conditions import ESTIMATE_BOUND, INITIAL_ERROR_SIZE, condition, short_name
from orchestration.figures import (fig_conditions, fig_convergence, fig_lag_sweeps,
                                   fig_monte_carlo, fig_pid_poles, fig_task_inertia)
from orchestration.metrics import (AXES, ERROR_KINDS, PAPER_SAMPLING, PAPER_TABLE_IV,
                                   STATISTIC_LABELS, STATISTICS, TABLE_IV_CONTROLLERS,
                                   paper_order, paper_sampled, paper_table_iv_row, table_iv_row)
from orchestration.paths import shown

TABLE_IV_COLUMNS = tuple(f"{axis} {STATISTIC_LABELS[stat]}" for axis in AXES
                         for stat in STATISTICS)
CSV_HEADER = ("sampling", "error", "controller") + TABLE_IV_COLUMNS
ERROR_TITLES = {"true": "true end-effector error (trajectory - plant.ee)",
                "measured": "measured end-effector error (trajectory - controller.ee_m, "
                            "aligned with the measurement instant)"}


# -- documents: one content, two renderings (Markdown and self-contained HTML) ---------------
@dataclass
class Document:
    """A report as blocks: ("h", level, text), ("p", text), ("list", items),
    ("table", header, rows), ("figure", path, caption), ("code", text). Text may hold
    `code` spans and **bold**."""

    blocks: list = field(default_factory=list)

    def h(self, level: int, text: str) -> None:
        self.blocks.append(("h", level, text))

    def p(self, text: str) -> None:
        self.blocks.append(("p", text))

    def items(self, items: Sequence[str]) -> None:
        self.blocks.append(("list", list(items)))

    def table(self, header: Sequence[str], rows: Sequence[Sequence[str]]) -> None:
        self.blocks.append(("table", list(header), [list(r) for r in rows]))

    def figure(self, path: Path, caption: str) -> None:
        self.blocks.append(("figure", Path(path), caption))

    def code(self, text: str) -> None:
        self.blocks.append(("code", text))


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(document: Document, folder: Path) -> str:
    """Markdown; figures as links relative to `folder` (where the file is written)."""
    out = []
    for block in document.blocks:
        kind = block[0]
        if kind == "h":
            out.append("#" * block[1] + " " + block[2] + "\n")
        elif kind == "p":
            out.append(block[1] + "\n")
        elif kind == "list":
            out.append("\n".join(f"- {item}" for item in block[1]) + "\n")
        elif kind == "table":
            header, rows = block[1], block[2]
            lines = ["| " + " | ".join(map(_md_cell, header)) + " |",
                     "|" + "---|" * len(header)]
            lines += ["| " + " | ".join(map(_md_cell, row)) + " |" for row in rows]
            out.append("\n".join(lines) + "\n")
        elif kind == "figure":
            link = os.path.relpath(block[1].resolve(), Path(folder).resolve())
            out.append(f"![{block[2]}]({link})\n\n*{block[2]}*\n")
        elif kind == "code":
            out.append("```\n" + block[1] + "\n```\n")
    return "\n".join(out)


_INLINE = re.compile(r"`([^`]+)`|\*\*([^*]+)\*\*|\[([^\]]+)\]\(([^)\s]+)\)")


def _inline_html(text: str) -> str:
    """HTML of a text with `code`, **bold** and [links](url); everything else escaped."""
    out, last = [], 0
    for match in _INLINE.finditer(text):
        out.append(html.escape(text[last:match.start()]))
        code, bold, link_text, url = match.groups()
        if code is not None:
            out.append(f"<code>{html.escape(code)}</code>")
        elif bold is not None:
            out.append(f"<strong>{html.escape(bold)}</strong>")
        else:
            out.append(f'<a href="{html.escape(url)}">{html.escape(link_text)}</a>')
        last = match.end()
    out.append(html.escape(text[last:]))
    return "".join(out)


HTML_STYLE = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: 1200px; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.7em; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.86em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.5em; vertical-align: top; text-align: left; }
th { background: #f0f0f0; } tr:nth-child(even) td { background: #fafafa; }
td.verdict-reproduced { background: #dff0d8 !important; }
td.verdict-partly { background: #fcf8e3 !important; }
td.verdict-not { background: #f2dede !important; }
td.verdict-not-tested { background: #eeeeee !important; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-style: italic; font-size: 0.9em; }
code, pre { background: #f4f4f4; font-size: 0.9em; } pre { padding: 0.6em; overflow-x: auto; }
"""


def render_html(document: Document, title: str) -> str:
    """One self-contained HTML page: every figure embedded as a data URI."""
    body = []
    for block in document.blocks:
        kind = block[0]
        if kind == "h":
            body.append(f"<h{block[1]}>{_inline_html(block[2])}</h{block[1]}>")
        elif kind == "p":
            body.append(f"<p>{_inline_html(block[1])}</p>")
        elif kind == "list":
            body.append("<ul>" + "".join(f"<li>{_inline_html(i)}</li>" for i in block[1])
                        + "</ul>")
        elif kind == "table":
            header, rows = block[1], block[2]
            verdict = header.index("verdict") if "verdict" in header else None
            cells = ["<tr>" + "".join(f"<th>{_inline_html(h)}</th>" for h in header) + "</tr>"]
            for row in rows:
                cells.append("<tr>" + "".join(
                    f'<td class="verdict-{str(c).replace(" ", "-")}">{_inline_html(c)}</td>'
                    if i == verdict else f"<td>{_inline_html(c)}</td>"
                    for i, c in enumerate(row)) + "</tr>")
            body.append("<table>" + "".join(cells) + "</table>")
        elif kind == "figure":
            data = base64.b64encode(Path(block[1]).read_bytes()).decode("ascii")
            body.append(f'<figure><img alt="{html.escape(block[2])}" '
                        f'src="data:image/png;base64,{data}"><figcaption>'
                        f"{_inline_html(block[2])}</figcaption></figure>")
        elif kind == "code":
            body.append(f"<pre>{html.escape(block[1])}</pre>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{HTML_STYLE}</style></head>"
            "<body>\n" + "\n".join(body) + "\n</body></html>\n")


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


TABLE_IV_HEADER = ("controller", *(f"{c} (m)" for c in TABLE_IV_COLUMNS))


def _table_rows(rows: Sequence[tuple[str, Sequence[float]]]) -> list[list[str]]:
    return [[name, *(_number(v) for v in values)] for name, values in rows]


def _markdown_table(rows: Sequence[tuple[str, Sequence[float]]]) -> str:
    lines = ["| " + " | ".join(TABLE_IV_HEADER) + " |", "|---" * len(TABLE_IV_HEADER) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in _table_rows(rows)]
    return "\n".join(lines)


def _our_rows(metrics_by_controller: Mapping[str, Mapping], key: str, kind: str):
    return [(label(c), table_iv_row(metrics_by_controller[c], key, kind))
            for c in _controllers(metrics_by_controller)]


def _paper_rows():
    return [(label(c), paper_table_iv_row(c)) for c in TABLE_IV_CONTROLLERS]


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
                            f"{_markdown_table(_our_rows(metrics_by_controller, key, kind))}\n")
    return "\n".join(sections)


def provenance_items(provenance: Mapping | None) -> list[str]:
    """The FMUs a run used (orchestration.systems.Selection.provenance), one item each."""
    if not provenance:
        return []
    if "variant" not in provenance:
        return [f"system '{name}': {path}" for name, path in provenance["systems"].items()]
    items = [f"variant: {provenance['variant']} (the FMUs of {provenance['fmus']}/)"]
    items += [f"{option}: model {about['model']}, GUID {about['guid']}"
              for option, about in provenance.get("swapped", {}).items()]
    items += [f"note: {note}" for note in provenance.get("notes", [])]
    return items


def _provenance_section(document: "Document", provenance: Mapping | None) -> None:
    if provenance:
        document.p("FMUs:")
        document.items(provenance_items(provenance))


def scenario_document(metrics_by_controller: Mapping[str, Mapping], scenario_name: str,
                      sampling_note: str, key: str, figure_paths: Sequence[Path],
                      provenance: Mapping | None = None) -> Document:
    """The report of one scenario: the FMUs it ran, the paper's Table IV, ours (true and
    measured error), the figures."""
    document = Document()
    document.h(1, f"Scenario '{scenario_name}': tracking results")
    what = condition(scenario_name)
    if what.plant != "its parameter set":
        document.p(f"Condition {what.tag} {what.title}: plant {what.plant}; controllers' "
                   f"model {what.controller}.")
    document.p(f"Sampling: {sampling_note}")
    _provenance_section(document, provenance)
    document.h(2, "Paper's Table IV (m), as printed")
    document.table(TABLE_IV_HEADER, _table_rows(_paper_rows()))
    for kind in ERROR_KINDS:
        document.h(2, f"Ours: {ERROR_TITLES[kind]}")
        document.p(f"Sampling: {_describe(metrics_by_controller, key, kind)}.")
        document.table(TABLE_IV_HEADER, _table_rows(_our_rows(metrics_by_controller, key, kind)))
    document.p("Every sampling (including every communication point) is in table_iv.md, "
               "table_iv.csv and metrics.json.")
    if figure_paths:
        document.h(2, "Figures")
        for path in figure_paths:
            document.figure(path, Path(path).stem)
    return document


def write_report(metrics_by_controller: Mapping[str, Mapping], out_dir: Path,
                 scenario_name: str, sampling_note: str, *,
                 figure_paths: Sequence[Path] | None = None,
                 sampling_key: str = PAPER_SAMPLING.key,
                 provenance: Mapping | None = None) -> list[Path]:
    """Write metrics.json, table_iv.md, table_iv.csv, report.md and report.html (the same,
    with the figures embedded) into out_dir; returns their paths. The report shows the
    `sampling_key` sampling beside the paper's table and the figures `figure_paths`
    (default: the PNG files already under out_dir); `provenance` (the FMUs the runs used)
    goes into metrics.json ("fmus") and the report."""
    out_dir = Path(out_dir)
    if sampling_key not in _sampling_keys(metrics_by_controller):
        raise KeyError(f"metrics have no sampling '{sampling_key}' for every controller "
                       f"(shared: {_sampling_keys(metrics_by_controller)})")
    if figure_paths is None:
        figure_paths = sorted(out_dir.rglob("*.png"))
    document = {"scenario": scenario_name, "sampling_note": sampling_note,
                **({"fmus": dict(provenance)} if provenance else {}),
                "controllers": {c: metrics_by_controller[c]
                                for c in _controllers(metrics_by_controller)}}
    report = scenario_document(metrics_by_controller, scenario_name, sampling_note,
                               sampling_key, figure_paths, provenance)
    contents = {
        "metrics.json": json.dumps(document, indent=2, allow_nan=False) + "\n",
        "table_iv.md": table_iv_markdown(metrics_by_controller),
        "table_iv.csv": table_iv_csv(metrics_by_controller),
        "report.md": render_markdown(report, out_dir),
        "report.html": render_html(report, f"AUVMS: scenario '{scenario_name}'"),
    }
    return [write_text_atomic(out_dir / name, text) for name, text in contents.items()]


# -- the report of the paper's claims, condition by condition --------------------------------
# Figs. 9-14 are drawn for these conditions; the runs of KEPT_CONDITIONS stay in memory for
# the report's own figures (convergence from the initial error).
FIGURE_CONDITIONS = (PAPER_SCENARIO, PAPER_NO_NOISE)
KEPT_CONDITIONS = FIGURE_CONDITIONS + (INITIAL_ERROR,)
STATISTICS_FILE = "conditions.json"
LIMITS = PlantParameters()  # the plant's lags and actuator limits (run_statistics's too)
RSIFLC = RsiflcSettings()   # the paper's gains
PAPER_NORM_RMS = {c: math.hypot(PAPER_TABLE_IV[c]["x"]["rms"], PAPER_TABLE_IV[c]["y"]["rms"])
                  for c in PAPER_TABLE_IV}


def read_study(folder: Path, metric: str = STUDY_METRIC) -> StudyResults | None:
    """The successful runs of the study in `folder` (its runs.csv; the longest stop time if
    it holds several), or None if it has none."""
    path = Path(folder) / "runs.csv"
    if not path.is_file():
        return None
    with path.open(encoding="utf-8", newline="") as stream:
        # the latest row of each run: `sweep --retry-failed` appends a new row for the same key
        rows = list({r["key"]: r for r in csv.DictReader(stream) if r.get("key")}.values())
    if not rows:
        return None
    stop = max(float(r["stop_time"]) for r in rows)
    rows = [r for r in rows if float(r["stop_time"]) == stop]
    axis = next((c[len("axis:"):] for c in rows[0] if c.startswith("axis:")), None)
    if axis is None:
        return None
    values: dict[str, dict[float, list[float]]] = {}
    for row in rows:
        if row.get("status") == "ok" and row.get(metric):
            values.setdefault(row["system"], {}).setdefault(
                float(row[f"axis:{axis}"]), []).append(float(row[metric]))
    return StudyResults({s: {x: sum(v) / len(v) for x, v in points.items()}
                         for s, points in values.items()},
                        runs=len(rows), failed=sum(r.get("status") == "failed" for r in rows),
                        wall_time=sum(float(r.get("wall_time_s") or 0.0) for r in rows),
                        axis=axis)


def read_studies(sweeps_dir: Path) -> dict[str, StudyResults]:
    out = {}
    for name in STUDIES:
        found = read_study(Path(sweeps_dir) / name)
        if found is not None:
            out[name] = found
    return out


def _row_label(name: str) -> str:
    what = condition(name)
    return f"{what.tag} {what.title}".strip()



def _conditions_section(document: Document, statistics) -> None:
    document.h(2, "The conditions")
    document.p("Each condition is a parameter set of every SSP system "
               "(`ssp/parameter_sets/<component>.<set>.ssv`, also bound alone in "
               "`<set>.ssd` of each archive), so any FMI/SSP tool can run it; "
               "`orchestration/conditions.py` writes the derived sets from the paper's.")
    document.table(("", "parameter set", "plant", "controllers' model", "what it tests"),
                   [(condition(c).tag, f"`{c}`", condition(c).plant, condition(c).controller,
                     condition(c).purpose) for c in statistics])


def _side_by_side(document: Document, statistics) -> None:
    document.h(2, "Table IV, condition by condition")
    document.p("True error = desired minus the plant's end effector; measured error = what the "
               "controller sees (desired minus the end effector from the measured state, "
               "aligned with the measurement instant). Sampled every 0.9 s (201 points over "
               "the 180 s run), as the paper's L2/RMS ratios imply. ME = max |e|, RMS, L2 = "
               "sqrt(sum e^2) per axis; norm RMS = RMS of ||e||; the last column is the RMS "
               "per axis of (true - measured error), which no controller can change.")
    controllers = paper_order(dict.fromkeys(s for v in statistics.values() for s in v))
    header = ("controller", *(f"x {STATISTIC_LABELS[s]} (m)" for s in STATISTICS),
              *(f"y {STATISTIC_LABELS[s]} (m)" for s in STATISTICS), "norm RMS (m)",
              "true - measured RMS x, y (m)")
    summary = []
    for name, by_system in statistics.items():
        length = next(iter(by_system.values()))["metrics"]["run"]["stop_time"]
        document.h(3, f"{_row_label(name)} (`{name}`, {length:g} s)")
        rows = []
        for system in controllers:
            if system not in by_system:
                continue
            stats = by_system[system]
            samples = stats["metrics"]["samplings"][PAPER_SAMPLING.key]
            for kind in ERROR_KINDS:
                values = [samples[kind][a][s] for a in AXES for s in STATISTICS]
                delta = stats["true_minus_measured"]
                rows.append((f"{label(system)}, {kind}", *(_number(v) for v in values),
                             _number(samples[kind]["norm"]["rms"]),
                             f"{_number(delta['x_rms'])}, {_number(delta['y_rms'])}"
                             if kind == "true" else ""))
        if name == PAPER_SCENARIO:
            for system in TABLE_IV_CONTROLLERS:
                rows.append((f"paper: {label(system)}", *(_number(v) for v in
                                                          paper_table_iv_row(system)),
                             _number(PAPER_NORM_RMS[system]), ""))
        document.table(header, rows)
    for system in controllers:
        cells = []
        for name, by_system in statistics.items():
            if system in by_system:
                samples = by_system[system]["metrics"]["samplings"][PAPER_SAMPLING.key]
                cells.append(f"{_number(samples['true']['x']['rms'])} / "
                             f"{_number(samples['measured']['x']['rms'])}")
            else:
                cells.append("-")
        paper = _number(PAPER_TABLE_IV[system]["x"]["rms"]) if system in PAPER_TABLE_IV else "-"
        summary.append((label(system), *cells, paper))
    document.h(3, "Summary: x RMS (m), true / measured, every condition")
    document.table(("controller", *(short_name(c) for c in statistics), "paper"), summary)


def _floor_section(document: Document, statistics, noise_mean: float, noise_std: float) -> None:
    document.h(2, "The sensor-bias floor, and why the paper's Table IV cannot be reproduced")
    if PAPER_SCENARIO not in statistics:
        document.p("Needs condition (a) `paper`.")
        return
    by_system = statistics[PAPER_SCENARIO]
    deltas = [by_system[s]["true_minus_measured"][f"{a}_rms"] for s in by_system for a in AXES]
    means = [by_system[s]["true_minus_measured"][f"{a}_mean"] for s in by_system for a in AXES]
    measured = [paper_sampled(by_system[s]["metrics"], "measured", a)
                for s in by_system if s != "pid" for a in AXES]
    measured_me = [paper_sampled(by_system[s]["metrics"], "measured", a, "me")
                   for s in by_system if s != "pid" for a in AXES]
    floor = math.sqrt(2.0) * noise_mean
    paper_rms = [PAPER_TABLE_IV[c][a]["rms"] for c in PAPER_TABLE_IV for a in AXES]
    integral = [s for s in ("rsiflc", PID_TUNED) if s in by_system]
    document.p(f"Under (a) the position sensors carry a bias of {noise_mean:g} m and a white "
               f"part of std {noise_std:g} m on x_m and y_m. The difference between the true "
               f"and the measured error (measured minus true end-effector position) has an RMS "
               f"of **{fmt(min(deltas))}-{fmt(max(deltas))} m per axis** and a mean of "
               f"{fmt(min(means))}-{fmt(max(means))} m over the controllers of this run: the "
               "bias, the white noise, the yaw noise times the end effector's lever arm and "
               "the sensor lag. No controller can change it. Per axis, with e the true and "
               "e_m the measured error:")
    document.items([
        f"**Measured error RMS >= {noise_std:g} m** for any causal controller: the noise "
        "sample at t_k is drawn fresh and the state at t_k depends only on earlier samples, "
        f"so E[e_m^2] >= sigma^2. Ours: {fmt(min(measured))}-{fmt(max(measured))} m for "
        f"every controller that tracks; the largest of 200 such samples is about 3 sigma, "
        f"so ME >= about {3 * noise_std:g} m (ours: {fmt(min(measured_me))}-"
        f"{fmt(max(measured_me))} m).",
        f"**True error RMS >= about {noise_mean:g} m with integral action**: RMS(e) >= "
        "|mean(e)|, and a controller that keeps the integral of e_m bounded has mean(e_m) "
        "about 0, so mean(e) is about the bias. Ours: " + ", ".join(
            f"{label(s)} {fmt(paper_sampled(by_system[s]['metrics']))}"
            for s in integral) + " m (x). Without integral action, RMS(e) + RMS(e_m) >= "
        "RMS(true - measured).",
        f"The paper's RMS values are {fmt(min(paper_rms))}-{fmt(max(paper_rms))} m: "
        f"**{noise_std / max(paper_rms):.2g}-{noise_std / min(paper_rms):.2g} x below** both "
        "bounds, so under the stated noise they can be neither true nor measured errors. The "
        "table also contradicts itself: the RSIFLC's ME is smaller than its RMS, and L2/RMS "
        "is sqrt(200) in every row.",
        f"**The bias floor**: a controller that follows a measurement biased by {noise_mean:g} m "
        f"in x and y has a true-error norm of {noise_mean:g} sqrt(2) = {floor:.4f} m. "
        "Ours, true-error norm RMS under (a): " + ", ".join(
            f"{label(s)} {fmt(paper_sampled(by_system[s]['metrics'], 'true', 'norm'))}"
            for s in paper_order(by_system) if s != "pid") + " m."])
    if PAPER_NO_NOISE in statistics:
        b = statistics[PAPER_NO_NOISE]
        document.p("The paper's magnitudes match our **noise-free true errors** of (b): "
                   + ", ".join(f"{label(s)} {fmt(paper_sampled(b[s]['metrics']))} m "
                               f"(paper {fmt(PAPER_TABLE_IV[s]['x']['rms'])})"
                               for s in ("rsiflc", "cflc", "smc") if s in b)
                   + " in x, except the PID (next section).")
    if "rsiflc" in statistics.get(PAPER_NO_NOISE, {}):
        rs = statistics[PAPER_NO_NOISE]["rsiflc"]
        document.p("Without noise the RSIFLC follows its measurement almost exactly (measured "
                   f"x RMS {fmt(paper_sampled(rs['metrics'], 'measured'))} m), "
                   f"so its true error ({fmt(paper_sampled(rs['metrics']))} m) "
                   "is the true-minus-measured difference "
                   f"({fmt(rs['true_minus_measured']['x_rms'])} m): the {LIMITS.T_sensor:g} s "
                   "sensor lag "
                   "(chosen here; the paper gives none) times the path's speed.")


def _pid_section(document: Document, statistics, analysis, folder: Path) -> None:
    document.h(2, "PID: the paper's gains are linearly unstable on this plant")
    rest, eig = analysis["rest_pose_deg"], analysis["task_inertia_rest_eigenvalues"]
    paper, tuned = analysis["pid"]["pid"], analysis["pid"][PID_TUNED]
    g1 = tuned["gains"]
    document.p("Along each eigenvector of the task inertia Lambda(q) = (J M^-1 J^T)^-1 the "
               "linearized closed task loop of a PID with scalar gains is "
               "Lambda_i s^3 + KD s^2 + KP s + KI, which is stable (Routh-Hurwitz) iff "
               "**Lambda_i < KP KD / KI** (`auvmslib/linear_analysis.py`; "
               "fmus/controller/Pid/README.md).")
    rows = []
    for key, data in (("pid", paper), (PID_TUNED, tuned)):
        g = data["gains"]
        rows.append((label(key), f"{fmt(g['KP'])}, {fmt(g['KI'])}, {fmt(g['KD'])}",
                     fmt(data["inertia_limit"]),
                     ", ".join("stable" if s else "**unstable**" for s in data["routh_stable"]),
                     "; ".join(", ".join(_complex_text(p) for p in poles)
                               for poles in data["axis_poles"]),
                     _complex_text(data["ideal_poles"][0]),
                     _complex_text(data["sampled_rightmost"]["1.0"]) + " / " +
                     _complex_text(data["sampled_rightmost"]["0.8"]),
                     fmt(data["sampled_damping"]["0.8"], 2)))
    document.p(f"Task inertia of the plant's model at the rest pose (psi, q1, q2 = "
               f"{rest[0]:g}, {rest[1]:g}, {rest[2]:g} deg): eigenvalues "
               f"**{fmt(eig[0], 4)} and {fmt(eig[1], 4)} kg** (the arm across link 2, and "
               "the direction that drags the vehicle).")
    document.table(("PID", "KP, KI, KD", "KP KD / KI (kg)", "Routh, light / heavy direction",
                    "poles per axis, light; heavy (1/s)", "rightmost, ideal 2x2 loop (1/s)",
                    "rightmost, sampled loop with lags, exact / 80 % model (1/s)",
                    "smallest damping, sampled (80 %)"), rows)
    path = statistics.get(PAPER_NO_NOISE, {}).get("rsiflc") or \
        next((s for v in statistics.values() for s in v.values()), None)
    if path is not None:
        values = np.asarray(path["path"]["task_inertia"], float)
        document.p(f"Along the paper's path the eigenvalues stay within "
                   f"{fmt(values[:, 0].min())}-{fmt(values[:, 0].max())} kg (light) and "
                   f"{fmt(values[:, 1].min())}-{fmt(values[:, 1].max())} kg (heavy), "
                   f"{values[:, 0].min() / paper['inertia_limit']:.2g}-"
                   f"{values[:, 1].max() / paper['inertia_limit']:.2g} x the paper-gain limit: "
                   "both directions are unstable everywhere on the path; the tuned PID's limit "
                   f"is {tuned['inertia_limit'] / values[:, 1].max():.2g} x the largest.")
        figure = fig_task_inertia(path["path"]["time"], path["path"]["task_inertia"],
                                  {"pid": paper["inertia_limit"],
                                   PID_TUNED: tuned["inertia_limit"]}, "RSIFLC run, (b)")
        document.figure(_save(figure, folder / "fig_pid_task_inertia.png"),
                        "Task inertia along the path against KP KD / KI")
    document.figure(_save(fig_pid_poles(analysis), folder / "fig_pid_poles.png"),
                    "Poles of the PID loops, and the tuning scan")
    if "pid" in statistics.get(PAPER_SCENARIO, {}):
        a = statistics[PAPER_SCENARIO]["pid"]
        samples = a["metrics"]["samplings"][PAPER_SAMPLING.key]["true"]
        document.p("What the simulation does with it (a): the error grows at the predicted "
                   "rate until the links' and the vehicle's quadratic drag supply the missing "
                   "damping, a drag-limited oscillation of "
                   f"{fmt(samples['x']['rms'])} / {fmt(samples['y']['rms'])} m RMS and "
                   f"{fmt(samples['x']['me'])} / {fmt(samples['y']['me'])} m ME (x / y), "
                   f"with q2 between {a['joints']['q2_min_deg']:.0f} and "
                   f"{a['joints']['q2_max_deg']:.0f} deg; the paper reports "
                   f"{PAPER_TABLE_IV['pid']['x']['me']:g} m ME. "
                   "tests/test_linear_analysis.py checks the linear prediction against a "
                   "closed-loop run.")
    document.p(f"**The tuned PID** (a second PID row; the paper's gains stay the `pid` row): "
               f"pole placement of a triple pole at -p on an inertia m, m (s + p)^3 = m s^3 + "
               "3 p m s^2 + 3 p^2 m s + p^3 m, so KD = 3 p m, KP = 3 p^2 m, KI = p^3 m and "
               "KP KD / KI = 9 m. Scalar gains cannot match both directions, so m is the "
               f"geometric mean of the rest pose's two eigenvalues, m = sqrt(det Lambda) = "
               f"{fmt(analysis['geometric_mean_inertia'], 4)} kg (the same relative mismatch "
               f"both ways), and p = {analysis['tuned_pid_pole']:g} 1/s, the largest whole "
               "number for which the sampled loop with the plant's lags keeps every mode's "
               f"damping ratio at least {analysis['tuned_pid_min_damping']:g} "
               f"(`auvmslib/tuning.py`): KP = {fmt(g1['KP'])} N/m, KI = {fmt(g1['KI'])} "
               f"N/(m.s), KD = {fmt(g1['KD'])} N.s/m. The RSIFLC's bandwidth (Lambda = "
               f"{RSIFLC.Lambda:g} 1/s) "
               "is out of reach for a PID here:")
    document.table(("pole p (1/s)", "KP, KI, KD", "rightmost pole, sampled (1/s)",
                    "smallest damping ratio"),
                   [(p, f"{fmt(v['gains']['KP'])}, {fmt(v['gains']['KI'])}, "
                        f"{fmt(v['gains']['KD'])}", _complex_text(v["rightmost"]),
                     fmt(v["damping"], 2)) for p, v in analysis["tuning_scan"].items()])


def _complex_text(value) -> str:
    """A pole: '-0.92 +- 1.73j', or '-0.77 (double)' for a pair split by rounding only."""
    real, imag = value
    if abs(imag) <= 1e-6:
        return f"{real:+.3g}"
    if abs(imag) < 1e-3 * abs(real):
        return f"{real:+.3g} (double)"
    return f"{real:+.3g} +- {abs(imag):.3g}j"


def _save(figure, path: Path) -> Path:
    figure.savefig(path, format="png")
    return path


def _lags_section(document: Document, analysis, studies, folder: Path) -> None:
    document.h(2, "Lag-limited ranges")
    document.p("The paper gives no actuator or sensor dynamics; we chose first-order lags of "
               f"{LIMITS.T_thruster:g} s (thrusters), {LIMITS.T_motor:g} s (joint motors) and "
               f"{LIMITS.T_sensor:g} s (sensors) "
               "(docs/parameters.md). The RSIFLC's robustness ranges end where its velocity "
               "loop outruns the joint-motor lag. Linear stability limits of the sampled loop "
               "at the rest-pose set point (80 % model; `orchestration/claims.py`, "
               "`linear_study`):")
    limits = analysis["rsiflc_limits"]
    names = (("Kc", "Kc <"), ("Gamma", "Gamma <"), ("Lambda", "Lambda <"),
             ("model_error", "model error (%) <"))
    document.table(("RSIFLC", *(n for _, n in names), "paper claims"),
                   [("default lags", *(fmt(limits["default_lags"][k]) for k, _ in names),
                     "80, 50, 10, 70 %"),
                    ("T_motor = 0", *(fmt(limits["no_motor_lag"][k]) for k, _ in names), ""),
                    ("no lags", *(fmt(limits["no_lags"][k]) for k, _ in names), "")])
    motor = analysis["motor_lag_limits"]
    document.p("Joint-motor lag at which the loop at rest turns unstable: " + ", ".join(
        f"{label(k)} {lag_text(v)}" for k, v in motor.items())
        + " (the SMC's sign() cannot be linearized). "
        "The Kc limit also depends on the other gains (\"no strong relations\", Sec. V-C): "
        + ", ".join(f"Kc < {fmt(r['Kc'], 2)} at Lambda {r['Lambda']:g}, Gamma {r['Gamma']:g}"
                    for r in analysis["gain_coupling"]) + ".")
    curves, ends = {}, []
    for study, lag in (("report-t-motor", "T_motor"), ("report-t-thruster", "T_thruster")):
        if study not in studies:
            continue
        res = studies[study]
        curves[lag] = {s: res.curve(s) for s in res.values}
        for s in paper_order(curves[lag]):
            x, y = curves[lag][s]
            end = range_end(x, y)
            linear = motor.get(s, "-") if lag == "T_motor" else "-"
            ends_at = [v for v in (end, linear) if isinstance(v, float)]
            ends.append((lag, label(s), fmt(y[0]), fmt(end) if end is not None else
                         f"not up to {x[-1]:g}", lag_text(linear) if linear != "-" else "-",
                         "no range (unstable at rest)" if ends_at and min(ends_at) == 0 else
                         f"{fmt(min(ends_at), 2)} s" if ends_at else f"beyond {x[-1]:g} s"))
    if curves:
        document.p(f"The sweeps ({STUDY_METRIC}, condition (b)): the range ends where the path "
                   f"error exceeds {RANGE_END_RATIO:g} x its value at zero lag; the linear limit "
                   "at rest is the other end (a loop unstable at rest can look fine on a "
                   "moving path).")
        document.table(("lag", "controller", "error norm RMS at zero lag (m)",
                        "path error doubled at (s)", "linear limit at rest",
                        "the range ends at"), ends)
        figure = fig_lag_sweeps(curves, {"T_motor": motor}, "RMS of ||e|| (m), (b)")
        document.figure(_save(figure, folder / "fig_lag_ranges.png"),
                        "The lag sweeps (dashed: linear limit at rest)")
    else:
        document.p("The lag sweeps have not been run; see \"Robustness studies\".")


def _studies_section(document: Document, statistics, studies, sweeps_dir: Path,
                     folder: Path) -> None:
    document.h(2, "Robustness studies")
    document.p("Sweeps of `orchestration/sweep.py`, each a full 180 s co-simulation per point, "
               "in conditions without sensor noise ((b), or the random model's plant), so that "
               "the bias floor does not flatten the curves by construction (Figs. 15-16 of the "
               "paper are under the noise). They are not part of this run; the report reads "
               f"their results from `{shown(sweeps_dir)}` when they exist. Metric: {STUDY_METRIC}.")
    rows = []
    for name, study in STUDIES.items():
        res = studies.get(name)
        rows.append((f"`{name}`", study.claims, f"`{study.command()}`",
                     f"{res.runs} runs ({res.failed} failed), {res.wall_time / 60:.1f} min of "
                     "run time" if res else "not run"))
    document.table(("study", "tests", "command", "results"), rows)
    mc = {n: studies[n] for n in ("report-montecarlo", "report-montecarlo-hard") if n in studies}
    if mc:
        values = {("x/ 1.3" if n.endswith("montecarlo") else "x/ 2"):
                  {s: list(v.values()) for s, v in r.values.items()} for n, r in mc.items()}
        reference = {s: paper_sampled(statistics[PAPER_NO_NOISE][s]["metrics"], "true", "norm")
                     for s in statistics.get(PAPER_NO_NOISE, {})}
        header = ["controller"]
        for level in values:
            header += [f"{level}: median (m)", f"{level}: worst (m)"]
        header.append("uniform 80 % model, (b) (m)")
        table = []
        for s in paper_order(dict.fromkeys(x for v in values.values() for x in v)):
            row = [label(s)]
            for level in values:
                points = values[level].get(s, [])
                row += [fmt(float(np.median(points))) if points else "-",
                        fmt(max(points)) if points else "-"]
            row.append(fmt(reference.get(s)))
            table.append(row)
        document.h(3, "Monte Carlo over random model errors")
        document.p("Every coefficient of the controllers' model off by its own factor, "
                   "log-uniform in [1/s, s] (s = 1.3 for inertia, added mass and damping, 1.05 "
                   "for the links' radii and the thruster positions; x/ 2 in the hard study); "
                   "kinematics exact (docs/parameters.md). True-error norm RMS per model seed:")
        document.table(header, table)
        document.figure(_save(fig_monte_carlo(values, reference, "RMS of ||e|| (m)"),
                              folder / "fig_monte_carlo.png"),
                        "Monte Carlo over random model errors")
    for name in ("report-kc", "report-gamma", "report-lambda", "report-inertia"):
        figures = sorted((Path(sweeps_dir) / name).glob("fig_*.png")) \
            if name in studies else []
        if figures:
            copy = folder / f"sweep_{name.removeprefix('report-')}.png"
            copy.write_bytes(figures[0].read_bytes())
            document.figure(copy, f"{STUDIES[name].claims}: `{name}` "
                                  f"({STUDIES[name].command()})")


def _effort_section(document: Document, statistics) -> None:
    document.h(2, "Control effort, chattering, vehicle and joints")
    document.p("||tau|| = norm of the four thrust and two torque commands (Fig. 9); command "
               "variation = sum over the commands of sum |u(k+1) - u(k)| per second, a "
               "measure of chattering; at a limit = share of steps with a command at its "
               f"limit ({LIMITS.thrust_max:g} N, {LIMITS.torque_max:g} N.m); du/dt, dv/dt = "
               "RMS of the vehicle's surge and sway accelerations (Fig. 11).")
    rows = []
    for name in (PAPER_SCENARIO, PAPER_NO_NOISE):
        for system in paper_order(statistics.get(name, {})):
            st = statistics[name][system]
            e, v, j = st["effort"], st["vehicle"], st["joints"]
            rows.append((short_name(name), label(system), fmt(e["tau_norm_rms"]),
                         fmt(e["thrust_variation"]), fmt(e["torque_variation"]),
                         f"{100 * e['at_limit_share']:.1f} %",
                         f"{fmt(v['du_rms'], 2)}, {fmt(v['dv_rms'], 2)}",
                         f"{v['u_min']:.2f}..{v['u_max']:.2f}, {v['v_min']:.2f}..{v['v_max']:.2f}",
                         f"{j['q1_min_deg']:.0f}..{j['q1_max_deg']:.0f}, "
                         f"{j['q2_min_deg']:.0f}..{j['q2_max_deg']:.0f}"))
    document.table(("", "controller", "||tau|| RMS", "thrust variation (N/s)",
                    "torque variation (N.m/s)", "at a limit", "du/dt, dv/dt RMS (m/s2)",
                    "u, v (m/s)", "q1, q2 (deg)"), rows)


def _convergence_section(document: Document, statistics, kept, folder: Path) -> None:
    if INITIAL_ERROR not in statistics:
        return
    document.h(2, "Convergence from an initial end-effector error")
    rows = []
    for system in paper_order(statistics[INITIAL_ERROR]):
        c = statistics[INITIAL_ERROR][system]["convergence"]
        rows.append((label(system), fmt(c["e0"]), fmt(c["t_10pct"], 2) if c["t_10pct"]
                     is not None else "never", fmt(c["t_converged"], 2)
                     if c["t_converged"] is not None else "never", fmt(c["norm_at_5s"])))
    document.p(f"Condition (e): the end effector starts {INITIAL_ERROR_SIZE:g} m from the path "
               "in x and in y (the vehicle moved, the arm in its rest pose), no noise. The "
               "paper states no initial error; its convergence statements (Figs. 9, 10, 13) "
               f"are tested here on the first {CONVERGENCE_WINDOW:g} s (the path's first "
               "segment). `run --initial-error EX,EY` applies any offset to any condition.")
    document.table(("controller", "||e(0)|| (m)", "within 10 % of e(0) from (s)",
                    f"below {CONVERGED * 1000:g} mm from (s)", "||e|| at 5 s (m)"), rows)
    if INITIAL_ERROR in kept:
        document.figure(_save(fig_convergence(kept[INITIAL_ERROR], CONVERGENCE_WINDOW,
                                              CONVERGED), folder / "fig_convergence.png"),
                        "Convergence from the initial error, condition (e)")


def _gaps_section(document: Document, statistics) -> None:
    estimate = statistics.get(PAPER_NO_NOISE, {}).get("rsiflc", {}).get("estimate")
    document.h(2, "What the paper states and this project now models")
    document.items([
        "**Random initial estimates** (Sec. V-B: \"random values were assigned to the "
        "estimated system disturbance vectors\"): the RSIFLC's parameters `upsilon0_x`, "
        "`upsilon0_y` (N, default 0) set the estimator's initial state; `run "
        f"--random-estimates SEED` draws them uniform in +-{ESTIMATE_BOUND:g} N, each from "
        "its own seeded stream (`orchestration/conditions.py`)" + (
            f"; the estimate the RSIFLC converges to on the path in (b) is "
            f"{fmt(estimate['rms'], 2)} N RMS, at most {fmt(estimate['max'], 2)} N"
            if estimate else "") + ".",
        "**Surge and sway velocities in Fig. 11**: Fig. 11 has six panels, x, y, psi, u, v, "
        "r.",
        "**An initial end-effector error**: the condition `initial_error` and the option "
        "`run --initial-error EX,EY`.",
        "**Lambda = chi/2 in eq. 24**: chi = 1 is the switching line's slope on the "
        "normalized inputs; the physical slope of the augmented line is 2 Lambda, so the "
        f"implementation (chi = {RSIFLC.chi:g}, Lambda = {RSIFLC.Lambda:g}, k1 = "
        f"{RSIFLC.k1:g} s/m) is the reading Lambda = chi_phys / 2 with the position "
        f"normalized by E = 1 / (2 Lambda k1) = {1 / (2 * RSIFLC.Lambda * RSIFLC.k1):g} m "
        "(fmus/controller/Rsiflc/README.md, docs/paper.md).",
        "**Random model errors**: the condition `random_model` and `run --model-seed N`.",
    ])


def _claims_section(document: Document, found) -> None:
    document.h(2, "The paper's claims")
    counts = {v: sum(c.verdict == v for c in found)
              for v in (REPRODUCED, PARTLY, NOT, NOT_TESTED)}
    document.p("Each claim in one row: the claim (where), our figure or number, the verdict "
               "for this plant (whose actuator and sensor lags are chosen by us), the reason. "
               + ", ".join(f"{n} {v}" for v, n in counts.items()) + ".")
    document.table(("#", "claim", "where", "ours", "verdict", "reason"),
                   [(str(c.number), c.claim, c.where, c.ours, c.verdict, c.reason)
                    for c in found])


def conditions_document(statistics, kept, analysis, studies, folder: Path,
                        sweeps_dir: Path, noise_mean: float, noise_std: float,
                        run_note: str, provenance: Mapping | None = None) -> Document:
    """The report of the paper's claims (module doc); draws its figures into `folder`."""
    found = claims(Evidence(statistics, analysis, studies, noise_std, noise_mean))
    document = Document()
    document.h(1, "The paper's claims, condition by condition")
    document.p("Londhe et al. 2016 (RSIFLC, CFLC, SMC, PID on a planar AUVMS), reproduced by "
               "the FMUs of this project in the SSP systems of build/ssp/. " + run_note)
    _provenance_section(document, provenance)
    _claims_section(document, found)
    _conditions_section(document, statistics)
    document.figure(_save(fig_conditions(statistics,
                                         {c: f"{short_name(c)}\n{c}".strip() for c in statistics},
                                         PAPER_NORM_RMS, math.sqrt(2.0) * noise_mean),
                          folder / "fig_conditions.png"),
                    "Error norm RMS per condition and controller; black marks: the paper's "
                    "Table IV (the norm of its x and y RMS), the same in every group")
    _side_by_side(document, statistics)
    _floor_section(document, statistics, noise_mean, noise_std)
    _pid_section(document, statistics, analysis, folder)
    _lags_section(document, analysis, studies, folder)
    _studies_section(document, statistics, studies, sweeps_dir, folder)
    _effort_section(document, statistics)
    _convergence_section(document, statistics, kept, folder)
    document.h(2, "Figs. 9-14")
    for name in FIGURE_CONDITIONS:
        if name in statistics:
            for figure in sorted((folder / name).glob("fig*.png")):
                document.figure(figure, f"{short_name(name)} `{name}`: {figure.stem}")
    _gaps_section(document, statistics)
    document.h(2, "Files and how to regenerate")
    document.items([
        "`<condition>/`: per condition, metrics.json, table_iv.md, table_iv.csv (every "
        "sampling), report.md and .html; for " + ", ".join(f"`{c}`" for c in KEPT_CONDITIONS)
        + " also one CSV per controller (every output at every step), and Figs. 9-14 for "
        + ", ".join(f"`{c}`" for c in FIGURE_CONDITIONS) + "; `run -s NAME` writes them for "
        "any one condition.",
        f"`{STATISTICS_FILE}`: every number of this report (per condition and controller, "
        "and the linear analysis).",
        "`python3 orchestration/run.py` regenerates this folder; `-s NAME` (repeatable) runs "
        "other conditions; the studies' commands are in \"Robustness studies\"."])
    return document


def write_conditions_report(statistics, kept, folder: Path, *, analysis, overrides,
                            sweeps_dir: Path, noise: tuple[float, float],
                            run_note: str, provenance: Mapping | None = None) -> list[Path]:
    """Write report.md, report.html, conditions.json and the report's figures into
    `folder` (the conditions' own folders are already there)."""
    folder = Path(folder)
    studies = read_studies(sweeps_dir)
    document = conditions_document(statistics, kept, analysis, studies, folder, sweeps_dir,
                                   noise[0], noise[1], run_note, provenance)
    data = {"conditions": {c: {"condition": condition(c).__dict__, "systems": by_system}
                           for c, by_system in statistics.items()},
            "overrides": {f"{c}/{s}": v for (c, s), v in overrides.items()},
            "linear_analysis": analysis,
            "studies": {n: r.__dict__ for n, r in studies.items()},
            **({"fmus": dict(provenance)} if provenance else {})}
    contents = {STATISTICS_FILE: json.dumps(data, indent=1, allow_nan=False, default=float)
                + "\n",
                "report.md": render_markdown(document, folder),
                "report.html": render_html(document, "AUVMS: the paper's claims, condition "
                                                     "by condition")}
    return [write_text_atomic(folder / name, text) for name, text in contents.items()]
