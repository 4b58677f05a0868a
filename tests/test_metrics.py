"""Tests of lipwalk_drake.metrics on synthetic log arrays with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lipwalk_drake import metrics

G = 9.81
Y0 = 0.75


def test_orbit_energy_series_synthetic_lip() -> None:
    tc = math.sqrt(Y0 / G)
    x0, xd0, foot = -0.2, 0.8, 1.3  # hip relative to foot (m, m/s), foot in world (m)
    t = np.linspace(0.0, 0.5, 501)
    rel = x0 * np.cosh(t / tc) + tc * xd0 * np.sinh(t / tc)
    vel = x0 / tc * np.sinh(t / tc) + xd0 * np.cosh(t / tc)
    e0 = 0.5 * xd0**2 - G / (2 * Y0) * x0**2  # eq (3)
    e = metrics.orbit_energy_series(foot + rel, vel, foot, Y0)
    np.testing.assert_allclose(e, e0, rtol=1e-10)
    # per-sample foot array and the g keyword
    e = metrics.orbit_energy_series(foot + rel, vel, np.full_like(t, foot), Y0, g=G)
    np.testing.assert_allclose(e, 0.5 * vel**2 - G / (2 * Y0) * rel**2, rtol=1e-12)
    e2 = metrics.orbit_energy_series(np.array([0.3]), np.array([1.0]), 0.0, Y0, g=2.0)
    assert e2[0] == pytest.approx(0.5 - 2.0 / 1.5 * 0.09)
    # velocity from finite differences of the logged positions: still conserved
    e_fd = metrics.orbit_energy_series(foot + rel, metrics.finite_difference(t, rel), foot, Y0)
    np.testing.assert_allclose(e_fd, e0, rtol=1e-4)


def test_finite_difference_second_order_nonuniform() -> None:
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 200))
    y = 3 * t**2 - 2 * t + 1
    # second-order differences are exact for a quadratic, ends included
    np.testing.assert_allclose(metrics.finite_difference(t, y), 6 * t - 2, rtol=1e-8, atol=1e-8)
    yy = np.stack([y, -y], axis=1)
    d = metrics.finite_difference(t, yy)
    assert d.shape == (200, 2)
    np.testing.assert_allclose(d[:, 1], -(6 * t - 2), rtol=1e-8, atol=1e-8)
    with pytest.raises(ValueError):
        metrics.finite_difference(t[:2], y[:2])


def test_step_segments() -> None:
    st = np.array([0, 0, 1, 1, 1, 0, 2])
    assert metrics.step_segments(st) == [(0, 2), (2, 5), (5, 6), (6, 7)]
    assert metrics.step_segments(np.array([1, 1, 1])) == [(0, 3)]
    assert metrics.step_segments(np.array([], dtype=int)) == []


def test_per_step_mean() -> None:
    v = np.array([1.0, 3.0, np.nan, 4.0, 8.0, np.nan])
    out = metrics.per_step_mean(v, [(0, 2), (2, 5), (5, 6)])
    np.testing.assert_allclose(out[:2], [2.0, 6.0])
    assert np.isnan(out[2])


def test_friction_ratio() -> None:
    f = np.array([[10.0, 100.0], [-30.0, 60.0], [5.0, 10.0], [1.0, 20.0], [0.0, 25.0]])
    r = metrics.friction_ratio(f)
    np.testing.assert_allclose(r[[0, 1, 4]], [0.1, 0.5, 0.0])
    assert np.isnan(r[2]) and np.isnan(r[3])  # Fz <= 20 N
    r = metrics.friction_ratio(f, fz_min=5.0)
    assert r[2] == pytest.approx(0.5)


def test_stance_slip() -> None:
    n = 300
    stance = np.repeat([0, 1, 0], 100)
    x = np.concatenate(
        [
            np.full(100, 0.0),  # no slip
            0.4 + np.concatenate([np.zeros(30), np.linspace(0, 0.012, 40), np.full(30, 0.012)]),
            np.full(100, 0.8),
        ]
    )
    loaded = np.ones(n, dtype=bool)
    # unloaded samples (flight / lift-off) with wild positions must be ignored
    x[0:5] = 5.0
    loaded[0:5] = False
    x[290:] = -3.0
    loaded[290:] = False
    slip = metrics.stance_slip(x, metrics.step_segments(stance), loaded)
    np.testing.assert_allclose(slip, [0.0, 0.012, 0.0], atol=1e-15)
    loaded[200:] = False
    slip = metrics.stance_slip(x, metrics.step_segments(stance), loaded)
    assert np.isnan(slip[2])


def test_touchdown_mask() -> None:
    dt = 2.0**-10  # exact binary times
    t = np.arange(1024) * dt
    stance = np.zeros(1024, dtype=int)
    stance[400:700] = 1
    stance[700:] = 0
    m = metrics.touchdown_mask(t, stance, window=30 * dt)
    expected = np.zeros(1024, dtype=bool)
    expected[0:30] = True
    expected[400:430] = True
    expected[700:730] = True
    np.testing.assert_array_equal(m, expected)
    m = metrics.touchdown_mask(t + 5.0, stance)  # default 0.03 s, offset start time
    assert m[0] and m[30] and not m[31] and m[400] and not m[400 + 31]


def _walk_log(slide: float = 0.0, fx: float = 10.0, spike: float = 0.0):
    """Two stances of a synthetic log: foot rolls (or slides by ``slide`` m) under load."""
    n = 400
    t = np.arange(n) * 0.001
    stance = np.where(t < 0.2, 0, 1)
    q = np.zeros((n, 7))
    q[:, 0] = 0.5 * t  # hip moves at 0.5 m/s
    roll = np.linspace(0.0, 0.3, n)  # shank absolute angle: right leg (3, 4), left (5, 6)
    q[:, 3] = roll
    q[:, 5] = roll
    r = 0.01
    # Pure rolling: centre x follows +r * angle; sliding adds a ramp within each stance.
    phase = np.where(t < 0.2, t / 0.2, (t - 0.2) / 0.2)
    foot_x = r * roll + slide * phase
    xy = np.stack([foot_x, np.full(n, r)], axis=1)
    force = np.tile([fx, 200.0], (n, 1))
    force[200:205, 0] = spike  # a touchdown transient just after the stance change
    return {
        "t": t,
        "q": q,
        "stance": stance,
        "force_right": force,
        "force_left": force,
        "foot_right_xy": xy,
        "foot_left_xy": xy,
        "orbit_energy": np.full(n, 0.3),
        "tau": np.full((n, 4), -42.0),
    }


def test_judge_walk_rolling_is_not_slip():
    j = metrics.judge_walk(_walk_log(), mu=0.4, e_des=0.25, foot_radius=0.01, last=0.3)
    assert j["max_slip"] == pytest.approx(0.0, abs=1e-12)
    assert j["steps"] == 1
    assert j["speed"] == pytest.approx(0.5)
    assert j["energy_error"] == pytest.approx(0.05)
    assert j["peak_torque"] == 42.0
    assert j["peak_ratio"] == pytest.approx(10.0 / 200.0)


def test_judge_walk_sees_sliding_and_ignores_touchdown_spikes():
    j = metrics.judge_walk(_walk_log(slide=0.003, spike=190.0), 0.4, 0.3, 0.01, last=0.3)
    assert j["max_slip"] == pytest.approx(0.003, rel=0.02)
    assert j["peak_ratio"] == pytest.approx(0.05)  # the 0.95 spike lies in the 30 ms window
    j = metrics.judge_walk(_walk_log(spike=190.0), 0.4, 0.3, 0.01, last=0.3, window=0.001)
    assert j["peak_ratio"] == pytest.approx(0.95)


def test_contact_onset_mask_marks_30ms_after_each_touchdown():
    t = np.arange(200) * 0.001
    fz = np.zeros(200)
    fz[50:120] = 300.0  # touchdown at 0.050 s, lift-off at 0.120 s
    fz[150:] = 80.0  # second touchdown at 0.150 s
    m = metrics.contact_onset_mask(t, fz, window=0.03)
    assert np.flatnonzero(m).tolist() == list(range(50, 80)) + list(range(150, 180))
