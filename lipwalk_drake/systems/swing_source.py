"""SwingTrajectorySource: task-space targets P_des, Pdot_des, Pddot_des (eqs 20, 27, 28).

Targets are in the stance-foot frame S for the task vector [theta, y_height, x_swing,
y_swing]; y_height is the hip height (eq 20) or, with ``controller.height_task = "com"``, the
COM height. The swing targets are functions of the LIP point's horizontal position x in S
(the hip in the paper), and their time derivatives follow by the chain rule with xdot and the
LIP's xddot = g x / z0. The slopes dP/dx and d2P/dx2 are output as well, for a controller that
tracks y = P - P_des(x(q)) (virtual constraints). With ``swing.retime`` the curves follow the
re-timed phase sigma = s - delta of the planner (x - delta (X_step - x_start), moving at kappa
xdot), and their slopes scale with kappa and kappa^2.
With ``planner.drop_slope`` the COM height target is a function of the COM's x in S too
while the planner's drop or rise flag is set (:func:`lipwalk_drake.control.swing_law`'s
``_height_targets``: the descent into a drop landing, the landing path through the weight
transfer, the rise back to com_height), with its slopes for the controller's Jacobian.

As a Drake system: no state; the targets are computed once per context, by the ``targets``
output port (prerequisites: both inputs and the time; the controller's input, so the loop's
hot path has no further cache layer), in one call of the compiled kernel
:func:`lipwalk_drake.control.swing_law.swing_targets` (numba, the same arithmetic as the steps
above in Python floats), and ``task_targets`` and ``landing_guard`` read that port's cached
value. The COM phase variable comes from the closed form
:func:`lipwalk_drake.planar.com_momentum_x` (no plant context); nothing in the system object
changes after __init__.

Settings: the scenario's :class:`~lipwalk_drake.control_config.SwingConfig` as the source
honours it and the planner's :class:`~lipwalk_drake.lip.LipModel` (its phase variable and
xddot = g x / z0), both from :func:`lipwalk_drake.control_config.walking_config`.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from lipwalk_drake import model
from lipwalk_drake.control import swing_law
from lipwalk_drake.control_config import SwingConfig
from lipwalk_drake.lip import LipModel
from lipwalk_drake.systems.ports import (
    PLAN_STATE_SIZE,
    TASK_TARGET_SLICES,
    TASK_TARGETS_SIZE,
    TaskTargets,
)

_TASK = TASK_TARGET_SLICES["task_targets"]
_GUARD = TASK_TARGET_SLICES["landing_guard"]
if swing_law.TARGETS_SIZE != TASK_TARGETS_SIZE:
    raise RuntimeError("control.swing_law's targets differ from ports.TASK_TARGET_FIELDS")


def _kernel_settings(
    swing: SwingConfig,
    lip_model: LipModel,
    height_target: float,
    catch_time: float,
    drop_slope: float | None = None,
) -> np.ndarray:
    """The compiled targets' settings vector (:data:`swing_law.PRM_SIZE`; NaN: off)."""
    k = swing_law
    nan = float("nan")
    values = {
        k.P_COM: lip_model.point == "com",
        k.P_Z0: lip_model.z0,
        k.P_G: lip_model.g,
        k.P_X: lip_model.X,
        k.P_HEIGHT: height_target,
        k.P_RETIME: swing.retime,
        k.P_TRANSFER: swing.weight_transfer,
        k.P_PAPER: swing.shape == "paper",
        k.P_CLEARANCE: swing.clearance,
        k.P_DEPTH: swing.landing_depth,
        k.P_PRESS_SLOPE: swing.press_slope,
        k.P_PRESS_SPEED: nan if swing.press_speed is None else swing.press_speed,
        k.P_GUARD_HEIGHT: nan if swing.guard_height is None else swing.guard_height,
        k.P_GUARD_START: swing.guard_start,
        k.P_CATCH_TIME: catch_time,
        k.P_CATCH_SPEED: swing.catch_landing_speed,
        k.P_HALF: 0.5,
        k.P_DROP: nan if drop_slope is None else drop_slope,
    }
    if len(values) != k.PRM_SIZE:
        raise RuntimeError("swing settings: not every swing_law.P_* index is set")
    prm = np.full(k.PRM_SIZE, nan)
    for index, value in values.items():
        prm[index] = float(value)
    return prm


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
        drop_slope: planner.drop_slope [-] (None: off).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        swing: SwingConfig,
        lip_model: LipModel,
        height_target: float,
        catch_time: float,
        drop_slope: float | None = None,
    ) -> None:
        super().__init__()
        self.set_name("swing_trajectory")
        self._prm = _kernel_settings(swing, lip_model, height_target, catch_time, drop_slope)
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
        """The ``targets`` output: one call of the compiled kernel
        (:func:`lipwalk_drake.control.swing_law.swing_targets`), written into the output."""
        swing_law.swing_targets(
            self._state_in.Eval(context),
            self._plan_in.Eval(context),
            context.get_time(),
            self._prm,
            out.get_mutable_value(),
        )
