"""The LIP planner's update of one tick, compiled (numba; no Drake).

:class:`~lipwalk_drake.systems.planner.LipFootPlacementPlanner` is a thin Drake system around
:func:`planner_update`: its periodic discrete update reads the plant state, the measured foot
forces, the energy target and the time, calls the kernel once and stores the new state. The
kernel is the planner's documented update (the system's module docstring: stance switch,
planning, re-plan after a push, weight transfer, catch step, swing re-timing), with the LIP's
closed forms of :mod:`lipwalk_drake.lip` (its compiled functions themselves: orbit energy, eqs
15 and 18 with the adaptive trigger, the swing's reach, the catch foothold) and the foot points
of :mod:`lipwalk_drake.model` written out in the same arithmetic.

Compiled without fast-math (IEEE operations in the order written, libm's sqrt, log, sin, cos,
cosh, sinh; Python's ``min`` and ``max`` as :func:`lipwalk_drake.lip.py_min` and
:func:`~lipwalk_drake.lip.py_max`): the values are those of the same expressions in Python
floats (``benchmarks/log_identity.py`` compares whole logs).

Argument layout (float64 vectors):

* ``state`` (PLAN_STATE_SIZE): the planner state, :data:`STATE_FIELDS` (indices ``S_*``; the
  planner system checks it is :data:`lipwalk_drake.systems.ports.PLAN_STATE_FIELDS` at
  import); the new state goes into ``out``;
* ``xs`` (14): plant q, v; ``forces`` (4): measured [right Fx, Fz, left Fx, Fz] [N];
* ``prm`` (:data:`PRM_SIZE`): the settings, indices ``P_*`` (NaN where a setting is off).
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from lipwalk_drake import model
from lipwalk_drake.lip import (
    catch_foothold,
    orbit_energy,
    plan_step_core,
    py_max,
    py_min,
    reach_distance,
    step_length_core,
    time_to_reach,
)
from lipwalk_drake.planar import com_momentum_x

_LINK = model.LINK_LENGTH
_QX, _QZ, _QP = model.Q_X, model.Q_Z, model.Q_PITCH
_RH, _RK, _LH, _LK = model.Q_RHIP, model.Q_RKNEE, model.Q_LHIP, model.Q_LKNEE
_NQ = model.NQ
_LEFT = model.LEFT

(
    S_STANCE,
    S_FOOT_X,
    S_FOOT_Z,
    S_X_START,
    S_L_PREV,
    S_L_DES,
    S_STEPS,
    S_T_TD,
    S_SW_X0,
    S_SW_Y0,
    S_X_STEP,
    S_E_PLAN,
    S_LAG,
    S_HOLD,
    S_STANCE_FZ,
    S_RATE,
    S_CATCH,
    S_T_CATCH,
    S_CATCH_X0,
    S_CATCH_Y0,
    S_CATCH_VX0,
    S_CATCH_VY0,
    S_CATCH_FOOT,
    S_POST_CATCH,
    S_RISE,
    S_DROP,
    S_DROP_X,
    S_DROP_Q,
    S_Z_TD,
    S_X_TD,
    S_TD_SLOPE,
) = range(31)
#: The state's layout as these indices read it: checked against
#: lipwalk_drake.systems.ports.PLAN_STATE_FIELDS by the planner system at import.
STATE_FIELDS = (
    "stance",
    "foot_x_W",
    "foot_z_W",
    "x_start_S",
    "L_prev",
    "L_des",
    "steps",
    "t_touchdown",
    "swing_x0_S",
    "swing_y0_S",
    "X_step",
    "E_plan",
    "swing_lag",
    "transfer_hold",
    "stance_fz",
    "swing_rate",
    "catch",
    "t_catch",
    "catch_x0_S",
    "catch_y0_S",
    "catch_vx0_S",
    "catch_vy0_S",
    "catch_foot_S",
    "post_catch",
    "rise",
    "drop",
    "drop_x_S",
    "drop_slope",
    "td_height",
    "td_x_S",
    "td_slope",
)
PLAN_STATE_SIZE = len(STATE_FIELDS)

#: ``prm`` layout. Flags are 0 / 1; a NaN is a setting that is off.
(
    P_COM,  # 1: the LIP point is the whole-body COM, 0: the hip
    P_Z0,  # LIP height [m]
    P_X,  # trigger X [m]
    P_LO,  # clamps of L_des, multiples of X
    P_HI,
    P_G,  # [m/s^2]
    P_MASS,  # total mass [kg]
    P_TRIGGER_MIN,  # adaptive trigger's closest trigger, multiple of X (NaN: off)
    P_SWING_ACCEL,  # swing foot's acceleration bound [m/s^2] (NaN: none)
    P_DT,  # update period [s]
    P_SWITCH_POSITION,  # 1: switch when x >= X_step (the paper), 0: on the touchdown force
    P_TD_MIN_RATIO,
    P_TD_FORCE,  # [N]
    P_CATCH_TIME,  # [s]
    P_CATCH_ENERGY,  # [J/kg]
    P_FREEZE,  # freeze phase (NaN: never frozen)
    P_TRIGGER_MIN_TIME,  # [s] (NaN: no bound)
    P_REPLAN_ENERGY,  # [J/kg]
    P_REACHABLE,  # 1: reachable_replan
    P_MEASURED_PREV,  # 1: measured_prev_step
    P_CATCH_STEP,  # 1: catch_step
    P_RETIME,  # 1: swing.retime
    P_RETIME_LAG,  # [m]
    P_RETIME_SPAN,  # [m]
    P_TRANSFER_MIN_FORCE,  # [N] (NaN: a fixed weight transfer)
    P_TRANSFER,  # swing.weight_transfer [s]
    P_TRANSFER_MAX,  # swing.weight_transfer_max [s]
    P_TRANSFER_HORIZON,  # swing.transfer_force_horizon [s]
    P_TWO,  # 2.0, the exponent lip.plan_step_core squares (trigger_min X) with
    P_DROP,  # planner.drop_slope: the drop landing's steepest descent slope [-] (NaN: off)
) = range(30)
PRM_SIZE = 30


@numba.njit(cache=True)
def _leg_dx_dz(pitch: float, hip: float, knee: float):
    """model.leg_foot_offset."""
    a1 = pitch + hip
    a2 = a1 + knee
    return -_LINK * (math.sin(a1) + math.sin(a2)), -_LINK * (math.cos(a1) + math.cos(a2))


@numba.njit(cache=True)
def foot_points4(q):
    """model.foot_points as (right x, right z, left x, left z) [m], world."""
    x, z, pitch = q[_QX], q[_QZ], q[_QP]
    rdx, rdz = _leg_dx_dz(pitch, q[_RH], q[_RK])
    ldx, ldz = _leg_dx_dz(pitch, q[_LH], q[_LK])
    return x + rdx, z + rdz, x + ldx, z + ldz


@numba.njit(cache=True)
def _foot(q, leg: int):
    rx, rz, lx, lz = foot_points4(q)
    if leg == _LEFT:
        return lx, lz
    return rx, rz


@numba.njit(cache=True)
def swing_foot_x(q, stance: int) -> float:
    """model.swing_foot_x."""
    x, pitch = q[_QX], q[_QP]
    rdx, _ = _leg_dx_dz(pitch, q[_RH], q[_RK])
    ldx, _ = _leg_dx_dz(pitch, q[_LH], q[_LK])
    right, left = x + rdx, x + ldx
    return right - left if stance == _LEFT else left - right


# --- the planner's update ------------------------------------------------------------------------


@numba.njit(cache=True)
def lip_point(xs, foot_x: float, foot_z: float, prm):
    """LipState.with_com_velocity: (x, xdot) of the LIP point in S and the COM's horizontal
    velocity (NaN with the hip); then the xdot a moving COM height gives (a drop landing's
    descent or the rise after it), (L_y / m + x zdot) / z, which is L_y / (m z0) at constant
    height z0, and the COM's height in S and vertical velocity (NaN with the hip)."""
    if prm[P_COM] == 0.0:
        return xs[_QX] - foot_x, xs[_NQ + _QX], math.nan, math.nan, math.nan, math.nan
    cx, cz, cvx, cvz, ly = com_momentum_x(xs, foot_x, foot_z)
    x = cx - foot_x
    xd_moving = (ly / prm[P_MASS] + x * cvz) / (cz - foot_z)
    return x, ly / (prm[P_MASS] * prm[P_Z0]), cvx, xd_moving, cz - foot_z, cvz


@numba.njit(cache=True)
def drop_slope(e, X_step, L, e_target, z0, g, x_d, q_max) -> float:
    """The descent slope q [-] of a drop landing that brings the orbit energy about the next
    foot, a step L [m] ahead of the trigger X_step [m], to ``e_target`` [J/kg] from this
    stance's ``e`` [J/kg], at most ``q_max``.

    The COM reaches the trigger at xdot_X^2 = 2 e + g X_step^2 / z0 (eq 3) descending at slope
    -q, and rises after the touchdown at slope p = c q, c = (X_step - x_d) / L (the descent
    from x_d is q (X_step - x_d) / 2 deep, regained over L). The new leg, along
    d = (-L, z0) / l, stops the velocity's component along it: the horizontal speed keeps
    1 - kappa, kappa = |d_x| (p + q) / (d_z + p |d_x|); kappa from the target,
    (1 - kappa)^2 xdot_X^2 = 2 e_target + g L^2 / z0, gives q. (A point-mass model of the
    collision at the touchdown: the swing source starts the rise only once the weight
    transfer ends, a few cm later, so the collision acts at a slightly steeper leg.)"""
    v2 = 2.0 * e + g * X_step * X_step / z0
    want = 2.0 * e_target + g * L * L / z0
    if v2 <= want or L <= 0.0:
        return 0.0
    kappa = 1.0 - math.sqrt(want / v2)
    ell = math.sqrt(L * L + z0 * z0)
    dx, dz = L / ell, z0 / ell
    c = py_max(X_step - x_d, 0.0) / L
    den = dx * (c + 1.0 - kappa * c)
    if den <= 0.0:
        return q_max
    return py_min(kappa * dz / den, q_max)


@numba.njit(cache=True)
def _decide_drop(s, e, x, X_step, L, e_target, z0, g, saturated: bool, q_max) -> None:
    """While the step is clamped (the energy cannot come down to the target by its length),
    descend into a drop landing from x (at least from over the foot) at the slope that brings
    the energy to the target (:func:`drop_slope`); a descent once begun runs on, its slope
    re-planned with the step."""
    if s[S_CATCH] > 0.0:
        return
    if s[S_DROP] <= 0.0:
        if not saturated:
            return
        s[S_DROP] = 1.0
        s[S_DROP_X] = py_max(x, 0.0)
    s[S_DROP_Q] = drop_slope(e, X_step, L, e_target, z0, g, s[S_DROP_X], q_max)


@numba.njit(cache=True)
def _swing_foot_S(s, xs):
    """planner._swing_foot_S: swing foot (x, y, xdot, ydot) in S."""
    st = int(s[S_STANCE])
    h = 1e-6
    q = xs[:_NQ]
    qh = np.empty(_NQ)
    for k in range(_NQ):
        qh[k] = q[k] + h * xs[_NQ + k]
    fx, fz = _foot(q, 1 - st)
    hx, hz = _foot(qh, 1 - st)
    return fx - s[S_FOOT_X], fz - s[S_FOOT_Z], (hx - fx) / h, (hz - fz) / h


@numba.njit(cache=True)
def _swing_state(s, xs, now, prm):
    """planner._swing_state: the swing foot's x, xdot in S and its time to lift-off."""
    x_sw, _, vx_sw, _ = _swing_foot_S(s, xs)
    t_hold = 0.0
    if s[S_HOLD] > 0.0 or s[S_T_TD] < 0.0:
        since = now - s[S_T_TD] if s[S_T_TD] >= 0.0 else 0.0
        t_hold = py_max(prm[P_TRANSFER] - since, 0.0)
    return x_sw, vx_sw, t_hold


@numba.njit(cache=True)
def _catch(s, xs, x, xd, switch, now, prm):
    """planner._catch."""
    z0, g = prm[P_Z0], prm[P_G]
    if s[S_CATCH] <= 0.0:
        in_transfer = s[S_HOLD] > 0.0 or (s[S_T_TD] >= 0.0 and now - s[S_T_TD] < prm[P_TRANSFER])
        if switch or in_transfer or x + math.sqrt(z0 / g) * xd >= 0.0:
            return
        s[S_CATCH] = 1.0
        s[S_T_CATCH] = now
        a, b, c, d = _swing_foot_S(s, xs)
        s[S_CATCH_X0], s[S_CATCH_Y0], s[S_CATCH_VX0], s[S_CATCH_VY0] = a, b, c, d
        s[S_LAG], s[S_RATE] = 0.0, 1.0
    tau = s[S_T_CATCH] + prm[P_CATCH_TIME] - now
    s[S_CATCH_FOOT] = catch_foothold(x, xd, tau, prm[P_CATCH_ENERGY], prm[P_HI] * prm[P_X], z0, g)[
        0
    ]


@numba.njit(cache=True)
def _advance_swing_phase(s, xs, x, xd, switch, prm):
    """planner._advance_swing_phase."""
    if switch:
        s[S_LAG], s[S_RATE] = 0.0, 1.0
        return
    X_step, x_start = s[S_X_STEP], s[S_X_START]
    span = X_step - x_start
    if span <= 1e-6:
        return
    sig = (x - x_start) / span - s[S_LAG]
    x_sw = swing_foot_x(xs, int(s[S_STANCE]))
    xs0 = s[S_SW_X0]
    xe = X_step + s[S_L_DES]
    c = py_min(py_max(sig, 0.0), 1.0)
    lag = xs0 + (xe - xs0) * c * c * (3.0 - 2.0 * c) - x_sw
    k = 1.0 - (lag - prm[P_RETIME_LAG]) / prm[P_RETIME_SPAN]
    k = py_min(py_max(k, 0.0), 1.0)
    s[S_RATE] = k
    if k < 1.0:
        s[S_LAG] += prm[P_DT] * (1.0 - k) * xd / span


@numba.njit(cache=True)
def planner_update(state, xs, forces, e_target: float, now: float, prm, out) -> None:
    """One tick of the planner (module docstring for the layouts): ``out`` = the new state
    from ``state`` at plant state ``xs``, measured ``forces``, the energy target ``e_target``
    [J/kg] (max(E_des, e_floor)) and the time ``now`` [s]."""
    s = out
    for k in range(PLAN_STATE_SIZE):
        s[k] = state[k]
    z0, g, X = prm[P_Z0], prm[P_G], prm[P_X]
    lo, hi = prm[P_LO], prm[P_HI]
    stance = int(s[S_STANCE])
    x, xd, com_vx, xd_moving, cz, cvz = lip_point(xs, s[S_FOOT_X], s[S_FOOT_Z], prm)
    X_step = s[S_X_STEP]
    x_acc = x
    retime = prm[P_RETIME] != 0.0
    if retime:
        x_acc = x - s[S_LAG] * (X_step - s[S_X_START])
    catching = s[S_CATCH] > 0.0
    if catching:
        since = now - s[S_T_CATCH]
        switch = (
            since >= prm[P_TD_MIN_RATIO] * prm[P_CATCH_TIME]
            and forces[2 * (1 - stance) + 1] > prm[P_TD_FORCE]
        )
    elif prm[P_SWITCH_POSITION] != 0.0:
        switch = x >= X_step
    else:
        fz_swing = forces[2 * (1 - stance) + 1]
        switch = x_acc >= prm[P_TD_MIN_RATIO] * X_step and fz_swing > prm[P_TD_FORCE]
    if switch:
        rx, rz, lx, lz = foot_points4(xs)
        new = 1 - stance
        nx, nz = (lx, lz) if new == _LEFT else (rx, rz)
        ox, oz = (lx, lz) if stance == _LEFT else (rx, rz)
        s[S_STANCE] = new
        s[S_FOOT_X], s[S_FOOT_Z] = nx, nz
        x, xd, cvx, xd_moving, cz, cvz = lip_point(xs, nx, nz, prm)
        s[S_X_START] = x
        s[S_HOLD] = 1.0 if prm[P_TRANSFER_MIN_FORCE] == prm[P_TRANSFER_MIN_FORCE] else 0.0
        s[S_L_PREV] = -x if prm[P_MEASURED_PREV] != 0.0 else s[S_L_DES]
        s[S_STEPS] += 1.0
        s[S_T_TD] = now
        s[S_SW_X0] = ox - nx
        s[S_SW_Y0] = oz - nz
        s[S_CATCH] = 0.0
        s[S_POST_CATCH] = 1.0 if catching else 0.0
        if prm[P_DROP] == prm[P_DROP]:
            s[S_RISE] = s[S_DROP]
            s[S_DROP] = 0.0
            s[S_DROP_Q] = 0.0
            s[S_Z_TD] = cz
            s[S_X_TD] = x
            # the landing path's slope; a COM barely moving forward (a catch step's landing)
            # has none worth following
            s[S_TD_SLOPE] = cvz / cvx if cvx > 0.1 else 0.0
    elif s[S_POST_CATCH] > 0.0 and x < s[S_X_START]:
        s[S_X_START] = x
    x_start = s[S_X_START]
    ph = (x - x_start) / (X - x_start) if X > x_start else 1.0
    drop_on = prm[P_DROP] == prm[P_DROP]
    if drop_on and (s[S_RISE] > 0.0 or s[S_DROP] > 0.0):
        xd = xd_moving
    e = orbit_energy(x, xd, z0, g)
    freeze = prm[P_FREEZE]
    if switch or freeze != freeze or ph < freeze:
        t_left = 0.0
        tmt = prm[P_TRIGGER_MIN_TIME]
        if tmt == tmt and s[S_T_TD] >= 0.0:
            t_left = tmt - (now - s[S_T_TD])
        xs_, ld = plan_step_core(
            e, x, e_target, z0, g, X, lo, hi, prm[P_TRIGGER_MIN], xd, t_left, prm[P_TWO]
        )
        s[S_X_STEP], s[S_L_DES] = xs_, ld
        s[S_E_PLAN] = e
        if drop_on:
            _decide_drop(s, e, x, xs_, ld, e_target, z0, g, ld >= hi * X, prm[P_DROP])
    elif prm[P_REACHABLE] != 0.0 and abs(e - s[S_E_PLAN]) > prm[P_REPLAN_ENERGY]:
        L = step_length_core(e, X_step, e_target, z0, g, X, lo, hi)
        L_want = L
        a_sw = prm[P_SWING_ACCEL]
        if a_sw == a_sw and L > s[S_L_DES]:
            x_sw, v_sw, t_hold = _swing_state(s, xs, now, prm)
            t_rem = time_to_reach(x, xd, X_step, z0, g) - t_hold
            if t_rem < math.inf:
                reach = x_sw + reach_distance(py_max(t_rem, 0.0), v_sw, a_sw)
                L = py_max(s[S_L_DES], py_min(L, reach - X_step))
        s[S_L_DES] = L
        s[S_E_PLAN] = e
        if drop_on:
            sat = L_want >= hi * X
            _decide_drop(s, e, x, X_step, L, e_target, z0, g, sat, prm[P_DROP])
    tmf = prm[P_TRANSFER_MIN_FORCE]
    if tmf == tmf:
        fz = forces[2 * int(s[S_STANCE]) + 1]
        if s[S_HOLD] > 0.0 and not switch:
            since = now - s[S_T_TD]
            fz_ahead = fz
            hor = prm[P_TRANSFER_HORIZON]
            if hor > 0.0:
                fz_ahead = fz + (fz - s[S_STANCE_FZ]) * (hor / prm[P_DT])
            loaded = py_min(fz, fz_ahead) >= tmf
            if since >= prm[P_TRANSFER_MAX] or (since >= prm[P_TRANSFER] and loaded):
                s[S_HOLD] = 0.0
                if s[S_RISE] > 0.0:
                    # the rise starts where the transfer ends, the landing foot at rest
                    s[S_X_TD] = x
                    s[S_Z_TD] = cz
        s[S_STANCE_FZ] = fz
    if prm[P_CATCH_STEP] != 0.0:
        _catch(s, xs, x, xd, switch, now, prm)
    if retime and s[S_CATCH] <= 0.0:
        if prm[P_COM] != 0.0:
            xd = com_vx
        _advance_swing_phase(s, xs, x, xd, switch, prm)


def warm_up() -> float:
    """Compile the kernel (or load it from numba's cache) at the types the planner passes, so
    that it happens when the diagram is built and not inside the first simulated step. Returns
    the time taken [s]."""
    t0 = time.perf_counter()
    prm = np.full(PRM_SIZE, np.nan)
    prm[[P_COM, P_Z0, P_X, P_LO, P_HI, P_G, P_MASS, P_DT]] = (1, 0.6, 0.2, 0.6, 1.1, 9.81, 1, 1e-3)
    prm[[P_RETIME_LAG, P_RETIME_SPAN, P_TWO]] = (0.08, 0.04, 2.0)
    x = np.zeros(2 * model.NQ)
    x[: model.NQ] = model.table2_positions()
    state = np.zeros(PLAN_STATE_SIZE)
    planner_update(state, x, np.zeros(4), 0.5, 0.0, prm, np.empty(PLAN_STATE_SIZE))
    return time.perf_counter() - t0
