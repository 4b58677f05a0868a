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
    from lipwalk_drake.scenario import Scenario
    from lipwalk_drake.simulate import Run

__all__ = [
    "FZ_LOADED",
    "METRIC_NAMES",
    "TOUCHDOWN_WINDOW",
    "TABLE_COLUMNS",
    "CompareResult",
    "compare",
    "comparison_rows",
    "e_max_of",
    "lip_geometry",
    "load_run",
    "parse_variant",
    "plan_compare",
    "push_intervals",
    "run_label",
    "run_metrics",
    "stance_force",
    "step_table",
    "write_table",
]

#: One name and unit per quantity of :func:`lipwalk_drake.metrics.judge_walk` (the reference
#: judge, defaults last = 3 s, window = 30 ms), keyed by judge_walk's own keys. Every table that
#: shows one of them uses this name: ``lipwalk compare``, ``benchmarks/walking_report.py`` and
#: docs/results.md; docs/metrics.md gives each definition.
METRIC_NAMES: dict[str, tuple[str, str]] = {
    "steps": ("steps", ""),
    "speed": ("speed, last 3 s", "m/s"),
    "energy_mean": ("step energy, last 3 s", "J/kg"),
    "energy_error": ("step energy error, last 3 s", "J/kg"),
    "peak_ratio": ("peak |Fx|/Fz", ""),
    "max_slip": ("max slip", "m"),
    "peak_torque": ("peak |tau|", "N*m"),
}


def _judged(key: str) -> tuple[str, str]:
    return METRIC_NAMES[key]


#: (key, header, unit, format) of the comparison table, in column order. The judged columns
#: carry :data:`METRIC_NAMES`' names (their keys name the window: ``speed_last_3s``).
TABLE_COLUMNS: tuple[tuple[str, str, str, str], ...] = (
    ("label", "run", "", "{}"),
    ("falls", "falls", "", "{:d}"),
    ("fall_time", "fall time", "s", "{:.3f}"),
    ("steps", *_judged("steps"), "{:d}"),
    ("speed_last_3s", *_judged("speed"), "{:.3f}"),
    ("energy_last_3s", *_judged("energy_mean"), "{:.3f}"),
    ("energy_error_last_3s", *_judged("energy_error"), "{:+.3f}"),
    ("peak_friction_ratio", *_judged("peak_ratio"), "{:.3f}"),
    ("mu", "mu", "", "{:.2f}"),
    ("max_slip", *_judged("max_slip"), "{:.4f}"),
    ("peak_torque", *_judged("peak_torque"), "{:.1f}"),
    ("torque_limit", "torque limit", "N*m", "{:.0f}"),
)


def run_metrics(run: Run) -> dict:
    """The comparison metrics of one run (see :data:`TABLE_COLUMNS`), each the quantity of the
    same name of :func:`lipwalk_drake.metrics.judge_walk` (last 3 s, 30 ms windows, Fz > 20 N).

    falls: 1 if the run fell, else 0; fall_time [s] or NaN; steps: number of stance changes;
    speed_last_3s: hip x travel over the last 3 s of the log divided by that time [m/s];
    energy_last_3s: the mean over the stances that start in the last 3 s of each stance's mean
    hip orbit energy (eq 3) [J/kg]; energy_error_last_3s: that minus the scenario's E_des
    [J/kg]; peak_friction_ratio: the largest |Fx|/Fz of the stance foot while loaded, eq (7),
    outside the 30 ms after each touchdown; max_slip: the largest sliding of the loaded stance
    foot's material point within one stance [m] (rolling excluded); peak_torque: the largest
    |tau| of any joint [N*m].
    """
    a = run.arrays
    t = a["t"]
    nan = math.nan
    judged = (
        metrics.judge_walk(
            a,
            run.scenario.contact.mu,
            run.scenario.planner.e_des,
            model.FOOT_RADIUS,
            fz_min=FZ_LOADED,
        )
        if len(t)
        else {}
    )
    return {
        "falls": int(bool(run.fell)),
        "fall_time": math.nan if run.fall_time is None else float(run.fall_time),
        "steps": len(run.steps),
        "speed_last_3s": judged.get("speed", nan),
        "energy_last_3s": judged.get("energy_mean", nan),
        "energy_error_last_3s": judged.get("energy_error", nan),
        "peak_friction_ratio": judged.get("peak_ratio", nan),
        "mu": float(run.scenario.contact.mu),
        "max_slip": judged.get("max_slip", nan),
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

    CSV headers carry the unit in brackets (``speed_last_3s [m/s]``); missing values (NaN) are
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


def plan_compare(
    specs: Sequence[str | Path],
    *,
    overrides: Sequence[str] = (),
    variants: Sequence[str] = (),
) -> list[tuple[str, Path | Scenario]]:
    """Validate every input of :func:`compare` and return what it will do, in order.

    Returns:
        (label, a run folder to load | a validated Scenario to simulate) per run.

    Raises:
        ScenarioError: a bad scenario, override or variant (nothing is simulated or written).
    """
    from lipwalk_drake.scenario import ScenarioError, load_scenario

    if not specs:
        raise ScenarioError("compare needs at least one scenario or run folder")
    parsed = [parse_variant(v) for v in variants] or [[]]
    plan: list[tuple[str, Path | Scenario]] = []
    for spec in specs:
        p = Path(spec)
        if p.is_dir():
            if not (p / "log.npz").is_file() or not (p / "summary.json").is_file():
                raise ScenarioError(
                    f"{p} is a folder but not a lipwalk run folder (no log.npz and summary.json)"
                )
            plan.append((p.name, p))
            continue
        for var in parsed:
            scenario = load_scenario(spec, [*overrides, *var, "output.meshcat=false"])
            plan.append((run_label(scenario.name, var), scenario))
    return plan


def _unique_slugs(labels: Sequence[str]) -> list[str]:
    """A folder name per label, made unique with _2, _3, ... where two labels slug alike."""
    seen: dict[str, int] = {}
    out = []
    for label in labels:
        slug = _slug(label)
        seen[slug] = seen.get(slug, 0) + 1
        out.append(slug if seen[slug] == 1 else f"{slug}_{seen[slug]}")
    return out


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

    Every input is validated (:func:`plan_compare`) and ``out`` checked writable before
    anything is simulated or created. A folder written before by ``compare`` keeps only this
    comparison's outputs (earlier ``runs/<label>/`` folders not in it are removed).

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
        OutputError: ``out`` cannot be written (before any simulation).
    """
    from lipwalk_drake import outputs, plots

    plan = plan_compare(specs, overrides=overrides, variants=variants)
    outputs.check_writable(out)
    runs: list[Run] = []
    labels: list[str] = []
    files: dict[str, list[Path]] = {}
    inputs = [item for _, item in plan if isinstance(item, Path)]
    run_dirs: list[Path] = []
    slugs = _unique_slugs([label for label, _ in plan])
    for (label, item), slug in zip(plan, slugs, strict=True):
        if isinstance(item, Path):
            r = load_run(item)
        else:
            from lipwalk_drake.simulate import run as simulate

            r = simulate(item, progress=progress)
            if write_runs:
                written = outputs.write_run(r, out / "runs" / slug, figures=False)
                files.setdefault("runs", []).extend(written.values())
                run_dirs.append(out / "runs" / slug)
        runs.append(r)
        labels.append(label)
    rows = comparison_rows(runs, labels)
    out.mkdir(parents=True, exist_ok=True)
    files["table"] = list(write_table(rows, out).values())
    files["figures"] = plots.write_comparison_figures(runs, labels, out / "figures")
    known = {"comparison.md": None, "comparison.csv": None, "figures": outputs.figure_files}
    outputs.remove_stale(out, known, [*files["table"], *files["figures"]])
    outputs.remove_stale_runs(out / "runs", run_dirs, keep=inputs)
    return CompareResult(runs=runs, labels=labels, rows=rows, files=files)
