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
re-timed phase.

As a Drake system: the state is the one discrete vector, changed only by the periodic update
event; the outputs are functions of it and the inputs. With the COM as LIP point the update and
``orbit_energy`` take the COM and the angular momentum from the closed form
:func:`lipwalk_drake.planar.com_momentum_x` (compiled, no plant context); nothing in the
system object changes after __init__.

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
from lipwalk_drake.control_config import PlannerConfig, SwingConfig
from lipwalk_drake.lip import LipModel, plan_step
from lipwalk_drake.systems.ports import PLAN_STATE_SIZE, PlanState


class LipState:
    """The LIP point state of the planner (hip or whole-body COM) from a plant state.

    Holds only constants (the LIP model and the total mass of ``plant``); the COM and its
    angular momentum come from the closed form :func:`lipwalk_drake.planar.com_momentum`.
    """

    def __init__(self, plant: MultibodyPlant, lip_model: LipModel) -> None:
        self._lip = lip_model
        self._mass = plant.CalcTotalMass(plant.CreateDefaultContext())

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


def _swing_foot_S(s: PlanState, q: np.ndarray, v: np.ndarray) -> tuple[float, float, float, float]:
    """The swing foot point's (x, y) [m] and (xdot, ydot) [m/s] in S (about planner state
    ``s``'s stance foot) at plant positions ``q`` and velocities ``v``; the velocity by a
    directional difference of the closed-form kinematics along qdot = v."""
    st = int(s.stance)
    h = 1e-6
    feet = model.foot_points(q)
    feet_h = model.foot_points(q + h * v)
    return (
        feet[1 - st, 0] - s.foot_x_W,
        feet[1 - st, 1] - s.foot_z_W,
        (feet_h[1 - st, 0] - feet[1 - st, 0]) / h,
        (feet_h[1 - st, 1] - feet[1 - st, 1]) / h,
    )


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
        self._swing_accel = swing_accel
        self._cfg = planner
        self._sw = swing
        self._model = lip_model
        self._trigger_min = trigger_min(planner)
        self._lip = LipState(plant, lip_model)
        self._state_in = self.DeclareVectorInputPort("plant_state", 2 * model.NQ)
        self._forces_in = self.DeclareVectorInputPort("foot_forces_W", 4)
        self._edes_in = self.DeclareVectorInputPort("desired_orbit_energy", 1)
        self._dt = time_step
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
        p, sw, m = self._cfg, self._sw, self._model
        # The state as Python floats: the same arithmetic as on numpy scalars, fewer numpy calls.
        state = context.get_discrete_state(0).value().tolist()
        s = PlanState(state)  # named view: writes go to ``state``
        xs = self._state_in.Eval(context)
        q, v = xs[:7], xs[7:]
        stance = int(s.stance)
        x, xd, com_vx = self._lip.with_com_velocity(xs, s.foot_x_W, s.foot_z_W)
        X_step = s.X_step
        x_acc = x
        if sw.retime:  # the swing's own progress decides when a touchdown counts
            x_acc = x - s.swing_lag * (X_step - s.x_start_S)
        catching = s.catch > 0.0
        if catching:  # the catch swing's own time decides when a touchdown counts
            f = self._forces_in.Eval(context)
            since = context.get_time() - s.t_catch
            switch = (
                since >= p.touchdown_min_ratio * p.catch_time  # the catch swing's duration
                and f[2 * (1 - stance) + 1] > p.touchdown_force
            )
        elif p.switch == "position":
            switch = x >= X_step
        else:
            f = self._forces_in.Eval(context)
            fz_swing = f[2 * (1 - stance) + 1]
            switch = x_acc >= p.touchdown_min_ratio * X_step and fz_swing > p.touchdown_force
        e_target = self._e_target(context)
        if switch:
            feet = model.foot_points(q)
            new = 1 - stance
            s.stance = new
            s.foot_x_W, s.foot_z_W = feet[new]
            x, xd, _ = self._lip.with_com_velocity(xs, feet[new, 0], feet[new, 1])
            s.x_start_S = x
            s.transfer_hold = 1.0 if sw.transfer_min_force is not None else 0.0
            s.L_prev = -x if p.measured_prev_step else s.L_des
            s.steps += 1
            s.t_touchdown = context.get_time()
            s.swing_x0_S = feet[stance, 0] - feet[new, 0]
            s.swing_y0_S = feet[stance, 1] - feet[new, 1]
            s.catch = 0.0
            s.post_catch = 1.0 if catching else 0.0
        elif s.post_catch > 0.0 and x < s.x_start_S:
            # After a catch the point first keeps moving back toward the new foot: the
            # stance's swing starts from where it turns (x is monotone only from there).
            s.x_start_S = x
        x_start = s.x_start_S
        ph = (x - x_start) / (m.X - x_start) if m.X > x_start else 1.0
        e = lip.orbit_energy(x, xd, m.z0, m.g)
        if switch or p.freeze_phase is None or ph < p.freeze_phase:
            t_left = 0.0
            if p.trigger_min_time is not None and s.t_touchdown >= 0.0:
                t_left = p.trigger_min_time - (context.get_time() - s.t_touchdown)
            s.X_step, s.L_des = plan_step(e, x, e_target, m, self._trigger_min, xd, t_left)
            s.E_plan = e
        elif p.reachable_replan and abs(e - s.E_plan) > p.replan_energy:
            # A disturbance (a push) changed the energy after the freeze: re-plan L_des for the
            # same trigger.
            L = lip.step_length(e, X_step, e_target, m)
            if self._swing_accel is not None and L > s.L_des:
                # A longer step only as far as the swing foot can still get, and stop, before
                # the LIP point reaches the trigger.
                xs, vs, t_hold = self._swing_state(context, s, q, v)
                t_rem = lip.time_to_reach(x, xd, X_step, m.z0, m.g) - t_hold
                if t_rem < math.inf:
                    reach = xs + lip.reach_distance(max(t_rem, 0.0), vs, self._swing_accel)
                    L = max(s.L_des, min(L, reach - X_step))
            s.L_des = L
            s.E_plan = e
        if sw.transfer_min_force is not None:
            fz = self._forces_in.Eval(context)[2 * int(s.stance) + 1]
            if s.transfer_hold > 0.0 and not switch:
                since = context.get_time() - s.t_touchdown
                fz_ahead = fz
                if sw.transfer_force_horizon > 0.0:
                    fz_ahead = fz + (fz - s.stance_fz) * (sw.transfer_force_horizon / self._dt)
                loaded = min(fz, fz_ahead) >= sw.transfer_min_force
                if since >= sw.weight_transfer_max or (since >= sw.weight_transfer and loaded):
                    s.transfer_hold = 0.0
            s.stance_fz = fz
        if p.catch_step:
            self._catch(context, s, q, v, x, xd, switch)
        if sw.retime and s.catch <= 0.0:
            # The swing source moves the curve with the COM's own velocity, so integrate that
            # (L / (m z0) also counts the swing leg's angular momentum).
            if m.point == "com":
                xd = com_vx
            self._advance_swing_phase(s, q, x, xd, switch)
        discrete.set_value(0, np.array(state))

    def _swing_state(
        self, context: Context, s: PlanState, q: np.ndarray, v: np.ndarray
    ) -> tuple[float, float, float]:
        """The swing foot's x [m] and xdot [m/s] in S and the shortest time [s] before it may
        lift off (the weight transfer's minimum, swing.weight_transfer, from the touchdown)."""
        x_sw, _, vx_sw, _ = _swing_foot_S(s, q, v)
        t_hold = 0.0
        if s.transfer_hold > 0.0 or s.t_touchdown < 0.0:
            since = context.get_time() - s.t_touchdown if s.t_touchdown >= 0.0 else 0.0
            t_hold = max(self._sw.weight_transfer - since, 0.0)
        return x_sw, vx_sw, t_hold

    def _catch(
        self,
        context: Context,
        s: PlanState,
        q: np.ndarray,
        v: np.ndarray,
        x: float,
        xd: float,
        switch: bool,
    ) -> None:
        """Start a catch step once the capture point is behind the stance foot, and re-plan
        the catch foothold of one under way (planner.catch_step)."""
        m = self._model
        t = context.get_time()
        if s.catch <= 0.0:
            in_transfer = s.transfer_hold > 0.0 or (
                s.t_touchdown >= 0.0 and t - s.t_touchdown < self._sw.weight_transfer
            )
            if switch or in_transfer or lip.capture_point(x, xd, m.z0, m.g) >= 0.0:
                return
            s.catch = 1.0
            s.t_catch = t
            s.catch_x0_S, s.catch_y0_S, s.catch_vx0_S, s.catch_vy0_S = _swing_foot_S(s, q, v)
            s.swing_lag, s.swing_rate = 0.0, 1.0
        tau = s.t_catch + self._cfg.catch_time - t  # the catch swing's duration
        e_catch = self._cfg.catch_energy
        s.catch_foot_S = lip.catch_foothold(x, xd, tau, e_catch, m.hi * m.X, m.z0, m.g)[0]

    def _advance_swing_phase(
        self, s: PlanState, q: np.ndarray, x: float, xd: float, switch: bool
    ) -> None:
        """Integrate the swing curve's phase deficit delta over one tick (swing.retime)."""
        sw = self._sw
        if switch:
            s.swing_lag, s.swing_rate = 0.0, 1.0
            return
        X_step, x_start = s.X_step, s.x_start_S
        span = X_step - x_start
        if span <= 1e-6:
            return
        sig = (x - x_start) / span - s.swing_lag
        x_sw = model.swing_foot_x(q, int(s.stance))
        xs0 = s.swing_x0_S
        xe = X_step + s.L_des
        c = min(max(sig, 0.0), 1.0)
        lag = xs0 + (xe - xs0) * c * c * (3.0 - 2.0 * c) - x_sw
        k = 1.0 - (lag - sw.retime_lag) / sw.retime_span
        k = min(max(k, 0.0), 1.0)
        s.swing_rate = k
        if k < 1.0:
            s.swing_lag += self._dt * (1.0 - k) * xd / span
