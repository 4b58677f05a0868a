"""``lipwalk``: the command line. Argument parsing only; the work is done by the library.

Exit status: 0 success, 1 the robot fell, 2 bad input (scenario, override, output folder).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lipwalk_drake.scenario import DEFAULT_SCENARIO, ScenarioError, load_scenario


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
    r.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario field, e.g. --set planner.e_des=0.3 (repeatable)",
    )
    r.add_argument("--no-replay", action="store_true", help="skip the Meshcat recording")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _cmd_run(args: argparse.Namespace) -> int:
    from lipwalk_drake.outputs import check_writable, write_run
    from lipwalk_drake.simulate import run

    overrides = list(args.overrides)
    if args.no_replay:
        overrides.append("output.meshcat=false")
    scenario = load_scenario(args.scenario, overrides)
    out = args.out if args.out is not None else Path("out") / scenario.name
    try:
        check_writable(out)
    except OSError as err:
        print(f"lipwalk: {err}", file=sys.stderr)
        return 2
    result = run(scenario, progress=not args.quiet)
    written = write_run(result, out)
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


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lipwalk`` console script."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            return _cmd_run(args)
    except ScenarioError as err:
        print(f"lipwalk: bad scenario: {err}", file=sys.stderr)
        return 2
    except FileNotFoundError as err:
        print(f"lipwalk: {err}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    sys.exit(main())
