"""``lipwalk sweep SCENARIO --grid ...``: the command line of the push-recovery map."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lipwalk_drake.analysis.executor import add_executor_arguments
from lipwalk_drake.analysis.sweep.grid import GRID_KEYS, parse_grid
from lipwalk_drake.analysis.sweep.plots import plot_sweep
from lipwalk_drake.analysis.sweep.run import run_sweep
from lipwalk_drake.analysis.sweep.tasks import EARLY_STOP_STEPS

__all__ = ["add_subparser", "main"]


def add_subparser(subparsers) -> argparse.ArgumentParser:
    """Add ``lipwalk sweep`` to a ``subparsers`` object; the command calls :func:`main`."""
    p = subparsers.add_parser(
        "sweep",
        help="push-recovery map over push magnitude x onset phase x direction",
        description="Push-recovery maps: lipwalk sweep SCENARIO --grid ..., magnitude x onset x "
        "direction.",
    )
    p.add_argument("scenario", help="scenario YAML or a name in diagrams/")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=V1,V2|A:B:N",
        help=f"a grid axis, one of {', '.join(GRID_KEYS)} (repeatable)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="result CSV (default out/sweep_<scenario>.csv); resumed if present",
    )
    p.add_argument(
        "--after",
        type=float,
        default=2.0,
        help="push the first step starting at or after this time [s] (default 2)",
    )
    p.add_argument(
        "--post",
        type=float,
        default=3.0,
        help="simulated time after the push onset [s] (default 3)",
    )
    p.add_argument("--tol", type=float, default=0.05, help="energy tolerance [J/kg]")
    p.add_argument(
        "--ref-span",
        type=float,
        default=3.0,
        help="simulated time of each unpushed reference after --after [s] (default 3)",
    )
    p.add_argument(
        "--no-early-stop",
        action="store_true",
        help="simulate every cell --post seconds (default: a cell ends once "
        f"{EARLY_STOP_STEPS} stances after the push are inside every target, or it falls)",
    )
    p.add_argument("--no-plot", action="store_true", help="skip the heat maps")
    add_executor_arguments(p)
    p.set_defaults(func=main)
    return p


def main(args: argparse.Namespace) -> int:
    """``lipwalk sweep``: 0 done, 1 a task raised (rerun to retry it), 2 bad input."""
    from lipwalk_drake.scenario import ScenarioError, load_scenario

    try:
        grid = parse_grid(args.grid)
        scenario = load_scenario(args.scenario, list(args.overrides))
    except (ValueError, ScenarioError) as err:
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
    if not args.no_plot:
        for path in plot_sweep(result.rows, result.refs, out.with_suffix("")):
            print(f"  heat map: {path}")
    return 1 if result.errors else 0
