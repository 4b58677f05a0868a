"""The ``lipwalk`` command line: argument parsing only; the work is done by the library.

Every command validates all of its input before it creates a folder or simulates anything.
Exit status: 0 success, 1 the robot fell, 2 bad input (scenario, override, argument, output
folder: one line naming the field, its value and the limit, no traceback), 130 interrupted.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from lipwalk_drake.scenario import (
    DEFAULT_SCENARIO,
    ScenarioError,
    add_override_argument,
    load_scenario,
)

PAPER = "Online Biped Walking Pattern Generation with Contact Consistency"

DESCRIPTION = (
    "Simulate, in Drake, the planar 5-link point-foot biped of the paper "
    f'"{PAPER}": linear-inverted-pendulum foot placement that tracks a desired orbit energy '
    "while keeping the stance foot inside its friction cone, under a task-space controller."
)

EPILOG = """\
examples:
  lipwalk run                                   the paper's E_des = 0.5 J/kg walk with a push
  lipwalk run paper_edes0 --set planner.e_des=0.2 --out out/slow
  lipwalk replay out/paper_edes05               open the run's replay.html in a browser
  lipwalk live                                  walk live in Meshcat: E_des slider, push buttons
  lipwalk compare paper_edes0 paper_edes05      both paper energies on the same axes
  lipwalk show-config paper_edes05 --set contact.mu=0.5 > my.yaml
  lipwalk diagram                               the system diagram (Graphviz)

A scenario is a YAML file or a bare name in diagrams/ (paper_edes05, paper_edes0, ...).
Run "lipwalk COMMAND --help" for the options of each command.
exit status: 0 success, 1 the robot fell, 2 bad input (one line names it), 130 interrupted.
"""


class _HelpFormatter(argparse.HelpFormatter):
    """Wraps one-line descriptions, keeps multi-line text (the epilog) as written, and appends
    every option's default as the parser holds it (:func:`default_note`)."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)

    def _get_help_string(self, action: argparse.Action) -> str:
        return (action.help or "") + default_note(action)


def default_note(action: argparse.Action) -> str:
    """What ``--help`` appends to the help of ``action``: its default, from the parser.

    Nothing for ``--help`` (default SUPPRESS), a required option or a positional that must be
    given; " (default: off)" for a flag; for no value (None or an empty list) " (default:
    none)", unless the help says itself what happens then, as "(default: ...)" (e.g. "the
    scenario's"); any other default is argparse's own ``%(default)s``, never written by hand.
    """
    if action.default is argparse.SUPPRESS or action.required:
        return ""
    if not action.option_strings and action.nargs not in ("?", "*"):
        return ""
    if action.nargs == 0:  # a flag
        return " (default: on)" if action.default else " (default: off)"
    if action.default is None or action.default == []:
        return "" if "(default: " in (action.help or "") else " (default: none)"
    return " (default: %(default)s)"


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        ours = version("lipwalk_drake")
    except PackageNotFoundError:  # run from a checkout that was never installed
        ours = "unknown (not installed)"
    try:
        drake = version("drake")
    except PackageNotFoundError:
        drake = "unknown"
    return f"lipwalk {ours} (drake {drake}, Python {sys.version.split()[0]})"


def _program() -> str:
    """How the user called lipwalk (``.venv/bin/lipwalk`` under ``make run``), for hints."""
    called = Path(sys.argv[0]) if sys.argv and sys.argv[0] else Path("lipwalk")
    return str(called) if called.name == "lipwalk" and called.parent != Path(".") else "lipwalk"


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is out of range: must be >= 0")
    return value


def _scenario_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenario",
        nargs="?",
        default=str(DEFAULT_SCENARIO.stem),
        metavar="SCENARIO",
        help="scenario YAML file, or a bare name looked up in diagrams/",
    )


def _parser() -> argparse.ArgumentParser:
    from lipwalk_drake.live import DEFAULTS as LIVE

    fmt = _HelpFormatter
    p = argparse.ArgumentParser(
        prog="lipwalk", description=DESCRIPTION, epilog=EPILOG, formatter_class=fmt
    )
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser(
        "run",
        help="simulate a scenario; write replay.html, log.npz, summary.json, figures/",
        description="Simulate SCENARIO and write into --out: replay.html (a Meshcat replay "
        "that opens offline), log.npz (every signal at 1 kHz), summary.json (the scenario as "
        "run, the fall, the steps) and figures/ (the paper's Figs 6-9, PNG and SVG). Earlier "
        "outputs there that this run does not write (e.g. replay.html after --no-replay) are "
        "removed; other files stay.",
        formatter_class=fmt,
    )
    _scenario_argument(r)
    r.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="output folder (default: out/<scenario name>)",
    )
    add_override_argument(r)
    r.add_argument("--no-replay", action="store_true", help="skip the Meshcat recording")
    r.add_argument("--no-figures", action="store_true", help="skip DIR/figures/")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)

    c = sub.add_parser(
        "compare",
        help="run several scenarios (or load run folders) and overlay them, with a table",
        description="Simulate each SCENARIO (once per --variant) or load each run folder, then "
        "write comparison.md, comparison.csv and figures/ (all runs on the same axes) to --out, "
        "and each simulated run's log into --out/runs/. The table's metrics are those of "
        "lipwalk_drake.metrics.judge_walk (docs/metrics.md). Example: lipwalk compare "
        "paper_edes0 paper_edes05; lipwalk compare paper_edes05 --variant controller.mode=paper "
        "--variant controller.mode=completed",
        formatter_class=fmt,
    )
    c.add_argument(
        "scenarios",
        nargs="+",
        metavar="SCENARIO",
        help="scenario YAML or bare name in diagrams/, or a folder written by lipwalk run",
    )
    c.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="output folder (default: out/compare_<names>)",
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
        'an empty string "" is the scenario as it is',
    )
    c.add_argument("--quiet", action="store_true", help="no progress bars")
    c.set_defaults(func=_cmd_compare)

    d = sub.add_parser(
        "diagram",
        help="write the system diagram as Graphviz text (and SVG where Graphviz is installed)",
        description="Write SCENARIO's system diagram to --out/diagram.dot, and diagram.svg "
        "where Graphviz's dot program is installed (otherwise a message says how to make it).",
        formatter_class=fmt,
    )
    _scenario_argument(d)
    d.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="output folder (default: out/<scenario name>)",
    )
    add_override_argument(d)
    d.add_argument(
        "--max-depth",
        type=_non_negative_int,
        default=None,
        metavar="LEVELS",
        help="how many levels of subdiagrams to expand, >= 0 (default: all)",
    )
    d.set_defaults(func=_cmd_diagram)

    s = sub.add_parser(
        "show-config",
        help="print the fully resolved scenario YAML, every default included",
        description="Print SCENARIO with its --set overrides applied and every field filled "
        "in (defaults included), as YAML that lipwalk run accepts back. Validated first.",
        formatter_class=fmt,
    )
    _scenario_argument(s)
    add_override_argument(s)
    s.set_defaults(func=_cmd_show_config)

    rp = sub.add_parser(
        "replay",
        help="open a run's replay.html in a browser, or serve its folder on localhost",
        description="Open DIR/replay.html (written by lipwalk run) in the default browser. The "
        "file is self-contained and works offline. With --serve, serve DIR's own files over "
        "HTTP on localhost instead (nothing outside DIR, no folder listing; e.g. for a browser "
        "on another machine through an SSH tunnel) and print the URL; Ctrl-C stops the server.",
        formatter_class=fmt,
    )
    rp.add_argument("folder", metavar="DIR", type=Path, help="a run folder, or its replay.html")
    rp.add_argument("--serve", action="store_true", help="serve DIR's files on localhost over HTTP")
    rp.add_argument(
        "--port",
        type=int,
        default=0,
        help="TCP port for --serve, 0 or 1024-65535; 0 takes a free one",
    )
    rp.set_defaults(func=_cmd_replay)

    lv = sub.add_parser(
        "live",
        help="walk live in a Meshcat browser tab: E_des slider, push buttons",
        description="Simulate SCENARIO in real time in Meshcat and print the URL to open. The "
        "page has a slider for E_des [J/kg] (the planner's desired orbit energy, i.e. the "
        "walking speed), buttons that push the robot forward or backward (--push-force N for "
        "--push-duration s at the torso, keys F and B), Reset (R), a camera toggle (C) and "
        "Stop. Runs until Stop or Ctrl-C (or --duration). The scenario's speed_commands are "
        "replaced by the slider; its pushes still happen.",
        formatter_class=fmt,
    )
    _scenario_argument(lv)
    add_override_argument(lv)
    lv.add_argument(
        "--port",
        type=int,
        default=LIVE.port,
        help="Meshcat TCP port, 0 or 1024-65535; 0 takes the first free one of 7000-7099 "
        "(default: the scenario's output.meshcat_port)",
    )
    lv.add_argument(
        "--rate",
        dest="realtime_rate",
        type=float,
        default=LIVE.realtime_rate,
        metavar="FACTOR",
        help="target speed as a multiple of real time [-], >= 0; 0 runs as fast as possible",
    )
    lv.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="SECONDS",
        help="end after this much simulated time [s], > 0 (default: until Stop or Ctrl-C)",
    )
    lv.add_argument(
        "--push-force", type=float, default=LIVE.push_force, help="button push [N], >= 0"
    )
    lv.add_argument(
        "--push-duration",
        type=float,
        default=LIVE.push_duration,
        help=f"button push length [s], a whole number of {LIVE.poll_period:g} s polls",
    )
    lv.set_defaults(func=_cmd_live)

    from lipwalk_drake.analysis import basin_map, limit_cycle, study, suite, sweep

    for module in (sweep, suite, limit_cycle, study, basin_map):
        module.add_subparser(sub).formatter_class = fmt  # plain help, every default shown
    for command in sub.choices.values():  # a bad argument's message names its option
        flags = {a.dest: a.option_strings[-1] for a in command._actions if a.option_strings}
        command.set_defaults(option_names=flags)
    return p


def _cmd_run(args: argparse.Namespace) -> int:
    from lipwalk_drake.outputs import check_writable, write_run
    from lipwalk_drake.simulate import run

    overrides = list(args.overrides)
    if args.no_replay:
        overrides.append("output.meshcat=false")
    scenario = load_scenario(args.scenario, overrides)
    out = args.out if args.out is not None else Path("out") / scenario.name
    check_writable(out)  # an OutputError (exit 2) before anything is simulated
    result = run(scenario, progress=not args.quiet)
    written = write_run(result, out, figures=not args.no_figures)
    n = len(result.steps)
    print(
        f"{scenario.name}: {result.arrays['t'][-1]:.3f} s simulated in "
        f"{result.wall_time:.1f} s wall, {n} steps"
    )
    for kind, path in written.items():
        print(f"  {kind}: {path}")
    if "replay" in written:
        print(
            f"open the replay: {_program()} replay {out}  (or open {written['replay']} in any "
            "browser; it works offline)"
        )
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
    result = compare(  # validates every input and the folder before simulating or writing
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
    from lipwalk_drake.outputs import check_writable, write_diagram

    scenario = load_scenario(args.scenario, [*args.overrides, "output.meshcat=false"])
    out = args.out if args.out is not None else Path("out") / scenario.name
    check_writable(out)  # an OutputError (exit 2) before anything is written
    written, message = write_diagram(scenario, out, max_depth=args.max_depth)
    for kind, path in written.items():
        print(f"  {kind}: {path}")
    if message:
        print(f"lipwalk: {message}", file=sys.stderr)
    return 0


def _cmd_show_config(args: argparse.Namespace) -> int:
    from lipwalk_drake.control_config import energy_bound
    from lipwalk_drake.scenario import dump_scenario

    scenario = load_scenario(args.scenario, list(args.overrides))
    sets = "".join(f" --set {o}" for o in args.overrides)
    print(f"# lipwalk show-config {args.scenario}{sets}: every field, defaults included")
    s = scenario
    bound = energy_bound(s.planner, s.swing, s.controller, s.contact.mu)
    print(f"# E_max = {bound.e_max:.4f} J/kg, the largest planner.e_des ({bound})")
    print(dump_scenario(scenario), end="")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from lipwalk_drake.live import check_port
    from lipwalk_drake.replay import open_replay, replay_file, serve_replay

    check_port(args.port)
    try:
        html = replay_file(args.folder)
    except FileNotFoundError as err:
        print(f"lipwalk replay: {err}", file=sys.stderr)
        return 2
    if args.serve:
        try:
            serve_replay(html, port=args.port)
        except OSError as err:
            print(f"lipwalk replay: cannot serve on port {args.port}: {err}", file=sys.stderr)
            return 2
        return 0
    if open_replay(html):
        print(f"opened {html} in the browser")
    else:
        print(
            f"no browser could be started here; open {html} in a browser yourself, or "
            f"serve it: lipwalk replay {args.folder} --serve"
        )
    return 0


def _cmd_live(args: argparse.Namespace) -> int:
    from lipwalk_drake.live import live

    live(
        args.scenario,
        list(args.overrides),
        duration=args.duration,
        realtime_rate=args.realtime_rate,
        port=args.port,
        push_force=args.push_force,
        push_duration=args.push_duration,
        echo=lambda line: print(line, flush=True),
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lipwalk`` console script; returns the exit status."""
    from lipwalk_drake.live import ArgumentRangeError
    from lipwalk_drake.outputs import OutputError

    args = _parser().parse_args(argv)
    # Drake logs "Meshcat listening for connections at http://localhost:7000" (INFO) for every
    # run's recorder, a server that is gone when the command exits: the commands say where the
    # replay is instead (lipwalk live prints its own URL). Warnings still show.
    drake_logger = logging.getLogger("drake")
    if drake_logger.getEffectiveLevel() < logging.WARNING:
        drake_logger.setLevel(logging.WARNING)
    try:
        return args.func(args)  # every command's parser sets its func
    except ArgumentRangeError as err:  # named by its option, e.g. --rate for realtime_rate
        option = args.option_names.get(err.argument, err.argument)
        print(
            f"lipwalk {args.command}: bad argument: {option} = {err.value!r} is out of range: "
            f"{err.limit}",
            file=sys.stderr,
        )
        return 2
    except ScenarioError as err:
        print(f"lipwalk: bad scenario: {err}", file=sys.stderr)
        return 2
    except OutputError as err:
        print(f"lipwalk: {err}", file=sys.stderr)
        return 2
    except FileNotFoundError as err:
        print(f"lipwalk: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lipwalk: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
