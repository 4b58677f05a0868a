"""The physical bound of ``lipwalk basin`` on the sweep's map, and how the sweep compares with it.

``lipwalk basin`` (:mod:`lipwalk_drake.analysis.basin_map`) writes one CSV row per push it
tried: scenario, direction, onset phase, magnitude [N], status (``recovered`` when a motion
within the torque limit and the friction cone was found and confirmed by integration), and --
from the version that wrote them -- e_des [J/kg], mu and duration [s], and ``impacts`` (1: the
touchdowns are rigid impacts, 0: soft landings, ``lipwalk basin --soft``; both may share one
CSV). The physical bound of a phase is the largest magnitude recovered there under one landing
model (a lower bound on the true edge: a solver that finds no motion proves nothing); rows of the
other model are no part of it. Both commands put the pushed step at the first touchdown at or
after ``--after`` of the same unpushed reference, so their phases are the same.

A sweep cell is *inside* the physical bound when its magnitude is at most the bound linearly
interpolated between the basin's phases (cells outside their range, or in a sweep panel the
basin has no rows for, are not judged). This module reads the CSV itself: it must not import
the basin's modules (they import the sweep's LIP bound).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = [
    "LANDINGS",
    "at_cap",
    "capped_points",
    "panel_rows",
    "physical_bound",
    "physical_summary",
    "read_basin",
    "summary_lines",
    "within_physical",
]

#: Columns a basin CSV must have; e_des, mu, duration and impacts are matched when present.
REQUIRED = ("scenario", "direction", "phase", "magnitude", "status")
#: The landing models of a basin CSV's ``impacts`` column, as named in plots and summaries.
LANDINGS = {True: "rigid impacts", False: "soft landings"}


def read_basin(path: str | Path) -> list[dict]:
    """The rows of a ``lipwalk basin`` CSV (strings, as written). Raises ValueError when the
    file lacks a column of :data:`REQUIRED`."""
    with Path(path).open(newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in REQUIRED if c not in (reader.fieldnames or ())]
        if missing:
            raise ValueError(f"{path}: not a lipwalk basin CSV (no column {', '.join(missing)})")
        return list(reader)


def _same(a, b) -> bool:
    """Equal as numbers (a missing, empty or NaN basin value matches anything)."""
    if a is None or str(a) in ("", "nan"):
        return True
    try:
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-9)
    except ValueError:
        return str(a) == str(b)


def panel_rows(
    basin: Sequence[dict],
    scenario: str,
    direction: str,
    duration: float | str,
    mu: float | str,
    e_des: float | str,
    impacts: bool = True,
) -> list[dict]:
    """The basin rows of one panel: this scenario and direction, push ``duration`` [s], ``mu``,
    ``e_des`` [J/kg] and landing model (``impacts``: rigid impacts, else soft landings); a
    column a row lacks matches anything."""
    want = {"duration": duration, "mu": mu, "e_des": e_des, "impacts": int(impacts)}
    return [
        r
        for r in basin
        if r["scenario"] == scenario
        and r["direction"] == direction
        and all(_same(r.get(k), v) for k, v in want.items())
    ]


def physical_bound(
    basin: Sequence[dict],
    scenario: str,
    direction: str,
    duration: float | str,
    mu: float | str,
    e_des: float | str,
    impacts: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """(phases, bound [N]): the largest recovered magnitude per basin phase for this sweep
    panel, under one landing model (``impacts``: the rows solved with rigid impacts, else the
    soft-landing ones; :func:`panel_rows`); empty arrays when the basin has no row for it. A
    phase none of whose pushes was recovered has bound NaN (nothing shown there:
    :func:`within_physical` judges no cell next to it)."""
    edge: dict[float, float] = {}
    for r in panel_rows(basin, scenario, direction, duration, mu, e_des, impacts):
        ph = round(float(r["phase"]), 9)
        best = edge.get(ph, math.nan)
        if r["status"] == "recovered":
            m = float(r["magnitude"])
            best = m if math.isnan(best) else max(best, m)
        edge[ph] = best
    ph = np.array(sorted(edge), dtype=float)
    return ph, np.array([edge[p] for p in ph], dtype=float)


def at_cap(row: dict) -> bool:
    """Whether a basin row's magnitude is the largest-push search's cap (its ``at_cap`` column
    1; older CSVs have none: False) -- the edge there is at least that."""
    try:
        return float(row.get("at_cap")) == 1.0
    except (TypeError, ValueError):
        return False


def capped_points(
    basin: Sequence[dict],
    scenario: str,
    direction: str,
    duration: float | str,
    mu: float | str,
    e_des: float | str,
    impacts: bool = True,
) -> list[tuple[float, float]]:
    """(phase, magnitude [N]) of the panel's phases whose physical bound
    (:func:`physical_bound`) is a row at the search's cap (:func:`at_cap`): a lower bound,
    to be shown as ">= magnitude"."""
    ph, fb = physical_bound(basin, scenario, direction, duration, mu, e_des, impacts)
    bound = dict(zip(ph.tolist(), fb.tolist()))
    out = set()
    for r in panel_rows(basin, scenario, direction, duration, mu, e_des, impacts):
        p, m = round(float(r["phase"]), 9), float(r["magnitude"])
        if r["status"] == "recovered" and at_cap(r) and m >= bound.get(p, math.inf):
            out.add((p, m))
    return sorted(out)


def within_physical(bound: tuple[np.ndarray, np.ndarray], phase: float, magnitude: float):
    """True / False: ``magnitude`` [N] at ``phase`` is inside / outside the bound (linear in
    phase between the basin's phases); None when the phase is outside their range or next to a
    phase where nothing was recovered (no bound known there)."""
    ph, fb = bound
    if len(ph) == 0 or phase < ph[0] - 1e-9 or phase > ph[-1] + 1e-9:
        return None
    i = min(int(np.searchsorted(ph, phase - 1e-9)), len(ph) - 1)  # first basin phase >= it
    near = fb[i] if abs(ph[i] - phase) <= 1e-9 else fb[i - 1 : i + 1]  # it, or the two around
    if np.isnan(near).any():
        return None
    return bool(magnitude <= float(np.interp(phase, ph, fb)) + 1e-9)


def physical_summary(rows: Sequence[dict], basin: Sequence[dict], impacts: bool = True) -> dict:
    """How the sweep's cells fare against the physical bound (of the basin's rows with rigid
    impacts, or with soft landings when not ``impacts``): per direction and in total,
    ``inside`` (cells inside the bound), ``walk_on`` (of those, survived), ``outside`` and
    ``outside_walk_on`` (cells above the bound that still survived: the bound is a lower
    bound), and ``unjudged`` (no bound at that phase or panel). Cells without a result are left
    out."""
    out: dict[str, dict[str, int]] = {}
    bounds: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
    for r in rows:
        if r.get("survived") not in ("0", "1"):
            continue
        key = (r["scenario"], r["direction"], r["duration"], r["mu"], r["e_des"])
        if key not in bounds:
            bounds[key] = physical_bound(basin, *key, impacts=impacts)
        inside = within_physical(bounds[key], float(r["phase"]), float(r["magnitude"]))
        for name in (r["direction"], "all"):
            c = out.setdefault(name, dict.fromkeys(_COUNTS, 0))
            if inside is None:
                c["unjudged"] += 1
            elif inside:
                c["inside"] += 1
                c["walk_on"] += r["survived"] == "1"
            else:
                c["outside"] += 1
                c["outside_walk_on"] += r["survived"] == "1"
    return out


_COUNTS = ("inside", "walk_on", "outside", "outside_walk_on", "unjudged")


def summary_lines(summary: dict) -> list[str]:
    """One line per direction (and the total) of :func:`physical_summary`."""
    lines = []
    for name, c in summary.items():
        frac = f"{100.0 * c['walk_on'] / c['inside']:.0f} %" if c["inside"] else "-"
        lines.append(
            f"{name}: {c['walk_on']} of {c['inside']} pushes inside the physical bound walk on "
            f"({frac}); {c['outside_walk_on']} of {c['outside']} above it walk on; "
            f"{c['unjudged']} not judged"
        )
    return lines
