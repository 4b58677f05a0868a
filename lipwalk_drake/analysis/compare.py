"""Per-step tables, run metrics, and ``lipwalk compare``: several runs on the same axes.

Units: t [s], positions [m], speeds [m/s], forces [N], torques [N*m], orbit energies [J/kg].
Metrics come from the logged arrays through :mod:`lipwalk_drake.metrics` only, so a run that
was re-loaded from disk (:func:`load_run`) gives the same numbers as the fresh one.
"""

from __future__ import annotations

import csv
import dataclasses as dc
import io
import json
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lipwalk_drake import metrics, model
from lipwalk_drake.analysis.measures import (  # re-exported: the comparison's quantities
    FZ_LOADED,
    TOUCHDOWN_WINDOW,
    e_max_of,
    lip_geometry,
    nanmax,
    push_intervals,
    stance_force,
    step_table,
)

if TYPE_CHECKING:  # pragma: no cover
    from lipwalk_drake.simulate import Run

__all__ = [
    "FZ_LOADED",
    "TOUCHDOWN_WINDOW",
    "TABLE_COLUMNS",
    "CompareResult",
    "compare",
    "comparison_rows",
    "e_max_of",
    "lip_geometry",
    "load_run",
    "parse_variant",
    "push_intervals",
    "run_label",
    "run_metrics",
    "stance_force",
    "step_table",
    "write_table",
]

#: (key, header, unit, format) of the comparison table, in column order.
TABLE_COLUMNS: tuple[tuple[str, str, str, str], ...] = (
    ("label", "run", "", "{}"),
    ("falls", "falls", "", "{:d}"),
    ("fall_time", "fall time", "s", "{:.3f}"),
    ("steps", "steps", "", "{:d}"),
    ("mean_speed", "mean speed", "m/s", "{:.3f}"),
    ("energy_error", "energy error (RMS)", "J/kg", "{:.3f}"),
    ("peak_friction_ratio", "peak friction ratio |Fx|/Fz", "", "{:.3f}"),
    ("mu", "mu", "", "{:.2f}"),
    ("max_slip", "max slip", "m", "{:.4f}"),
    ("peak_torque", "peak torque |tau|", "N*m", "{:.1f}"),
    ("torque_limit", "torque limit", "N*m", "{:.0f}"),
)


def run_metrics(run: Run) -> dict:
    """The comparison metrics of one run (see :data:`TABLE_COLUMNS`).

    falls: 1 if the run fell, else 0; fall_time [s] or NaN; steps: number of stance changes;
    mean_speed: hip x travel over the logged time [m/s]; energy_error: RMS over the steps of
    the per-step mean hip orbit energy minus the scenario's E_des [J/kg]; peak_friction_ratio:
    the largest |Fx|/Fz of the stance foot while loaded (Fz > 20 N), eq (7), outside the 30 ms
    after each touchdown; max_slip: the largest sliding of the loaded stance foot's material
    point within one stance [m] (rolling excluded; metrics.judge_walk); peak_torque: the
    largest |tau| of any joint [N*m].
    """
    a = run.arrays
    t = a["t"]
    hip_x = a["hip_xy"][:, 0]
    span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    speed = float(hip_x[-1] - hip_x[0]) / span if span > 0 else math.nan
    steps = step_table(run)
    err = steps["energy"] - run.scenario.planner.e_des
    err = err[np.isfinite(err)]
    judged = (
        metrics.judge_walk(
            a,
            run.scenario.contact.mu,
            run.scenario.planner.e_des,
            model.FOOT_RADIUS,
            fz_min=FZ_LOADED,
        )
        if len(t)
        else {"peak_ratio": math.nan, "max_slip": math.nan}
    )
    return {
        "falls": int(bool(run.fell)),
        "fall_time": math.nan if run.fall_time is None else float(run.fall_time),
        "steps": len(run.steps),
        "mean_speed": speed,
        "energy_error": float(np.sqrt(np.mean(err**2))) if err.size else math.nan,
        "peak_friction_ratio": judged["peak_ratio"],
        "mu": float(run.scenario.contact.mu),
        "max_slip": judged["max_slip"],
        "peak_torque": nanmax(np.abs(a["tau"])),
        "torque_limit": float(run.scenario.controller.torque_limit),
    }


def comparison_rows(runs: Sequence[Run], labels: Sequence[str]) -> list[dict]:
    """One :func:`run_metrics` row per run, with its ``label`` first."""
    return [{"label": lab, **run_metrics(r)} for r, lab in zip(runs, labels, strict=True)]


def _cell(value: object, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return fmt.format(value)


def _md(text: str) -> str:
    """Escape a Markdown table cell."""
    return text.replace("|", "\\|")


def write_table(rows: Sequence[dict], out: Path, stem: str = "comparison") -> dict[str, Path]:
    """Write ``rows`` as ``<stem>.md`` (a Markdown table) and ``<stem>.csv`` into ``out``.

    CSV headers carry the unit in brackets (``mean_speed [m/s]``); missing values (NaN) are
    empty cells in both files.
    """
    from lipwalk_drake.files import write_atomic

    out.mkdir(parents=True, exist_ok=True)
    heads = [_md(f"{h} [{u}]" if u else h) for _, h, u, _ in TABLE_COLUMNS]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for row in rows:
        cells = [_md(_cell(row.get(k), f)) for k, _, _, f in TABLE_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    md = out / f"{stem}.md"
    write_atomic(md, ("\n".join(lines) + "\n").encode())
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([f"{k} [{u}]" if u else k for k, _, u, _ in TABLE_COLUMNS])
    for row in rows:
        writer.writerow([_cell(row.get(k), "{}") for k, *_ in TABLE_COLUMNS])
    path_csv = out / f"{stem}.csv"
    write_atomic(path_csv, buf.getvalue().encode())
    return {"markdown": md, "csv": path_csv}


# --- runs from disk -------------------------------------------------------------------------------


def load_run(folder: str | Path) -> Run:
    """Re-load a run written by ``lipwalk run`` (``log.npz`` + ``summary.json`` in ``folder``).

    The scenario goes back through the typed YAML loader; ``built`` is None.

    Raises:
        FileNotFoundError: naming the missing file.
    """
    import yaml

    from lipwalk_drake.scenario import Scenario
    from lipwalk_drake.simulate import Run

    folder = Path(folder)
    for name in ("log.npz", "summary.json"):
        if not (folder / name).is_file():
            raise FileNotFoundError(f"{folder / name} does not exist (not a lipwalk run folder)")
    summary = json.loads((folder / "summary.json").read_text())
    from pydrake.common.yaml import yaml_load_typed

    scenario = yaml_load_typed(schema=Scenario, data=yaml.safe_dump(summary["scenario"]))
    with np.load(folder / "log.npz") as log:
        arrays = {k: log[k] for k in log.files}
    return Run(
        scenario=scenario,
        arrays=arrays,
        steps=list(summary.get("steps", [])),
        fell=bool(summary.get("fell", False)),
        fall_time=summary.get("fall_time"),
        fall_cause=summary.get("fall_cause"),
        wall_time=float(summary.get("wall_time") or 0.0),
        built=None,
    )


# --- lipwalk compare ------------------------------------------------------------------------------

_VARIANT_SPLIT = re.compile(r",(?=\s*[A-Za-z_][\w.]*\s*=)")


def parse_variant(text: str) -> list[str]:
    """Split a variant: ``"controller.mode=paper,contact.mu=0.5"`` -> two overrides.

    Splits only at commas followed by ``key=``, so list values (``initial.q=[0, 1]``) survive.
    An empty string is the empty variant (the scenario as it is).
    """
    return [p.strip() for p in _VARIANT_SPLIT.split(text) if p.strip()]


def run_label(name: str, variant: Sequence[str] = ()) -> str:
    """A legend label: the scenario name, then the variant's overrides in brackets."""
    return f"{name} [{', '.join(variant)}]" if variant else name


def _slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label).strip("_") or "run"


@dc.dataclass
class CompareResult:
    """What :func:`compare` produced: the runs, their labels, the table rows, the files."""

    runs: list[Run]
    labels: list[str]
    rows: list[dict]
    files: dict[str, list[Path]]


def compare(
    specs: Sequence[str | Path],
    out: Path,
    *,
    overrides: Sequence[str] = (),
    variants: Sequence[str] = (),
    progress: bool = False,
    write_runs: bool = True,
) -> CompareResult:
    """Run (or load) several runs and draw them on the same axes with a metrics table.

    Args:
        specs: each a scenario (YAML path or bare name in ``diagrams/``) to simulate, or a
            folder written by ``lipwalk run`` (holding ``log.npz``) to load as it is.
        out: output folder; gets ``comparison.md``, ``comparison.csv``, ``figures/`` and, with
            ``write_runs``, each simulated run's ``log.npz``/``summary.json`` in ``runs/<label>/``.
        overrides: ``key=value`` applied to every simulated scenario (e.g. ``duration=4``).
        variants: each a comma-separated override list (:func:`parse_variant`); every scenario
            is run once per variant (none: once as it is).
        progress: draw each simulation's progress bar.

    Raises:
        ScenarioError: a bad scenario or override (before any simulation).
    """
    from lipwalk_drake import plots
    from lipwalk_drake.scenario import load_scenario

    parsed = [parse_variant(v) for v in variants] or [[]]
    plan: list[tuple[str, object]] = []  # (label, Path of a run folder | Scenario)
    for spec in specs:
        p = Path(spec)
        if p.is_dir() and (p / "log.npz").is_file():
            plan.append((p.name, p))
            continue
        for var in parsed:
            scenario = load_scenario(spec, [*overrides, *var, "output.meshcat=false"])
            plan.append((run_label(scenario.name, var), scenario))
    runs: list[Run] = []
    labels: list[str] = []
    files: dict[str, list[Path]] = {}
    out.mkdir(parents=True, exist_ok=True)
    for label, item in plan:
        if isinstance(item, Path):
            r = load_run(item)
        else:
            from lipwalk_drake.simulate import run as simulate

            r = simulate(item, progress=progress)
            if write_runs:
                from lipwalk_drake.outputs import write_run

                written = write_run(r, out / "runs" / _slug(label), figures=False)
                files.setdefault("runs", []).extend(written.values())
        runs.append(r)
        labels.append(label)
    rows = comparison_rows(runs, labels)
    files["table"] = list(write_table(rows, out).values())
    files["figures"] = plots.write_comparison_figures(runs, labels, out / "figures")
    return CompareResult(runs=runs, labels=labels, rows=rows, files=files)
