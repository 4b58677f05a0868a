"""The drop landing (planner.drop_slope): its slope law against the mechanics of the collision
it models, its COM height curve against its end conditions and its own derivatives, and the
settings that switch it off leave the walking systems' vectors as they were."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from lipwalk_drake.control import planner_law as pl
from lipwalk_drake.control import swing_law as sl
from lipwalk_drake.lip import GRAVITY

Z0 = 0.61
Q_MAX = 0.2


def _collision_speed_ratio(q: float, L: float, z0: float, c: float) -> tuple[float, float]:
    """A point mass arriving with velocity (1, -q) hits a leg from the foot (L ahead of it) to
    itself, d = (-L, z0) / l; the leg pushes along d until the velocity rises at slope c q:
    (horizontal speed after / before, the impulse along d per unit speed)."""
    ell = math.hypot(L, z0)
    dx, dz = -L / ell, z0 / ell
    p = c * q
    # (-q + lam dz) = p (1 + lam dx)
    lam = (p + q) / (dz - p * dx)
    return 1.0 + lam * dx, lam


def test_the_slope_brings_the_energy_after_the_collision_to_the_target() -> None:
    """For random states, the slope the law returns, put through the collision it models (an
    impulse along the new leg that turns the velocity from slope -q to +c q), leaves the orbit
    energy about the new foot at the target; when the target needs more than q_max the law
    returns q_max and the energy after stays above it; when the LIP step alone reaches it, 0."""
    r = random.Random(20261225)
    inside = capped = none = 0
    for _ in range(3000):
        e, e_t = r.uniform(0.2, 1.5), r.uniform(0.15, 0.6)
        X, L, x_d = r.uniform(0.12, 0.2), r.uniform(0.15, 0.22), r.uniform(0.0, 0.1)
        q = pl.drop_slope(e, X, L, e_t, Z0, GRAVITY, x_d, Q_MAX)
        assert q == pl.drop_slope.py_func(e, X, L, e_t, Z0, GRAVITY, x_d, Q_MAX)
        v2 = 2.0 * e + GRAVITY * X * X / Z0
        e_lip = 0.5 * v2 - GRAVITY * L * L / (2.0 * Z0)  # the energy with no collision
        if e_lip <= e_t:
            assert q == 0.0
            none += 1
            continue
        assert 0.0 < q <= Q_MAX
        ratio, lam = _collision_speed_ratio(q, L, Z0, (X - x_d) / L)
        assert lam > 0.0  # the leg pushes; it cannot pull on the ground
        e_after = 0.5 * v2 * ratio * ratio - GRAVITY * L * L / (2.0 * Z0)
        if q < Q_MAX:
            assert e_after == pytest.approx(e_t, abs=1e-9)
            inside += 1
        else:
            assert e_after >= e_t - 1e-9
            capped += 1
    assert min(inside, capped, none) > 100  # every branch was exercised


def _targets(x: float, plan: np.ndarray, z0: float = Z0) -> tuple[float, float, float]:
    """The height row (target, d/dx, d2/dx2) of the swing kernel's drop curve with the COM at x
    in S."""
    out = np.zeros(sl.TARGETS_SIZE)
    sl._height_targets(x, plan, z0, plan[pl.S_DROP_Q], out)
    return out[0 + 1], out[12 + 1], out[16 + 1]


def _plan(**fields: float) -> np.ndarray:
    p = np.zeros(pl.PLAN_STATE_SIZE)
    for k, v in fields.items():
        p[getattr(pl, k)] = v
    return p


def test_the_descent_starts_flat_and_reaches_the_trigger_at_slope_minus_q() -> None:
    plan = _plan(S_DROP=1.0, S_DROP_X=0.03, S_X_STEP=0.19, S_DROP_Q=0.15)
    z, z1, _ = _targets(0.03, plan)
    assert z == pytest.approx(Z0) and z1 == pytest.approx(0.0)
    z, z1, _ = _targets(0.19, plan)
    assert z1 == pytest.approx(-0.15)
    assert z == pytest.approx(Z0 - 0.15 * (0.19 - 0.03) / 2.0)
    assert _targets(-0.05, plan) == pytest.approx((Z0, 0.0, 0.0))  # before x_d: flat


def test_the_rise_starts_at_the_touchdown_height_and_ends_flat_at_z0_over_the_foot() -> None:
    plan = _plan(S_RISE=1.0, S_X_TD=-0.2, S_Z_TD=Z0 - 0.02)
    z, z1, _ = _targets(-0.2 + 1e-9, plan)
    assert z == pytest.approx(Z0 - 0.02)
    assert z1 == pytest.approx(2.0 * 0.02 / 0.2)  # rising at 2 d / |x_td|
    z, z1, _ = _targets(0.0, plan)
    assert z == pytest.approx(Z0) and z1 == pytest.approx(0.0)
    assert _targets(0.1, plan) == pytest.approx((Z0, 0.0, 0.0))


@pytest.mark.parametrize(
    "fields",
    [
        {"S_DROP": 1.0, "S_DROP_X": 0.02, "S_X_STEP": 0.18, "S_DROP_Q": 0.2},
        {"S_RISE": 1.0, "S_X_TD": -0.21, "S_Z_TD": Z0 - 0.025},
    ],
)
def test_the_slope_terms_are_the_curves_derivatives(fields: dict) -> None:
    """d/dx and d2/dx2 (the terms the controller's Jacobian and drift use) are the curve's
    finite differences."""
    plan = _plan(**fields)
    h = 1e-5
    for x in np.linspace(-0.2, 0.18, 23):
        z, z1, z2 = _targets(x, plan)
        zp, zm = _targets(x + h, plan)[0], _targets(x - h, plan)[0]
        assert z1 == pytest.approx((zp - zm) / (2 * h), abs=1e-6)
        z1p, z1m = _targets(x + h, plan)[1], _targets(x - h, plan)[1]
        assert z2 == pytest.approx((z1p - z1m) / (2 * h), abs=1e-4)


def test_on_by_default_and_nan_in_both_kernels_where_it_is_off() -> None:
    """planner.drop_slope is 0.2 by default; where it is off (the paper's mu = 0.4 floor, see
    the next test) both kernels' settings hold NaN, so the planner never sets its flags."""
    from lipwalk_drake.control_config import walking_config
    from lipwalk_drake.scenario import load_scenario
    from lipwalk_drake.systems.planner import _kernel_settings as planner_settings
    from lipwalk_drake.systems.swing_source import _kernel_settings as swing_settings

    sc = load_scenario("paper_edes05")
    assert sc.planner.drop_slope == 0.2
    for mu, on in ((0.4, False), (0.8, True)):
        cfg = walking_config(sc.planner, sc.swing, sc.controller, mu)
        prm = swing_settings(
            cfg.swing, cfg.lip, cfg.height_target, cfg.planner.catch_time, cfg.planner.drop_slope
        )
        assert math.isnan(prm[sl.P_DROP]) != on
        p = planner_settings(cfg.planner, cfg.swing, cfg.lip, 38.9, 0.001, cfg.swing_accel)
        assert math.isnan(p[pl.P_DROP]) != on


def test_used_only_on_floors_with_more_friction_than_the_plan_counts_on() -> None:
    """The drop's collision thrusts along the landing leg at the LIP touchdown's own ratio
    L / z0 while the ground stops the landing foot: at mu <= mu_plan (min(mu, mu_design)) the
    plan has no friction left for it, and walking_config switches it off."""
    from lipwalk_drake.scenario import load_scenario, walking_config_of

    for mu, on in ((0.35, False), (0.4, False), (0.41, True), (0.8, True)):
        sc = load_scenario("paper_edes05", ["planner.drop_slope=0.2", f"contact.mu={mu}"])
        assert (walking_config_of(sc).planner.drop_slope == 0.2) == on, mu
        assert on or walking_config_of(sc).planner.drop_slope is None
    hip = load_scenario(
        "paper_edes05", ["planner.drop_slope=0.2", "contact.mu=0.8", "controller.height_task=hip"]
    )
    assert walking_config_of(hip).planner.drop_slope is None


def test_a_bad_slope_is_rejected_with_its_field() -> None:
    from lipwalk_drake.scenario import load_scenario

    with pytest.raises(ValueError, match="planner.drop_slope"):
        load_scenario("paper_edes05", ["planner.drop_slope=-0.1"])


def test_inside_the_weight_transfer_the_com_goes_on_along_its_landing_path() -> None:
    """After a drop touchdown the rise waits for the weight transfer (the landing foot comes to
    rest before the new leg thrusts): until then the target continues the landing's line."""
    plan = _plan(S_RISE=1.0, S_HOLD=1.0, S_X_TD=-0.2, S_Z_TD=Z0 - 0.02, S_TD_SLOPE=-0.2)
    for x in (-0.2, -0.18, -0.15):
        z, z1, z2 = _targets(x, plan)
        assert z == pytest.approx(Z0 - 0.02 - 0.2 * (x + 0.2))
        assert (z1, z2) == pytest.approx((-0.2, 0.0))
    plan[pl.S_HOLD] = 0.0  # transfer over: the rise from where it ended
    assert _targets(0.0, plan) == pytest.approx((Z0, 0.0, 0.0))
