"""Results of a run as CSV: a header of column names ("time", "component.variable", ...),
then one row per recorded point; floats in their shortest round-trip form (repr: they read
back bit for bit), integers and booleans as digits. Written atomically.
"""
from __future__ import annotations

import csv
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from orchestration.atomic import write_atomic


BLOCK_ROWS = 10_000


def _csv_blocks(result: np.ndarray | Mapping[str, np.ndarray]) -> Iterator[str]:
    """The CSV text of `result`, a block of rows at a time (a long run's text is never whole
    in memory)."""
    names = result.dtype.names if isinstance(result, np.ndarray) else tuple(result)
    columns = [np.asarray(result[name]) for name in names]
    columns = [c.astype(np.int64) if c.dtype.kind in "biu" else c for c in columns]
    yield ",".join(names) + "\n"
    for begin in range(0, len(columns[0]) if columns else 0, BLOCK_ROWS):
        rows = zip(*(c[begin:begin + BLOCK_ROWS].tolist() for c in columns))
        yield "".join(",".join(map(repr, row)) + "\n" for row in rows)


def write_csv(result: np.ndarray | Mapping[str, np.ndarray], path: str | Path) -> Path:
    """Write `result` (the master's structured array, or a mapping column -> 1-D array) to
    `path` as CSV, atomically."""
    def write(temporary: Path) -> None:
        with open(temporary, "x", encoding="utf-8", newline="") as stream:
            for block in _csv_blocks(result):
                stream.write(block)
    return write_atomic(Path(path), write)


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a CSV of write_csv(), every one as float64."""
    with open(path, encoding="utf-8", newline="") as stream:
        header, *rows = list(csv.reader(stream))
    values = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return {name: values[:, i] for i, name in enumerate(header)}
