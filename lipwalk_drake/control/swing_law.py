"""The swing source's task targets of one tick, compiled (numba; no Drake).

:class:`~lipwalk_drake.systems.swing_source.SwingTrajectorySource` is a thin Drake system
around :func:`swing_targets`: its ``targets`` output reads the plant state, the planner's state
and the time, calls the kernel once and copies the result out. The kernel is the source's
documented computation (its module docstring): the phase variable (hip or whole-body COM, the
closed form :func:`lipwalk_drake.planar.com_momentum_x`) with the LIP's xddot = g x / z0, the
swing re-timing, the weight transfer's hold, a catch step's curve in time, the paper's or the
smooth curve of :mod:`lipwalk_drake.swing` (called, not copied) and the landing guard.

Compiled without fast-math (IEEE operations in the order written): the values are those of the
same expressions in Python floats (``benchmarks/log_identity.py`` compares whole logs).

Argument layout (float64 vectors):

* ``xs`` (14): plant q, v; ``plan`` (24): the planner's state
  (:data:`lipwalk_drake.control.planner_law.STATE_FIELDS`);
* ``prm`` (:data:`PRM_SIZE`): the settings, indices ``P_*`` (NaN where a setting is off);
* ``out`` (26): the targets, :data:`lipwalk_drake.systems.ports.TASK_TARGET_FIELDS` (the
  blocks at :data:`lipwalk_drake.control.law.TGT_BLOCKS`; the source checks the layout).
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from lipwalk_drake import model
from lipwalk_drake.control import planner_law as pl
from lipwalk_drake.control.law import TGT_BLOCKS
from lipwalk_drake.lip import py_max
from lipwalk_drake.planar import com_momentum_x
from lipwalk_drake.swing import catch_swing, landing_guard, swing_paper, swing_smooth_from

_NQ, _QX = model.NQ, model.Q_X
_PD, _VD, _AD, _D1, _D2, _GU, _VT, _AT = (b[1] for b in TGT_BLOCKS)
#: The targets' size (the blocks of law.TGT_BLOCKS end to end).
TARGETS_SIZE = TGT_BLOCKS[-1][1] + TGT_BLOCKS[-1][2]
_Y, _XS, _YS = 1, 2, 3  # task rows: height, swing x, swing y

#: ``prm`` layout. Flags are 0 / 1; a NaN is a setting that is off.
(
    P_COM,  # 1: the phase variable is the whole-body COM, 0: the hip
    P_Z0,  # LIP height [m]
    P_G,  # [m/s^2]
    P_X,  # the LIP's trigger X [m] (the paper's curve)
    P_HEIGHT,  # the vertical task's target [m]
    P_RETIME,  # 1: swing.retime
    P_TRANSFER,  # swing.weight_transfer [s]
    P_PAPER,  # 1: swing.shape "paper", 0: "smooth"
    P_CLEARANCE,  # h [m]
    P_DEPTH,  # swing.landing_depth [m]
    P_PRESS_SLOPE,  # swing.press_slope [-]
    P_PRESS_SPEED,  # swing.press_speed [m/s] (NaN: the fixed slope)
    P_GUARD_HEIGHT,  # swing.guard_height [m] (NaN: no guard)
    P_GUARD_START,  # swing.guard_start [-]
    P_CATCH_TIME,  # a catch step's swing duration [s]
    P_CATCH_SPEED,  # swing.catch_landing_speed [m/s]
    P_HALF,  # 0.5, the exponent of the source's ``max(v2, 0.09) ** 0.5`` (libm's pow)
    P_DROP,  # planner.drop_slope [-] (NaN: off)
) = range(18)
PRM_SIZE = 18


@numba.njit(cache=True)
def phase_state(xs, foot_x: float, com: bool):
    """(x, xdot) of the phase variable in S [m, m/s]: the hip, or the whole-body COM."""
    if not com:
        return xs[_QX] - foot_x, xs[_NQ + _QX]
    cx, _, cvx, _, _ = com_momentum_x(xs, 0.0, 0.0)
    return cx - foot_x, cvx


@numba.njit(cache=True)
def _height_targets(x: float, plan, z0: float, q: float, out) -> None:
    """The COM height target (in S, ``z0`` the constant one) of a drop landing
    (planner.drop_slope) with its slope terms, a function of the COM's x in S. After a drop
    touchdown (``rise``): z0 - d (x / x_td)^2 for x_td <= x <= 0, d the COM's height below z0
    at the touchdown, so it is back at z0 over the foot with zero slope. While a drop descends
    (``drop``) from x_d: z0 - q (x - x_d)^2 / (2 (X_step - x_d)), which reaches the trigger
    descending at slope -q (``q`` the planner's drop_slope state). Inside the weight transfer
    after a drop touchdown the COM goes on along its landing path, z_td + k (x - x_td), and the
    rise starts from where the transfer ended (the planner moves x_td, z_td there). ``x``: the
    COM's x in S [m] (not re-timed)."""
    z, z1, z2 = z0, 0.0, 0.0
    xt = plan[pl.S_X_TD]
    if plan[pl.S_RISE] > 0.0 and plan[pl.S_HOLD] > 0.0:
        # inside the weight transfer the COM goes on along its landing path
        k = plan[pl.S_TD_SLOPE]
        z, z1 = plan[pl.S_Z_TD] + k * (x - xt), k
    elif plan[pl.S_RISE] > 0.0 and x < 0.0 and xt < 0.0:
        d = z0 - plan[pl.S_Z_TD]
        u = py_max(x, xt)
        z = z0 - d * (u / xt) * (u / xt)
        if x >= xt:
            z1 = -2.0 * d * u / (xt * xt)
            z2 = -2.0 * d / (xt * xt)
    xd0 = plan[pl.S_DROP_X]
    span = plan[pl.S_X_STEP] - xd0
    if plan[pl.S_DROP] > 0.0 and x > xd0 and span > 1e-3:
        w = x - xd0
        z = z - q * w * w / (2.0 * span)
        z1 = z1 - q * w / span
        z2 = z2 - q / span
    out[_PD + _Y] = z
    out[_D1 + _Y] = z1
    out[_D2 + _Y] = z2


@numba.njit(cache=True)
def swing_targets(xs, plan, now: float, prm, out) -> None:
    """The ``targets`` at plant state ``xs``, planner state ``plan`` and time ``now`` [s] into
    ``out`` (module docstring for the layouts)."""
    for k in range(TARGETS_SIZE):
        out[k] = 0.0
    z0, g, height = prm[P_Z0], prm[P_G], prm[P_HEIGHT]
    X_step, x_start = plan[pl.S_X_STEP], plan[pl.S_X_START]
    x, xd = phase_state(xs, plan[pl.S_FOOT_X], prm[P_COM] != 0.0)
    x_lip = x  # the LIP point's own x (the drop landing's height curve is in it)
    xdd = g * x / z0  # LIP, eq (2)
    kap = 1.0
    if prm[P_RETIME] != 0.0:
        kap, lag = plan[pl.S_RATE], plan[pl.S_LAG]
        if kap < 1.0 or lag != 0.0:
            x = x - lag * (X_step - x_start)
            xd, xdd = kap * xd, kap * xdd
    out[_PD + _Y] = height
    if prm[P_DROP] == prm[P_DROP] and (plan[pl.S_RISE] > 0.0 or plan[pl.S_DROP] > 0.0):
        _height_targets(x_lip, plan, height, plan[pl.S_DROP_Q], out)
    t_td = plan[pl.S_T_TD]
    in_transfer = t_td >= 0.0 and now - t_td < prm[P_TRANSFER]
    if in_transfer or plan[pl.S_HOLD] > 0.0:
        out[_PD + _XS], out[_PD + _YS] = plan[pl.S_SW_X0], plan[pl.S_SW_Y0]  # at rest
        return
    h, depth = prm[P_CLEARANCE], prm[P_DEPTH]
    if plan[pl.S_CATCH] > 0.0:
        xw, vx, ax, yw, vy, ay = catch_swing(
            now - plan[pl.S_T_CATCH],
            prm[P_CATCH_TIME],
            plan[pl.S_CATCH_X0],
            plan[pl.S_CATCH_VX0],
            plan[pl.S_CATCH_Y0],
            plan[pl.S_CATCH_VY0],
            plan[pl.S_CATCH_FOOT],
            h,
            depth,
            prm[P_CATCH_SPEED],
        )
        out[_PD + _XS], out[_PD + _YS] = xw, yw
        out[_VD + _XS], out[_VD + _YS] = vx, vy
        out[_AD + _XS], out[_AD + _YS] = ax, ay
        out[_VT], out[_VT + 1] = vx, vy
        out[_AT], out[_AT + 1] = ax, ay
        return
    L_des, xs0 = plan[pl.S_L_DES], plan[pl.S_SW_X0]
    paper = prm[P_PAPER] != 0.0
    if paper:
        xw, xw1, xw2, yw, yw1, yw2 = swing_paper(x, plan[pl.S_L_PREV], L_des, prm[P_X], h)
    else:
        slope = prm[P_PRESS_SLOPE]
        speed = prm[P_PRESS_SPEED]
        if speed == speed:
            # Constant landing speed: slope = v_land / xdot at the trigger (eq 3/4).
            v2 = 2.0 * plan[pl.S_E_PLAN] + g / z0 * X_step * X_step
            slope = speed / math.pow(py_max(v2, 0.09), prm[P_HALF])
        xw, xw1, xw2, yw, yw1, yw2 = swing_smooth_from(
            x, x_start, X_step, L_des, h, xs0, plan[pl.S_SW_Y0], depth, slope
        )
    # The swing foot's height: the curve's, or the landing guard's (held, no motion).
    y, yd, ydd, y1, y2 = yw, yw1 * xd, yw2 * xd * xd + yw1 * xdd, yw1 * kap, yw2 * kap * kap
    gh = prm[P_GUARD_HEIGHT]
    if gh == gh and not paper and x < X_step:
        x_sw = pl.swing_foot_x(xs, int(plan[pl.S_STANCE]))
        yg, kg = landing_guard(x_sw, xs0, X_step + L_des, gh, prm[P_GUARD_START])
        if yg > yw:
            y, yd, ydd, y1, y2 = yg, 0.0, 0.0, 0.0, 0.0
            out[_GU] = kg
    out[_PD + _XS], out[_PD + _YS] = xw, y
    out[_VD + _XS], out[_VD + _YS] = xw1 * xd, yd
    out[_AD + _XS], out[_AD + _YS] = xw2 * xd * xd + xw1 * xdd, ydd
    out[_D1 + _XS], out[_D1 + _YS] = xw1 * kap, y1
    out[_D2 + _XS], out[_D2 + _YS] = xw2 * kap * kap, y2


def warm_up() -> float:
    """Compile the kernel (or load it from numba's cache) at the types the source passes.
    Returns the time taken [s]."""
    t0 = time.perf_counter()
    prm = np.full(PRM_SIZE, np.nan)
    prm[[P_COM, P_Z0, P_G, P_X, P_HEIGHT, P_RETIME, P_TRANSFER, P_PAPER, P_HALF]] = (
        1, 0.6, 9.81, 0.2, 0.6, 1, 0.03, 0, 0.5,
    )  # fmt: skip
    x = np.zeros(2 * model.NQ)
    x[: model.NQ] = model.table2_positions()
    swing_targets(x, np.zeros(pl.PLAN_STATE_SIZE), 0.0, prm, np.empty(TARGETS_SIZE))
    return time.perf_counter() - t0
