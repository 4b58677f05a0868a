"""Comparison study by one command: ``lipwalk study``.

Runs both paper scenarios (by default) over contact model (point, hydroelastic) x discrete
contact approximation (sap, similar, lagged) x plant time step (0.5, 1, 2 ms) x controller mode
(paper, completed), and tabulates per run: fell (time and cause), steps, the largest stance-foot
slip [m], the peak stance friction ratio |Fx|/Fz (touchdown transients excluded), the planner
energy error [J/kg] and the wall time of the simulation [s].

The planner energy error (column ``planner_energy_error``; not the judge's step energy error,
which compares the hip's energy with E_des: docs/metrics.md) is the RMS, over the complete
stances that start at least ``settle`` seconds after the last push ends (after t = settle
without pushes), of the per-stance mean of the planner's orbit energy minus the energy the
planner tracks, max(E_des, e_floor); NaN when the run has no such stance (e.g. it fell first).

Results go to ``study.csv`` (resumable like a sweep: runs already in it are skipped) and
``study.md``: a summary per factor level and the full table, ready for docs/results.md. Wall times
are measured with the runs sharing the machine's cores (``--workers``), so they compare runs of
one study, not machines.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from lipwalk_drake.analysis.executor import add_executor_arguments, executor_for, run_tasks
from lipwalk_drake.analysis.measures import energy_target, measure, step_energies
from lipwalk_drake.analysis.table import append_csv, read_table, row_key, write_csv
from lipwalk_drake.progress import Progress

__all__ = [
    "DEFAULT_FACTORS",
    "STUDY_COLUMNS",
    "add_subparser",
    "main",
    "markdown",
    "run_study",
    "steady_energy_error",
    "study_task",
]

#: Factor -> its levels (the order of the table).
DEFAULT_FACTORS: dict[str, list[str]] = {
    "scenario": ["paper_edes05", "paper_edes0"],
    "contact": ["point", "hydroelastic"],
    "approx": ["sap", "similar", "lagged"],
    "time_step": ["0.0005", "0.001", "0.002"],
    "mode": ["paper", "completed"],
}
FACTOR_KEYS = tuple(DEFAULT_FACTORS)
STUDY_COLUMNS = FACTOR_KEYS + (
    "duration",
    "fell",
    "fall_time",
    "fall_cause",
    "steps",
    "max_slip",
    "peak_friction_ratio",
    "mu",
    "planner_energy_error",
    "e_target",
    "wall_time",
)
_OVERRIDE = {
    "contact": "plant.contact_model",
    "approx": "plant.discrete_contact_approximation",
    "time_step": "plant.time_step",
    "mode": "controller.mode",
}


def steady_energy_error(arrays: dict[str, np.ndarray], target: float, t_from: float) -> float:
    """RMS [J/kg] of the per-stance energy minus ``target`` over the complete stances that
    start at or after ``t_from`` [s]; NaN when there is none."""
    starts, _, energies = step_energies(arrays)
    e = energies[(starts >= t_from) & np.isfinite(energies)]
    return float(np.sqrt(np.mean((e - target) ** 2))) if e.size else math.nan


def study_task(task: dict) -> dict:
    """Worker: simulate ``yaml`` and return the study's measures as plain values."""
    from lipwalk_drake.scenario import load_scenario_text
    from lipwalk_drake.simulate import run

    scenario = load_scenario_text(task["yaml"])
    r = run(scenario, progress=False)
    ends = [p.start + p.duration for p in scenario.pushes]
    t_from = (max(ends) if ends else 0.0) + task["settle"]
    target = energy_target(scenario)
    m = measure(r.arrays, 0.0)
    return {
        "fell": int(r.fell),
        "fall_time": math.nan if r.fall_time is None else float(r.fall_time),
        "fall_cause": r.fall_cause or "",
        "steps": len(r.steps),
        "max_slip": m["max_slip"],
        "peak_friction_ratio": m["peak_friction_ratio"],
        "mu": float(scenario.contact.mu),
        "planner_energy_error": steady_energy_error(r.arrays, target, t_from),
        "e_target": float(target),
        "wall_time": float(r.wall_time),
    }


def run_study(
    factors: dict[str, Sequence[str]] | None = None,
    out: str | Path = "out/study",
    *,
    overrides: Sequence[str] = (),
    duration: float | None = None,
    settle: float = 1.5,
    workers: int | None = None,
    scheduler: str | None = None,
    executor=None,
    progress: bool = True,
) -> list[dict[str, str]]:
    """Run every combination of ``factors`` (defaults: :data:`DEFAULT_FACTORS`) not yet in
    ``<out>/study.csv``; write ``study.csv`` and ``study.md``; return the rows in grid order.

    Raises:
        ScenarioError: a combination is not a valid scenario (checked before anything runs or
            is created).
        OutputError: ``out`` cannot be written (checked without creating it).
    """
    from lipwalk_drake.outputs import check_writable
    from lipwalk_drake.scenario import dump_scenario, load_scenario, validate

    out = Path(out)
    check_writable(out)
    levels = {k: list((factors or {}).get(k) or DEFAULT_FACTORS[k]) for k in FACTOR_KEYS}
    levels["time_step"] = [f"{float(v):.10g}" for v in levels["time_step"]]
    combos = [dict(zip(FACTOR_KEYS, c)) for c in itertools.product(*levels.values())]
    table = out / "study.csv"
    existing = [_renamed(r) for r in read_table(table)]
    done = {row_key(r, FACTOR_KEYS) for r in existing}
    order = {row_key(c, FACTOR_KEYS): i for i, c in enumerate(combos)}
    tasks, todo = [], []
    for c in combos:
        if row_key(c, FACTOR_KEYS) in done:
            continue
        ov = [*overrides, "output.meshcat=false"]
        ov += [f"{_OVERRIDE[k]}={c[k]}" for k in _OVERRIDE]
        if duration is not None:
            ov.append(f"duration={duration!r}")
        s = load_scenario(c["scenario"], ov)
        validate(s)
        tasks.append({"yaml": dump_scenario(s), "settle": settle})
        todo.append({**c, "duration": s.duration})
    out.mkdir(parents=True, exist_ok=True)  # every input is valid
    bar = Progress(len(tasks), "runs", enabled=progress, label="study")
    new: list[dict] = []

    def on_result(i: int, result: dict) -> None:
        row = {**todo[i], **result}
        new.append(row)
        append_csv(table, row, STUDY_COLUMNS)

    with executor_for(executor, workers, scheduler) as ex:
        run_tasks(ex, study_task, tasks, bar, on_result)
    bar.close()
    rows = existing + new
    rows.sort(key=lambda r: order.get(row_key(r, FACTOR_KEYS), len(order)))
    write_csv(table, rows, STUDY_COLUMNS)
    rows = read_table(table)
    (out / "study.md").write_text(markdown(rows))
    return rows


def _renamed(row: dict[str, str]) -> dict[str, str]:
    """A row of a study.csv written before the column was named ``planner_energy_error``."""
    if "planner_energy_error" not in row and "energy_error" in row:
        row = dict(row)
        row["planner_energy_error"] = row.pop("energy_error")
    return row


def _num(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def _cell(x: float, fmt: str) -> str:
    return "—" if math.isnan(x) else fmt.format(x)


def _median(values: list[float]) -> float:
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    return float(np.median(v)) if v.size else math.nan


def markdown(rows: Sequence[dict[str, str]]) -> str:
    """The study as Markdown: a summary per factor level, then one row per run."""
    lines = [
        "Summary per factor level (medians over the runs with that level; slip, friction "
        "ratio and planner energy error over all runs, fallen ones up to the fall):",
        "",
        "| factor | level | falls / runs | median max slip [mm] | median peak \\|Fx\\|/Fz "
        "| median planner energy error [J/kg] | median wall time [s] |",
        "|---|---|---|---|---|---|---|",
    ]
    for k in FACTOR_KEYS:
        for level in dict.fromkeys(r[k] for r in rows):
            sel = [r for r in rows if r[k] == level]
            falls = sum(1 for r in sel if r["fell"] == "1")
            lines.append(
                f"| {k} | {level} | {falls} / {len(sel)} "
                f"| {_cell(1e3 * _median([_num(r['max_slip']) for r in sel]), '{:.1f}')} "
                f"| {_cell(_median([_num(r['peak_friction_ratio']) for r in sel]), '{:.3f}')} "
                f"| {_cell(_median([_num(r['planner_energy_error']) for r in sel]), '{:.3f}')} "
                f"| {_cell(_median([_num(r['wall_time']) for r in sel]), '{:.1f}')} |"
            )
    lines += [
        "",
        "| scenario | contact | approximation | time step [ms] | controller | fell | steps "
        "| max slip [mm] | peak \\|Fx\\|/Fz (mu) | planner energy error [J/kg] (target) "
        "| wall time [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        fell = f"at {_num(r['fall_time']):.2f} s ({r['fall_cause']})" if r["fell"] == "1" else "no"
        lines.append(
            f"| {r['scenario']} | {r['contact']} | {r['approx']} "
            f"| {1e3 * _num(r['time_step']):g} | {r['mode']} | {fell} | {r['steps']} "
            f"| {_cell(1e3 * _num(r['max_slip']), '{:.1f}')} "
            f"| {_cell(_num(r['peak_friction_ratio']), '{:.3f}')} ({_num(r['mu']):g}) "
            f"| {_cell(_num(r['planner_energy_error']), '{:.3f}')} ({_num(r['e_target']):g}) "
            f"| {_cell(_num(r['wall_time']), '{:.1f}')} |"
        )
    return "\n".join(lines) + "\n"


def _levels(text: str | None) -> list[str] | None:
    return [v.strip() for v in text.split(",") if v.strip()] if text else None


def add_subparser(subparsers) -> argparse.ArgumentParser:
    """Add ``lipwalk study``; the command calls :func:`main`."""
    p = subparsers.add_parser(
        "study",
        help="contact model x approximation x time step x controller comparison",
        description="Comparison study: walk each scenario over contact model x discrete "
        "contact approximation x plant time step x controller mode (every combination of the "
        "levels below) and write study.csv (resumed: combinations already there are not run "
        "again) and study.md (a summary per factor level, then one row per run: fall, steps, "
        "max slip, peak |Fx|/Fz, planner energy error, wall time).",
    )
    levels = {k: ",".join(v) for k, v in DEFAULT_FACTORS.items()}  # the defaults, one home
    p.add_argument("--scenarios", default=levels["scenario"], help="comma-separated scenarios")
    p.add_argument(
        "--contact",
        default=levels["contact"],
        help="plant.contact_model levels, comma-separated",
    )
    p.add_argument(
        "--approx",
        default=levels["approx"],
        help="plant.discrete_contact_approximation levels, comma-separated",
    )
    p.add_argument(
        "--time-step",
        default=levels["time_step"],
        help="plant.time_step levels [s], comma-separated",
    )
    p.add_argument(
        "--mode",
        default=levels["mode"],
        help="controller.mode levels, comma-separated",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated time per run [s] (default: each scenario's)",
    )
    p.add_argument(
        "--settle",
        type=float,
        default=1.5,
        help="the planner energy error counts the stances that start this long after the "
        "last push ends [s]",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/study"),
        help="output folder; study.csv there is resumed",
    )
    add_executor_arguments(p)
    p.set_defaults(func=main)
    return p


def main(args: argparse.Namespace) -> int:
    """``lipwalk study``: 0 done, 2 bad input (nothing created)."""
    from lipwalk_drake.outputs import OutputError
    from lipwalk_drake.scenario import ScenarioError

    factors = {
        "scenario": _levels(args.scenarios),
        "contact": _levels(args.contact),
        "approx": _levels(args.approx),
        "time_step": _levels(args.time_step),
        "mode": _levels(args.mode),
    }
    try:
        rows = run_study(
            factors,
            args.out,
            overrides=args.overrides,
            duration=args.duration,
            settle=args.settle,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.quiet,
        )
    except (ValueError, ScenarioError, OutputError) as err:
        print(f"lipwalk study: {err}", file=sys.stderr)
        return 2
    falls = sum(1 for r in rows if r["fell"] == "1")
    print(f"{args.out / 'study.md'}: {len(rows)} runs, {falls} fell")
    return 0
