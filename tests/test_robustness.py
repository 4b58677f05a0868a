"""Robustness: determinism, a busy Meshcat port, numerical faults reported as falls."""

import socket

import numpy as np
from conftest import DIAGRAMS

from lipwalk_drake.diagram import make_meshcat
from lipwalk_drake.scenario import load_scenario
from lipwalk_drake.simulate import run


def _arrays(path, overrides):
    return run(load_scenario(path, overrides), progress=False).arrays


def test_same_scenario_gives_bit_identical_logs():
    overrides = ["duration=0.5", "output.meshcat=false"]
    a = _arrays(DIAGRAMS / "paper_edes05.yaml", overrides)
    b = _arrays(DIAGRAMS / "paper_edes05.yaml", overrides)
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=True), key


def test_busy_meshcat_port_falls_back_to_a_free_one(caplog):
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    port = busy.getsockname()[1]
    try:
        meshcat = make_meshcat(port)
        assert meshcat.port() != port
        assert "busy" in caplog.text
    finally:
        busy.close()
