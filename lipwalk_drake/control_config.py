"""Settings of the walking controller: LIP planner, swing trajectories, task-space controller.

Every value the paper leaves open is a field here with its default and the reason for it. These
dataclasses are nested into :class:`lipwalk_drake.scenario.Scenario` and loaded from YAML with
``pydrake.common.yaml.yaml_load_typed``.

Two families of fields:

* the paper's own parameters (E_des, H, T_min, X = 0.5 mu y0, the clamps 0.6X / 1.6X, h, the
  gains, the torque limit), used as printed;
* *completions*: additions beyond the paper that make the method work on the Table 1 robot.
  Each is a switchable field declared with :func:`completion`, which holds its paper value
  (also named in brackets in its comment). They take effect only with ``controller.mode =
  "completed"`` (the default); ``controller.mode = "paper"`` switches every completion to its
  paper value at once (:func:`with_paper_values`), so ``--set controller.mode=paper`` runs the
  paper's method as written on the same scenario.

A setting that can be off is off as a real value: ``null`` (None) for an optional number, False
for a switch, never a magic number.

:func:`walking_config` is the one home of what the three walking systems run with: these
configs with the paper values substituted, and the quantities derived from them (the LIP's
height z0, trigger X and clamps, mu_plan, the vertical task's target). :func:`check_configs`
rejects values the controller cannot honour.
"""

from __future__ import annotations

import dataclasses as dc
import math
from typing import Any, TypeVar

from lipwalk_drake import lip
from lipwalk_drake.lip import LipModel
from lipwalk_drake.model import swing_accel_bound
from lipwalk_drake.swing import PEAK_ACCEL_FACTOR

PAPER = "paper"
COMPLETED = "completed"

_C = TypeVar("_C")


def completion(default: Any, paper: Any) -> Any:
    """A completion field: ``default`` is its value with controller.mode = "completed", ``paper``
    the paper's (kept in the field's metadata for :func:`with_paper_values`)."""
    return dc.field(default=default, metadata={PAPER: paper})


@dc.dataclass
class PlannerConfig:
    """LIP foot-placement planner (paper section 2, eqs 3-18)."""

    # Desired orbit energy E_des [J/kg] (eq 14). The paper runs 0 and 0.5.
    e_des: float = 0.5
    # Height y0 of the hip LIP [m] and the hip-height target H of eq (20). The paper uses 0.75 m.
    height: float = 0.75
    # Minimum step period T_min [s] of eq (12), which sets E_max [null: the swing leg's own,
    # step_time_min]. The horizontal swing curve (3 s^2 - 2 s^3 in the phase, eqs 27/28 and the
    # smooth curve alike) asks for a peak acceleration of 6 D / T^2 over its travel D = 4 X in
    # a steady gait (from X + L behind the stance foot to X + L ahead, L = X), and the hip
    # torque limit gives the stretched leg's tip at most a = torque_limit * 0.8 m / 2.145 kg m^2
    # (56 m/s^2 at 150 N m; 45-52 measured with the hips saturated), so T_min =
    # swing.weight_transfer + sqrt(24 X / a): 0.32 s for the COM LIP (X = 0.195 m, E_max =
    # 0.65 J/kg), 0.25 s for the paper's hip LIP (X = 0.15 m, 0.65). Faster, the swing lands
    # short of its foothold, the step adds energy instead of removing it and the gait runs
    # away: measured, E_des 0.68 walks and 0.7 falls at 150 N m, 0.5 / 0.6 at 120 N m; at
    # 200 N m (E_max 0.87) 0.8 falls, another limit first: a bound, not a promise
    # (docs/tuning.md).
    t_min: float | None = None
    # Duration of a catch step's swing [s] (catch_step). Its travel, from the trailing foot to
    # at most com_step_max_ratio X = 0.21 m behind the COM, is at most ~0.4 m: the weight
    # transfer's 0.03 s + sqrt(6 * 0.4 m / 56 m/s^2) = 0.24 s, so 0.25 s.
    catch_time: float = 0.25
    # Friction the plan counts on [-]: the planner's trigger X (eq 11), its clamps (eq 18), the
    # E_max of eq 12 and the controller's friction limit use mu_plan = min(contact.mu, mu_design).
    # Friction bounds a step (eq 10: |x| < mu y0), it does not set its length: above mu_design
    # the step is set by the swing leg's reach and time, and a floor with more friction leaves
    # the gait as it is and only adds margin (|Fx|/(mu Fz) falls as mu_design / mu). 0.4: the
    # longest step of the paper's planner, 1.6 X = 0.8 mu y0, is the leg's 0.278 m reach ahead
    # of the hip at mu ~ 0.46, so 0.4 keeps it inside with margin. Below 0.4 the steps shrink
    # with mu.
    mu_design: float = 0.4
    # Step trigger X = trigger_ratio * mu_plan * y0 [m] (eq 11; the paper's ratio is 0.5). Used
    # with lip_point = "hip" (the paper's planner).
    trigger_ratio: float = 0.5
    # Clamps of eq (18) on L_des as multiples of X (paper 0.6 and 1.6), lip_point = "hip".
    step_min_ratio: float = 0.6
    step_max_ratio: float = 1.6

    # --- completions (paper values in brackets) -----------------------------------------------
    # LIP point ["hip"]: "com" models the whole-body COM as the LIP at height com_height, with
    # its velocity taken from the angular momentum about the stance foot, L / (m z0). At Table 2
    # the COM is 4.2 cm ahead of the hip and 0.61 m high; with the hip as LIP point the model
    # builds in ~+0.2 J/kg per step the planner cannot remove, so energy is not controllable.
    lip_point: str = completion("com", paper="hip")
    # LIP height z0 of the COM [m] (lip_point = "com"); also the COM-height target of the
    # vertical task when controller.height_task = "com". 0.61 m: the COM height over the stance
    # foot point at Table 2, where the hip stands at H = 0.75 m.
    com_height: float = 0.61
    # Step trigger of the COM LIP, X = ratio * mu_plan * z0 [m] [paper: 0.5 * mu * y0], the ratio
    # scheduled linearly on the scenario's energy target max(e_des, e_floor): from
    # com_trigger_ratio_slow at e_floor to com_trigger_ratio at trigger_schedule_energy and
    # above (fixed for a run: a change of the desired_orbit_energy input keeps X). A longer
    # stance than the paper's gives the swing leg 0.35-0.6 s per step, so its accelerations and
    # their friction load stay moderate: the swing foot's peak acceleration grows as 1/T^2.
    # Fast gaits (0.8: X = 0.195 m) need the time; slow gaits have little swing reaction to
    # offset the LIP's own touchdown ratio L/z0, so a shorter step (0.75: X = 0.183 m, L/z0 =
    # 0.30 < mu_plan) keeps the landing foot inside the cone.
    com_trigger_ratio: float = 0.8
    com_trigger_ratio_slow: float = 0.75
    trigger_schedule_energy: float = 0.5
    # Clamps of L_des for the COM LIP, multiples of X [0.6, 1.6]. 1.1 X = 0.215 m keeps the
    # touchdown LIP friction ratio L/z0 = 0.35 under mu_plan = 0.4, with ~12 % left for the
    # touchdown impact, and the foot inside the leg's reach (0.278 m ahead of the hip, whose
    # COM is ~4 cm ahead).
    com_step_min_ratio: float = 0.6
    com_step_max_ratio: float = 1.10
    # Floor on the planner's own energy target [J/kg] [0]: the planner tracks
    # max(E_des, e_floor). E = 0 means coming to rest over the foot, a degenerate target for a
    # correct LIP point (a target of exactly 0 stalls and falls); 0.15 keeps the COM moving.
    e_floor: float = completion(0.15, paper=0.0)
    # Phase s = (x + L')/(L' + X) after which L_des is frozen for the rest of the stance [null:
    # never frozen, recomputed every tick up to the step]. 0.3: the energy estimate is settled
    # after the touchdown transient, and the swing foot's goal no longer moves in the last part
    # of its swing.
    freeze_phase: float | None = completion(0.3, paper=None)
    # After the freeze, L_des is re-planned only if the orbit energy moves by more than this
    # [J/kg] from the value it was planned with [the paper freezes nothing]. 0.05: ~5x the LIP
    # estimate's within-stance drift (the legs' mass makes the orbit energy drift), while a
    # 100 N x 0.1 s push changes it by ~0.2-0.4.
    replan_energy: float = 0.05
    # A re-plan lengthens the step only as far as the swing foot can still get and stop before
    # the LIP point reaches the trigger, accelerating and braking at the most the hip torque
    # limit gives the stretched leg (controller.torque_limit * 0.8 m / 2.145 kg m^2 = 56 m/s^2
    # at 150 N m, model.swing_accel_bound) [False: nothing is re-planned]. A physical bound in
    # place of a phase window (0.7 of the stance before): a late push still gets the step the
    # swing can make.
    reachable_replan: bool = completion(True, paper=False)
    # Move the step trigger closer (down to trigger_min_ratio * X) when even the longest step
    # cannot bring the energy down to the target [False]: eq (6) removes
    # g/(2 z0) (L^2 - X^2), so with L limited by friction and reach only an earlier step removes
    # more energy after a forward push. Decided with L_des, up to freeze_phase.
    adaptive_trigger: bool = completion(True, paper=False)
    # Closest trigger, as a multiple of X [1]. 0.6: at the fastest gait the swing still has
    # ~T_min = 0.25 s to reach its foothold.
    trigger_min_ratio: float = 0.6
    # ... and never so close that the stance would last less than this [s] (null: no bound);
    # the LIP's closed-form solution gives where the point gets in that time. Off: after a
    # forward push an earlier step is the only way energy comes down (docs/tuning.md).
    trigger_min_time: float | None = None
    # When the stance switches ["position": when the LIP point reaches X]. "touchdown": when the
    # swing foot's normal force passes touchdown_force once the LIP point is past
    # touchdown_min_ratio * X; switching on position alone fails when the new stance foot has
    # bounced off or not yet arrived.
    switch: str = completion("touchdown", paper="position")
    # Swing-foot normal force that counts as touchdown [N]: ~13% of the 382 N weight, well
    # above contact noise, reached within a few ms of landing.
    touchdown_force: float = 50.0
    # Touchdown is accepted only once x >= touchdown_min_ratio * X (a scuff at lift-off must not
    # switch the stance, and an early landing would shorten the step the planner counted on).
    # 0.9: a landing up to 10 % of X (~2 cm) early changes the next orbit energy by < 0.03 J/kg.
    touchdown_min_ratio: float = 0.9
    # L' of a new stance (the distance from its foot back to the LIP point, where the paper's
    # swing curve of eqs 27/28 starts; the step_lengths output) is measured: the LIP point's
    # position at the switch, -x [False: the L_des the last step was planned with]. A foot
    # lands where it does, not exactly where it was planned.
    measured_prev_step: bool = completion(True, paper=False)
    # Catch step [False: the planner only steps forward]: once the LIP point's capture point
    # xi = x + Tc xdot about the stance foot is behind the foot (xi < 0; E < 0 with x < 0, or
    # moving backward with E > 0), the point will never reach the trigger X, only fall back
    # over the foot (after a backward push). The swing foot is then sent, along a time-
    # parameterised curve lasting t_min (the shortest step period the leg makes, eq 12), to
    # the foothold L_b behind the point's predicted touchdown state (closed-form LIP solution)
    # where the orbit energy about the new foot becomes catch_energy < 0: the point stops
    # before the new foot and walks forward again under the normal law (lip.catch_foothold).
    # L_b is bounded like a forward step, by com_step_max_ratio X (friction |x| < mu z0 at the
    # touchdown; the leg reaches ~0.32 m behind the COM). The touchdown counts once
    # touchdown_min_ratio of the catch swing's time has passed. Only with switch = "touchdown":
    # the catch step's touchdown is the swing foot's normal force.
    catch_step: bool = completion(True, paper=False)
    # Orbit energy the catch step aims for about its new foot [J/kg], < 0. -0.05: the LIP
    # estimate scatters by ~0.02 J/kg about a touchdown (the trailing foot's load, the swing
    # leg's momentum), so at -0.05 the point surely turns, sqrt(-2 z0 E / g) = 0.11 m ahead of
    # the new foot; from there one shortest forward step (0.6 X) brings the energy back to
    # ~0.12 J/kg (eq 6), near the e_floor target.
    catch_energy: float = -0.05
    # Drop landing: the steepest slope q [-] the COM may descend into a landing at [null: the
    # COM height never moves]. Once a step had to be clamped at its longest
    # (com_step_max_ratio X) and the LIP's step, trigger included, cannot bring the orbit
    # energy down to the target, the COM height target descends from over the foot to the
    # trigger along a parabola that arrives at slope -q. After the touchdown the COM goes on
    # along that path through the weight transfer (the landing foot comes to rest first), then
    # rises back to com_height over its foot: the new leg turns the COM velocity upward with an
    # impulse along itself and takes 2 q |d_x| / (d_z + q |d_x|) of the horizontal speed (d the
    # leg's direction; ~12 % at q = 0.2): a rimless wheel's collision, where the LIP's longest
    # step removes ~0.07 J/kg. q is the smallest slope that brings the energy to the target
    # (control.planner_law.drop_slope), at most this. 0.2: the descent of the physical basin's
    # recovering motions (the COM comes down at -0.24 to -0.27 m/s at 1.2-1.3 m/s, a 2 cm
    # drop; docs/basin.md). Used only on a floor with more friction than the plan counts on
    # (contact.mu > mu_plan): the collision thrusts along the landing leg at the LIP
    # touchdown's own ratio L/z0 = 0.35, and mu_plan keeps only 12 % beyond that ratio (at
    # mu = 0.4 the eight paper cases slid 2.4-20 mm with it), so the paper's cases run without
    # it; on such floors it spends friction beyond mu_design. With the COM LIP and the COM
    # height task only. Measured on held-out suites 2038-2044: 558 -> 561 of 591 pass, falls
    # 17 -> 6 (docs/history.md, "The drop landing").
    drop_slope: float | None = completion(0.2, paper=None)


@dc.dataclass
class SwingConfig:
    """Swing-foot trajectory in the LIP point's horizontal position (section 3, eqs 19-28)."""

    # Maximum swing-foot clearance h [m] (eq 23). 0.03 m: clears the ground (flat floor, 2 mm
    # contact penetration) with margin while keeping the swing leg's vertical accelerations,
    # (16 h s^2 (1-s)^2: peak 32 h / T^2), and their share of the stance foot's friction load,
    # low. (Table 2 starts the swing foot 0.04 m high.)
    clearance: float = 0.03
    # ["paper"]: eqs (27)(28) as printed, two sine pieces in x_hip. "smooth": one curve over
    # the whole stance in the phase s = (x + L')/(L' + X), horizontal 3s^2 - 2s^3 from where
    # the swing foot actually is at lift-off to X + L_des, vertical 16 h s^2 (1-s)^2. The paper's
    # curve asks for ~54 m/s^2 at lift-off after a short step; the smooth one peaks at lift-off
    # and touchdown, where the swing reaction eases the stance foot's friction load.
    shape: str = completion("smooth", paper="paper")
    # Depth below the ground [m] the smooth swing target ends at, s = 1 [0]. 0: the descent
    # slope below makes the touchdown sure without aiming into the ground (which lands early).
    landing_depth: float = completion(0.0, paper=0.0)
    # The smooth target reaches the ground descending at press_slope metres per metre of
    # LIP-point travel and keeps descending beyond s = 1 until touchdown [0: tangent landing,
    # then hold]. 0.15: a 0.1-0.15 m/s vertical landing speed at 0.7-1 m/s of COM speed, so the
    # foot lands at s ~ 1 despite ~1 cm tracking errors (1 cm / 0.12 m/s = 80 ms late at worst)
    # with an impact impulse (38.9 kg x 0.12 m/s ~ 5 N s) the stance leg absorbs.
    press_slope: float = completion(0.15, paper=0.0)
    # If set, the descent slope is instead press_speed / xdot_X per stance [m/s], xdot_X the
    # LIP's speed at the trigger (eqs 3, 4), so the vertical landing speed is the same at every
    # walking speed [null: the fixed press_slope]. Off (measured in docs/tuning.md).
    press_speed: float | None = completion(None, paper=None)
    # Weight-transfer time after touchdown [s] [0]: the new swing foot is held where it is for
    # this long while the new stance leg takes the load. 30 ms: ~1/3 of the contact period
    # 2 pi sqrt(m/k) = 88 ms, enough to unload the trailing foot without a jerk.
    weight_transfer: float = completion(0.03, paper=0.0)
    # ... and beyond it, up to weight_transfer_max [s], until the new stance foot's measured
    # normal force is back above transfer_min_force [N] [null: a fixed weight_transfer]. A hard
    # landing rebounds (the contact is a spring: the load dips ~30 ms after the impact), and a
    # swing started in that dip loads a barely loaded stance foot past its cone. 100 N: ~1/4 of
    # the 382 N weight, so the foot's cone mu Fz covers the swing's start-up reaction. 80 ms:
    # less than one contact period (88 ms) past the landing.
    transfer_min_force: float | None = completion(100.0, paper=None)
    weight_transfer_max: float = 0.08
    # ... the normal force taken as extrapolated this far ahead along its last change [s] [0:
    # the measured value], so a force passing 100 N on its way down into the rebound's dip does
    # not end the transfer. Off (measured in docs/tuning.md).
    transfer_force_horizon: float = 0.0
    # Landing guard [null: none]: while the swing foot's own horizontal progress sigma toward
    # X + L_des is past guard_start, it may not come below guard_height (1 - sigma) /
    # (1 - guard_start) [m]. A foot slowed down by the friction scaling then lands where it was
    # sent, with little horizontal speed, instead of scuffing down short. 1 cm over the last
    # 20 % of the swing (~4 cm): five times the 2 mm contact penetration, a third of the
    # clearance, so the guard never lifts a foot that is on time.
    guard_height: float | None = completion(0.01, paper=None)
    guard_start: float = 0.8
    # Vertical speed at which a catch step's swing foot (planner.catch_step) reaches the
    # ground and keeps descending until touchdown [m/s]. 0.1: the landing speed press_slope
    # gives a forward step, for the same reasons (a sure touchdown despite ~1 cm tracking
    # errors, a small impact impulse).
    catch_landing_speed: float = 0.1
    # Re-time the swing against the foot's actual progress [False: the swing curve's phase is
    # the LIP point's s]. True: the curve (both rows) follows sigma = s - delta; the planner
    # integrates the phase deficit delta at the rate (1 - kappa) ds/dt, kappa = 1 - (lag -
    # retime_lag) / retime_span clamped to [0, 1], lag the swing foot's horizontal shortfall
    # behind the curve at sigma [m], and a touchdown counts once x - delta (L' + X_step), not
    # x, is past touchdown_min_ratio X_step. A foot held back (by the friction scaling, the
    # weight transfer) is then not asked to catch up at a speed whose reaction the stance foot
    # cannot carry. 8 cm: the largest lag of an undisturbed step (so steady walking is
    # unchanged); 4 cm more stop the curve. Sensitive (docs/tuning.md).
    retime: bool = completion(True, paper=False)
    retime_lag: float = 0.08
    retime_span: float = 0.04


@dc.dataclass
class ControllerConfig:
    """Task-space PD controller of eq (36)."""

    # "paper": eq (36) exactly as written (and every completion off); "completed": eq (36)
    # completed as described in lipwalk_drake/systems/controller.py.
    mode: str = "completed"
    # Task-space PD gains for [theta, y_hip, x_swing, y_swing] (eq 36). kp 400 1/s^2, kd 40 1/s:
    # critically damped (kd = 2 sqrt(kp)) with a 20 rad/s bandwidth, well under the 1 kHz loop.
    kp: list[float] = dc.field(default_factory=lambda: [400.0, 400.0, 400.0, 400.0])
    kd: list[float] = dc.field(default_factory=lambda: [40.0, 40.0, 40.0, 40.0])
    # Symmetric joint torque limit [N*m] for every actuator. 150 N*m: about 4x the static knee
    # torque of the 38.9 kg robot at the Table 2 crouch, a size typical of electric leg actuators.
    torque_limit: float = 150.0

    # --- completions (paper values in brackets) -----------------------------------------------
    # Use the 1-D null space of J_tsk so that the unactuated (torso pitch) row of eq (30)
    # holds [False: q_ddot = J# P_ddot only]. Eq (36) leaves that row unbalanced: at Table 2 it
    # commands 64.7 rad/s^2 of pitch and its feedback gain has an eigenvalue of -75, so the
    # literal law destabilises for any positive gain. Still no inverse of M.
    null_space: bool = completion(True, paper=False)
    # Track y = P - P_des(x(q)) with the swing targets' dependence on the phase x(q) inside
    # the Jacobian (virtual constraints) [False: P_ddot_des from the LIP's x_ddot = g x / y0].
    phase_in_jacobian: bool = completion(True, paper=False)
    # Vertical task ["hip": hip height H]. "com": the COM height com_height, so the LIP point
    # really stays at its modelled height while the swing leg moves.
    height_task: str = completion("com", paper="hip")
    # Scale the swing part of the commanded acceleration down (closed form, no M^-1) whenever
    # the predicted stance-foot |Fx| would pass friction_margin * mu_plan * Fz [null: never].
    # 0.92 (0.37 at mu = 0.4): 8 % under the cone for the rigid model's error against the
    # compliant contact (the measured force is one tick old).
    friction_margin: float | None = completion(0.92, paper=None)
    # Bound the friction cone of the swing scaling also by the measured normal force
    # extrapolated this far ahead along its last change [s] [0: the last measured value]. The
    # measurement is a tick old and the rigid pinned model cannot foresee the contact's own
    # rebound after a landing (the normal force can fall 15 N/ms). 2 ms: two ticks, the age of
    # the measurement when the command acts.
    normal_force_lookahead: float = completion(0.002, paper=0.0)
    # Likewise scale the swing part down whenever a predicted torque would pass torque_limit
    # [False], so the saturation does not distort the posture tasks.
    torque_scaling: bool = completion(True, paper=False)
    # The scaling acts on the horizontal swing row only (False) or on both swing rows (True).
    # False: the horizontal swing acceleration is what loads the stance foot's friction.
    scale_vertical: bool = False
    # When the scaling binds, scale the swing foot's own horizontal acceleration (the foot
    # coasts) instead of the phase-coupled row, which still drags the foot along with the LIP
    # point at beta = 0 [False]. Off (measured in docs/tuning.md).
    coast_swing: bool = completion(False, paper=False)
    # How the commanded task acceleration is made feasible ["beta": scale the swing row(s) by
    # beta in [0, 1], see friction_margin]. "qp": the whole task acceleration r (all four rows,
    # the phase-coupled swing terms included) is replaced by the feasible one nearest to the
    # command in the weighted norm qp_weights, subject to the same friction margin and torque
    # limit (tau and lambda are affine in r; a 4-variable QP solved by a small active set).
    # "beta_qp": beta, then the "qp" from the scaled command whenever that is still infeasible
    # (rows the swing scale cannot fix: the posture rows alone would pull on the ground, leave
    # the cone or pass the torque limit): the swing gives way first, then every row (weighted),
    # so every command sent is feasible whenever a feasible one exists. With "beta" such a
    # command goes out as it is (after a forward push the predicted stance-foot Fz went to
    # -195 N and the foot slid 15 mm); the QP runs on those ticks only (with transfer_qp's,
    # 136 of the 8001 ticks of the paper's push case, 48 before; docs/history.md). Until
    # 2026-12-24 the QP ran only at beta = 0, and whether a tick got there could hang on the
    # sign of rounding noise in a swing row of ~0 (docs/history.md).
    feasibility: str = completion("beta_qp", paper="beta")
    # During the weight-transfer time, once the trailing foot has left the ground (its normal
    # force < 1 N) and the command is infeasible, use the nearest feasible whole task
    # acceleration (the "qp" feasibility) [False: no friction or torque check in the
    # transfer]: the landing's rebound can unload the new stance foot inside the transfer while
    # the posture tasks still ask for accelerations its cone cannot carry.
    transfer_qp: bool = completion(True, paper=False)
    # Weights of [theta, height, x_swing, y_swing] deviations in the "qp" feasibility and
    # transfer_qp [-] (larger: kept closer to the command). Posture rows stiff, the horizontal
    # swing gives way first, then the swing height.
    qp_weights: list[float] = dc.field(default_factory=lambda: [100.0, 100.0, 1.0, 10.0])


def planning_mu(mu: float, planner: PlannerConfig) -> float:
    """The friction coefficient the plan and the controller count on, min(mu, mu_design) [-]
    (``mu``: the floor's, ``contact.mu``); see ``PlannerConfig.mu_design``."""
    return min(float(mu), float(planner.mu_design))


def with_paper_values(config: _C) -> _C:
    """A copy of ``config`` (a PlannerConfig, SwingConfig or ControllerConfig) with every
    completion at its paper value (the ``paper`` of its :func:`completion` field)."""
    paper = {f.name: f.metadata[PAPER] for f in dc.fields(config) if PAPER in f.metadata}
    return dc.replace(config, **paper)


def lip_model(planner: PlannerConfig, mu: float) -> LipModel:
    """The LIP ``planner`` plans with on a floor of friction ``mu`` [-] (``contact.mu``).

    ``planner`` as the planner runs it (paper values substituted, :func:`walking_config`).
    Hip (the paper): z0 = H, X = trigger_ratio mu_plan H (eq 11), clamps step_min_ratio and
    step_max_ratio (eq 18). COM: z0 = com_height, X = ratio mu_plan z0 with the ratio scheduled
    on the energy target max(e_des, e_floor) (see ``com_trigger_ratio``), the COM clamps.
    """
    pl = planner
    mu = planning_mu(mu, pl)
    if pl.lip_point == "hip":
        X = pl.trigger_ratio * mu * pl.height
        return LipModel("hip", pl.height, X, pl.step_min_ratio, pl.step_max_ratio, mu)
    if pl.lip_point != "com":
        raise ValueError(f"planner.lip_point = {pl.lip_point!r}: one of 'hip', 'com'")
    e_t = max(pl.e_des, pl.e_floor)
    e_lo, e_hi = pl.e_floor, pl.trigger_schedule_energy
    w = 1.0 if e_hi <= e_lo else min(max((e_t - e_lo) / (e_hi - e_lo), 0.0), 1.0)
    ratio = pl.com_trigger_ratio_slow + w * (pl.com_trigger_ratio - pl.com_trigger_ratio_slow)
    X = ratio * mu * pl.com_height
    return LipModel("com", pl.com_height, X, pl.com_step_min_ratio, pl.com_step_max_ratio, mu)


@dc.dataclass(frozen=True)
class WalkingConfig:
    """What the three walking systems run with (:func:`walking_config`).

    ``planner``, ``swing`` and ``controller`` are the scenario's configs as the systems honour
    them: with controller.mode = "paper" every completion at its paper value, and no catch step
    without touchdown switching. ``lip`` is the LIP they plan with (z0, X, clamps, mu_plan).
    """

    planner: PlannerConfig
    swing: SwingConfig
    controller: ControllerConfig
    lip: LipModel
    # The vertical task's target [m] over the stance foot: com_height (controller.height_task
    # "com") or the hip height H of eq (20).
    height_target: float
    # The swing foot's acceleration bound [m/s^2] a re-plan counts on
    # (planner.reachable_replan; None: off), model.swing_accel_bound(controller.torque_limit).
    swing_accel: float | None = None


def walking_config(
    planner: PlannerConfig, swing: SwingConfig, controller: ControllerConfig, mu: float
) -> WalkingConfig:
    """The :class:`WalkingConfig` of a scenario's ``planner``, ``swing`` and ``controller`` on a
    floor of friction ``mu`` [-] (``contact.mu``), checked by :func:`check_configs`.

    Raises:
        ValueError: controller.mode is not a walking controller ("hold").
    """
    if controller.mode not in (PAPER, COMPLETED):
        raise ValueError(
            f"controller.mode = {controller.mode!r} has no walking controller: "
            f"one of {PAPER!r}, {COMPLETED!r}"
        )
    if controller.mode == PAPER:
        planner, swing, controller = map(with_paper_values, (planner, swing, controller))
    if planner.catch_step and planner.switch != "touchdown":
        planner = dc.replace(planner, catch_step=False)
    if planner.drop_slope is not None and not (
        mu > planning_mu(mu, planner)
        and planner.lip_point == "com"
        and controller.height_task == "com"
    ):
        planner = dc.replace(planner, drop_slope=None)
    height = planner.com_height if controller.height_task == "com" else planner.height
    accel = swing_accel_bound(controller.torque_limit) if planner.reachable_replan else None
    return WalkingConfig(planner, swing, controller, lip_model(planner, mu), height, accel)


def step_time_min(cfg: WalkingConfig) -> float:
    """T_min [s] of eq (12): planner.t_min, or (null) the swing leg's shortest steady step,
    swing.weight_transfer + sqrt(6 * 4 X / a): the swing curve's peak acceleration 6 D / T^2
    (lipwalk_drake.swing.PEAK_ACCEL_FACTOR) over its steady travel D = 4 X (X the LIP's
    trigger [m]) at the tip acceleration a [m/s^2] the torque limit gives the stretched leg
    (model.swing_accel_bound)."""
    if cfg.planner.t_min is not None:
        return cfg.planner.t_min
    a = swing_accel_bound(cfg.controller.torque_limit)
    return cfg.swing.weight_transfer + math.sqrt(PEAK_ACCEL_FACTOR * 4.0 * cfg.lip.X / a)


@dc.dataclass(frozen=True)
class EnergyBound:
    """E_max of eq (12) for the LIP a walking controller plans with: the orbit energy [J/kg]
    whose stance from -X to X [m] lasts T_min [s] at LIP height z0 [m]."""

    e_max: float
    X: float
    t_min: float
    z0: float
    point: str

    def __str__(self) -> str:
        return (
            f"eq 12 for the {self.point} LIP: X = {self.X:.4f} m, T_min = {self.t_min:.3f} s, "
            f"z0 = {self.z0} m"
        )


def energy_bound(
    planner: PlannerConfig, swing: SwingConfig, controller: ControllerConfig, mu: float
) -> EnergyBound:
    """The one E_max (eq 12) of a scenario's walking controller on a floor of friction ``mu``:
    for the LIP point in use (:func:`walking_config`) with T_min of :func:`step_time_min`.
    Validation, plots, the sweep's and the suite's bound and live mode's slider all use it.
    Without a walking controller (controller.mode "hold") the completed controller's."""
    if controller.mode not in (PAPER, COMPLETED):
        controller = dc.replace(controller, mode=COMPLETED)
    cfg = walking_config(planner, swing, controller, mu)
    t_min = step_time_min(cfg)
    m = cfg.lip
    return EnergyBound(lip.e_max(m.X, t_min, m.z0), m.X, t_min, m.z0, m.point)


def _check(cond: bool, field: str, value: object, limit: str) -> None:
    if not cond:
        raise ValueError(f"{field} = {value!r} is out of range: {limit}")


def check_configs(
    planner: PlannerConfig, swing: SwingConfig, controller: ControllerConfig, mu: float
) -> None:
    """Reject planner, swing and controller values the walking controller cannot honour (on a
    floor of friction ``mu``, ``contact.mu``), naming the field, its value and the limit.

    Raises:
        ValueError: "<field> = <value> is out of range: <limit>", for the first offending field.
    """
    from lipwalk_drake.model import LEG_LENGTH, leg_reach

    pl, sw, ct = planner, swing, controller
    _check(
        0 < pl.height < LEG_LENGTH,
        "planner.height",
        pl.height,
        f"must be in (0, {LEG_LENGTH}) m, the stretched leg",
    )
    _check(pl.t_min is None or pl.t_min > 0, "planner.t_min", pl.t_min, "must be > 0 s, or null")
    _check(pl.catch_time > 0, "planner.catch_time", pl.catch_time, "must be > 0 s")
    _check(pl.trigger_ratio > 0, "planner.trigger_ratio", pl.trigger_ratio, "must be > 0")
    _check(
        0 < pl.step_min_ratio <= pl.step_max_ratio,
        "planner.step_min_ratio",
        pl.step_min_ratio,
        f"must be in (0, step_max_ratio = {pl.step_max_ratio}]",
    )
    _check(pl.mu_design > 0, "planner.mu_design", pl.mu_design, "must be > 0")
    mu_plan = planning_mu(mu, pl)
    x_trig = lip.step_trigger(mu_plan, pl.height, pl.trigger_ratio)
    reach = leg_reach(pl.height)
    longest = pl.step_max_ratio * x_trig
    _check(
        longest <= reach,
        "planner.step_max_ratio",
        pl.step_max_ratio,
        f"the longest step {pl.step_max_ratio} X = {longest:.3f} m (X with mu_plan = "
        f"min(contact.mu, planner.mu_design) = {mu_plan:g}) must be within the leg's reach "
        f"sqrt(0.8^2 - H^2) = {reach:.3f} m (lower planner.mu_design or the ratio)",
    )
    for field, value, options in (
        ("planner.lip_point", pl.lip_point, ("hip", "com")),
        ("planner.switch", pl.switch, ("position", "touchdown")),
        ("swing.shape", sw.shape, ("paper", "smooth")),
        ("controller.mode", ct.mode, (PAPER, COMPLETED, "hold")),
        ("controller.height_task", ct.height_task, ("hip", "com")),
        ("controller.feasibility", ct.feasibility, ("beta", "qp", "beta_qp")),
    ):
        _check(value in options, field, value, f"one of {options}")
    if ct.mode == COMPLETED and pl.lip_point == "com":
        com = lip_model(pl, mu)
        _check(
            com.hi * com.X <= reach + 0.05,
            "planner.com_step_max_ratio",
            pl.com_step_max_ratio,
            f"the longest step {com.hi} X = {com.hi * com.X:.3f} m of the COM LIP (X = "
            f"{com.X:.4f} m) must be within the leg's reach {reach:.3f} m (+0.05 m COM lead)",
        )
    _check(pl.catch_energy < 0, "planner.catch_energy", pl.catch_energy, "must be < 0 J/kg")
    for field, value, unit, off in (
        ("planner.trigger_min_time", pl.trigger_min_time, "s", "no bound"),
        ("swing.press_speed", sw.press_speed, "m/s", "the fixed press_slope"),
        ("swing.transfer_min_force", sw.transfer_min_force, "N", "a fixed weight_transfer"),
        ("swing.guard_height", sw.guard_height, "m", "no landing guard"),
        ("planner.drop_slope", pl.drop_slope, "", "no drop landing"),
        ("controller.friction_margin", ct.friction_margin, "", "no friction limit"),
    ):
        off_note = f"must be > 0{' ' + unit if unit else ''}, or null for {off}"
        _check(value is None or value > 0, field, value, off_note)
    for field, value in (
        ("swing.transfer_force_horizon", sw.transfer_force_horizon),
        ("controller.normal_force_lookahead", ct.normal_force_lookahead),
    ):
        _check(value >= 0, field, value, "must be >= 0 s (0: the measured value)")
    _check(sw.clearance > 0, "swing.clearance", sw.clearance, "must be > 0 m")
    for name in ("kp", "kd"):
        g = getattr(ct, name)
        _check(len(g) == 4, f"controller.{name}", g, "4 values: theta, y_hip, x_swing, y_swing")
        _check(all(x > 0 for x in g), f"controller.{name}", g, "every gain must be > 0")
    _check(ct.torque_limit > 0, "controller.torque_limit", ct.torque_limit, "must be > 0 N*m")
    bound = energy_bound(pl, sw, ct, mu)
    _check(
        0 <= pl.e_des <= bound.e_max,
        "planner.e_des",
        pl.e_des,
        f"must be in [0, E_max = {bound.e_max:.4f}] J/kg ({bound})",
    )
