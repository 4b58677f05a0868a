"""Effective gait parameters and the completed swing curve (plain numpy/math, no Drake).

:func:`resolve` turns a scenario's planner/swing/controller settings into one flat
:class:`Gait`: with ``controller.mode = "paper"`` every completion takes its paper value
(hip LIP, X = 0.5 mu H, clamps 0.6X/1.6X, position switching, eqs 27/28, eq 36 literally),
with ``"completed"`` each completion field is honoured as set.

Frames: the stance-foot frame S (origin at the stance foot point, x forward, y up), metres.
"""

from __future__ import annotations

import dataclasses as dc
import math

from lipwalk_drake.control_config import planning_mu
from lipwalk_drake.lip import GRAVITY

PAPER = "paper"
COMPLETED = "completed"


@dc.dataclass(frozen=True)
class Gait:
    """Flat, effective parameters of one walking controller (SI units)."""

    mode: str
    mu: float
    g: float
    # planner
    e_des: float  # J/kg, scenario's E_des (the input port's default)
    e_floor: float  # J/kg, floor on the planner's target
    lip_point: str  # "hip" | "com"
    z0: float  # m, LIP height
    X: float  # m, step trigger (eq 11)
    lo: float  # L_des clamps as multiples of X (eq 18)
    hi: float
    freeze_phase: float | None  # None: never frozen (the paper re-plans every tick)
    replan_energy: float | None  # J/kg; None: no re-plan after the freeze (nothing frozen)
    replan_phase: float
    switch: str  # "position" | "touchdown"
    touchdown_force: float  # N
    touchdown_min_ratio: float
    catch_step: bool  # step behind the LIP point when its capture point is behind the foot
    catch_energy: float  # J/kg, < 0: orbit energy about the catch foot
    catch_time: float  # s, the catch swing's duration (t_min)
    catch_landing_speed: float  # m/s
    # swing
    shape: str  # "paper" | "smooth"
    clearance: float  # m
    landing_depth: float  # m
    press_slope: float  # m/m
    press_speed: float  # m/s, 0 = use press_slope
    adaptive_trigger: bool
    trigger_min: float
    trigger_min_time: float  # s
    weight_transfer: float  # s
    transfer_min_force: float  # N, 0 = off
    weight_transfer_max: float  # s
    transfer_force_horizon: float  # s
    guard_height: float  # m, 0 = off
    guard_start: float
    retime: bool
    retime_lag: float  # m
    retime_span: float  # m
    height_target: float  # m, target of the vertical task
    hip_height: float  # m, H of eq (20): the y0 of the hip's orbit energy (eq 3)
    # controller
    null_space: bool
    phase_in_jacobian: bool
    height_task: str  # "hip" | "com"
    friction_limit: float | None  # |Fx|/Fz limit of the swing scaling; None: no limit (paper)
    fz_lookahead: float  # s
    torque_scaling: bool
    scale_vertical: bool
    coast_swing: bool
    feasibility: str  # "beta" | "qp" | "beta_qp"
    transfer_qp: bool
    qp_weights: tuple[float, float, float, float]
    kp: tuple[float, float, float, float]
    kd: tuple[float, float, float, float]
    torque_limit: float  # N m


def resolve(scenario) -> Gait:
    """Effective :class:`Gait` of a :class:`lipwalk_drake.scenario.Scenario`.

    Raises:
        ValueError: on an unknown option value or a longest step beyond the leg's reach.
    """
    pl, sw, ct = scenario.planner, scenario.swing, scenario.controller
    mu = planning_mu(scenario.contact.mu, pl)
    if ct.mode not in (PAPER, COMPLETED):
        raise ValueError(f"controller.mode = {ct.mode!r}: one of 'paper', 'completed'")
    paper = ct.mode == PAPER
    lip_point = "hip" if paper else pl.lip_point
    if lip_point not in ("hip", "com"):
        raise ValueError(f"planner.lip_point = {lip_point!r}: one of 'hip', 'com'")
    if lip_point == "hip":
        z0, X = pl.height, pl.trigger_ratio * mu * pl.height
        lo, hi = pl.step_min_ratio, pl.step_max_ratio
    else:
        # Trigger ratio scheduled on the scenario's energy target (see PlannerConfig).
        e_t = max(pl.e_des, pl.e_floor)
        e_lo, e_hi = pl.e_floor, pl.trigger_schedule_energy
        w = 1.0 if e_hi <= e_lo else min(max((e_t - e_lo) / (e_hi - e_lo), 0.0), 1.0)
        ratio = pl.com_trigger_ratio_slow + w * (pl.com_trigger_ratio - pl.com_trigger_ratio_slow)
        z0, X = pl.com_height, ratio * mu * pl.com_height
        lo, hi = pl.com_step_min_ratio, pl.com_step_max_ratio
    switch = "position" if paper else pl.switch
    if switch not in ("position", "touchdown"):
        raise ValueError(f"planner.switch = {switch!r}: one of 'position', 'touchdown'")
    shape = "paper" if paper else sw.shape
    if shape not in ("paper", "smooth"):
        raise ValueError(f"swing.shape = {shape!r}: one of 'paper', 'smooth'")
    height_task = "hip" if paper else ct.height_task
    if height_task not in ("hip", "com"):
        raise ValueError(f"controller.height_task = {height_task!r}: one of 'hip', 'com'")
    if pl.catch_energy >= 0.0:
        raise ValueError(f"planner.catch_energy = {pl.catch_energy}: must be < 0 J/kg")
    if ct.feasibility not in ("beta", "qp", "beta_qp"):
        raise ValueError(f"controller.feasibility = {ct.feasibility!r}: one of 'beta', 'qp'")
    # The longest step must be reachable: foot at most sqrt(0.8^2 - H^2) ahead of the hip.
    reach = math.sqrt(0.8**2 - pl.height**2)
    if hi * X > reach + 0.05:
        raise ValueError(
            f"longest step {hi} X = {hi * X:.3f} m is beyond the leg's reach "
            f"{reach:.3f} m (+0.05 m COM lead)"
        )
    return Gait(
        mode=ct.mode,
        mu=mu,
        g=GRAVITY,
        e_des=pl.e_des,
        e_floor=0.0 if paper else pl.e_floor,
        lip_point=lip_point,
        z0=z0,
        X=X,
        lo=lo,
        hi=hi,
        freeze_phase=None if paper else pl.freeze_phase,
        replan_energy=None if paper else pl.replan_energy,
        replan_phase=pl.replan_phase,
        switch=switch,
        touchdown_force=pl.touchdown_force,
        touchdown_min_ratio=pl.touchdown_min_ratio,
        catch_step=not paper and switch == "touchdown" and pl.catch_step,
        catch_energy=pl.catch_energy,
        catch_time=pl.t_min,
        catch_landing_speed=sw.catch_landing_speed,
        shape=shape,
        clearance=sw.clearance,
        landing_depth=0.0 if paper else sw.landing_depth,
        press_slope=0.0 if paper else sw.press_slope,
        press_speed=0.0 if paper else sw.press_speed,
        adaptive_trigger=False if paper else pl.adaptive_trigger,
        trigger_min=pl.trigger_min_ratio,
        trigger_min_time=pl.trigger_min_time,
        weight_transfer=0.0 if paper else sw.weight_transfer,
        transfer_min_force=0.0 if paper else sw.transfer_min_force,
        weight_transfer_max=sw.weight_transfer_max,
        transfer_force_horizon=sw.transfer_force_horizon,
        guard_height=0.0 if paper else sw.guard_height,
        guard_start=sw.guard_start,
        retime=False if paper else sw.retime,
        retime_lag=sw.retime_lag,
        retime_span=sw.retime_span,
        height_target=pl.com_height if height_task == "com" else pl.height,
        hip_height=pl.height,
        null_space=False if paper else ct.null_space,
        phase_in_jacobian=False if paper else ct.phase_in_jacobian,
        height_task=height_task,
        friction_limit=None if paper or ct.friction_margin <= 0.0 else ct.friction_margin * mu,
        fz_lookahead=0.0 if paper else ct.normal_force_lookahead,
        torque_scaling=False if paper else ct.torque_scaling,
        scale_vertical=ct.scale_vertical,
        coast_swing=False if paper else ct.coast_swing,
        feasibility="beta" if paper else ct.feasibility,
        transfer_qp=False if paper else ct.transfer_qp,
        qp_weights=tuple(ct.qp_weights),
        kp=tuple(ct.kp),
        kd=tuple(ct.kd),
        torque_limit=ct.torque_limit,
    )


def phase(x: float, x_start: float, X: float) -> float:
    """Stance phase s = (x - x_start)/(X - x_start) (0 at lift-off, 1 at the trigger X).

    ``x_start`` = -L' is the LIP point's position in S when the stance began [m].
    """
    return (x - x_start) / (X - x_start)


def swing_smooth_from(
    x: float,
    x_start: float,
    X: float,
    L_des: float,
    h: float,
    xs0: float,
    ys0: float,
    depth: float,
    slope: float,
) -> tuple[float, float, float, float, float, float]:
    """One-curve swing target from the actual lift-off position (completion of eqs 27/28).

    With s = phase(x, x_start, X), b(s) = 3 s^2 - 2 s^3 and span = X - x_start:
        x_sw = xs0 + (X + L_des - xs0) b(s),
        y_sw = ys0 + (-depth - ys0) b(s) + 16 h s^2 (1 - s)^2 + slope span s^2 (1 - s)
    for s in [0, 1]: the foot arrives at X + L_des descending with dy_sw/dx = -slope, so it
    lands at s ~ 1 whatever a small tracking error. For s > 1 it is held at X + L_des and keeps
    descending, y_sw = -depth - slope (x - X), until touchdown switches the stance; for s < 0
    the start is held. ``xs0``, ``ys0`` are the swing foot's position in S at lift-off [m].
    Returns (x_sw, dx_sw/dx, d2x_sw/dx2, y_sw, dy_sw/dx, d2y_sw/dx2), x the LIP point's
    position in S [m, -, 1/m].
    """
    span = X - x_start
    xe = X + L_des
    if x <= x_start:
        return xs0, 0.0, 0.0, ys0, 0.0, 0.0
    if x >= X:
        return xe, 0.0, 0.0, -depth - slope * (x - X), -slope, 0.0
    s = (x - x_start) / span
    inv = 1.0 / span
    u = 1.0 - s
    b, b1, b2 = s * s * (3.0 - 2.0 * s), 6.0 * s * u, 6.0 - 12.0 * s
    dx = xe - xs0
    dy = -depth - ys0
    bump = 16.0 * h
    k = slope * span
    return (
        xs0 + dx * b,
        dx * b1 * inv,
        dx * b2 * inv * inv,
        ys0 + dy * b + bump * s * s * u * u + k * s * s * u,
        (dy * b1 + bump * 2.0 * s * u * (1.0 - 2.0 * s) + k * (2.0 * s - 3.0 * s * s)) * inv,
        (dy * b2 + bump * 2.0 * (1.0 - 6.0 * s + 6.0 * s * s) + k * (2.0 - 6.0 * s)) * inv * inv,
    )


def plan_step(
    E: float, x: float, e_target: float, g: Gait, xd: float = 0.0, t_left: float = 0.0
) -> tuple[float, float]:
    """(X_step, L_des) [m] for the current stance from its orbit energy E [J/kg] (eqs 15, 18).

    L_des is eq (15) clamped by eq (18) with the trigger X. Completion (``adaptive_trigger``,
    paper: off): when even the longest step hi X cannot bring E down to the target, the trigger
    is moved closer, X_step = sqrt((hi X)^2 - 2 z0/g (E - E_target)) >= trigger_min X, since
    eq (6) removes g/(2 z0) (X_step^2 - L^2): a step taken earlier removes more energy. X_step
    stays ahead of the LIP point's current position x by 2 cm, and (``t_left`` > 0) no closer
    than where the LIP, from its current state (x, xd) [m, m/s], gets in ``t_left`` seconds
    (closed-form LIP solution): the swing needs that long to get there.
    """
    a = 2.0 * g.z0 / g.g * (E - e_target)
    X = g.X
    L_max = g.hi * X
    X_step = X
    if g.adaptive_trigger and a + X * X > L_max * L_max:
        X_step = math.sqrt(max(L_max * L_max - a, (g.trigger_min * X) ** 2))
        X_step = max(X_step, x + 0.02)
        if t_left > 0.0:
            tc = math.sqrt(g.z0 / g.g)
            u = t_left / tc
            X_step = max(X_step, x * math.cosh(u) + tc * xd * math.sinh(u))
        X_step = min(X, X_step)
    b = a + X_step * X_step
    L = g.lo * X if b <= 0.0 else min(max(math.sqrt(b), g.lo * X), L_max)
    return X_step, L
