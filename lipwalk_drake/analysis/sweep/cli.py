"""``lipwalk sweep SCENARIO --grid ...``: the command line of the push-recovery map."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lipwalk_drake.analysis.executor import add_executor_arguments
from lipwalk_drake.analysis.sweep.grid import GRID_KEYS, parse_grid
from lipwalk_drake.analysis.sweep.physical import (
    LANDINGS,
    physical_summary,
    read_basin,
    summary_lines,
)
from lipwalk_drake.analysis.sweep.plots import plot_sweep
from lipwalk_drake.analysis.sweep.run import run_sweep
from lipwalk_drake.analysis.sweep.tasks import EARLY_STOP_STEPS

__all__ = ["DESCRIPTION", "add_subparser", "main"]

#: ``lipwalk sweep --help``'s description (plain text; kept as written, lines < 80 characters).
DESCRIPTION = """\
Push-recovery map: SCENARIO is walked once per cell of the grid, each cell one push
(its own pushes replaced), and one CSV row per cell says whether it survived (or its
fall cause), the peak |Fx|/Fz and slip after the push and the steps it took to recover;
heat maps beside the CSV. Each push starts in the first step that starts at or after
--after, at the cell's phase of that step.

grid axes (--grid NAME=V1,V2,... or NAME=START:STOP:N, N values, ends included):
  magnitude  push force [N], >= 0                        without it: 100
  phase      onset in the step [-], in [0, 1): 0 at its touchdown, 1 at the next
                                                         without it: 0.5
  direction  forward, backward, up, down, or an angle from +x towards +z [deg]
                                                         without it: forward
  duration   push length [s], >= 0                       without it: the scenario's
                                                         first push's, else 0.1
  mu         contact.mu [-], validated as that field     without it: the scenario's
  e_des      planner.e_des [J/kg], in [0, E_max (eq 12)] without it: the scenario's
With no --grid: one cell, a 100 N forward push at phase 0.5.

example: lipwalk sweep paper_edes05 --grid magnitude=0:200:11 --grid phase=0:0.95:20
         --grid direction=forward,backward"""


def add_subparser(subparsers) -> argparse.ArgumentParser:
    """Add ``lipwalk sweep`` to a ``subparsers`` object; the command calls :func:`main`."""
    p = subparsers.add_parser(
        "sweep",
        help="push-recovery map over push magnitude x onset phase x direction",
        description=DESCRIPTION,
    )
    p.add_argument("scenario", help="scenario YAML file, or a bare name looked up in diagrams/")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=V1,V2|A:B:N",
        help=f"a grid axis, one of {', '.join(GRID_KEYS)}, with its unit and range above "
        "(repeatable; with none, the one cell above)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="result CSV, resumed if present (default: out/sweep_<scenario>.csv)",
    )
    p.add_argument(
        "--after",
        type=float,
        default=2.0,
        help="push the first step starting at or after this time [s]",
    )
    p.add_argument(
        "--post",
        type=float,
        default=3.0,
        help="simulated time after the push onset [s]",
    )
    p.add_argument(
        "--tol",
        type=float,
        default=0.05,
        help="a step has recovered when its energy is within this of the planner's target "
        "max(E_des, e_floor) [J/kg]",
    )
    p.add_argument(
        "--ref-span",
        type=float,
        default=3.0,
        help="simulated time of each unpushed reference after --after [s]",
    )
    p.add_argument(
        "--no-early-stop",
        action="store_true",
        help="simulate every cell --post seconds (without it, a cell ends once "
        f"{EARLY_STOP_STEPS} stances after the push are inside every target, or it falls)",
    )
    p.add_argument(
        "--basin",
        type=Path,
        default=None,
        metavar="CSV",
        help="a lipwalk basin CSV: draw its physical bound on the heat maps and count the "
        "pushes inside it that walk on",
    )
    p.add_argument(
        "--soft-landings",
        action="store_true",
        help="take the physical bound from the basin's soft-landing rows (lipwalk basin --soft; "
        "without it, its rows with rigid impacts)",
    )
    p.add_argument(
        "--no-plot",
        action="store_true",
        help="skip the heat maps (without it, PNG heat maps beside the CSV)",
    )
    add_executor_arguments(p)
    p.set_defaults(func=main)
    return p


def main(args: argparse.Namespace) -> int:
    """``lipwalk sweep``: 0 done, 1 a task raised (rerun to retry it), 2 bad input."""
    from lipwalk_drake.scenario import ScenarioError, load_scenario

    try:
        grid = parse_grid(args.grid)
        scenario = load_scenario(args.scenario, list(args.overrides))
        basin = read_basin(args.basin) if args.basin is not None else None
    except (ValueError, ScenarioError, OSError) as err:
        print(f"lipwalk sweep: {err}", file=sys.stderr)
        return 2
    out = args.out if args.out is not None else Path("out") / f"sweep_{scenario.name}.csv"
    try:
        result = run_sweep(
            scenario,
            grid,
            out,
            workers=args.workers,
            scheduler=args.scheduler,
            after=args.after,
            post=args.post,
            tol=args.tol,
            ref_span=args.ref_span,
            early_stop=0 if args.no_early_stop else EARLY_STOP_STEPS,
            progress=not args.quiet,
        )
    except (ValueError, ScenarioError) as err:
        print(f"lipwalk sweep: {err}", file=sys.stderr)
        return 2
    for e in result.errors:
        print(f"lipwalk sweep: a task failed (rerun to retry): {e}", file=sys.stderr)
    n_ok = sum(1 for r in result.rows if r["survived"] == "1")
    print(
        f"{out}: {len(result.rows)} cells ({result.ran} run, {result.skipped} already there), "
        f"{n_ok} survived"
    )
    if basin is not None:
        summary = physical_summary(result.rows, basin, impacts=not args.soft_landings)
        print(f"  physical bound of {args.basin} ({LANDINGS[not args.soft_landings]}):")
        for line in summary_lines(summary):
            print(f"  {line}")
    if not args.no_plot:
        prefix = out.with_suffix("")
        for path in plot_sweep(result.rows, result.refs, prefix, basin, not args.soft_landings):
            print(f"  heat map: {path}")
    return 1 if result.errors else 0
