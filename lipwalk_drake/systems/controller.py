"""TaskSpaceController: joint torques from the task targets (paper section 4, eq 36).

Both modes use the pinned-stance dynamics in the paper's coordinates q_e and never form the
inverse of an inertia matrix (only the 4x4 J J^T of the pseudo-inverse of eq 32 is solved):
mode "paper" through Drake (:mod:`lipwalk_drake.dynamics`), mode "completed" from the same
terms in closed form (:mod:`lipwalk_drake.planar`, equal to Drake's to rounding, tested), in
Python floats with the small linear algebra of :mod:`lipwalk_drake.control.small_linalg`: at
these sizes that is a third of the cost of ~15 Drake queries and ~60 numpy calls a tick.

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
  extrapolated along its last change (a two-sample discrete state of the measured forces);
* ``transfer_qp`` (and ``feasibility = "qp"`` / ``"beta_qp"``): the whole task acceleration r
  is replaced by the feasible one nearest to the command in a weighted norm (tau and lambda are
  affine in r: a 4-variable QP, :func:`nearest_feasible`); ``"beta_qp"`` does so after the
  beta scaling whenever the scaled command is still infeasible, ``transfer_qp`` inside the
  weight transfer once the trailing foot has left the ground;
* the landing guard of the swing source enters J_y like the phase: y_sw - y_guard(x_sw(q));
* torques saturate at +-torque_limit in both modes.

As a Drake system: the control law is computed once per context into the cache entry
``control_law`` (prerequisites: the four input ports, the time and the discrete state it reads),
whose value (:class:`ControlLawValue`) holds the torques and the diagnostics; the ``actuation``
and ``diagnostics`` outputs both read it. The only state is Drake state (the two-sample force
history, updated by a periodic event); nothing in the system object changes after __init__.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

from lipwalk_drake import model, planar
from lipwalk_drake.control.small_linalg import (
    beta_limit,
    chol4,
    chol_solve,
    dot5,
    nearest_feasible,
    null_vector5,
)
from lipwalk_drake.control_config import ControllerConfig
from lipwalk_drake.dynamics import PAPER_TO_ACTUATOR, UNACTUATED, PinnedStanceDynamics, PinnedTerms
from lipwalk_drake.lip import LipModel
from lipwalk_drake.systems.ports import (
    PLAN_STATE_SIZE,
    TASK_TARGETS_SIZE,
    PlanState,
    TaskTargets,
)

_ACTUATOR_ORDER = tuple(PAPER_TO_ACTUATOR.tolist())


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
            computes in closed form): overwritten by each calculation before being read, never
            carried from one calculation to the next.
    A clone of the context (``copy.deepcopy`` of this value) copies the result and gets
    scratch of its own.
    """

    __slots__ = ("tau", "diagnostics", "dyn", "terms", "_plant")

    def __init__(self, plant: MultibodyPlant | None) -> None:
        """``plant``: the plant of mode "paper"'s Drake scratch; None: no scratch."""
        self._plant = plant
        self.tau = np.zeros(model.NU)
        self.diagnostics = np.zeros(4)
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
        time_step: the update period [s] of the normal-force history (0: no history).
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
        self._lip_point = lip_model.point
        self._transfer_time = weight_transfer
        # |Fx|/Fz limit of the feasibility checks [-]; None: no friction limit.
        margin = cfg.friction_margin
        self._mu_limit = None if margin is None else margin * lip_model.mu
        self._kp = np.array(cfg.kp)
        self._kd = np.array(cfg.kd)
        self._kp_l, self._kd_l = list(cfg.kp), list(cfg.kd)
        self._lim = cfg.torque_limit
        self._world = plant.world_frame()
        self._state_in = self.DeclareVectorInputPort("plant_state", 2 * model.NQ)
        self._plan_in = self.DeclareVectorInputPort("planner_state", PLAN_STATE_SIZE)
        self._tgt_in = self.DeclareVectorInputPort("targets", TASK_TARGETS_SIZE)
        self._forces_in = self.DeclareVectorInputPort("foot_forces_W", 4)
        # What the control law reads: the inputs, the time (the weight-transfer window) and,
        # with the normal-force lookahead, the discrete state.
        deps = {
            self._state_in.ticket(),
            self._plan_in.ticket(),
            self._tgt_in.ticket(),
            self._forces_in.ticket(),
            self.time_ticket(),
        }
        self._fz_rate = cfg.normal_force_lookahead > 0.0 and time_step > 0.0
        if self._fz_rate:
            # [forces one tick ago (4), forces now (4)], for the normal force's rate of change.
            self._dt = time_step
            self._fxd = self.DeclareDiscreteState(BasicVector(np.full(8, np.nan)))
            self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._store_forces)
            deps.add(self.xd_ticket())
        scratch_plant = plant if cfg.mode == "paper" else None  # Drake scratch: paper only
        self._law = self.DeclareCacheEntry(
            "control_law",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(ControlLawValue(scratch_plant)),
                calc=self._calc_law,
            ),
            prerequisites_of_calc=deps,
        )
        law = {self._law.ticket()}
        self.DeclareVectorOutputPort(
            "actuation",
            model.NU,
            lambda c, o: o.SetFromVector(self._law.Eval(c).tau),
            prerequisites_of_calc=law,
        )
        self.DeclareVectorOutputPort(
            "diagnostics",
            4,
            lambda c, o: o.SetFromVector(self._law.Eval(c).diagnostics),
            prerequisites_of_calc=law,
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
        self, context: Context, dyn: PinnedStanceDynamics, terms: PinnedTerms
    ) -> tuple[list[float], tuple[float, float, float, float]]:
        """(unsaturated torques (4, paper order) [N m], diagnostics (4)) at ``context``, with
        ``dyn`` and ``terms`` as scratch (mode "paper" only)."""
        if self._cfg.mode == "paper":
            return self._paper_torques(context, dyn, terms)
        return self._completed_torques(context)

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
        self, context: Context
    ) -> tuple[list[float], tuple[float, float, float, float]]:
        """Mode "completed": the pinned terms in closed form (:mod:`lipwalk_drake.planar`).

        Every vector and matrix is a Python list of floats (rows of 5 for the 4 x 5 task
        Jacobian and the 5 x 5 inertia): at this size scalar arithmetic costs a fraction of
        numpy's per-call overhead. numpy is used only where the QP runs (rare ticks)."""
        cfg = self._cfg
        xs = self._state_in.Eval(context).tolist()
        plan = PlanState(self._plan_in.Eval(context).tolist())  # Python floats: the same values
        tgt = TaskTargets(self._tgt_in.Eval(context).tolist())  # Python floats (blocks are lists)
        stance = int(plan.stance)
        t = planar.pinned_terms(xs[:7], xs[7:], stance)
        P, Jt, Jdv, qd = list(t.P), t.J, list(t.Jdv), t.qd
        J = [list(r) for r in Jt]
        pd, vd, ad = tgt.P_des, tgt.Pdot_des, tgt.Pddot_des
        if cfg.height_task == "com":
            P[1], J[1], Jdv[1] = t.com[1], list(t.com_J[1]), t.com_dv[1]
        kp, kd = self._kp_l, self._kd_l
        e = [a - b for a, b in zip(P, pd)]
        if cfg.phase_in_jacobian:
            if self._lip_point == "com":
                Jx, Jdvx = t.com_J[0], t.com_dv[0]
            else:
                Jx, Jdvx = t.hip_x, t.hip_x_dv
            d1, d2 = tgt.dP_dx, tgt.d2P_dx2
            xd = dot5(Jx, qd)
            for i in range(4):
                di = d1[i]
                if di != 0.0:
                    J[i] = [a - di * b for a, b in zip(J[i], Jx)]
            guard = tgt.landing_guard
            if guard[0] != 0.0:  # landing guard: the y_sw target depends on x_sw(q)
                xsd = dot5(Jt[2], qd)
                g0 = guard[0]
                J[3] = [a - g0 * b for a, b in zip(J[3], Jt[2])]
                Jdv[3] -= guard[1] * xsd * xsd + g0 * t.Jdv[2]
            # pd already is P_des(x); the slope terms replace vd, ad.
            ed = [dot5(r, qd) for r in J]
            xx = xd * xd
            cmd = [
                -kp[i] * e[i] - kd[i] * ed[i] - (Jdv[i] - d2[i] * xx - d1[i] * Jdvx)
                for i in range(4)
            ]
            vt, at = tgt.swing_dt, tgt.swing_dt2
            if vt[0] != 0.0 or vt[1] != 0.0 or at[0] != 0.0 or at[1] != 0.0:
                # Swing targets that are functions of time too (a catch step): y = P -
                # P_des(x(q), t), ydot = J_y qdot - dP_des/dt, and the same for ydd.
                for i in (2, 3):
                    cmd[i] += at[i - 2] + kd[i] * vt[i - 2]
        else:
            ed = [dot5(r, qd) for r in J]
            cmd = [ad[i] - kp[i] * e[i] - kd[i] * (ed[i] - vd[i]) - Jdv[i] for i in range(4)]
        # Split the command into the swing row(s) (b), scaled by beta, and the rest (a).
        ra = list(cmd)
        ra[2] = 0.0
        if cfg.scale_vertical:
            ra[3] = 0.0
        rb = [c_ - a_ for c_, a_ in zip(cmd, ra)]
        in_transfer = (
            plan.t_touchdown >= 0.0 and context.get_time() - plan.t_touchdown < self._transfer_time
        ) or plan.transfer_hold > 0.0
        forces = (
            self._forces_in.Eval(context).tolist() if self._forces_in.HasValue(context) else None
        )
        fz_meas = forces[2 * stance + 1] if forces is not None else np.inf
        if self._fz_rate and forces is not None:
            prev = context.get_discrete_state_vector().GetAtIndex(2 * stance + 1)
            if prev == prev:  # not NaN (the first tick)
                ahead = cfg.normal_force_lookahead / self._dt
                fz_meas = min(fz_meas, fz_meas + (fz_meas - prev) * ahead)
        sh = self._shared(t, J)
        if in_transfer and cfg.transfer_qp and forces is not None and forces[3 - 2 * stance] < 1.0:
            ta, _, la, _ = self._family(t, J, sh, cmd, [0.0] * 4)
            if self._infeasible(ta, la, fz_meas):
                tau, diag = self._qp(t, J, cmd, fz_meas, False)
                return tau, (-1.0, *diag[1:])
        if cfg.feasibility == "qp":
            return self._qp(t, J, cmd, fz_meas, in_transfer)
        ta, tb, la, lb = self._family(t, J, sh, ra, rb)
        beta = 1.0 if in_transfer else self._beta(ta, tb, la, lb, fz_meas)
        Jf, raf, rbf = J, ra, rb  # the family the torques below are of
        if beta < 1.0 and cfg.coast_swing and cfg.phase_in_jacobian:
            # The phase-coupled swing row keeps the foot locked to the LIP point's progress even
            # at beta = 0. Coasting instead scales the foot's own horizontal acceleration,
            # x_sw_ddot = beta (Pdd_des,x - kp e - kd edot) with Pdd_des,x from x_ddot = g x/z0.
            J2 = list(J)
            J2[2] = Jt[2]
            ra2 = list(ra)
            ra2[2] = -t.Jdv[2]
            rb2 = [0.0] * 4
            rb2[2] = (
                tgt.Pddot_des_x_swing
                - kp[2] * e[2]
                - kd[2] * (dot5(Jt[2], qd) - tgt.Pdot_des_x_swing)
            )
            f2 = self._family(t, J2, self._shared(t, J2), ra2, rb2)
            beta = self._beta(*f2, fz_meas)
            ta, tb, la, lb = f2
            Jf, raf, rbf = J2, ra2, rb2
        tau = [a + beta * b for a, b in zip(ta, tb)]
        lam = [a + beta * b for a, b in zip(la, lb)]
        if cfg.feasibility == "beta_qp" and not in_transfer and self._infeasible(tau, lam, fz_meas):
            # The scaled command can still be infeasible: rows the swing scale cannot fix (the
            # posture rows alone pull on the ground, leave the cone or pass the torque limit).
            # Then the nearest feasible whole task acceleration to it, ra + beta rb, so every
            # command sent is feasible whenever one is.
            r = [a + beta * b for a, b in zip(raf, rbf)]
            tau, diag = self._qp(t, Jf, r, fz_meas, False)
            return tau, (-1.0, *diag[1:])
        return tau[:4], (beta, lam[0], lam[1], tau[UNACTUATED])

    def _infeasible(self, ta, la, fz_meas: float) -> bool:
        """Whether torques ``ta`` (5, paper order) or ground force ``la`` (2) break a limit."""
        cfg = self._cfg
        if cfg.torque_scaling and max(abs(ta[0]), abs(ta[1]), abs(ta[2]), abs(ta[3])) > self._lim:
            return True
        if self._mu_limit is not None:
            fz = min(la[1], fz_meas)
            return abs(la[0]) > self._mu_limit * fz
        return False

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
            n = np.array(null_vector5(J))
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

    def _shared(self, t: planar.PlanarTerms, J: list) -> tuple:
        """What every :meth:`_family` of task Jacobian ``J`` (4 rows of 5) shares: (the Cholesky
        factor of J J^T, the null vector n of J (None without ``null_space``), M_5 (row 5 of
        M), M_5 n)."""
        chol = chol4(J)
        if self._cfg.null_space:
            n = null_vector5(J)
            M5 = t.M[UNACTUATED]
            return chol, n, M5, dot5(M5, n)
        return chol, None, None, None

    def _family(self, t: planar.PlanarTerms, J: list, sh: tuple, ra, rb):
        """Torques and ground force affine in beta: (tau_a, tau_b, lambda_a, lambda_b), lists.

        qdd = J# (ra + beta rb) (+ the null-space term that balances the unactuated row),
        tau = M qdd + C qdot + G (paper order, 5 rows; the 5th is the residual), lambda = LF qdd
        + lf0. ``sh`` is :meth:`_shared` of ``J``.
        """
        chol, n, M5, m5n = sh
        a0, a1, a2, a3 = chol_solve(chol, ra)
        b0, b1, b2, b3 = chol_solve(chol, rb)
        j0, j1, j2, j3 = J
        qa = [j0[k] * a0 + j1[k] * a1 + j2[k] * a2 + j3[k] * a3 for k in range(5)]
        qb = [j0[k] * b0 + j1[k] * b1 + j2[k] * b2 + j3[k] * b3 for k in range(5)]
        h = t.h
        if n is not None:
            ca = (dot5(M5, qa) + h[UNACTUATED]) / m5n
            cb = dot5(M5, qb) / m5n
            qa = [a - ca * b for a, b in zip(qa, n)]
            qb = [a - cb * b for a, b in zip(qb, n)]
        # M qdd + h and LF qdd + lf0 with the dot products written out (dot5's order).
        p0, p1, p2, p3, p4 = qa
        r0, r1, r2, r3, r4 = qb
        M = t.M
        ta = [m[0] * p0 + m[1] * p1 + m[2] * p2 + m[3] * p3 + m[4] * p4 + hh for m, hh in zip(M, h)]
        tb = [m[0] * r0 + m[1] * r1 + m[2] * r2 + m[3] * r3 + m[4] * r4 for m in M]
        LFx, LFz = t.LF
        la = [dot5(LFx, qa) + t.lf0[0], dot5(LFz, qa) + t.lf0[1]]
        lb = [dot5(LFx, qb), dot5(LFz, qb)]
        return ta, tb, la, lb

    def _beta(self, ta, tb, la, lb, fz_meas: float) -> float:
        """Largest beta in [0, 1] within the torque limit and the friction margin."""
        cfg = self._cfg
        beta = 1.0
        if cfg.torque_scaling:
            lim = self._lim
            ta4, tb4 = ta[:4], tb[:4]
            beta = min(
                beta,
                beta_limit(
                    [a - lim for a in ta4] + [-a - lim for a in ta4],
                    tb4 + [-b for b in tb4],
                ),
            )
        if self._mu_limit is not None:
            mu = self._mu_limit
            # The rigid pinned model cannot foresee the contact's own vertical oscillation
            # after touchdown, so the measured normal force also bounds the cone.
            la0, la1 = la[0], la[1]
            lb0, lb1 = lb[0], lb[1]
            fz_a, fz_b = la1, lb1
            if fz_meas < la1:
                fz_a, fz_b = fz_meas, 0.0
            beta = min(
                beta,
                beta_limit(
                    (la0 - mu * fz_a, -la0 - mu * fz_a),
                    (lb0 - mu * fz_b, -lb0 - mu * fz_b),
                ),
            )
        return beta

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

    def _store_forces(self, context: Context, discrete) -> None:
        x = context.get_discrete_state(0).value()
        new = np.empty(8)
        new[0:4] = x[4:8]
        new[4:8] = self._forces_in.Eval(context)
        discrete.set_value(0, new)

    def _calc_law(self, context: Context, value: AbstractValue) -> None:
        """The ``control_law`` cache entry: torques (saturated, actuation order) and diagnostics."""
        w: ControlLawValue = value.get_mutable_value()
        tau, diag = self._torques(context, w.dyn, w.terms)
        lim = self._lim
        w.tau[:] = [min(max(tau[k], -lim), lim) for k in _ACTUATOR_ORDER]
        w.diagnostics[:] = diag
