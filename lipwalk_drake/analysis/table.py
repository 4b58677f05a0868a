"""Resumable result tables (CSV) of the analysis commands: appended to as tasks finish,
rewritten in grid order at the end, and read back on the next run so that rows already there
(by their key columns) are not run again. Floats are written as ``repr`` (round-trip exact),
NaN as ``nan``, booleans as 0/1.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Sequence
from pathlib import Path

__all__ = ["append_csv", "fmt", "read_table", "row_key", "write_csv"]


def fmt(value: object) -> str:
    """A cell's text: floats as ``repr`` (NaN ``nan``), booleans 0/1, anything else ``str``."""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    return str(value)


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a CSV as dicts of strings ([] when the file does not exist)."""
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def write_csv(path: Path, rows: Sequence[dict], columns: Sequence[str]) -> None:
    """Write ``rows`` (missing columns empty) atomically."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({c: fmt(row.get(c, "")) for c in columns})
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(buf.getvalue())
    os.replace(tmp, path)


def append_csv(path: Path, row: dict, columns: Sequence[str]) -> None:
    """Append one row (writing the header first into a new or empty file) and flush."""
    new = not path.is_file() or path.stat().st_size == 0
    with path.open("a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), lineterminator="\n")
        if new:
            w.writeheader()
        w.writerow({c: fmt(row.get(c, "")) for c in columns})
        f.flush()


def row_key(row: dict, columns: Sequence[str]) -> tuple[str, ...]:
    """The resume key of a row: its key columns as canonical strings."""
    return tuple(fmt(row[c]) for c in columns)
