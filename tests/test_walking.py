"""System level: whole 8 s runs of the paper scenarios, judged from their logs alone.

The judging code (lipwalk_drake.metrics.judge_walk and the checks below) recomputes energy, slip
and friction ratio from positions and contact forces; it shares nothing with the controller.
Known failures are marked ``xfail(strict=True)`` with the measured reason: if one starts to pass,
the suite says so.
"""

import numpy as np
import pytest

from lipwalk_drake import metrics, model
from lipwalk_drake.scenario import load_scenario
from lipwalk_drake.simulate import run

pytestmark = pytest.mark.slow

BACKWARD = "pushes=[{force_x: -100.0, force_z: 0.0, start: 2.5, duration: 0.1}]"
HYDRO = "plant.contact_model=hydroelastic"
CASES = {
    "edes0": ("paper_edes0", []),
    "edes05": ("paper_edes05", []),
    "edes0_backward": ("paper_edes0", [BACKWARD]),
    "edes05_backward": ("paper_edes05", [BACKWARD]),
    "edes0_hydro": ("paper_edes0", [HYDRO]),
    "edes05_hydro": ("paper_edes05", [HYDRO]),
    "edes0_hydro_backward": ("paper_edes0", [HYDRO, BACKWARD]),
    "edes05_hydro_backward": ("paper_edes05", [HYDRO, BACKWARD]),
    # The paper's push +-10 %: how robust the 100 N result is.
    "edes05_push90": ("paper_edes05", ["pushes=[{force_x: 90.0, start: 2.5, duration: 0.1}]"]),
    "edes05_push110": ("paper_edes05", ["pushes=[{force_x: 110.0, start: 2.5, duration: 0.1}]"]),
}
# Measured on this implementation (see README, "Walking results"): the eight paper cases and
# the -10 % push meet every target; the +10 % push slides within the slide target but touches
# the cone. A case that fails gets a strict xfail here with its measured reason, as
# (case, target): reason.
KNOWN: dict[tuple[str, str], str] = {
    ("edes05_push110", "friction"): (
        "the +10 % push sits at the cone's edge: |Fx| reaches mu Fz (slide 1.5 mm, inside the "
        "2 mm target) since controller.feasibility beta_qp makes every infeasible command "
        "feasible (2026-12-24). Over 104-116 N in 2 N steps the friction and slide targets both "
        "hold at 106, 108, 112, 114 N (before: 106, 108, 110 N), docs/history.md"
    ),
}

_cache: dict = {}


def _run(case: str):
    if case not in _cache:
        name, overrides = CASES[case]
        scenario = load_scenario(name, [*overrides, "output.meshcat=false"])
        _cache[case] = run(scenario, progress=False)
    return _cache[case]


def _judge(case: str) -> dict:
    r = _run(case)
    s = r.scenario
    return metrics.judge_walk(r.arrays, s.contact.mu, s.planner.e_des, model.FOOT_RADIUS)


def _params(target: str):
    out = []
    for case in CASES:
        reason = KNOWN.get((case, target))
        marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
        out.append(pytest.param(case, marks=marks, id=case))
    return out


@pytest.mark.parametrize("case", _params("walk"))
def test_walks_8_s_without_falling(case):
    r = _run(case)
    a = r.arrays
    assert not r.fell, f"fell at {r.fall_time} s ({r.fall_cause})"
    assert a["t"][-1] == pytest.approx(8.0)
    lower_foot = np.minimum(a["foot_left_xy"][:, 1], a["foot_right_xy"][:, 1])
    assert np.min(a["hip_xy"][:, 1] - lower_foot) >= 0.6
    assert metrics.judge_walk(a, 0.4, 0.0, model.FOOT_RADIUS)["steps"] >= 10
    # Every step moves forward: each new stance foot lands ahead of the previous one.
    xs = [s["stance_foot_x"] for s in r.steps]
    assert np.all(np.diff(xs) > 0)


@pytest.mark.parametrize("case", _params("energy"))
def test_tracks_orbit_energy_over_the_last_3_s(case):
    j = _judge(case)
    assert len(j["energy_steps"]) >= 3
    assert abs(j["energy_error"]) <= 0.15, j["energy_steps"]


@pytest.mark.parametrize("case", _params("friction"))
def test_stance_foot_stays_inside_the_friction_cone(case):
    """Strictly inside: with exact Coulomb friction (sap) |Fx|/Fz can never exceed mu, it sits
    at mu while the foot slides, so the margin of 0.5 % tells sticking from sliding."""
    j = _judge(case)
    assert j["peak_ratio"] < 0.995 * _run(case).scenario.contact.mu


@pytest.mark.parametrize("case", _params("slip"))
def test_stance_foot_does_not_slide(case):
    assert _judge(case)["max_slip"] < 0.002


@pytest.mark.parametrize("case", _params("torque"))
def test_torques_within_limits(case):
    r = _run(case)
    assert _judge(case)["peak_torque"] <= r.scenario.controller.torque_limit + 1e-9


def test_higher_energy_walks_faster():
    slow = _judge("edes0")["speed"]
    fast = _judge("edes05")["speed"]
    assert fast > slow + 0.2, (slow, fast)
    # The LIP relation: E = v^2/2 at mid-stance, so the faster gait's speed grows with E_des.
    assert fast > 0.8


@pytest.mark.parametrize("name", ["paper_edes0", "paper_edes05"])
def test_paper_mode_falls_within_a_fifth_of_a_second(name):
    """Eq (36) taken literally leaves the unactuated torso row unbalanced (README)."""
    scenario = load_scenario(name, ["controller.mode=paper", "output.meshcat=false"])
    r = run(scenario, progress=False)
    assert r.fell
    assert r.fall_time < 0.2
    assert r.fall_cause == "torso_pitch"
    assert np.max(np.abs(r.arrays["tau"])) == pytest.approx(scenario.controller.torque_limit)


@pytest.mark.parametrize("mu", [0.6, 1.0])
def test_more_friction_walks_with_more_margin(mu):
    """Issue 11 / 14 item 5: a floor with more friction than the plan counts on
    (planner.mu_design) walks the paper's push case meeting every target, and the margin to
    the floor's cone, 1 - max |Fx| / (mu Fz), is larger than on the paper's mu = 0.4 floor.
    (The drop landing spends friction beyond mu_design there, so |Fx|/Fz itself may pass it:
    0.50 at mu 0.6, 0.64 at mu 1.0; before the drop landing this test asked |Fx|/Fz <=
    mu_design.)"""
    scenario = load_scenario("paper_edes05", [f"contact.mu={mu}", "output.meshcat=false"])
    r = run(scenario, progress=False)
    assert not r.fell, f"fell at {r.fall_time} s ({r.fall_cause})"
    j = metrics.judge_walk(r.arrays, mu, scenario.planner.e_des, model.FOOT_RADIUS)
    assert abs(j["energy_error"]) <= 0.15, j["energy_steps"]
    assert j["max_slip"] < 0.002
    assert j["peak_torque"] <= scenario.controller.torque_limit + 1e-9
    base = _judge("edes05")  # the same push on the paper's floor
    assert 1.0 - j["peak_ratio"] / mu > 1.0 - base["peak_ratio"] / 0.4, j["peak_ratio"]


def test_catch_step_recovers_an_early_backward_push():
    """Issue 11: a 100 N x 0.1 s backward push early in a step at E_des = 0 (2.217 s, phase 0.1
    of the step from 2.16 s) leaves the COM behind the stance foot with negative orbit energy:
    it can never reach the forward trigger. With planner.catch_step the swing foot steps behind
    it and the robot walks on meeting every target; without it the robot falls backward."""
    push = "pushes=[{force_x: -100.0, force_z: 0.0, start: 2.217, duration: 0.1}]"
    common = [push, "duration=5.5", "output.meshcat=false"]
    scenario = load_scenario("paper_edes0", common)
    r = run(scenario, progress=False)
    assert not r.fell, f"fell at {r.fall_time} s ({r.fall_cause})"
    j = metrics.judge_walk(r.arrays, scenario.contact.mu, scenario.planner.e_des, model.FOOT_RADIUS)
    assert j["max_slip"] < 0.002
    assert j["peak_ratio"] <= scenario.contact.mu, j["peak_ratio"]
    assert j["peak_torque"] <= scenario.controller.torque_limit + 1e-9
    off = run(load_scenario("paper_edes0", [*common, "planner.catch_step=false"]), progress=False)
    assert off.fell


def test_drop_landing_recovers_a_late_forward_push_on_a_high_friction_floor():
    """Issue 11: on a mu = 0.8 floor a 100 N x 0.1 s forward push late in a step (2.32 s, phase
    0.85 of the step from 2.03 s) raises the orbit energy beyond what the longest step and the
    closest trigger can remove, and the gait runs away. With planner.drop_slope the COM
    descends into the next landing and the new leg's collision takes the excess: the robot
    walks on meeting every target; without it it falls."""
    push = "pushes=[{force_x: 100.0, force_z: 0.0, start: 2.32, duration: 0.1}]"
    common = ["contact.mu=0.8", push, "output.meshcat=false"]
    scenario = load_scenario("paper_edes05", [*common, "planner.drop_slope=0.2"])
    r = run(scenario, progress=False)
    assert not r.fell, f"fell at {r.fall_time} s ({r.fall_cause})"
    j = metrics.judge_walk(r.arrays, scenario.contact.mu, scenario.planner.e_des, model.FOOT_RADIUS)
    assert abs(j["energy_error"]) <= 0.15, j["energy_steps"]
    assert j["max_slip"] < 0.002
    assert j["peak_ratio"] <= scenario.contact.mu, j["peak_ratio"]
    assert j["peak_torque"] <= scenario.controller.torque_limit + 1e-9
    off = run(load_scenario("paper_edes05", [*common, "planner.drop_slope=null"]), progress=False)
    assert off.fell
