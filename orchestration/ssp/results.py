"""Results of a run as CSV: a header of column names ("time", "component.variable", ...),
then one row per recorded point; floats in their shortest round-trip form (repr: they read
back bit for bit), integers and booleans as digits. Written atomically.
"""
from __future__ import annotations

import csv
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from orchestration.atomic import write_text_atomic


def csv_text(result: np.ndarray | Mapping[str, np.ndarray]) -> str:
    """`result` (the master's structured array, or a mapping column -> 1-D array) as CSV."""
    names = result.dtype.names if isinstance(result, np.ndarray) else tuple(result)
    columns = [np.asarray(result[name]) for name in names]
    columns = [c.astype(np.int64) if c.dtype.kind in "biu" else c for c in columns]
    lines = [",".join(names)]
    lines += [",".join(map(repr, row)) for row in zip(*(c.tolist() for c in columns))]
    return "\n".join(lines) + "\n"


def write_csv(result: np.ndarray | Mapping[str, np.ndarray], path: str | Path) -> Path:
    """Write csv_text(result) to `path`."""
    return write_text_atomic(Path(path), csv_text(result))


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a CSV of csv_text(), every one as float64."""
    with open(path, encoding="utf-8", newline="") as stream:
        header, *rows = list(csv.reader(stream))
    values = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return {name: values[:, i] for i, name in enumerate(header)}
