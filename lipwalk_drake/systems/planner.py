"""LipFootPlacementPlanner: when to step and where (paper eqs 3, 11, 15, 18).

State (one discrete vector, changed only by a periodic discrete update at the plant's time
step) -- see :data:`lipwalk_drake.systems.ports.PLAN_STATE_FIELDS`, read and written through
the named view :class:`~lipwalk_drake.systems.ports.PlanState`. The LIP point is the hip (paper)
or the whole-body COM (completion, ``planner.lip_point``), its position taken relative to the
stance foot point and its velocity from the hip velocity (paper) or from the angular momentum
about the stance foot, L_y / (m z0) (completion).

Each tick: (1) stance switch -- paper: the LIP point reaches x >= X; completed: the swing foot's
normal force passes ``touchdown_force`` once x >= ``touchdown_min_ratio`` X_step. A switch sets
the new stance leg and stance foot (the actual swing foot point), x_start = -L', the new swing
foot's lift-off position and the step count. (2) planning -- on a switch and while the phase
s < ``freeze_phase``, (X_step, L_des) = :func:`lipwalk_drake.lip.plan_step` of the current
orbit energy (eqs 15, 18 and the adaptive trigger); later in the stance L_des is re-planned only
if the energy moves by more than ``replan_energy`` (a push), and (``reachable_replan``) only as
far as the swing foot can still get and stop before the trigger. (3) the
weight transfer (``transfer_hold``) ends once the new stance foot carries
``swing.transfer_min_force``; (4) ``swing.retime``: the swing curve's phase deficit delta grows
while the swing foot lags more than ``retime_lag`` behind the curve, and a touchdown counts on the
re-timed phase; (5) ``planner.drop_slope``: while a step is clamped at its longest and the
energy cannot come down to the target, the drop landing's descent and its slope
(:func:`lipwalk_drake.control.planner_law.drop_slope`), the touchdown's COM height, x and
path slope, and where the weight transfer ends (the rise starts there).

As a Drake system: the state is the one discrete vector, changed only by the periodic update
event, which is one call of the compiled kernel
:func:`lipwalk_drake.control.planner_law.planner_update` (numba, the same arithmetic as these
steps in Python floats; with the COM as LIP point it takes the COM and the angular momentum from
the closed form :func:`lipwalk_drake.planar.com_momentum_x`, no plant context); the outputs are
functions of the state and the inputs. Nothing in the system object changes after __init__.

Settings: the scenario's :class:`~lipwalk_drake.control_config.PlannerConfig` and
:class:`~lipwalk_drake.control_config.SwingConfig` as the planner honours them (the weight
transfer's end and the swing's re-timing are kept here), and the
:class:`~lipwalk_drake.lip.LipModel` it plans with, both from
:func:`lipwalk_drake.control_config.walking_config`.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiscreteValues,
    LeafSystem,
)

from lipwalk_drake import lip, model, planar
from lipwalk_drake.control import planner_law
from lipwalk_drake.control_config import PlannerConfig, SwingConfig
from lipwalk_drake.lip import LipModel, plan_step
from lipwalk_drake.systems.ports import PLAN_STATE_FIELDS, PLAN_STATE_SIZE, PlanState

if planner_law.STATE_FIELDS != PLAN_STATE_FIELDS:
    raise RuntimeError("control.planner_law.STATE_FIELDS differs from ports.PLAN_STATE_FIELDS")


class LipState:
    """The LIP point state of the planner (hip or whole-body COM) from a plant state.

    Holds only constants (the LIP model and the total mass of ``plant``); the COM and its
    angular momentum come from the closed form :func:`lipwalk_drake.planar.com_momentum`.
    """

    def __init__(self, plant: MultibodyPlant, lip_model: LipModel) -> None:
        self._lip = lip_model
        self._mass = plant.CalcTotalMass(plant.CreateDefaultContext())

    @property
    def mass(self) -> float:
        """The plant's total mass [kg]."""
        return self._mass

    def __call__(self, q, v, foot_x: float, foot_z: float) -> tuple[float, float]:
        """(x, xdot) of the LIP point in S [m, m/s] about the foot point (foot_x, foot_z) [m,
        world], the plant at positions ``q`` (7) and velocities ``v`` (7), Python floats or
        indexable: with the COM, x from its position and xdot = L_y / (m z0), L_y the angular
        momentum about the foot point."""
        xs = np.empty(2 * model.NQ)
        xs[: model.NQ] = q
        xs[model.NQ :] = v
        return self.with_com_velocity(xs, foot_x, foot_z)[:2]

    def with_com_velocity(
        self, xs: np.ndarray, foot_x: float, foot_z: float
    ) -> tuple[float, float, float]:
        """(x, xdot) as :meth:`__call__` at plant state ``xs`` = [q, v] (14, float64) and the
        whole-body COM's horizontal velocity [m/s] (world; nan with the hip as LIP point),
        from one closed-form evaluation (:func:`lipwalk_drake.planar.com_momentum_x`)."""
        if self._lip.point == "hip":
            return float(xs[model.Q_X]) - foot_x, float(xs[model.NQ + model.Q_X]), math.nan
        cx, _, cvx, _, ly = planar.com_momentum_x(xs, float(foot_x), float(foot_z))
        return cx - foot_x, ly / (self._mass * self._lip.z0), cvx


def trigger_min(planner: PlannerConfig) -> float | None:
    """The adaptive trigger's closest trigger as a multiple of X; None without it (the paper's
    trigger is X)."""
    return planner.trigger_min_ratio if planner.adaptive_trigger else None


def initial_state(q0: np.ndarray, planner: PlannerConfig, lip_model: LipModel) -> np.ndarray:
    """Planner state for plant positions ``q0`` at rest: the lower foot stands (``planner`` and
    ``lip_model`` as the planner runs with, :func:`lipwalk_drake.control_config.walking_config`)."""
    feet = model.foot_points(q0)
    stance = model.RIGHT if feet[model.RIGHT, 1] <= feet[model.LEFT, 1] else model.LEFT
    if lip_model.point == "hip":
        x = q0[model.Q_X] - feet[stance, 0]
    else:
        x = model.com_position(q0)[0] - feet[stance, 0]
    out = np.zeros(PLAN_STATE_SIZE)
    s = PlanState(out)
    s.stance = stance
    s.foot_x_W, s.foot_z_W = feet[stance]
    s.x_start_S = min(x, 0.5 * lip_model.X)
    s.L_prev = lip_model.X
    e0 = lip.orbit_energy(x, 0.0, lip_model.z0, lip_model.g)
    e_target = max(planner.e_des, planner.e_floor)
    s.X_step, s.L_des = plan_step(e0, x, e_target, lip_model, trigger_min(planner))
    s.E_plan = e0
    s.t_touchdown = -1.0
    s.swing_x0_S = feet[1 - stance, 0] - feet[stance, 0]
    s.swing_y0_S = feet[1 - stance, 1] - feet[stance, 1]
    s.swing_lag = 0.0
    s.swing_rate = 1.0
    return out


def _kernel_settings(
    planner: PlannerConfig,
    swing: SwingConfig,
    lip_model: LipModel,
    mass: float,
    time_step: float,
    swing_accel: float | None,
) -> np.ndarray:
    """The compiled update's settings vector (:data:`planner_law.PRM_SIZE`; NaN: off)."""
    k = planner_law
    nan = math.nan

    def opt(value: float | None) -> float:
        return nan if value is None else float(value)

    prm = np.full(k.PRM_SIZE, nan)
    tm = trigger_min(planner)
    values = {
        k.P_COM: lip_model.point == "com",
        k.P_Z0: lip_model.z0,
        k.P_X: lip_model.X,
        k.P_LO: lip_model.lo,
        k.P_HI: lip_model.hi,
        k.P_G: lip_model.g,
        k.P_MASS: mass,
        k.P_TRIGGER_MIN: opt(tm),
        k.P_SWING_ACCEL: opt(swing_accel),
        k.P_DT: time_step,
        k.P_SWITCH_POSITION: planner.switch == "position",
        k.P_TD_MIN_RATIO: planner.touchdown_min_ratio,
        k.P_TD_FORCE: planner.touchdown_force,
        k.P_CATCH_TIME: planner.catch_time,
        k.P_CATCH_ENERGY: planner.catch_energy,
        k.P_FREEZE: opt(planner.freeze_phase),
        k.P_TRIGGER_MIN_TIME: opt(planner.trigger_min_time),
        k.P_REPLAN_ENERGY: planner.replan_energy,
        k.P_REACHABLE: planner.reachable_replan,
        k.P_MEASURED_PREV: planner.measured_prev_step,
        k.P_CATCH_STEP: planner.catch_step,
        k.P_RETIME: swing.retime,
        k.P_RETIME_LAG: swing.retime_lag,
        k.P_RETIME_SPAN: swing.retime_span,
        k.P_TRANSFER_MIN_FORCE: opt(swing.transfer_min_force),
        k.P_TRANSFER: swing.weight_transfer,
        k.P_TRANSFER_MAX: swing.weight_transfer_max,
        k.P_TRANSFER_HORIZON: swing.transfer_force_horizon,
        k.P_TWO: 2.0,
        k.P_DROP: opt(planner.drop_slope),
    }
    if len(values) != k.PRM_SIZE:
        raise RuntimeError("planner settings: not every planner_law.P_* index is set")
    for index, value in values.items():
        prm[index] = float(value)
    return prm


class LipFootPlacementPlanner(LeafSystem):
    """Foot placement controller of section 2 with contact-consistent step trigger.

    Input ports:
        plant_state (14): plant q, v (plant order, SI).
        foot_forces_W (4): ground force on [right Fx, right Fz, left Fx, left Fz] [N], world.
        desired_orbit_energy (1): E_des [J/kg]; unconnected -> planner.e_des.
    Output ports:
        stance_leg (1): 0 right, 1 left.
        stance_foot_x (1): world x of the stance foot point [m].
        step_lengths (2): [L'_des, L_des] [m].
        orbit_energy (1): eq (3) of the planner's LIP point about the stance foot [J/kg].
        hip_orbit_energy (1): eq (3) of the hip about the stance foot point, y0 = H
            (planner.height) [J/kg]: the paper's quantity whatever the LIP point (the walking
            targets judge it).
        planner_state (PLAN_STATE_SIZE): the whole state vector, :class:`PlanState`.

    Args:
        planner, swing: the settings as the planner runs them (paper values substituted).
        lip_model: the LIP it plans with (z0, X, clamps).
        q0: the plant positions it starts at (:func:`initial_state`).
        time_step: the update period [s] (the plant's).
        swing_accel: the swing foot's acceleration bound [m/s^2] that bounds a re-plan
            (planner.reachable_replan); None: a re-plan is not bounded by the swing's reach.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        planner: PlannerConfig,
        swing: SwingConfig,
        lip_model: LipModel,
        q0: np.ndarray,
        time_step: float,
        swing_accel: float | None = None,
    ) -> None:
        super().__init__()
        self.set_name("lip_planner")
        self._cfg = planner
        self._model = lip_model
        self._lip = LipState(plant, lip_model)
        self._state_in = self.DeclareVectorInputPort("plant_state", 2 * model.NQ)
        self._forces_in = self.DeclareVectorInputPort("foot_forces_W", 4)
        self._edes_in = self.DeclareVectorInputPort("desired_orbit_energy", 1)
        self._prm = _kernel_settings(
            planner, swing, lip_model, self._lip.mass, time_step, swing_accel
        )
        self._x0 = initial_state(q0, planner, lip_model)
        self._xd = self.DeclareDiscreteState(BasicVector(self._x0))
        self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._update)
        xd_ticket = {self.xd_ticket()}
        self.DeclareVectorOutputPort(
            "stance_leg",
            1,
            lambda c, o: o.SetAtIndex(0, PlanState(c.get_discrete_state(0).value()).stance),
            prerequisites_of_calc=xd_ticket,
        )
        self.DeclareVectorOutputPort(
            "stance_foot_x",
            1,
            lambda c, o: o.SetAtIndex(0, PlanState(c.get_discrete_state(0).value()).foot_x_W),
            prerequisites_of_calc=xd_ticket,
        )
        self.DeclareVectorOutputPort(
            "step_lengths", 2, self._calc_steps, prerequisites_of_calc=xd_ticket
        )
        # The discrete state itself, copied out by Drake (no Python callback).
        self.DeclareStateOutputPort("planner_state", self._xd)
        self.DeclareVectorOutputPort(
            "orbit_energy",
            1,
            self._calc_energy,
            prerequisites_of_calc={self.xd_ticket(), self._state_in.ticket()},
        )
        self.DeclareVectorOutputPort(
            "hip_orbit_energy",
            1,
            self._calc_hip_energy,
            prerequisites_of_calc={self.xd_ticket(), self._state_in.ticket()},
        )

    @property
    def config(self) -> PlannerConfig:
        """The planner's settings as it runs them."""
        return self._cfg

    @property
    def lip_model(self) -> LipModel:
        """The LIP it plans with."""
        return self._model

    def _e_target(self, context: Context) -> float:
        e = self._edes_in.Eval(context)[0] if self._edes_in.HasValue(context) else self._cfg.e_des
        return max(e, self._cfg.e_floor)

    def _calc_steps(self, context: Context, out: BasicVector) -> None:
        s = PlanState(context.get_discrete_state(0).value())
        out.SetAtIndex(0, s.L_prev)
        out.SetAtIndex(1, s.L_des)

    def energy(self, q, v, s) -> float:
        """Orbit energy (eq 3) of the LIP point about planner state ``s``'s stance foot at
        plant positions ``q`` (7) and velocities ``v`` (7) [J/kg] (the ``orbit_energy``
        output)."""
        p = PlanState(s)
        x, xd = self._lip(q, v, p.foot_x_W, p.foot_z_W)
        return lip.orbit_energy(x, xd, self._model.z0, self._model.g)

    def energy_series(self, x: np.ndarray, s: np.ndarray) -> np.ndarray:
        """:meth:`energy` of each row of logged plant states ``x`` (N, 14) and planner states
        ``s`` (N, PLAN_STATE_SIZE): the same computation as the output port, after the
        simulation."""
        out = np.empty(len(x))
        for k, (xi, si) in enumerate(zip(x.tolist(), s.tolist())):
            out[k] = self.energy(xi[:7], xi[7:], si)
        return out

    def _calc_hip_energy(self, context: Context, out: BasicVector) -> None:
        xs = self._state_in.Eval(context)
        s = PlanState(context.get_discrete_state(0).value())
        x = xs[model.Q_X] - s.foot_x_W
        y0 = self._cfg.height  # H
        out.SetAtIndex(0, lip.orbit_energy(x, xs[model.NQ + model.Q_X], y0, self._model.g))

    def _calc_energy(self, context: Context, out: BasicVector) -> None:
        xs = self._state_in.Eval(context).tolist()
        s = context.get_discrete_state(0).value().tolist()
        out.SetAtIndex(0, self.energy(xs[:7], xs[7:], s))

    def _update(self, context: Context, discrete: DiscreteValues) -> None:
        """The periodic update: one call of the compiled kernel
        (:func:`lipwalk_drake.control.planner_law.planner_update`)."""
        out = np.empty(PLAN_STATE_SIZE)
        planner_law.planner_update(
            context.get_discrete_state(0).value(),
            self._state_in.Eval(context),
            self._forces_in.Eval(context),
            self._e_target(context),
            context.get_time(),
            self._prm,
            out,
        )
        discrete.set_value(0, out)
