"""The benchmark's stand-ins stay faithful to the diagram they measure (not a timing test)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.floor import floor_run  # noqa: E402
from lipwalk_drake.scenario import load_scenario  # noqa: E402
from lipwalk_drake.simulate import run  # noqa: E402


def test_floor_replays_the_closed_loop_exactly():
    """With the walking systems replaced by do-nothing stand-ins that replay the recorded
    torques, the plant moves exactly as in the closed loop (so the floor does the same plant
    work), through the push and several steps."""
    s = load_scenario("paper_edes05", ["duration=3.0", "output.meshcat=false"])
    closed = run(s, progress=False)
    assert not closed.fell and len(closed.steps) >= 5
    _, same = floor_run(s, closed.arrays)
    assert same


def test_floor_detects_different_torques():
    s = load_scenario("paper_edes05", ["duration=0.3", "output.meshcat=false"])
    closed = run(s, progress=False)
    other = dict(closed.arrays)
    other["tau"] = np.zeros_like(closed.arrays["tau"])
    _, same = floor_run(s, other)
    assert not same
