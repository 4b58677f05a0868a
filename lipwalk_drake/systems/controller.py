"""TaskSpaceController: joint torques from the task targets (paper section 4, eq 36).

Both modes use the pinned-stance dynamics in the paper's coordinates q_e and never form the
inverse of an inertia matrix (only the 4x4 J J^T of the pseudo-inverse of eq 32 is solved):
mode "paper" through Drake (:mod:`lipwalk_drake.dynamics`), mode "completed" from the same
terms in closed form (:mod:`lipwalk_drake.planar`, equal to Drake's to rounding, tested), as
one call of the compiled law :func:`lipwalk_drake.control.law.completed_law` a tick (numba; the
rare QP ticks in numpy, :meth:`TaskSpaceController._qp`).

``mode = "paper"`` -- eq (36) as written::

    qdd = J# (Pdd_des - Kp e - Kd edot) + d(J#)/dt Pdot          (eq 33)
    tau = S (M qdd + C qdot + G)                                 (eqs 34-36)

(``C J# Pdot`` is evaluated as ``C qdot``, equal when qdot lies in the row space of J;
d(J#)/dt from Jdot = dJ/dq_e . qdot by a directional difference). The fifth (unactuated) row
of eq (30) is not enforced, and the task targets use the LIP's x_ddot = g x / y0.

``mode = "completed"`` (each item switchable in ControllerConfig / PlannerConfig / SwingConfig):

* ``phase_in_jacobian``: track y = P(q) - P_des(x(q)) with x(q) the LIP point (virtual
  constraints): J_y = J - P_des' J_x, Jdot_y qdot = Jdot qdot - P_des'' xdot^2 - P_des' Jdot_x
  qdot, commanded ydd = -Kp y - Kd ydot;
* ``null_space``: qdd = J_y# r + alpha n, n the null vector of J_y, alpha such that the
  unactuated row M_5 qdd + (C qdot + G)_5 = 0 holds (no M^-1): the task accelerations are then
  exactly those commanded, if the foot holds;
* ``height_task = "com"``: the vertical task is the COM height instead of the hip height;
* ``friction_margin`` / ``torque_scaling``: the horizontal swing row's command (both swing rows
  with ``scale_vertical``) is scaled by the largest beta in [0, 1] for which the predicted
  torques stay within the limit and the predicted stance-foot force within |Fx| <= margin mu
  Fz, Fz the lesser of the predicted and the measured normal force (torques and the ground
  force lambda = (M vdot + C v - tau_g)[base x, z] are affine in beta, so beta is closed form);
  not applied during the weight-transfer time after a touchdown, when the trailing foot still
  carries load the pinned model does not see;
* ``normal_force_lookahead``: that Fz is also bounded by the measured normal force
  extrapolated along its change over the last plant step (input ``foot_forces_prev_W``);
* ``transfer_qp`` (and ``feasibility = "qp"`` / ``"beta_qp"``): the whole task acceleration r
  is replaced by the feasible one nearest to the command in a weighted norm (tau and lambda are
  affine in r: a 4-variable QP, :func:`nearest_feasible`); ``"beta_qp"`` does so after the
  beta scaling whenever the scaled command is still infeasible, ``transfer_qp`` inside the
  weight transfer once the trailing foot has left the ground;
* the landing guard of the swing source enters J_y like the phase: y_sw - y_guard(x_sw(q));
* torques saturate at +-torque_limit in both modes.

As a Drake system: the control law is computed once per context into the cache entry
``control_law`` (prerequisites: the five input ports and the time), whose value
(:class:`ControlLawValue`) holds the torques and the diagnostics; the ``actuation`` and
``diagnostics`` outputs both read it. The system has no state (the forces one step earlier
come in on a port, from a compiled delay) and nothing in the system object changes after
__init__.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import Context, LeafSystem, ValueProducer

from lipwalk_drake import model, planar
from lipwalk_drake.control import law
from lipwalk_drake.control.small_linalg import nearest_feasible, null5
from lipwalk_drake.control_config import ControllerConfig
from lipwalk_drake.dynamics import PAPER_TO_ACTUATOR, UNACTUATED, PinnedStanceDynamics, PinnedTerms
from lipwalk_drake.lip import LipModel
from lipwalk_drake.systems.ports import (
    PLAN_STATE_FIELDS,
    PLAN_STATE_SIZE,
    TASK_TARGET_SLICES,
    TASK_TARGETS_SIZE,
    PlanState,
    TaskTargets,
)

_ACTUATOR_ORDER = tuple(PAPER_TO_ACTUATOR.tolist())
# The planner-state entries the compiled law reads, and its layout of the targets (checked).
_STANCE = PLAN_STATE_FIELDS.index("stance")
_T_TOUCHDOWN = PLAN_STATE_FIELDS.index("t_touchdown")
_TRANSFER_HOLD = PLAN_STATE_FIELDS.index("transfer_hold")
for _name, _start, _n in law.TGT_BLOCKS:
    if TASK_TARGET_SLICES[_name] != slice(_start, _start + _n):
        raise RuntimeError(f"control.law.TGT_BLOCKS {_name} differs from ports' targets layout")


class ControlLawValue:
    """The value of the controller's ``control_law`` cache entry in one context.

    Attributes:
        tau: (4,) joint torques [N m], plant actuation order (right_hip, right_knee, left_hip,
            left_knee), saturated at +-torque_limit (the ``actuation`` output).
        diagnostics: (4,) [flag, predicted stance-foot Fx, Fz [N] (world), unactuated residual
            (M qdd + C qdot + G)_5 [N m]] (the ``diagnostics`` output); flag: the swing scale
            beta in [0, 1] ("beta" feasibility; 1 in the weight transfer and in mode "paper"),
            1 or 0 (the command feasible / replaced by the QP, feasibility "qp"), -1 when the
            transfer or beta = 0 QP replaced the command.
        dyn, terms: this context's scratch for mode "paper" (a pinned-stance dynamics object
            with its own plant context, and its terms; None for mode "completed", which
            computes in closed form); out: mode "completed"'s (the compiled law's result,
            :data:`lipwalk_drake.control.law.OUT_SIZE`): overwritten by each calculation
            before being read, never carried from one calculation to the next.
    A clone of the context (``copy.deepcopy`` of this value) copies the result and gets
    scratch of its own.
    """

    __slots__ = ("tau", "diagnostics", "dyn", "terms", "out", "_plant")

    def __init__(self, plant: MultibodyPlant | None) -> None:
        """``plant``: the plant of mode "paper"'s Drake scratch; None: no scratch."""
        self._plant = plant
        self.out = np.zeros(law.OUT_SIZE)
        # Views of ``out``: the compiled law writes the outputs in place.
        self.tau = self.out[law.O_ACT : law.O_ACT + model.NU]
        self.diagnostics = self.out[law.O_DIAG : law.O_DIAG + 4]
        self.dyn = PinnedStanceDynamics(plant) if plant is not None else None
        self.terms = PinnedTerms() if plant is not None else None

    def __deepcopy__(self, memo: dict) -> ControlLawValue:
        new = ControlLawValue(self._plant)
        new.tau[:] = self.tau
        new.diagnostics[:] = self.diagnostics
        return new


class TaskSpaceController(LeafSystem):
    """Task-space PD controller of eq (36), paper or completed.

    Input ports:
        plant_state (14): plant q, v.
        planner_state (PLAN_STATE_SIZE): the planner's state vector (stance leg, stance foot,
            ...), :class:`~lipwalk_drake.systems.ports.PlanState`.
        targets (TASK_TARGETS_SIZE = 26): the swing source's ``targets`` output, task_targets
            (20), landing_guard (2) and the swing targets' time derivatives (4),
            :class:`~lipwalk_drake.systems.ports.TaskTargets`.
        foot_forces_W (4): measured ground force on [right Fx, Fz, left Fx, Fz] [N], world
            (optional; bounds the friction cone of the swing scaling).
        foot_forces_prev_W (4): the same one plant step earlier (optional; the normal-force
            lookahead extrapolates along the change since then; zeros before the first step:
            :func:`lipwalk_drake.systems.walking.connect_walking_systems` feeds it from a
            compiled ``DiscreteTimeDelay`` of ``foot_forces_W``).
    Output ports:
        actuation (4): joint torques [N m] in plant actuation order (right_hip, right_knee,
            left_hip, left_knee), saturated at +-torque_limit.
        diagnostics (4): [beta (swing scale), predicted Fx_S, predicted Fz_S [N], unactuated
            residual (M qdd + C qdot + G)_5 [N m]].
    Both outputs read the one ``control_law`` cache entry (:class:`ControlLawValue`).

    Args:
        controller: the controller's settings as it runs them (paper values substituted).
        lip_model: the planner's LIP: its point is the phase variable x(q) of the swing
            targets, its mu_plan the friction the swing scaling counts on.
        weight_transfer: the weight-transfer time after a touchdown [s] (swing.weight_transfer),
            in which the pinned model's friction and torque predictions are not used.
        time_step: the plant's step [s], the interval of ``foot_forces_prev_W`` (0: no
            normal-force lookahead).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        controller: ControllerConfig,
        lip_model: LipModel,
        weight_transfer: float,
        time_step: float = 0.0,
    ) -> None:
        super().__init__()
        self.set_name("task_space_controller")
        cfg = self._cfg = controller
        self._plant = plant
        # |Fx|/Fz limit of the feasibility checks [-]; None: no friction limit.
        margin = cfg.friction_margin
        self._mu_limit = None if margin is None else margin * lip_model.mu
        self._kp = np.array(cfg.kp)
        self._kd = np.array(cfg.kd)
        self._lim = cfg.torque_limit
        self._world = plant.world_frame()
        self._state_in = self.DeclareVectorInputPort("plant_state", 2 * model.NQ)
        self._plan_in = self.DeclareVectorInputPort("planner_state", PLAN_STATE_SIZE)
        self._tgt_in = self.DeclareVectorInputPort("targets", TASK_TARGETS_SIZE)
        self._forces_in = self.DeclareVectorInputPort("foot_forces_W", 4)
        self._prev_in = self.DeclareVectorInputPort("foot_forces_prev_W", 4)
        # What the control law reads: the inputs, the time (the weight-transfer window) and,
        # with the normal-force lookahead, the forces one step earlier.
        deps = {
            self._state_in.ticket(),
            self._plan_in.ticket(),
            self._tgt_in.ticket(),
            self._forces_in.ticket(),
            self._prev_in.ticket(),
            self.time_ticket(),
        }
        self._fz_rate = cfg.normal_force_lookahead > 0.0 and time_step > 0.0
        self._dt = time_step
        # The compiled law's settings (control.law's prm and flags layouts), constant.
        prm = np.zeros(law.PRM_SIZE)
        prm[law.P_KP : law.P_KP + 4] = cfg.kp
        prm[law.P_KD : law.P_KD + 4] = cfg.kd
        prm[law.P_LIM] = cfg.torque_limit
        prm[law.P_MU] = np.nan if self._mu_limit is None else self._mu_limit
        prm[law.P_TRANSFER] = weight_transfer
        prm[law.P_AHEAD] = cfg.normal_force_lookahead / self._dt if self._fz_rate else 0.0
        self._prm = prm
        flags = np.zeros(law.FLAGS_SIZE, dtype=np.int64)
        flags[law.F_HEIGHT_COM] = cfg.height_task == "com"
        flags[law.F_PHASE] = cfg.phase_in_jacobian
        flags[law.F_LIP_COM] = lip_model.point == "com"
        flags[law.F_SCALE_VERTICAL] = cfg.scale_vertical
        flags[law.F_FZ_RATE] = self._fz_rate
        flags[law.F_TRANSFER_QP] = cfg.transfer_qp
        flags[law.F_FEASIBILITY] = {
            "beta": law.FEAS_BETA,
            "qp": law.FEAS_QP,
            "beta_qp": law.FEAS_BETA_QP,
        }[cfg.feasibility]
        flags[law.F_COAST] = cfg.coast_swing
        flags[law.F_NULL] = cfg.null_space
        flags[law.F_TORQUE] = cfg.torque_scaling
        flags[law.F_ORDER : law.F_ORDER + 4] = _ACTUATOR_ORDER
        self._flags = flags
        self._no_forces, self._no_prev = np.zeros(4), np.full(4, np.nan)  # read-only stand-ins
        scratch_plant = plant if cfg.mode == "paper" else None  # Drake scratch: paper only
        self._law = self.DeclareCacheEntry(
            "control_law",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(ControlLawValue(scratch_plant)),
                calc=self._calc_law,
            ),
            prerequisites_of_calc=deps,
        )
        law_ticket = {self._law.ticket()}
        self.DeclareVectorOutputPort(
            "actuation",
            model.NU,
            lambda c, o: o.SetFromVector(self._law.Eval(c).tau),
            prerequisites_of_calc=law_ticket,
        )
        self.DeclareVectorOutputPort(
            "diagnostics",
            4,
            lambda c, o: o.SetFromVector(self._law.Eval(c).diagnostics),
            prerequisites_of_calc=law_ticket,
        )

    # -- helpers ----------------------------------------------------------------------------
    def _com_rows(
        self, dyn: PinnedStanceDynamics, t: PinnedTerms
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """COM position (x, z) [m], its q_e Jacobian (2, 5) and Jdot qdot (2,) at the state of
        ``dyn``'s last compute (world frame); mode "paper" only."""
        plant, ctx = self._plant, dyn.context
        kV = JacobianWrtVariable.kV
        c = plant.CalcCenterOfMassPositionInWorld(ctx)
        Jc = plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, kV, self._world, self._world)[
            0::2
        ]
        bc = plant.CalcBiasCenterOfMassTranslationalAcceleration(ctx, kV, self._world, self._world)[
            0::2
        ]
        return c[0::2], Jc @ t.T, Jc @ t.Tdv + bc

    def _torques(
        self, context: Context, w: ControlLawValue
    ) -> tuple[list[float], tuple[float, float, float, float]] | None:
        """(unsaturated torques (4, paper order) [N m], diagnostics (4)) at ``context``, with
        ``w``'s scratch; None when the compiled law already wrote ``w``'s outputs."""
        if self._cfg.mode == "paper":
            return self._paper_torques(context, w.dyn, w.terms)
        return self._completed_torques(context, w.out)

    def _paper_torques(self, context: Context, dyn: PinnedStanceDynamics, terms: PinnedTerms):
        """Mode "paper": the pinned terms through Drake (:mod:`lipwalk_drake.dynamics`)."""
        xs = self._state_in.Eval(context)
        plan = PlanState(self._plan_in.Eval(context).tolist())
        tgt_np = TaskTargets(self._tgt_in.Eval(context))
        q, v = xs[:7], xs[7:]
        t = dyn.compute(q, v, int(plan.stance), terms)
        P, J, Jdv, qd = t.P.copy(), t.J.copy(), t.Jdv.copy(), t.qd
        if self._cfg.height_task == "com":
            c, Jc, bc = self._com_rows(dyn, t)
            P[1], J[1], Jdv[1] = c[1] - (q[model.Q_Z] - P[1]), Jc[1], bc[1]
        return self._paper(dyn, t, P, J, Jdv, qd, tgt_np.P_des, tgt_np.Pdot_des, tgt_np.Pddot_des)

    def _completed_torques(
        self, context: Context, out: np.ndarray
    ) -> tuple[list[float], tuple[float, float, float, float]] | None:
        """Mode "completed": one call of the compiled law (:func:`law.completed_law`), with
        ``out`` (the context's scratch) for its result. None: the law wrote the saturated
        outputs into ``out``; on the rare ticks it asks for the QP, :meth:`_qp` (numpy) on the
        Jacobian and command it returns: (unsaturated torques, diagnostics) as :meth:`_torques`."""
        x = self._state_in.Eval(context)
        plan = self._plan_in.Eval(context)
        stance = int(plan[_STANCE])
        has_forces = self._forces_in.HasValue(context)
        forces = self._forces_in.Eval(context) if has_forces else self._no_forces
        prev = (
            self._prev_in.Eval(context)
            if self._fz_rate and self._prev_in.HasValue(context)
            else self._no_prev
        )
        code = law.completed_law(
            x,
            stance,
            plan[_T_TOUCHDOWN],
            plan[_TRANSFER_HOLD],
            context.get_time(),
            self._tgt_in.Eval(context),
            forces,
            has_forces,
            prev,
            self._prm,
            self._flags,
            out,
        )
        if code == law.DONE:
            return None  # the law wrote the outputs into ``out``
        J = out[law.O_J : law.O_J + 20].reshape(4, 5).tolist()
        r = out[law.O_R : law.O_R + 4].tolist()
        fz = float(out[law.O_FZ])
        t = planar.pinned_terms(x[:7], x[7:], stance)
        if code == law.QP_ALWAYS or code == law.QP_ALWAYS_TRANSFER:
            return self._qp(t, J, r, fz, code == law.QP_ALWAYS_TRANSFER)
        tau, diag = self._qp(t, J, r, fz, False)
        return tau, (-1.0, *diag[1:])

    def _qp(self, t: planar.PlanarTerms, J, cmd, fz_meas: float, in_transfer: bool) -> tuple:
        """(torques (4, paper order) [N m], diagnostics (4)) of the feasible task acceleration
        nearest to ``cmd`` (feasibility = "qp"); diagnostics[0] is 0 if the QP changed it.

        In numpy (the rare ticks the QP runs on): tau and lambda are affine in the task
        acceleration r, ``tau = tc + tB d``, ``lambda = lc + lB d`` for r = cmd + d."""
        cfg = self._cfg
        Jn = np.array(J)
        M = np.array(t.M)
        h = np.array(t.h)
        LF = np.array(t.LF)
        A = Jn @ Jn.T
        R = np.linalg.solve(A, np.column_stack((cmd, np.eye(4))))
        Q = Jn.T @ R  # (5, 5): qdd of cmd, then of each unit direction
        if cfg.null_space:
            n = np.array(null5(Jn))
            M5 = M[UNACTUATED]
            corr = (M5 @ Q) / (M5 @ n)
            corr[0] += h[UNACTUATED] / (M5 @ n)
            Q = Q - np.multiply.outer(n, corr)
        TQ = M @ Q
        LQ = LF @ Q
        tc, tB = TQ[:, 0] + h, TQ[:, 1:]
        lc, lB = LQ[:, 0] + np.array(t.lf0), LQ[:, 1:]
        flag = 1.0
        if not in_transfer:
            rows, rhs = [], []
            mu = self._mu_limit
            if mu is not None:
                fz, fzB = lc[1], lB[1]
                if fz_meas < fz:
                    fz, fzB = fz_meas, np.zeros(4)
                rows += [lB[0] - mu * fzB, -lB[0] - mu * fzB]
                rhs += [-(lc[0] - mu * fz), -(-lc[0] - mu * fz)]
            n_fric = len(rows)
            if cfg.torque_scaling:
                lim = self._lim
                for i in range(4):
                    rows += [tB[i], -tB[i]]
                    rhs += [lim - tc[i], lim + tc[i]]
            Ac, b = np.array(rows), np.array(rhs)
            if Ac.size and np.any(b < 0.0):
                w = np.array(cfg.qp_weights)
                d = nearest_feasible(Ac, b, w)
                if d is None and n_fric:  # friction alone
                    d = nearest_feasible(Ac[:n_fric], b[:n_fric], w)
                if d is not None:
                    tc = tc + tB @ d
                    lc = lc + lB @ d
                    flag = 0.0
        tc, lc = tc.tolist(), lc.tolist()
        return tc[:4], (flag, lc[0], lc[1], tc[UNACTUATED])

    def _paper(self, dyn: PinnedStanceDynamics, t: PinnedTerms, P, J, Jdv, qd, pd, vd, ad) -> tuple:
        """Eq (36) literally: qdd = J# (Pdd_des - Kp e - Kd edot) + d(J#)/dt Pdot.

        Returns (torques (4, paper order) [N m], diagnostics (4)).
        """
        A = J @ J.T
        Pdot = J @ qd
        e, ed = P - pd, Pdot - vd
        r = ad - self._kp * e - self._kd * ed
        # Jdot by a directional difference of J along qdot (same stance, positions only).
        hstep = 1e-6
        q = self._plant.GetPositions(dyn.context).copy()
        # T qd is the plant's qdot with the foot pinned (positions' rates equal v here).
        J1 = dyn.compute(q + hstep * (t.T @ qd), np.zeros(7), t.stance, dynamics=False).J
        Jd = (J1 - J) / hstep
        Ainv_r = np.linalg.solve(A, r)
        Ainv_P = np.linalg.solve(A, Pdot)
        # d(J#)/dt = Jd^T A^-1 - J^T A^-1 (Jd J^T + J Jd^T) A^-1
        dJs_Pdot = Jd.T @ Ainv_P - J.T @ np.linalg.solve(A, (Jd @ J.T + J @ Jd.T) @ Ainv_P)
        qdd = J.T @ Ainv_r + dJs_Pdot
        tau = t.M @ qdd + t.Cv + t.G
        lam = dyn.ground_force(t, qdd)
        return tau[:4], (1.0, lam[0], lam[1], tau[UNACTUATED])

    def _calc_law(self, context: Context, value: AbstractValue) -> None:
        """The ``control_law`` cache entry: torques (saturated, actuation order) and diagnostics."""
        w: ControlLawValue = value.get_mutable_value()
        res = self._torques(context, w)
        if res is None:
            return
        tau, diag = res
        lim = self._lim
        w.tau[:] = [min(max(tau[k], -lim), lim) for k in _ACTUATOR_ORDER]
        w.diagnostics[:] = diag
