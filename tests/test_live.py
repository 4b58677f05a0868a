"""Live mode, headless: the slider and buttons are driven through Drake's Meshcat API (as a
browser would, by websocket messages) and the walk must react."""

from __future__ import annotations

import re
import signal
import subprocess
import sys

import msgpack
import numpy as np
import pytest
from conftest import REPO


def _click(meshcat, name: str) -> None:
    """Press a Meshcat button as the browser does: a websocket message to the server."""
    meshcat._InjectWebsocketMessage(message=msgpack.packb({"type": "button", "name": name}))


@pytest.fixture(scope="module")
def session():
    from pydrake.geometry import Meshcat, MeshcatParams

    from lipwalk_drake import live

    params = MeshcatParams()
    params.host = "localhost"
    meshcat = Meshcat(params)
    # no scheduled push: every push in the log comes from a button
    s = live.start_live("paper_edes05", ["pushes=[]"], meshcat=meshcat, realtime_rate=0.0)
    assert s.advance_to(1.0)
    meshcat.SetSliderValue(live.SLIDER, 0.25)  # from the scenario's 0.5 J/kg
    _click(meshcat, live.PUSH_FORWARD)
    assert s.advance_to(1.5)
    _click(meshcat, live.PUSH_BACKWARD)
    assert s.advance_to(4.0), s.fell
    return s


@pytest.mark.slow
def test_the_buttons_push_the_robot_and_the_push_is_logged(session):
    log = session.log()
    t, fx = log["t"], log["push"][:, 0]
    forward = t[fx == 100.0]
    backward = t[fx == -100.0]
    assert set(np.unique(fx)) == {-100.0, 0.0, 100.0}
    # 0.1 s each, from the first poll after the click (the 1 kHz log counts 99-100 samples)
    assert 99 <= forward.size <= 100 and 99 <= backward.size <= 100
    assert 1.0 <= forward[0] < 1.02 and forward[-1] < 1.12
    assert 1.5 <= backward[0] < 1.52 and backward[-1] < 1.62
    # the walk reacts: the hip speeds up during the forward push and slows during the backward
    xdot = log["v"][:, 0]
    k = np.searchsorted(t, [forward[0], forward[-1], backward[0], backward[-1]])
    assert xdot[k[1]] > xdot[k[0]] and xdot[k[3]] < xdot[k[2]]


@pytest.mark.slow
def test_the_planner_follows_the_slider(session):
    planner = session.built.systems["lip_planner"]
    context = planner.GetMyContextFromRoot(session.simulator.get_context())
    assert planner.GetInputPort("desired_orbit_energy").Eval(context)[0] == pytest.approx(0.25)
    log = session.log()
    t, energy = log["t"], log["planner_energy"]
    late = np.nanmean(energy[t > 3.0])
    # The scenario's own walk holds the planner's energy at its 0.5 J/kg (docs/results.md:
    # 0.494 over the last 3 s); after the slider moved to 0.25 it must settle near 0.25 (the
    # judge's band is +-0.15; two seconds after the change it is within 0.1).
    assert abs(late - 0.25) < 0.1


@pytest.mark.slow
def test_a_reset_starts_again_and_does_not_replay_old_clicks():
    from pydrake.geometry import Meshcat

    from lipwalk_drake import live

    meshcat = Meshcat()
    s = live.start_live("paper_edes05", ["pushes=[]"], meshcat=meshcat, realtime_rate=0.0)
    assert s.advance_to(0.3)
    _click(meshcat, live.PUSH_FORWARD)
    s.reset()  # the click came before the reset: it must not push the new walk
    assert s.time == 0.0 and s.log()["t"].size <= 1
    assert s.advance_to(0.3)
    log = s.log()
    assert not np.any(log["push"]) and log["t"][-1] == pytest.approx(0.3)


def _live(*args, **kwargs):
    return subprocess.Popen(
        [sys.executable, "-m", "lipwalk_drake", "live", *args],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


@pytest.mark.slow
def test_lipwalk_live_prints_the_url_and_ends_at_its_duration():
    proc = _live("--duration", "0.3", "--rate", "0", "--set", "pushes=[]")
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert re.search(r"open http://localhost:\d+ in a browser", out)
    assert "Meshcat listening" not in err and "Traceback" not in err


@pytest.mark.slow
def test_lipwalk_live_serves_until_ctrl_c():
    proc = _live("--rate", "1")
    try:
        url = re.search(r"http://localhost:\d+", proc.stdout.readline()).group(0)
        import urllib.request

        with urllib.request.urlopen(url, timeout=20) as page:  # the Meshcat page is up
            assert page.status == 200
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert "stopped at t =" in out and "Traceback" not in err


def test_ctrl_c_while_the_url_is_printed_is_a_stop_not_an_escape():
    """The interrupt raised as the first lines are written (a Ctrl-C that the busy main thread
    sees only as print returns) stops the session before the walk, as the docstring promises,
    instead of leaving live() (lipwalk live then exited 130, not 0)."""
    from lipwalk_drake import live

    lines = []

    def say(line: str) -> None:
        lines.append(line)
        if len(lines) == 1:
            signal.raise_signal(signal.SIGINT)  # Python raises KeyboardInterrupt right here

    try:
        session = live.live("paper_edes05", ["pushes=[]"], realtime_rate=0.0, echo=say)
    except KeyboardInterrupt:
        pytest.fail("the Ctrl-C left live()")
    assert "open http://localhost:" in lines[0]
    assert lines[1:] == ["stopped at t = 0.00 s"] and session.time == 0.0


@pytest.mark.slow
def test_a_fall_stops_the_walk_until_reset():
    from pydrake.geometry import Meshcat

    from lipwalk_drake import live

    meshcat = Meshcat()
    # 1500 N for 0.1 s: 15 times the paper's push, far past what a step can recover
    s = live.start_live(
        "paper_edes05", ["pushes=[]"], meshcat=meshcat, realtime_rate=0.0, push_force=1500.0
    )
    assert s.advance_to(1.0)
    _click(meshcat, live.PUSH_FORWARD)
    assert not s.advance_to(3.0)
    t_fall, cause = s.fell
    assert 1.0 < t_fall < 3.0 and cause in ("torso_pitch", "hip_too_low")
    assert not s.advance_to(3.0) and s.time == t_fall  # stays fallen
    s.reset()
    assert s.fell is None and s.advance_to(0.2)
