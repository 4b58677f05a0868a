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
