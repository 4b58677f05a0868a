"""SwingTrajectorySource: task-space targets P_des, Pdot_des, Pddot_des (eqs 20, 27, 28).

Targets are in the stance-foot frame S for the task vector [theta, y_height, x_swing,
y_swing]; y_height is the hip height (eq 20) or, with ``controller.height_task = "com"``, the
COM height. The swing targets are functions of the LIP point's horizontal position x in S
(the hip in the paper), and their time derivatives follow by the chain rule with xdot and the
LIP's xddot = g x / z0. The slopes dP/dx and d2P/dx2 are output as well, for a controller that
tracks y = P - P_des(x(q)) (virtual constraints). With ``swing.retime`` the curves follow the
re-timed phase sigma = s - delta of the planner (x - delta (X_step - x_start), moving at kappa
xdot), and their slopes scale with kappa and kappa^2.

As a Drake system: no state; the targets are computed once per context, by the ``targets``
output port (prerequisites: both inputs and the time; the controller's input, so the loop's
hot path has no further cache layer), and ``task_targets`` and ``landing_guard`` read that
port's cached value. The COM phase variable comes from the closed form
:func:`lipwalk_drake.planar.com_momentum` (no plant context); nothing in the system object
changes after __init__.

Settings: the scenario's :class:`~lipwalk_drake.control_config.SwingConfig` as the source
honours it and the planner's :class:`~lipwalk_drake.lip.LipModel` (its phase variable and
xddot = g x / z0), both from :func:`lipwalk_drake.control_config.walking_config`.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from lipwalk_drake import model, planar, swing
from lipwalk_drake.control_config import SwingConfig
from lipwalk_drake.lip import LipModel
from lipwalk_drake.swing import catch_swing, swing_smooth_from
from lipwalk_drake.systems.ports import (
    PLAN_STATE_SIZE,
    TASK_TARGET_SLICES,
    TASK_TARGETS_SIZE,
    PlanState,
    TaskTargets,
)

_TASK = TASK_TARGET_SLICES["task_targets"]
_GUARD = TASK_TARGET_SLICES["landing_guard"]


def landing_guard(
    x_sw: float, xs0: float, xe: float, height: float, start: float
) -> tuple[float, float]:
    """Least swing-foot height [m] and its slope d/dx_sw at horizontal position x_sw [m].

    The foot may not come below ``height`` (1 - sigma)/(1 - start) while its own horizontal
    progress sigma = (x_sw - xs0)/(xe - xs0) is in [start, 1) (``height`` before ``start``),
    so a foot that lags behind its horizontal target lands only when it gets there, with little
    horizontal speed, instead of scuffing down short of it. (The source applies it only until
    the LIP point reaches the trigger: past it the foot must land wherever it is.)
    """
    span = xe - xs0
    if span <= 1e-6:
        return 0.0, 0.0
    sigma = (x_sw - xs0) / span
    if sigma >= 1.0:
        return 0.0, 0.0
    if sigma <= start:
        return height, 0.0
    k = height / ((1.0 - start) * span)
    return height * (1.0 - sigma) / (1.0 - start), -k


class SwingTrajectorySource(LeafSystem):
    """Task targets from the plant state and the planner's state.

    Input ports:
        plant_state (14): plant q, v.
        planner_state (PLAN_STATE_SIZE): the planner's state vector, :class:`PlanState`.
    Output ports:
        task_targets (20): [P_des (4), Pdot_des (4), Pddot_des (4), dP_des/dx (4),
            d2P_des/dx2 (4)] in S [rad or m, per s, per s^2, per m of x, per m^2 of x], task
            order [theta, y_height, x_swing, y_swing].
        landing_guard (2): [dy_sw_des/dx_sw, d2y_sw_des/dx_sw2] [-, 1/m], non-zero only while
            the landing guard holds the swing foot up: its height target then depends on the
            swing foot's own horizontal position x_sw.
        targets (TASK_TARGETS_SIZE = 26): task_targets, landing_guard and the swing targets'
            explicit time derivatives (a catch step's time-parameterised swing), named by
            :class:`~lipwalk_drake.systems.ports.TaskTargets` (the controller's input); the other
            two read its cached value.

    Args:
        plant: the Table 1 biped (the COM phase variable is its closed form,
            :mod:`lipwalk_drake.planar`; the walking diagram checks the two agree).
        swing: the swing settings as the source runs them (paper values substituted).
        lip_model: the planner's LIP (its point is the phase variable).
        height_target: the vertical task's target over the stance foot [m] (the COM height
            or the hip height H of eq 20, by controller.height_task).
        catch_time: a catch step's swing duration [s] (planner.catch_time).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        swing: SwingConfig,
        lip_model: LipModel,
        height_target: float,
        catch_time: float,
    ) -> None:
        super().__init__()
        self.set_name("swing_trajectory")
        self._sw = swing
        self._lip = lip_model
        self._height = height_target
        self._catch_time = catch_time
        self._state_in = self.DeclareVectorInputPort("plant_state", 2 * model.NQ)
        self._plan_in = self.DeclareVectorInputPort("planner_state", PLAN_STATE_SIZE)
        deps = {self._state_in.ticket(), self._plan_in.ticket(), self.time_ticket()}
        self._targets_out = self.DeclareVectorOutputPort(
            "targets", TASK_TARGETS_SIZE, self._calc_targets, prerequisites_of_calc=deps
        )
        cached = {self._targets_out.cache_entry().ticket()}
        self.DeclareVectorOutputPort(
            "task_targets",
            _TASK.stop - _TASK.start,
            lambda c, o: o.SetFromVector(TaskTargets(self._targets_out.Eval(c)).task_targets),
            prerequisites_of_calc=cached,
        )
        self.DeclareVectorOutputPort(
            "landing_guard",
            _GUARD.stop - _GUARD.start,
            lambda c, o: o.SetFromVector(TaskTargets(self._targets_out.Eval(c)).landing_guard),
            prerequisites_of_calc=cached,
        )

    def _calc_targets(self, context: Context, out: BasicVector) -> None:
        """The ``targets`` output."""
        out.SetFromVector(self._targets(context))

    def phase_state(self, xs: np.ndarray, foot_x: float) -> tuple[float, float]:
        """(x, xdot) of the phase variable in S [m, m/s] at plant state ``xs`` (14, float64):
        hip (paper) or whole-body COM position and velocity
        (:func:`lipwalk_drake.planar.com_momentum_x`), relative to the world x ``foot_x`` [m] of
        the stance foot point."""
        if self._lip.point == "hip":
            return float(xs[model.Q_X]) - foot_x, float(xs[model.NQ + model.Q_X])
        cx, _, cvx, _, _ = planar.com_momentum_x(xs, 0.0, 0.0)
        return cx - foot_x, cvx

    def _targets(self, context: Context) -> np.ndarray:
        """The ``targets`` (:class:`TaskTargets`: task_targets followed by landing_guard) at
        the context's inputs and time."""
        sw, m, height = self._sw, self._lip, self._height
        xs = self._state_in.Eval(context)
        # Python floats: the same arithmetic as on numpy scalars, fewer numpy calls.
        p = PlanState(self._plan_in.Eval(context).tolist())
        X_step, x_start = p.X_step, p.x_start_S
        x, xd = self.phase_state(xs, p.foot_x_W)
        xdd = m.g * x / m.z0  # LIP, eq (2)
        kap = 1.0
        if sw.retime:
            # The curve follows the planner's swing phase sigma: x_v = x_start + sigma span,
            # moving at kappa times the LIP point (d/dx of the targets scale with kappa).
            kap, lag = p.swing_rate, p.swing_lag
            if kap < 1.0 or lag != 0.0:
                x = x - lag * (X_step - x_start)
                xd, xdd = kap * xd, kap * xdd
        out = [0.0] * TASK_TARGETS_SIZE
        r = TaskTargets(out)  # named view: writes go to ``out``; blocks in TASKS order
        t_td = p.t_touchdown
        in_transfer = t_td >= 0.0 and context.get_time() - t_td < sw.weight_transfer
        if in_transfer or p.transfer_hold > 0.0:
            r.P_des = [0.0, height, p.swing_x0_S, p.swing_y0_S]  # lift-off point, at rest
            return np.array(out)
        if p.catch > 0.0:
            # Catch step: a curve in time (the LIP point's x is not monotone), no slopes in x.
            xw, vx, ax, yw, vy, ay = catch_swing(
                context.get_time() - p.t_catch,
                self._catch_time,
                p.catch_x0_S,
                p.catch_vx0_S,
                p.catch_y0_S,
                p.catch_vy0_S,
                p.catch_foot_S,
                sw.clearance,
                sw.landing_depth,
                sw.catch_landing_speed,
            )
            r.P_des = [0.0, height, xw, yw]
            r.Pdot_des = [0.0, 0.0, vx, vy]
            r.Pddot_des = [0.0, 0.0, ax, ay]
            r.swing_dt = [vx, vy]
            r.swing_dt2 = [ax, ay]
            return np.array(out)
        L_des, xs0 = p.L_des, p.swing_x0_S
        if sw.shape == "paper":
            c = swing.swing_paper(x, p.L_prev, L_des, m.X, sw.clearance)
        else:
            slope = sw.press_slope
            if sw.press_speed is not None:
                # Constant landing speed: slope = v_land / xdot at the trigger (eq 3/4).
                v2 = 2.0 * p.E_plan + m.g / m.z0 * X_step * X_step
                slope = sw.press_speed / max(v2, 0.09) ** 0.5
            c = swing_smooth_from(
                x,
                x_start,
                X_step,
                L_des,
                sw.clearance,
                xs0,
                p.swing_y0_S,
                sw.landing_depth,
                slope,
            )
        xw, xw1, xw2, yw, yw1, yw2 = c
        # The swing foot's height: the curve's, or the landing guard's (held, no motion).
        y, yd, ydd, y1, y2 = yw, yw1 * xd, yw2 * xd * xd + yw1 * xdd, yw1 * kap, yw2 * kap * kap
        if sw.guard_height is not None and sw.shape == "smooth" and x < X_step:
            x_sw = model.swing_foot_x(xs[:7], int(p.stance))
            xe = X_step + L_des
            yg, kg = landing_guard(x_sw, xs0, xe, sw.guard_height, sw.guard_start)
            if yg > yw:
                y, yd, ydd, y1, y2 = yg, 0.0, 0.0, 0.0, 0.0
                r.guard_dy_dx = kg
        r.P_des = [0.0, height, xw, y]
        r.Pdot_des = [0.0, 0.0, xw1 * xd, yd]
        r.Pddot_des = [0.0, 0.0, xw2 * xd * xd + xw1 * xdd, ydd]
        r.dP_dx = [0.0, 0.0, xw1 * kap, y1]
        r.d2P_dx2 = [0.0, 0.0, xw2 * kap * kap, y2]
        return np.array(out)
