"""Each walking LeafSystem alone (issue 12 item 5): its inputs fixed with FixValue on the named
ports, its outputs and discrete updates checked against values computed by hand here.

Configurations are chosen so that the hand computation is short: straight legs (knee 0) and an
upright torso, where the foot points, the whole-body COM and the gravity torques have closed
forms in the link angles (Table 1: links 0.4 m, 5.024 kg, COM 0.2 m from the proximal joint;
torso 18.84 kg, COM 0.1 m above the hip; g = 9.81 m/s^2). Positive joint angles swing the
distal end toward -x (lipwalk_drake.model). Frames: world W (x forward, z up) and the
stance-foot frame S (origin at the stance foot point, axes parallel to W).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lipwalk_drake.scenario import load_scenario, walking_config_of
from lipwalk_drake.systems.controller import TaskSpaceController
from lipwalk_drake.systems.planner import LipFootPlacementPlanner, initial_state
from lipwalk_drake.systems.ports import TASK_TARGETS_SIZE, PlanState, TaskTargets
from lipwalk_drake.systems.swing_source import SwingTrajectorySource

DT = 0.001  # s, the plant's time step (the planner's and controller's update period)
G = 9.81  # m/s^2
M_LINK, M_TORSO = 5.024, 18.84  # kg
M_TOTAL = M_TORSO + 4 * M_LINK  # 38.936 kg
L = 0.4  # m, thigh and shank


@pytest.fixture(scope="module")
def plant(plant_and_context):
    return plant_and_context[0]


def _cfg(mode: str, *overrides: str):
    """The walking settings of paper_edes05 in ``mode`` (paper values substituted in "paper")."""
    return walking_config_of(
        load_scenario(
            "paper_edes05", [f"controller.mode={mode}", "output.meshcat=false", *overrides]
        )
    )


def _q(x_hip: float, z_hip: float, hip_r: float, hip_l: float) -> np.ndarray:
    """Plant positions: torso upright, both knees straight, thighs at hip_r, hip_l [rad]."""
    return np.array([x_hip, z_hip, 0.0, hip_r, 0.0, hip_l, 0.0])


def _foot(x_hip: float, z_hip: float, hip: float) -> tuple[float, float]:
    """World x, z of the foot point of a straight leg at thigh angle ``hip`` (upright torso)."""
    return x_hip - 2 * L * math.sin(hip), z_hip - 2 * L * math.cos(hip)


def _com_x(x_hip: float, hip_r: float, hip_l: float) -> float:
    """Whole-body COM x [m] for straight legs and an upright torso: each leg's thigh and shank
    COMs are 0.2 m and 0.6 m along the leg from the hip."""
    return x_hip - M_LINK * 0.8 * (math.sin(hip_r) + math.sin(hip_l)) / M_TOTAL


def _plan_state(cfg, **fields: float) -> np.ndarray:
    s = initial_state(_q(0.0, 0.8, 0.0, 0.0), cfg.planner, cfg.lip)
    p = PlanState(s)
    p.t_touchdown = -1.0
    p.transfer_hold = 0.0
    p.swing_lag = 0.0
    p.swing_rate = 1.0
    for k, v in fields.items():
        setattr(p, k, v)
    return s


# --- planner -------------------------------------------------------------------------------------


def _planner(plant, cfg, s: np.ndarray, q: np.ndarray, v: np.ndarray, forces, t: float = 1.25):
    planner = LipFootPlacementPlanner(
        plant, cfg.planner, cfg.swing, cfg.lip, q, DT, cfg.swing_accel
    )
    ctx = planner.CreateDefaultContext()
    ctx.SetTime(t)
    ctx.get_mutable_discrete_state_vector().SetFromVector(s)
    planner.GetInputPort("plant_state").FixValue(ctx, np.concatenate([q, v]))
    planner.GetInputPort("foot_forces_W").FixValue(ctx, np.asarray(forces, dtype=float))
    return planner, ctx


def _update(planner, ctx) -> PlanState:
    return PlanState(planner.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).CopyToVector())


@pytest.mark.parametrize("ahead", [True, False])
def test_planner_switches_stance_when_the_hip_reaches_the_trigger(plant, ahead):
    """Paper planner (hip LIP point, position switch): once x = x_hip - foot_x reaches X the
    stance flips to the other leg, whose foot point becomes the stance foot, the step count
    increments and the new stance starts at x_start = -(distance from the new foot to the hip);
    just short of X nothing switches."""
    g = _cfg("paper")
    X = 0.5 * 0.4 * 0.75  # eq (11): 0.5 mu H
    assert g.lip.X == pytest.approx(X, rel=1e-12)
    # right (stance) foot behind the hip by exactly X (+-1 mm), left foot 0.2 m ahead
    d = X + (1e-3 if ahead else -1e-3)
    hip_r, hip_l = math.asin(d / (2 * L)), -math.asin(0.2 / (2 * L))
    xh, zh = 1.0, 0.8 * math.cos(hip_r)
    q = _q(xh, zh, hip_r, hip_l)
    fr, fl = _foot(xh, zh, hip_r), _foot(xh, zh, hip_l)
    s = _plan_state(
        g, stance=0, foot_x_W=fr[0], foot_z_W=fr[1], steps=3, L_des=0.2, X_step=X, t_touchdown=0.7
    )
    planner, ctx = _planner(plant, g, s, q, np.zeros(7), [0.0, 300.0, 0.0, 80.0])
    new = _update(planner, ctx)
    if not ahead:
        assert (new.stance, new.steps, new.foot_x_W) == (0, 3, PlanState(s).foot_x_W)
        return
    assert new.stance == 1 and new.steps == 4
    assert new.foot_x_W == pytest.approx(xh + 0.2, abs=1e-12)
    assert new.foot_z_W == pytest.approx(fl[1], abs=1e-12)
    assert new.t_touchdown == 1.25
    assert new.x_start_S == pytest.approx(-0.2, abs=1e-12)
    assert new.L_prev == 0.2  # paper: L' = the L_des the step was planned with
    assert new.swing_x0_S == pytest.approx(-(d + 0.2), abs=1e-12)  # old foot in new S
    assert new.swing_y0_S == pytest.approx(fr[1] - fl[1], abs=1e-12)


@pytest.mark.parametrize(
    "xd, case", [(0.85, "eq15"), (1.3, "clamp_hi"), (0.62, "clamp_lo"), (0.2, "b<=0")]
)
def test_planner_foot_placement_is_eq15_clamped_by_eq18(plant, xd, case):
    """L_des = sqrt(2 y0/g (E - E_des) + X^2) (eq 15), clamped to [0.6 X, 1.6 X] (eq 18), with
    E = xd^2/2 - g x^2/(2 y0) (eq 3) of the hip about the stance foot, y0 = H = 0.75 m, E_des
    from the desired_orbit_energy input; the trigger stays X (no adaptive trigger)."""
    g = _cfg("paper")
    y0, X, e_des = 0.75, 0.5 * 0.4 * 0.75, 0.3
    assert (g.lip.lo, g.lip.hi, g.lip.z0) == (0.6, 1.6, 0.75)
    x = 0.04  # hip 4 cm ahead of the right foot
    hip_r = math.asin(x / (2 * L))
    xh, zh = 2.0, 0.8 * math.cos(hip_r)
    q = _q(xh, zh, hip_r, -0.2)
    v = np.zeros(7)
    v[0] = xd
    fr = _foot(xh, zh, hip_r)
    s = _plan_state(g, stance=0, foot_x_W=fr[0], foot_z_W=fr[1], x_start_S=-0.15, X_step=X)
    planner, ctx = _planner(plant, g, s, q, v, [0.0, 380.0, 0.0, 0.0])
    planner.GetInputPort("desired_orbit_energy").FixValue(ctx, [e_des])
    new = _update(planner, ctx)
    E = 0.5 * xd * xd - 0.5 * G / y0 * x * x
    b = 2 * y0 / G * (E - e_des) + X * X
    L_hand = {
        "eq15": math.sqrt(b) if b > 0 else None,
        "clamp_hi": 1.6 * X,
        "clamp_lo": 0.6 * X,
        "b<=0": 0.6 * X,
    }[case]
    if case == "eq15":
        assert 0.6 * X < L_hand < 1.6 * X
    if case == "clamp_lo":
        assert 0 < b < (0.6 * X) ** 2
    if case == "b<=0":
        assert b <= 0
    assert new.stance == 0 and new.steps == PlanState(s).steps
    assert new.L_des == pytest.approx(L_hand, rel=1e-12)
    assert new.X_step == pytest.approx(X, rel=1e-12)
    assert new.E_plan == pytest.approx(E, rel=1e-12, abs=1e-15)
    # the outputs read the state as it is in the context (before the update)
    assert planner.GetOutputPort("step_lengths").Eval(ctx)[1] == PlanState(s).L_des
    e_out = planner.GetOutputPort("orbit_energy").Eval(ctx)[0]
    assert e_out == pytest.approx(E, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("fz_swing", [80.0, 40.0])
def test_planner_touchdown_switch_needs_the_swing_foots_normal_force(plant, fz_swing):
    """Completed planner (COM LIP point, touchdown switch): with the COM past 0.9 X_step, the
    stance switches when the swing foot's normal force exceeds touchdown_force (50 N), not
    below it. The new stance's x_start is the COM relative to the new foot, L' = -x_start; the
    weight transfer starts (transfer_hold = 1) and the swing phase is reset."""
    g = _cfg("completed")
    pl = g.planner
    assert (pl.switch, g.lip.point, pl.touchdown_force, pl.touchdown_min_ratio) == (
        "touchdown",
        "com",
        50.0,
        0.9,
    )
    a = 0.3  # right thigh behind, left thigh ahead: both feet on the same level
    xh, zh = 0.5, 2 * L * math.cos(a)
    q = _q(xh, zh, a, -a)
    fr, fl = _foot(xh, zh, a), _foot(xh, zh, -a)
    x = _com_x(xh, a, -a) - fr[0]  # = 0.8 sin a: the COM is over the hip here
    X_step = 0.2
    assert x >= 0.9 * X_step
    s = _plan_state(
        g, stance=0, foot_x_W=fr[0], foot_z_W=fr[1], steps=7, X_step=X_step, x_start_S=-0.18
    )
    planner, ctx = _planner(plant, g, s, q, np.zeros(7), [0.0, 330.0, 0.0, fz_swing], t=2.0)
    new = _update(planner, ctx)
    if fz_swing < 50.0:
        assert (new.stance, new.steps) == (0, 7)
        return
    assert (new.stance, new.steps, new.t_touchdown) == (1, 8, 2.0)
    assert new.foot_x_W == pytest.approx(fl[0], abs=1e-12)
    x_new = _com_x(xh, a, -a) - fl[0]
    assert new.x_start_S == pytest.approx(x_new, abs=1e-12)
    assert new.L_prev == pytest.approx(-x_new, abs=1e-12)
    assert new.swing_x0_S == pytest.approx(fr[0] - fl[0], abs=1e-12)
    assert new.transfer_hold == 1.0 and new.stance_fz == fz_swing
    assert (new.swing_lag, new.swing_rate) == (0.0, 1.0)


@pytest.mark.parametrize("x_sw, binds", [(0.20, True), (0.30, False), (0.20, None)])
def test_planner_replan_after_a_push_is_bounded_by_the_swing_foots_reach(plant, x_sw, binds):
    """Completed planner, hip as LIP point (x, xdot by hand), past the freeze phase: the energy
    moved by more than replan_energy since the plan (a push), so L_des is re-planned by eq (15)
    for the same trigger -- but (planner.reachable_replan) only as far as the swing foot, at
    x_sw in S moving with the hip (straight legs, joints at rest), can get and stop, bang-bang
    at a = 150 N m * 0.8 m / 2.145 kg m^2, in the time the hip takes to reach X_step.
    ``binds`` None: reachable_replan off, nothing is re-planned (L_des stays)."""
    over = ["planner.lip_point=hip"] + (
        [] if binds is not None else ["planner.reachable_replan=false"]
    )
    c = _cfg("completed", *over)
    y0, X, X_step, e_des = 0.75, 0.5 * 0.4 * 0.75, 0.15, 0.5
    assert (c.lip.z0, c.lip.X, c.lip.hi) == (y0, pytest.approx(X, rel=1e-12), 1.6)
    x, xd = 0.05, 1.2  # hip 5 cm ahead of the right (stance) foot, at 1.2 m/s
    hip_r, hip_l = math.asin(x / (2 * L)), -math.asin((x_sw - x) / (2 * L))
    xh, zh = 2.0, 0.8 * math.cos(hip_r)
    q = _q(xh, zh, hip_r, hip_l)
    v = np.zeros(7)
    v[0] = xd
    fr = _foot(xh, zh, hip_r)
    s = _plan_state(
        c, stance=0, foot_x_W=fr[0], foot_z_W=fr[1], x_start_S=-0.15, X_step=X_step,
        L_des=0.15, E_plan=0.1, t_touchdown=1.0,
    )  # fmt: skip
    planner, ctx = _planner(plant, c, s, q, v, [0.0, 380.0, 0.0, 0.0])
    planner.GetInputPort("desired_orbit_energy").FixValue(ctx, [e_des])
    new = _update(planner, ctx)
    E = 0.5 * xd * xd - 0.5 * G / y0 * x * x
    L_law = math.sqrt(2 * y0 / G * (E - e_des) + X_step * X_step)
    assert 0.15 < L_law < 1.6 * X  # eq (15) inside the clamps
    # time for the hip LIP to get from x to X_step, by bisection on its closed form
    tc = math.sqrt(y0 / G)
    lo_t, hi_t = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo_t + hi_t)
        pos = x * math.cosh(mid / tc) + tc * xd * math.sinh(mid / tc)
        lo_t, hi_t = (mid, hi_t) if pos < X_step else (lo_t, mid)
    t_rem = lo_t
    a = 150.0 * 0.8 / (2 * 0.06766 + 5.024 * (0.2**2 + 0.6**2))
    t1 = 0.5 * (t_rem - xd / a)  # accelerate, then brake to rest at t_rem
    reach = x_sw + xd * t1 + 0.5 * a * t1 * t1 + 0.5 * (xd + a * t1) ** 2 / a
    expected = L_law if binds is None else min(L_law, reach - X_step)
    if binds is None:  # reachable_replan off: nothing is re-planned after the freeze
        expected = 0.15
    if binds:
        assert reach - X_step < L_law
    elif binds is False:
        assert reach - X_step > L_law
    assert new.stance == 0 and new.X_step == X_step
    assert new.L_des == pytest.approx(expected, rel=1e-9)
    assert new.E_plan == pytest.approx(E if binds is not None else 0.1, rel=1e-12)


# --- swing trajectory source ---------------------------------------------------------------------


def _swing(plant, cfg, s: np.ndarray, q: np.ndarray, v: np.ndarray, t: float = 1.0):
    src = SwingTrajectorySource(
        plant, cfg.swing, cfg.lip, cfg.height_target, cfg.planner.catch_time
    )
    ctx = src.CreateDefaultContext()
    ctx.SetTime(t)
    src.GetInputPort("plant_state").FixValue(ctx, np.concatenate([q, v]))
    src.GetInputPort("planner_state").FixValue(ctx, s)
    return src, ctx


@pytest.mark.parametrize("x", [-0.06, 0.075])  # before and after mid-stance (x = 0)
def test_swing_source_follows_the_paper_curve_eqs27_28(plant, x):
    """Paper swing curve of the hip position x in S: x <= 0: x_sw = (L' + X) sin(pi x/(2L')),
    y_sw = h/2 (1 + cos(pi x/L')); x > 0 the same with X, L_des; time derivatives by the chain
    rule with xdot and the LIP's xddot = g x / H. Posture targets: theta = 0, y_hip = H."""
    g = _cfg("paper")
    X, H, h = 0.5 * 0.4 * 0.75, 0.75, 0.03
    assert g.swing.clearance == h
    Lp, Ld, xd = 0.13, 0.17, 0.45
    hip_r = math.asin(x / (2 * L))  # x = x_hip - foot_x = 0.8 sin(hip_r)
    xh, zh = 3.0, 0.8 * math.cos(hip_r)
    q = _q(xh, zh, hip_r, 0.1)
    v = np.zeros(7)
    v[0] = xd
    fr = _foot(xh, zh, hip_r)
    s = _plan_state(g, stance=0, foot_x_W=fr[0], foot_z_W=fr[1], L_prev=Lp, L_des=Ld, X_step=X)
    src, ctx = _swing(plant, g, s, q, v)
    r = TaskTargets(src.GetOutputPort("targets").Eval(ctx))
    span, amp = (Lp, Lp + X) if x <= 0 else (X, Ld + X)
    kx, ky = math.pi / (2 * span), math.pi / span
    xw, xw1, xw2 = (
        amp * math.sin(kx * x),
        amp * kx * math.cos(kx * x),
        -amp * kx**2 * math.sin(kx * x),
    )
    yw = h / 2 * (1 + math.cos(ky * x))
    yw1, yw2 = -h / 2 * ky * math.sin(ky * x), -h / 2 * ky**2 * math.cos(ky * x)
    xdd = G * x / H
    expect = TaskTargets(np.zeros(TASK_TARGETS_SIZE))
    expect.P_des = [0.0, H, xw, yw]
    expect.Pdot_des = [0.0, 0.0, xw1 * xd, yw1 * xd]
    expect.Pddot_des = [0.0, 0.0, xw2 * xd * xd + xw1 * xdd, yw2 * xd * xd + yw1 * xdd]
    expect.dP_dx = [0.0, 0.0, xw1, yw1]
    expect.d2P_dx2 = [0.0, 0.0, xw2, yw2]  # landing_guard stays 0
    np.testing.assert_allclose(r[:], expect[:], rtol=1e-9, atol=1e-12)
    # the other two outputs are the same computation, split
    np.testing.assert_array_equal(src.GetOutputPort("task_targets").Eval(ctx), r.task_targets)
    np.testing.assert_array_equal(src.GetOutputPort("landing_guard").Eval(ctx), r.landing_guard)


def test_swing_source_smooth_curve_at_half_phase_and_the_weight_transfer(plant):
    """Completed swing curve (COM phase variable) at phase s = 1/2, where b(s) = 3s^2 - 2s^3 =
    1/2 and b'(s) = 3/2: x_sw = (xs0 + X + L)/2, y_sw = ys0/2 + h + slope span/8 (landing
    depth 0), dx_sw/dt = 3/2 (X + L - xs0)/span xdot_com. Inside the weight transfer after a
    touchdown the target is the lift-off point itself."""
    g = _cfg("completed")
    h, slope = 0.03, 0.15
    sw = g.swing
    assert (sw.shape, sw.clearance, sw.press_slope, sw.landing_depth) == ("smooth", h, slope, 0.0)
    a = 0.05
    xh, zh = 1.0, 2 * L * math.cos(a)
    q = _q(xh, zh, a, -0.3)
    v = np.zeros(7)
    v[0] = 0.4  # every body translates: the COM moves at 0.4 m/s
    fr = _foot(xh, zh, a)
    x = _com_x(xh, a, -0.3) - fr[0]
    X_step, L_des, xs0, ys0 = 0.19, 0.2, -0.25, 0.004
    x_start = 2 * x - X_step  # so that s = (x - x_start)/(X_step - x_start) = 1/2
    span = X_step - x_start
    fields = dict(stance=0, foot_x_W=fr[0], foot_z_W=fr[1], X_step=X_step, L_des=L_des)
    fields.update(x_start_S=x_start, swing_x0_S=xs0, swing_y0_S=ys0, t_touchdown=0.5)
    s = _plan_state(g, **fields)
    src, ctx = _swing(plant, g, s, q, v, t=1.0)
    r = TaskTargets(src.GetOutputPort("targets").Eval(ctx))
    assert r.P_des_y_height == g.height_target == 0.61  # COM height task
    assert r.P_des_x_swing == pytest.approx((xs0 + X_step + L_des) / 2, abs=1e-12)
    assert r.P_des_y_swing == pytest.approx(ys0 / 2 + h + slope * span / 8, abs=1e-12)
    assert r.Pdot_des_x_swing == pytest.approx(1.5 * (X_step + L_des - xs0) / span * 0.4, rel=1e-9)
    assert r.guard_dy_dx == 0.0  # the landing guard does not hold the foot up at this height
    # 10 ms after a touchdown (weight transfer 30 ms): the lift-off point, no motion
    s2 = s.copy()
    PlanState(s2).t_touchdown = 0.99
    src.GetInputPort("planner_state").FixValue(ctx, s2)
    r2 = TaskTargets(src.GetOutputPort("targets").Eval(ctx))
    moving = (r2.Pdot_des, r2.Pddot_des, r2.dP_dx, r2.d2P_dx2)
    assert (r2.P_des_x_swing, r2.P_des_y_swing) == (xs0, ys0) and not np.any(moving)


def test_swing_source_computes_once_per_context(plant, monkeypatch):
    """The three outputs read one cache entry: one computation (one call of the compiled
    kernel) per change of an input (or of the time, which the weight-transfer window reads)."""
    from lipwalk_drake.control import swing_law

    g = _cfg("completed")
    s = _plan_state(g, stance=0, foot_x_W=-0.1, foot_z_W=0.0)
    src, ctx = _swing(plant, g, s, _q(0.0, 0.78, 0.1, -0.1), np.zeros(7))
    calls = []
    real = swing_law.swing_targets
    monkeypatch.setattr(
        swing_law, "swing_targets", lambda xs, p, t, *a: calls.append(t) or real(xs, p, t, *a)
    )
    for name in ("task_targets", "targets", "landing_guard", "targets"):
        src.GetOutputPort(name).Eval(ctx)
    assert len(calls) == 1
    ctx.SetTime(1.5)
    src.GetOutputPort("targets").Eval(ctx)
    src.GetOutputPort("task_targets").Eval(ctx)
    assert calls == [1.0, 1.5]


# --- task-space controller -----------------------------------------------------------------------


def _controller(plant, cfg, q: np.ndarray, plan: np.ndarray, targets: np.ndarray):
    ctrl = TaskSpaceController(plant, cfg.controller, cfg.lip, cfg.swing.weight_transfer, DT)
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("plant_state").FixValue(ctx, np.concatenate([q, np.zeros(7)]))
    ctrl.GetInputPort("planner_state").FixValue(ctx, plan)
    ctrl.GetInputPort("targets").FixValue(ctx, targets)
    return ctrl, ctx


def _static_case(cfg, beta: float, phi: float, height: str):
    """At rest, upright torso, straight legs: the right (stance) leg at thigh angle beta with
    its foot point at (0.3, 0), the left leg at phi; the targets equal the task positions
    [theta, y_height, x_sw - x_st, y_sw - y_st] (zero task error, zero desired rates). (A
    vertical straight stance leg is a singular J: the hip cannot move up or down.)"""
    sb, cb, sp, cp = math.sin(beta), math.cos(beta), math.sin(phi), math.cos(phi)
    xh, zh = 0.3 + 2 * L * sb, 2 * L * cb
    q = _q(xh, zh, beta, phi)
    plan = _plan_state(cfg, stance=0, foot_x_W=0.3, foot_z_W=0.0)
    if height == "hip":
        y = zh
    else:  # COM height over the stance foot: torso COM 0.1 m above the hip
        mz = M_TORSO * (zh + 0.1) + M_LINK * (0.8 * cb + 2 * zh - 0.8 * cp)
        y = mz / M_TOTAL
    tgt = np.zeros(TASK_TARGETS_SIZE)
    TaskTargets(tgt).P_des = [0.0, y, 2 * L * (sb - sp), 2 * L * (cb - cp)]
    return q, plan, tgt


def _gravity(beta: float, phi: float) -> tuple[np.ndarray, float]:
    """G = dV/dq_e of the pinned biped of :func:`_static_case` by hand: (actuated rows in
    actuation order [right_hip, right_knee, left_hip, left_knee] [N m], G_5 = dV/dtheta).

    Stance knee: the shank turns about the foot, the rest (m_total - m) rides on the knee:
    -g sin(beta) (0.2 m + 0.4 (m_total - m)). Stance hip: the whole stance leg turns about the
    foot, the rest (m_total - 2m) rides on the hip: -0.8 g sin(beta) (m_total - m). Swing hip
    and knee: 0.8 m g sin(phi), 0.2 m g sin(phi). Torso pitch (everything turns about the
    foot): -g m_total (x_com - x_foot) = the sum of both hips' rows.
    """
    sb, sp = math.sin(beta), math.sin(phi)
    hip_r = -0.8 * G * sb * (M_TOTAL - M_LINK)
    knee_r = -G * sb * (0.2 * M_LINK + 0.4 * (M_TOTAL - M_LINK))
    hip_l, knee_l = 0.8 * M_LINK * G * sp, 0.2 * M_LINK * G * sp
    return np.array([hip_r, knee_r, hip_l, knee_l]), hip_r + hip_l


@pytest.mark.parametrize("beta, phi", [(0.15, 0.35), (-0.1, -0.2)])
def test_controller_at_zero_task_error_compensates_gravity(plant, beta, phi):
    """Paper controller, at rest with zero task error: qdd = 0, so tau = G (eq 36), the
    gravity torques of :func:`_gravity`. The diagnostics report the stance foot's force
    (0, m_total g) and the unactuated row G_5 (not enforced by the paper's controller)."""
    g = _cfg("paper")
    ctrl, ctx = _controller(plant, g, *_static_case(g, beta, phi, "hip"))
    tau_hand, g5 = _gravity(beta, phi)
    tau = ctrl.GetOutputPort("actuation").Eval(ctx)
    np.testing.assert_allclose(tau, tau_hand, rtol=1e-9, atol=1e-8)
    diag = ctrl.GetOutputPort("diagnostics").Eval(ctx)
    np.testing.assert_allclose(diag, [1.0, 0.0, M_TOTAL * G, g5], rtol=1e-9, atol=1e-8)


@pytest.mark.parametrize("beta, phi", [(0.15, 0.3), (-0.1, -0.2)])
def test_completed_controller_keeps_the_weight_on_the_stance_foot(plant, beta, phi):
    """Completed controller (COM height task, null-space term), at rest with zero task error:
    the commanded task accelerations are zero, so the COM does not accelerate vertically and
    the predicted normal force is m_total g; the null-space term makes the unactuated row
    vanish (the paper's controller leaves G_5 there), so the torques differ from G."""
    g = _cfg("completed")
    assert g.controller.null_space and g.controller.height_task == "com"
    ctrl, ctx = _controller(plant, g, *_static_case(g, beta, phi, "com"))
    diag = ctrl.GetOutputPort("diagnostics").Eval(ctx)
    assert diag[0] == 1.0  # beta: nothing to scale
    assert diag[2] == pytest.approx(M_TOTAL * G, rel=1e-9)
    assert diag[3] == pytest.approx(0.0, abs=1e-9)
    tau = ctrl.GetOutputPort("actuation").Eval(ctx)
    assert np.max(np.abs(tau - _gravity(beta, phi)[0])) > 1.0


@pytest.mark.parametrize("beta, phi", [(0.15, 0.4), (-0.15, -0.4)])
def test_controller_saturates_each_torque_at_the_limit(plant, beta, phi):
    """With torque_limit = 10 N m each of the gravity torques of :func:`_gravity` beyond
    +-10 N m (both stance joints, 21-40 N m, and the swing hip, 15.4 N m) is clamped to
    exactly +-10 while the swing knee's 3.8 N m passes unchanged; the diagnostics keep the
    model's unclamped residual."""
    # (T_min given: the swing of a 10 N m leg could not make a step at E_des 0.5)
    g = _cfg("paper", "controller.torque_limit=10.0", "planner.t_min=0.25")
    ctrl, ctx = _controller(plant, g, *_static_case(g, beta, phi, "hip"))
    tau_hand, g5 = _gravity(beta, phi)
    tau = ctrl.GetOutputPort("actuation").Eval(ctx)
    s = math.copysign(10.0, phi)
    assert (tau[0], tau[1], tau[2]) == (-s, -s, s)
    assert abs(tau_hand[3]) < 10.0
    assert tau[3] == pytest.approx(tau_hand[3], rel=1e-9)
    assert ctrl.GetOutputPort("diagnostics").Eval(ctx)[3] == pytest.approx(g5, rel=1e-9)


def test_controller_computes_the_law_once_for_both_outputs(plant):
    """actuation and diagnostics read one cache entry: one control-law computation per change
    of what it depends on (an input, the time), none for a second read."""
    g = _cfg("completed")
    ctrl, ctx = _controller(plant, g, *_static_case(g, 0.15, 0.3, "com"))
    calls = []
    real = ctrl._torques
    ctrl._torques = lambda *a: calls.append(1) or real(*a)
    act, diag = ctrl.GetOutputPort("actuation"), ctrl.GetOutputPort("diagnostics")
    d0 = diag.Eval(ctx).copy()
    t0 = act.Eval(ctx).copy()
    act.Eval(ctx)
    diag.Eval(ctx)
    assert len(calls) == 1
    ctx.SetTime(0.5)
    np.testing.assert_array_equal(act.Eval(ctx), t0)  # recomputed, the same values
    assert len(calls) == 2
    ctrl.GetInputPort("foot_forces_prev_W").FixValue(ctx, np.zeros(4))
    np.testing.assert_array_equal(diag.Eval(ctx), d0)  # no foot_forces_W: prev does not act
    assert len(calls) == 3


def test_the_walking_diagram_feeds_the_forces_one_step_earlier():
    """The normal-force lookahead reads foot_forces_W and the same one plant step earlier: the
    controller's foot_forces_prev_W at time t is the foot_forces_W it read at t - dt (a
    compiled DiscreteTimeDelay; zeros before the first step)."""
    from lipwalk_drake.diagram import build_diagram, make_simulator
    from lipwalk_drake.scenario import load_scenario

    built = build_diagram(load_scenario("paper_edes05", ["output.meshcat=false"]))
    sim = make_simulator(built)
    ctrl = built.systems["task_space_controller"]
    now, prev = ctrl.GetInputPort("foot_forces_W"), ctrl.GetInputPort("foot_forces_prev_W")
    dt = built.plant.time_step()
    seen = []
    for k in range(1, 60):
        sim.AdvanceTo(k * dt)
        c = ctrl.GetMyContextFromRoot(sim.get_context())
        seen.append((now.Eval(c).copy(), prev.Eval(c).copy()))
    assert any(np.any(f != 0.0) for f, _ in seen)
    for (f_before, _), (_, p_now) in zip(seen[:-1], seen[1:], strict=True):
        np.testing.assert_array_equal(p_now, f_before)


def test_qp_feasibility_without_a_friction_limit(plant):
    """controller.friction_margin null (no friction limit) with the QP feasibility: at rest
    with zero task error the command is feasible as it is (flag 1) and the stance foot carries
    m_total g, as with the limit on."""
    g = _cfg("completed", "controller.feasibility=qp", "controller.friction_margin=null")
    assert g.controller.friction_margin is None
    ctrl, ctx = _controller(plant, g, *_static_case(g, 0.15, 0.3, "com"))
    diag = ctrl.GetOutputPort("diagnostics").Eval(ctx)
    assert diag[0] == 1.0
    assert diag[2] == pytest.approx(M_TOTAL * G, rel=1e-9)
    assert np.all(np.isfinite(ctrl.GetOutputPort("actuation").Eval(ctx)))


@pytest.mark.parametrize("feasibility", ["beta", "beta_qp"])
def test_an_infeasible_posture_command_is_made_feasible(plant, feasibility):
    """Issue 11: the COM-height target 5 cm below the COM at rest (kp 400: 20 m/s^2 down, more
    than g) asks for a pull on the ground, which no scaling of the swing rows removes. "beta"
    passes it on (predicted Fz < 0, every torque at the limit); "beta_qp" replaces it by the
    nearest feasible task acceleration: the predicted stance-foot force inside the controller's
    cone (|Fx| <= friction_margin mu Fz, Fz > 0) with every torque within the limit."""
    g = _cfg("completed", f"controller.feasibility={feasibility}")
    q, plan, tgt = _static_case(g, 0.15, 0.3, "com")
    TaskTargets(tgt).P_des[1] -= 0.05
    ctrl, ctx = _controller(plant, g, q, plan, tgt)
    flag, fx, fz, _ = ctrl.GetOutputPort("diagnostics").Eval(ctx)
    tau = ctrl.GetOutputPort("actuation").Eval(ctx)
    lim = g.controller.torque_limit
    if feasibility == "beta":
        # Passed on, not replaced (flag -1). Its beta is immaterial: the swing command is 0 here,
        # so beta scales nothing (a swing coefficient of rounding size does not decide it).
        assert flag >= 0.0 and fz < 0.0
        np.testing.assert_array_equal(np.abs(tau), lim)
    else:
        assert flag == -1.0
        assert fz > 0.0
        assert abs(fx) <= g.controller.friction_margin * g.lip.mu * fz * (1 + 1e-9)
        assert np.max(np.abs(tau)) <= lim * (1 + 1e-9)
