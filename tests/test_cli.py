"""``lipwalk run`` as a user runs it: files, their contents, exit codes, an offline replay."""

import json
import re
import subprocess
import sys
from html.parser import HTMLParser

import numpy as np
import pytest
from conftest import DIAGRAMS, REPO

LOG_KEYS = {
    "t": None,
    "q": 7,
    "v": 7,
    "tau": 4,
    "hip_xy": 2,
    "foot_left_xy": 2,
    "foot_right_xy": 2,
    "force_left": 2,
    "force_right": 2,
    "stance": None,
    "orbit_energy": None,
}


def lipwalk(*args, cwd=REPO):
    return subprocess.run(
        [sys.executable, "-m", "lipwalk_drake", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    proc = lipwalk(
        "run", str(DIAGRAMS / "bare_plant_hold.yaml"), "--out", str(out), "--set", "duration=0.3"
    )
    assert proc.returncode == 0, proc.stderr
    return out, proc


def test_run_writes_the_three_files(short_run):
    out, proc = short_run
    for name in ("replay.html", "log.npz", "summary.json"):
        assert (out / name).is_file(), name
        assert str(out / name) in proc.stdout
    assert not list(out.glob(".*")), "temporary files were left behind"


def test_log_is_on_one_1khz_time_base(short_run):
    out, _ = short_run
    log = np.load(out / "log.npz")
    t = log["t"]
    assert np.allclose(np.diff(t), 0.001)
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.3)
    for key, width in LOG_KEYS.items():
        assert key in log.files, key
        arr = log[key]
        assert arr.shape[0] == len(t), key
        if width is not None:
            assert arr.shape[1] == width, key
    # Positions in the log agree with the kinematic channels derived from them.
    assert np.array_equal(log["hip_xy"], log["q"][:, [0, 1]])


def test_summary_has_the_scenario_as_run(short_run):
    out, _ = short_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"]["name"] == "bare_plant_hold"
    assert summary["scenario"]["duration"] == 0.3
    for key in ("fell", "fall_time", "steps", "wall_time"):
        assert key in summary
    assert summary["fell"] is False and summary["fall_time"] is None


class _Fetches(HTMLParser):
    """Collects every URL an HTML page would load by itself: src/href of any tag."""

    def __init__(self):
        super().__init__()
        self.urls = []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("src", "href", "data") and value:
                self.urls.append((tag, value))


def test_replay_fetches_nothing_from_the_network(short_run):
    out, _ = short_run
    html = (out / "replay.html").read_text()
    parser = _Fetches()
    parser.feed(html)
    remote = [(tag, url) for tag, url in parser.urls if re.match(r"(https?:)?//", url)]
    assert remote == []
    # No script loads or imports anything by absolute URL. The one absolute fetch URL in
    # Meshcat's bundle is three.js's WebXR controller-profile CDN, used only inside a VR
    # session; everything a normal browser needs is inline.
    code_fetches = re.findall(r"""(?:fetch|import)\s*\(\s*["'](https?://[^"']+)""", html)
    assert code_fetches == []
    urls = set(re.findall(r"https?://[^\s\"'<>)`]+", html))
    allowed = (
        "http://www.w3.org/",
        "https://developer.mozilla.org/",
        "https://beej.us/",
        "https://immersiveweb.dev/",
        "https://cdn.jsdelivr.net/npm/@webxr-input-profiles/",
    )
    assert [u for u in urls if not u.startswith(allowed)] == []
    # The recording itself is embedded.
    assert "animation" in html


def test_fall_exits_1_with_reason(tmp_path):
    proc = lipwalk(
        "run",
        str(DIAGRAMS / "bare_plant_hold.yaml"),
        "--out",
        str(tmp_path),
        "--no-replay",
        "--set",
        "fall.stop_on_fall=true",
    )
    assert proc.returncode == 1
    assert "FELL" in proc.stderr and "hip_too_low" in proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["fell"] is True and summary["fall_cause"] == "hip_too_low"
    assert 0.1 < summary["fall_time"] < 2.0
    # The run stopped at the fall.
    assert np.load(tmp_path / "log.npz")["t"][-1] == pytest.approx(summary["fall_time"], abs=2e-3)


def test_bad_scenario_value_exits_2_without_traceback(tmp_path):
    proc = lipwalk("run", "paper_edes05", "--out", str(tmp_path), "--set", "contact.mu=-1")
    assert proc.returncode == 2
    assert "contact.mu" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "log.npz").exists()


def test_unwritable_out_fails_before_simulating(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    proc = lipwalk("run", "bare_plant_hold", "--out", str(blocker / "sub"))
    assert proc.returncode == 2
    assert "not writable" in proc.stderr and "Traceback" not in proc.stderr


# --- issue 14: a new user's path ------------------------------------------------------------


def _help(*args) -> str:
    """The text of ``lipwalk ARGS --help`` (argparse exits 0 after printing it)."""
    import contextlib
    import io

    from lipwalk_drake.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit) as done:
        main([*args, "--help"])
    assert done.value.code == 0
    return buf.getvalue()


OUR_COMMANDS = ("run", "compare", "diagram", "show-config", "replay", "live")
ANALYSIS_COMMANDS = ("sweep", "suite", "limit-cycle", "study", "basin")


def _option_help(text: str, option: str) -> str:
    """The help block of ``option`` (an option string, or a positional's metavar) in a rendered
    ``--help``, its lines joined by single spaces."""
    body = text.split("\npositional arguments:\n", 1)[-1]
    body = body.split("\noptions:\n", 1) if "\noptions:\n" in body else [body]
    blocks = [b for part in body for b in re.split(r"\n(?=  \S)", part)]
    (block,) = [b for b in blocks if re.match(rf"\s+(-\w, )?{re.escape(option)}\b", b)]
    return " ".join(block.split())


def _subparser(command: str, parser=None):
    from lipwalk_drake.cli import _parser

    parser = _parser() if parser is None else parser
    return next(a for a in parser._actions if a.dest == "command").choices[command]


def _stale_defaults(command, text: str) -> list[str]:
    """Every option of the argparse parser ``command`` whose rendered help ``text`` does not show
    the parser's own default, or that writes a default of its own by hand."""
    import argparse

    bad = []
    for action in command._actions:
        if action.default is argparse.SUPPRESS:  # --help
            continue
        name = action.option_strings[-1] if action.option_strings else action.metavar
        if not action.option_strings and action.nargs not in ("?", "*"):
            continue  # a positional that must be given
        block = _option_help(text, name)
        written = (action.help or "").lower()
        if action.required:
            ok = "required" in block
        elif action.nargs == 0:  # a flag
            ok = "default" not in written and block.endswith("(default: off)")
        elif action.default is None or action.default == []:
            # "none", or what the help says happens without the option
            ok = "(default: " in block
        else:  # the parser's own default, and no other
            ok = "default" not in written and block.endswith(f"(default: {action.default})")
        if not ok:
            bad.append(f"{name}: default {action.default!r}, help {block!r}")
    return bad


def test_top_level_help_is_plain_text_not_a_docstring():
    text = _help()
    assert "``" not in text and "Argument parsing only" not in text
    description = text.split("\n\n")[1]
    assert "Online Biped Walking Pattern Generation with Contact Consistency" in " ".join(
        description.split()
    )
    for command in OUR_COMMANDS:
        assert command in text
    assert "exit status" in text


@pytest.mark.parametrize("command", OUR_COMMANDS + ANALYSIS_COMMANDS)
def test_every_option_shows_the_parsers_own_default_and_no_rst(command):
    text = _help(command)
    assert "``" not in text
    assert _stale_defaults(_subparser(command), text) == []


def test_the_default_check_catches_a_stale_or_missing_default():
    """The check above fails on a hand-written default that is no longer the parser's, and on
    an option whose default is not shown."""
    import argparse
    import contextlib
    import io

    from lipwalk_drake.cli import _HelpFormatter

    p = argparse.ArgumentParser(prog="x", formatter_class=_HelpFormatter)
    sub = p.add_subparsers(dest="command")
    c = sub.add_parser("c", formatter_class=_HelpFormatter)
    c.add_argument("--after", type=float, default=2.5, help="first step after [s] (default 2)")
    c.add_argument("--post", type=float, default=3.0, help="time after the push [s]")
    plain = sub.add_parser("plain")  # no formatter: no default is shown
    plain.add_argument("--post", type=float, default=3.0, help="time after the push [s]")

    def rendered(parser) -> str:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf), contextlib.suppress(SystemExit):
            parser.parse_args(["--help"])
        return buf.getvalue()

    assert _option_help(rendered(c), "--post") == "--post POST time after the push [s] " + (
        "(default: 3.0)"
    )
    assert [b.split(":")[0] for b in _stale_defaults(c, rendered(c))] == ["--after"]
    assert [b.split(":")[0] for b in _stale_defaults(plain, rendered(plain))] == ["--post"]


def test_live_defaults_have_one_home():
    """lipwalk live's options and live.start_live / live.live take their defaults from
    live.DEFAULTS, and --help shows them."""
    import inspect

    from lipwalk_drake import live

    sub = _subparser("live")
    defaults = {a.dest: a.default for a in sub._actions}
    text = _help("live")
    for key in ("port", "realtime_rate", "push_force", "push_duration"):
        assert defaults[key] == getattr(live.DEFAULTS, key), key
        for function in (live.start_live, live.live):
            assert inspect.signature(function).parameters[key].default == defaults[key]
    assert _option_help(text, "--push-force").endswith(f"(default: {live.DEFAULTS.push_force})")
    assert _option_help(text, "--rate").endswith(f"(default: {live.DEFAULTS.realtime_rate})")
    controls = inspect.signature(live.LiveControls.__init__).parameters
    assert controls["push_force"].default == live.DEFAULTS.push_force
    assert controls["period"].default == live.DEFAULTS.poll_period


def test_numeric_options_name_their_unit():
    text = _help("live")
    for option, unit in (("--duration", "[s]"), ("--push-force", "[N]"), ("--rate", "[-]")):
        assert unit in _option_help(text, option), option


@pytest.mark.parametrize(
    ("command", "units"),
    [
        (
            "sweep",
            {"--after": "[s]", "--post": "[s]", "--tol": "[J/kg]", "--ref-span": "[s]"},
        ),
        ("limit-cycle", {"--hip-speed": "[m/s]", "--duration": "[s]", "--tol": "[J/kg]"}),
        ("study", {"--time-step": "[s]", "--duration": "[s]", "--settle": "[s]"}),
    ],
)
def test_analysis_options_name_their_unit_and_default(command, units):
    text = _help(command)
    for option, unit in units.items():
        block = _option_help(text, option)
        assert unit in block and "default" in block, (option, block)


def test_sweep_help_gives_the_grid_axes_units_ranges_and_the_default_cell():
    text = " ".join(_help("sweep").split())
    for axis, unit in (
        ("magnitude", "[N]"),
        ("phase", "[0, 1)"),
        ("direction", "[deg]"),
        ("duration", "[s]"),
        ("mu", "contact.mu"),
        ("e_des", "[J/kg]"),
    ):
        assert f"{axis} " in text and unit in text, axis
    assert "With no --grid: one cell, a 100 N forward push at phase 0.5" in text


def test_version_is_the_package_metadata():
    from importlib.metadata import version

    proc = lipwalk("--version")
    assert proc.returncode == 0
    assert proc.stdout.startswith(f"lipwalk {version('lipwalk_drake')} ")


def test_run_says_how_to_open_the_replay_not_a_dead_meshcat_url(short_run):
    out, proc = short_run
    assert "Meshcat listening" not in proc.stdout + proc.stderr
    assert "localhost:70" not in proc.stdout + proc.stderr
    assert f"lipwalk replay {out}" in proc.stdout


def test_rerun_without_replay_leaves_only_its_own_outputs(short_run, tmp_path):
    import shutil

    out, _ = short_run
    folder = tmp_path / "run"
    shutil.copytree(out, folder)
    (folder / "notes.txt").write_text("the user's own file")
    assert (folder / "replay.html").is_file() and (folder / "figures").is_dir()
    proc = lipwalk(
        "run",
        "bare_plant_hold",
        "--out",
        str(folder),
        "--set",
        "duration=0.2",
        "--no-replay",
        "--no-figures",
    )
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in folder.iterdir()) == ["log.npz", "notes.txt", "summary.json"]
    assert json.loads((folder / "summary.json").read_text())["scenario"]["duration"] == 0.2


@pytest.mark.parametrize(
    "args",
    [
        ("compare", "paper_edes05", "nosuch"),
        ("compare", "paper_edes05", "--variant", "foo.bar=1"),
        ("compare", "paper_edes05", "--set", "contact.mu=-1"),
        ("run", "nosuch"),
        ("run", "--set", "planner.e_dez=0.3"),
        ("diagram", "--set", "duration=fast"),
        ("diagram", "--max-depth", "-1"),
        ("show-config", "nosuch"),
        ("live", "--set", "planner.e_dez=0.3"),
        ("live", "--rate", "-1"),
        ("live", "--port", "80"),
        ("live", "--push-duration", "0.105"),
        ("live", "--duration", "0"),
        ("live", "bare_plant_hold"),
        ("replay", "nosuch"),
        ("replay", ".", "--serve", "--port", "70000"),
    ],
    ids=lambda a: " ".join(a),
)
def test_failed_commands_exit_2_and_create_nothing(args, tmp_path):
    proc = lipwalk(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("live", "--rate", "-1"), "--rate = -1.0 is out of range: must be >= 0 and finite"),
        (("live", "--rate", "nan"), "--rate = nan is out of range: must be >= 0 and finite"),
        (("live", "--port", "80"), "--port = 80 is out of range: 0 (any free) or 1024-65535"),
        (("live", "--push-force", "-5"), "--push-force = -5.0 is out of range: must be >= 0"),
        (("live", "--push-duration", "0.105"), "a whole number (>= 1) of poll periods (0.01 s)"),
        (("live", "--push-duration", "1e-9"), "a whole number (>= 1) of poll periods (0.01 s)"),
        (("live", "--duration", "0"), "--duration = 0.0 is out of range: must be > 0 s"),
        (("replay", ".", "--port", "70000"), "--port = 70000 is out of range: 0 (any free)"),
    ],
    ids=lambda a: " ".join(a) if isinstance(a, tuple) else "",
)
def test_a_live_or_server_argument_out_of_range_is_one_line_naming_the_option(args, message):
    """Not a scenario error: the option, its value and its limit, in one line, before anything
    starts (the live checks are live.check_live_arguments, also for Python callers)."""
    proc = lipwalk(*args)
    assert proc.returncode == 2
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(f"lipwalk {args[0]}: bad argument: --") and message in line, line
    assert "scenario" not in line and proc.stdout == ""


def test_start_live_rejects_a_bad_argument_before_it_starts_a_server():
    from lipwalk_drake import live

    for kwargs, argument in (
        ({"realtime_rate": -1.0}, "realtime_rate"),
        ({"port": 65536}, "port"),
        ({"push_duration": 0.0}, "push_duration"),
        ({"keep_log": 0.0}, "keep_log"),
    ):
        with pytest.raises(live.ArgumentRangeError) as err:
            live.start_live("paper_edes05", meshcat=None, **kwargs)  # a server would be made
        assert err.value.argument == argument and str(err.value).startswith(f"{argument} = ")


def test_show_config_prints_every_field_resolved_and_loads_back(tmp_path):
    import dataclasses as dc

    from lipwalk_drake.scenario import Scenario, load_scenario

    sets = ["contact.mu=0.35", "planner.freeze_phase=null"]  # an optional setting off
    proc = lipwalk("show-config", "paper_edes0", *(a for o in sets for a in ("--set", o)))
    assert proc.returncode == 0, proc.stderr
    path = tmp_path / "resolved.yaml"
    path.write_text(proc.stdout)
    again = load_scenario(path)
    assert again == load_scenario("paper_edes0", sets)
    assert again.contact.mu == 0.35 and again.planner.e_des == 0.0
    assert again.planner.freeze_phase is None  # written as null, not left to its default
    from lipwalk_drake.analysis.measures import e_max_of

    # the one E_max (eq 12) it admits, as a comment the YAML loader skips
    assert f"# E_max = {e_max_of(again):.4f} J/kg, the largest planner.e_des" in proc.stdout

    def leaves(cls, prefix=""):
        for f in dc.fields(cls):
            if dc.is_dataclass(f.type):
                yield from leaves(f.type, f"{prefix}{f.name}.")
            else:
                yield f.name

    # defaults included: every field of the schema is spelled out
    for name in leaves(Scenario):
        assert f"{name}:" in proc.stdout, name


def test_replay_opens_the_file_in_a_browser(short_run, tmp_path):
    import os

    out, _ = short_run
    seen = tmp_path / "browser_was_given.txt"
    fake = tmp_path / "fake-browser"
    fake.write_text(f'#!/bin/sh\necho "$1" > {seen}\n')
    fake.chmod(0o755)
    env = dict(os.environ, BROWSER=str(fake))
    proc = subprocess.run(
        [sys.executable, "-m", "lipwalk_drake", "replay", str(out)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert seen.read_text().strip() == (out / "replay.html").resolve().as_uri()


def test_replay_of_a_run_without_replay_says_why(tmp_path):
    (tmp_path / "summary.json").write_text("{}")
    proc = lipwalk("replay", str(tmp_path))
    assert proc.returncode == 2 and "--no-replay" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_replay_serve_serves_the_file_until_interrupted(short_run):
    import signal
    import urllib.request

    out, _ = short_run
    proc = subprocess.Popen(
        [sys.executable, "-m", "lipwalk_drake", "replay", str(out), "--serve", "--port", "0"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        url = re.search(r"http://localhost:\d+/replay\.html", line).group(0)
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.read() == (out / "replay.html").read_bytes()
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0 and "Traceback" not in err
