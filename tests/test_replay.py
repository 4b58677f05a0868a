"""Replay annotations: what the recording in replay.html holds, frame by frame.

The animation is decoded from the exported HTML (base64 msgpack commands, as Meshcat's
StaticHtml embeds them) and compared with the run's own logs and scenario.
"""

from __future__ import annotations

import base64
import math
import re

import numpy as np
import pytest

from lipwalk_drake import replay
from lipwalk_drake.scenario import load_scenario
from lipwalk_drake.simulate import run

msgpack = pytest.importorskip("msgpack")

FPS = 40.0  # frames on the 1 kHz log grid


def animation_tracks(html: str) -> dict[tuple[str, str], dict[int, object]]:
    """{(path, property): {frame: value}} of the set_animation command in a StaticHtml."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    tracks: dict[tuple[str, str], dict[int, object]] = {}
    for blob in blobs:
        cmd = msgpack.unpackb(base64.b64decode(blob), raw=False, strict_map_key=False)
        if cmd.get("type") != "set_animation":
            continue
        for anim in cmd["animations"]:
            for track in anim["clip"]["tracks"]:
                keys = {int(k["time"]): k["value"] for k in track["keys"]}
                tracks[(anim["path"], track["name"])] = keys
    return tracks


def scene_objects(html: str) -> set[str]:
    paths = set()
    for blob in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html):
        cmd = msgpack.unpackb(base64.b64decode(blob), raw=False, strict_map_key=False)
        if cmd.get("type") == "set_object":
            paths.add(cmd["path"])
    return paths


def annotated(name: str, overrides: list[str]):
    scenario = load_scenario(name, [*overrides, f"output.replay_fps={FPS}"])
    result = run(scenario, progress=False)
    return result, result.built.meshcat.StaticHtml()


A = "/drake/annotations"


@pytest.fixture(scope="module")
def bare():
    """The bare plant for 0.4 s with a 60 N push over [0.1, 0.2) s."""
    return annotated(
        "bare_plant_hold",
        ["duration=0.4", "pushes=[{force_x: 60, start: 0.1, duration: 0.1}]"],
    )


def test_annotation_objects_are_in_the_exported_scene(bare):
    _, html = bare
    objects = scene_objects(html)
    for name in ("force_right/cylinder", "force_right/head", "friction_cone", "push/cylinder"):
        assert any(p.startswith(f"{A}/{name}") for p in objects), name


def test_push_arrow_is_visible_exactly_while_the_push_acts(bare):
    result, html = bare
    visible = animation_tracks(html)[(f"{A}/push", ".visible")]
    shown = sorted(f for f, v in visible.items() if v)
    assert shown, "the push never appeared"
    times = np.array(shown) / FPS
    assert times.min() >= 0.1 - 1e-9 and times.max() < 0.2
    assert len(shown) >= math.floor(0.1 * FPS) - 1
    assert not any(v for f, v in visible.items() if f / FPS > 0.2 + 1e-9)


def test_force_arrow_length_follows_the_logged_force(bare):
    result, html = bare
    tracks = animation_tracks(html)
    scale = tracks[(f"{A}/force_right/cylinder", ".scale")]
    t, f = result.arrays["t"], result.arrays["force_right"]
    checked = 0
    for frame, value in scale.items():
        k = int(np.argmin(np.abs(t - frame / FPS)))
        if abs(t[k] - frame / FPS) > 1e-6:
            continue
        length = value[2] + 3 * 0.008  # shaft + head
        # the frame and the log sample agree to within one 1 ms step of the plant
        near = np.hypot(f[k - 1 : k + 2, 0], f[k - 1 : k + 2, 1]) / replay.NEWTONS_PER_METER
        assert np.min(np.abs(near - length)) < 1e-6 * length, (frame, length, near)
        checked += 1
    assert checked >= 5


def test_friction_cone_follows_the_loaded_foot(bare):
    result, html = bare
    pos = animation_tracks(html)[(f"{A}/friction_cone", ".position")]
    t = result.arrays["t"]
    for frame, value in pos.items():
        k = int(np.argmin(np.abs(t - frame / FPS)))
        if abs(t[k] - frame / FPS) > 1e-6 or result.arrays["force_right"][k, 1] < 50:
            continue
        near = result.arrays["foot_right_xy"][k - 1 : k + 2, 0]
        assert np.min(np.abs(near - value[0])) < 1e-6, (frame, value, near)


def test_replay_still_opens_offline(bare):
    _, html = bare
    assert not re.findall(r"""<script[^>]+src=["'](https?:)?//""", html)
    assert not re.findall(r"""(?:fetch|import)\s*\(\s*["'](https?://[^"']+)""", html)


def test_walking_replay_shows_foothold_and_swing_target():
    result, html = annotated("paper_edes05", ["duration=0.3"])
    if "lip_planner" not in result.built.systems:
        pytest.skip("no planner in this diagram")
    tracks = animation_tracks(html)
    for name in ("foothold", "swing_target"):
        assert any(tracks[(f"{A}/{name}", ".visible")].values()), name
    # the foothold lies on the ground, on the swing (left) leg's side, ahead of the stance foot
    pos = tracks[(f"{A}/foothold", ".position")]
    frame = max(pos)
    k = int(np.argmin(np.abs(result.arrays["t"] - frame / FPS)))
    x, y, z = pos[frame]
    assert z == pytest.approx(0.002) and y == pytest.approx(0.06)
    assert x > result.arrays["stance_foot_x"][k]


def test_add_replay_annotations_without_meshcat_adds_nothing():
    from pydrake.systems.framework import DiagramBuilder

    assert replay.add_replay_annotations(DiagramBuilder(), None, None) is None


class _FakeMeshcat:
    def __init__(self):
        self.calls = []

    def SetObject(self, path, shape, rgba):  # noqa: N802
        self.calls.append(("object", path))

    def SetTransform(self, path, X, t=None):  # noqa: N802
        self.calls.append(("transform", path, X, t))

    def SetProperty(self, path, prop, value, t=None):  # noqa: N802
        self.calls.append(("property", path, prop, value, t))


def test_arrow_tip_is_tail_plus_vector():
    mc = _FakeMeshcat()
    arrow = replay._Arrow(mc, "a", replay._FORCE_RGBA, radius=0.01)
    tail, vec = np.array([1.0, 0.0, 0.2]), np.array([0.3, 0.0, 0.4])
    arrow.show(tail, vec, 0.5)
    (X_frame,) = [c[2] for c in mc.calls if c[0] == "transform" and c[1] == "a"]
    (X_head,) = [c[2] for c in mc.calls if c[0] == "transform" and c[1] == "a/head"]
    tip = (X_frame @ X_head).translation()  # the cone's apex is its frame origin
    np.testing.assert_allclose(tip, tail + vec, atol=1e-12)
    assert ("property", "a", "visible", True, 0.5) in mc.calls


def test_serve_replay_serves_the_run_folder_only(tmp_path):
    """--serve: the replay and the run's own files; no listing, nothing beside or above the
    run folder, also through a symbolic link that leads out of it."""
    import http.client
    import threading
    import urllib.error
    import urllib.request

    run_dir = tmp_path / "runs" / "a"
    (run_dir / "figures").mkdir(parents=True)
    (run_dir / "replay.html").write_bytes(b"<html>replay</html>")
    (run_dir / "figures" / "steps.svg").write_bytes(b"<svg/>")
    (tmp_path / "runs" / "secret.txt").write_bytes(b"beside the run")
    (run_dir / "link.txt").symlink_to(tmp_path / "runs" / "secret.txt")
    started = threading.Event()
    servers = []

    def ready(server):
        servers.append(server)
        started.set()

    lines = []
    thread = threading.Thread(
        target=replay.serve_replay,
        args=(run_dir / "replay.html",),
        kwargs={"echo": lines.append, "ready": ready},
        daemon=True,
    )
    thread.start()
    assert started.wait(10)
    port = servers[0].server_address[1]
    base = f"http://localhost:{port}"

    def status(path: str, host: str | None = None) -> int:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        headers = {"Host": host} if host else {}
        conn.request("GET", path, headers=headers)  # sent as written: no normalization
        code = conn.getresponse().status
        conn.close()
        return code

    try:
        assert f"serving {run_dir.resolve()} at {base}/replay.html" in lines[0]
        with urllib.request.urlopen(f"{base}/", timeout=10) as page:  # / leads to the replay
            assert page.read() == b"<html>replay</html>"
        with urllib.request.urlopen(f"{base}/figures/steps.svg", timeout=10) as page:
            assert page.read() == b"<svg/>"
        for path in ("/figures/", "/figures", "/link.txt", "/../secret.txt", "/%2e%2e/secret.txt"):
            assert status(path) == 404, path
        # A page of another site that points its name here (DNS rebinding) is refused.
        assert status("/replay.html", f"evil.example:{port}") == 421
        assert status("/replay.html", f"127.0.0.1:{port}") == 200
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(f"{base}/link.txt", timeout=10)
    finally:
        servers[0].shutdown()
        thread.join(10)
