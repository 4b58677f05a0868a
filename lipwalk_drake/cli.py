"""``lipwalk``: the command line. Argument parsing only; the work is done by the library.

Exit status: 0 success, 1 the robot fell, 2 bad input (scenario, override, output folder).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lipwalk_drake.scenario import (
    DEFAULT_SCENARIO,
    ScenarioError,
    add_override_argument,
    load_scenario,
)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lipwalk", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="simulate a scenario and write replay, log and summary")
    r.add_argument(
        "scenario",
        nargs="?",
        default=str(DEFAULT_SCENARIO),
        help="scenario YAML (default diagrams/paper_edes05.yaml); a bare name is "
        "looked up in diagrams/",
    )
    r.add_argument(
        "--out", type=Path, default=None, help="output folder (default out/<scenario name>)"
    )
    add_override_argument(r)
    r.add_argument("--no-replay", action="store_true", help="skip the Meshcat recording")
    r.add_argument("--no-figures", action="store_true", help="skip DIR/figures/")
    r.add_argument("--quiet", action="store_true", help="no progress bar")

    c = sub.add_parser(
        "compare",
        help="run several scenarios (or load run folders) and overlay them, with a table",
        description="Simulate each SCENARIO (once per --variant) or load each run folder, then "
        "write comparison.md, comparison.csv and figures/ (all runs on the same axes) to --out. "
        "Example: lipwalk compare paper_edes0 paper_edes05; lipwalk compare paper_edes05 "
        "--variant controller.mode=paper --variant controller.mode=completed",
    )
    c.add_argument(
        "scenarios",
        nargs="+",
        metavar="SCENARIO",
        help="scenario YAML or bare name in diagrams/, or a folder written by `lipwalk run`",
    )
    c.add_argument(
        "--out", type=Path, default=None, help="output folder (default out/compare_<names>)"
    )
    add_override_argument(
        c, help="override applied to every scenario, e.g. --set duration=4 (repeatable)"
    )
    c.add_argument(
        "--variant",
        dest="variants",
        action="append",
        default=[],
        metavar="KEY=VALUE[,KEY=VALUE]",
        help="run every scenario once more with these overrides (repeatable); "
        "an empty string is the scenario as it is",
    )
    c.add_argument("--quiet", action="store_true", help="no progress bars")

    d = sub.add_parser(
        "diagram",
        help="write the system diagram as Graphviz text (and SVG when `dot` is installed)",
    )
    d.add_argument(
        "scenario",
        nargs="?",
        default=str(DEFAULT_SCENARIO),
        help="scenario YAML or bare name (default diagrams/paper_edes05.yaml)",
    )
    d.add_argument(
        "--out", type=Path, default=None, help="output folder (default out/<scenario name>)"
    )
    add_override_argument(d)
    d.add_argument(
        "--max-depth",
        type=int,
        default=None,
        help="how many levels of subdiagrams to expand (default all)",
    )
    from lipwalk_drake.analysis import limit_cycle, study, suite, sweep

    for module in (sweep, suite, limit_cycle, study):
        module.add_subparser(sub)
    return p


def _writable(out: Path) -> bool:
    """Whether output folder ``out`` can be written; says why not on stderr."""
    from lipwalk_drake.outputs import check_writable

    try:
        check_writable(out)
    except OSError as err:
        print(f"lipwalk: {err}", file=sys.stderr)
        return False
    return True


def _cmd_run(args: argparse.Namespace) -> int:
    from lipwalk_drake.outputs import write_run
    from lipwalk_drake.simulate import run

    overrides = list(args.overrides)
    if args.no_replay:
        overrides.append("output.meshcat=false")
    scenario = load_scenario(args.scenario, overrides)
    out = args.out if args.out is not None else Path("out") / scenario.name
    if not _writable(out):
        return 2
    result = run(scenario, progress=not args.quiet)
    written = write_run(result, out, figures=not args.no_figures)
    n = len(result.steps)
    print(
        f"{scenario.name}: {result.arrays['t'][-1]:.3f} s simulated in "
        f"{result.wall_time:.1f} s wall, {n} steps"
    )
    for kind, path in written.items():
        print(f"  {kind}: {path}")
    if result.fell:
        print(
            f"lipwalk: the robot FELL at t = {result.fall_time:.3f} s ({result.fall_cause})",
            file=sys.stderr,
        )
        return 1
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from lipwalk_drake.analysis.compare import compare

    if args.out is not None:
        out = args.out
    else:
        names = [Path(s).stem for s in args.scenarios]
        out = Path("out") / ("compare_" + "_vs_".join(names))[:120]
    if not _writable(out):
        return 2
    result = compare(
        args.scenarios,
        out,
        overrides=args.overrides,
        variants=args.variants,
        progress=not args.quiet,
    )
    print((out / "comparison.md").read_text(), end="")
    for kind in ("table", "figures"):
        for path in result.files.get(kind, []):
            print(f"  {kind}: {path}")
    return 0


def _cmd_diagram(args: argparse.Namespace) -> int:
    from lipwalk_drake.outputs import write_diagram

    scenario = load_scenario(args.scenario, [*args.overrides, "output.meshcat=false"])
    out = args.out if args.out is not None else Path("out") / scenario.name
    if not _writable(out):
        return 2
    written, message = write_diagram(scenario, out, max_depth=args.max_depth)
    for kind, path in written.items():
        print(f"  {kind}: {path}")
    if message:
        print(f"lipwalk: {message}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lipwalk`` console script."""
    args = _parser().parse_args(argv)
    try:
        if hasattr(args, "func"):
            return args.func(args)
        if args.command == "run":
            return _cmd_run(args)
        if args.command == "compare":
            return _cmd_compare(args)
        if args.command == "diagram":
            return _cmd_diagram(args)
    except ScenarioError as err:
        print(f"lipwalk: bad scenario: {err}", file=sys.stderr)
        return 2
    except FileNotFoundError as err:
        print(f"lipwalk: {err}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    sys.exit(main())
