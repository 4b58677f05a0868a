"""Resumable result tables (CSV) of the analysis commands: appended to as tasks finish,
rewritten in grid order at the end, and read back on the next run so that rows already there
(by their key columns) are not run again. Floats are written as ``repr`` (round-trip exact),
NaN as ``nan``, booleans as 0/1.

A kill never costs more than the row being written: a rewrite replaces the file atomically
(:func:`lipwalk_drake.files.write_atomic`), and a row cut short while it was appended is left
out when the table is read (and the next row starts on a line of its own), so it is run again.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path

from lipwalk_drake.files import write_atomic

__all__ = ["append_csv", "fmt", "read_table", "row_key", "write_csv"]


def fmt(value: object) -> str:
    """A cell's text: floats as ``repr`` of the Python float (NaN ``nan``; a numpy float64 too,
    whose own repr under numpy 2 is ``np.float64(...)``), booleans 0/1, anything else ``str``."""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(float(value))
    return str(value)


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a CSV as dicts of strings ([] when the file does not exist). A row cut short by
    a kill while it was appended is left out: a last line without its newline (even one cut
    inside its last field, which has the right number of fields), and any row with fewer or
    more fields than the header."""
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        text = f.read()
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    return [
        r
        for r in csv.DictReader(io.StringIO(text, newline=""))
        if None not in r and None not in r.values()
    ]


def write_csv(path: Path, rows: Sequence[dict], columns: Sequence[str]) -> None:
    """Write ``rows`` (missing columns empty) atomically: the file is the old one or the new
    one, never a part (a temporary file in the same folder, then ``os.replace``)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({c: fmt(row.get(c, "")) for c in columns})
    write_atomic(path, buf.getvalue().encode())


def append_csv(path: Path, row: dict, columns: Sequence[str]) -> None:
    """Append one row (writing the header first into a new or empty file) and flush. A last
    line cut short by a kill (no newline at the end of the file) is removed first: the file
    is truncated back to its last newline, so a cut row can never pass for a whole one."""
    if path.is_file() and path.stat().st_size > 0:
        with path.open("r+b") as f:
            f.seek(-1, 2)
            if f.read(1) != b"\n":
                f.seek(0)
                f.truncate(f.read().rfind(b"\n") + 1)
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
