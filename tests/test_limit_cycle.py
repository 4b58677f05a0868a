"""Limit-cycle analysis: initial conditions, the mid-stance section, the return-map fit, the
LIP's own prediction, and a short walk from two initial conditions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lipwalk_drake import lip, model
from lipwalk_drake.analysis import limit_cycle as lc


def test_rigid_rotation_moves_the_hip_and_not_the_stance_foot():
    q = model.table2_positions()
    v = lc.rigid_rotation_velocity(q, 0.4)
    h = 1e-6
    feet_v = (model.foot_points(q + h * v) - model.foot_points(q - h * v)) / (2 * h)
    stance = int(np.argmin(model.foot_points(q)[:, 1]))
    assert feet_v[stance] == pytest.approx([0.0, 0.0], abs=1e-6)
    assert v[model.Q_X] == pytest.approx(0.4)
    assert np.all(v[3:] == 0.0)  # no joint moves


def _two_stances():
    t = np.arange(0.0, 1.0, 0.001)
    stance = np.where(t < 0.5, 0, 1).astype(np.int8)
    foot = np.where(t < 0.5, 0.2, 0.6)
    return {
        "t": t,
        "stance": stance,
        "stance_foot_x": foot,
        "hip_xy": np.column_stack([0.8 * t, np.full_like(t, 0.75)]),
        "v": np.tile([0.8, 0, 0, 0, 0, 0, 0], (len(t), 1)),
        "planner_energy": np.where(t < 0.5, 0.3, 0.35),
        "orbit_energy": np.full_like(t, np.nan),
    }


def test_crossings_at_mid_stance():
    c = lc.crossings(_two_stances(), "hip")
    # hip at 0.8 t passes the foot at 0.2 m at t = 0.25 s and the one at 0.6 m at t = 0.75 s
    assert c["t"] == pytest.approx([0.25, 0.75], abs=1e-6)
    assert c["energy"] == pytest.approx([0.3, 0.35])
    assert math.isnan(c["length"][0]) and c["length"][1] == pytest.approx(0.4)
    assert c["period"][1] == pytest.approx(0.5, abs=1e-6)


def test_fit_return_map_recovers_a_known_slope():
    e_star, lam = 0.5, 0.4
    e = [0.2]
    for _ in range(6):
        e.append(e_star + lam * (e[-1] - e_star))
    e = np.array(e) + np.array([0, 1e-4, -1e-4, 2e-4, 0, -2e-4, 1e-4])  # small noise
    fit, n = lc.fit_return_map(e[:-1], e[1:], e_star, min_dev=0.001)
    assert fit == pytest.approx(lam, abs=0.02) and n >= 4
    # outside the window (the clamped region of the map) the pairs are left out
    _, n_win = lc.fit_return_map(e[:-1], e[1:], e_star, min_dev=0.001, window=(-0.1, 0.1))
    assert n_win == n - 2


@pytest.fixture(scope="module")
def scenario():
    from lipwalk_drake.scenario import load_scenario

    return load_scenario("paper_edes05", ["output.meshcat=false", "pushes=[]"])


def test_lip_prediction_is_the_deadbeat_cycle(scenario):
    from lipwalk_drake.scenario import walking_config_of

    cfg = walking_config_of(scenario)
    g = cfg.lip
    p = lc.lip_prediction(scenario)
    target = max(scenario.planner.e_des, cfg.planner.e_floor)
    # unclamped eq (18): E+ = E_des whatever E, so the fixed point is E_des, slope 0,
    # L_des = X (foot-to-foot 2X) and the period is eq (45) from -X to X.
    assert p["energy"] == pytest.approx(target)
    assert p["lambda"] == pytest.approx(0.0, abs=1e-6)
    assert p["length"] == pytest.approx(2 * g.X)
    tc = math.sqrt(g.z0 / lip.GRAVITY)
    v = math.sqrt(2 * target + lip.GRAVITY * g.X**2 / g.z0)
    assert p["period"] == pytest.approx(tc * math.log((g.X + tc * v) / (-g.X + tc * v)))


@pytest.mark.slow
def test_walks_converge_to_one_stable_cycle(scenario, tmp_path):
    result = lc.run_limit_cycle(
        scenario, [0.0, 0.5], tmp_path, duration=5.0, workers=2, progress=False
    )
    assert not any(w["fell"] for w in result.walks)
    target = lc.lip_prediction(scenario)["target"]
    assert abs(result.fixed_point["energy"] - target) <= 0.05
    assert all(c <= 6 for c in result.convergence_steps)  # NaN (never) fails too
    assert abs(result.eigenvalue) < 1.0  # a stable cycle
    assert result.spread["period"] < 0.03
    assert (tmp_path / "limit_cycle.md").is_file() and (tmp_path / "limit_cycle.png").is_file()
    assert "return-map eigenvalue" in (tmp_path / "limit_cycle.md").read_text()
