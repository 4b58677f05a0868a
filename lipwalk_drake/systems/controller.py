"""TaskSpaceController: joint torques from the task targets (paper section 4, eq 36).

Both modes use the pinned-stance dynamics of :mod:`lipwalk_drake.dynamics` in the paper's
coordinates q_e and never form the inverse of an inertia matrix (only the 4x4 J J^T of the
pseudo-inverse of eq 32 is solved).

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
  affine in r: a 4-variable QP, :func:`_nearest_feasible`); ``transfer_qp`` does so inside the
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

from lipwalk_drake import model
from lipwalk_drake.control_config import ControllerConfig
from lipwalk_drake.dynamics import PAPER_TO_ACTUATOR, UNACTUATED, PinnedStanceDynamics, PinnedTerms
from lipwalk_drake.lip import LipModel
from lipwalk_drake.systems.ports import (
    PLAN_STATE_SIZE,
    TASK_TARGETS_SIZE,
    PlanState,
    TaskTargets,
)

_MINORS = np.array([[j for j in range(5) if j != i] for i in range(5)])
_SIGNS = np.array([1.0, -1.0, 1.0, -1.0, 1.0])
_ACTUATOR_ORDER = tuple(PAPER_TO_ACTUATOR.tolist())


def null_vector(J: np.ndarray) -> np.ndarray:
    """Null vector of a rank-4 (4, 5) matrix by cofactors (generalized cross product)."""
    return _SIGNS * np.linalg.det(J.take(_MINORS, axis=1).transpose(1, 0, 2))


def _beta_limit(g0, g1) -> float:
    """Largest beta in [0, 1] with g0 + beta g1 <= 0 for every row that holds at beta = 0."""
    beta = 1.0
    for a, b in zip(g0, g1, strict=True):
        if a + b > 0.0 and b > 0.0:
            beta = min(beta, max(0.0, -a / b))
    return beta


def _nearest_feasible(A: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray | None:
    """argmin 0.5 d^T diag(w) d subject to A d <= b (small dense problem), or None.

    Primal active set on z = sqrt(w) d: add the most violated constraint, project 0 onto the
    active constraints' affine set, drop any with a negative multiplier; at most 4 active.
    """
    iw = 1.0 / np.sqrt(w)
    At = A * iw  # A W^-1/2
    active: list[int] = []
    z = np.zeros(A.shape[1])
    for _ in range(12):
        viol = At @ z - b
        k = int(np.argmax(viol))
        if viol[k] <= 1e-9 * (1.0 + abs(b[k])):
            return iw * z
        if k in active or len(active) >= A.shape[1]:
            return None
        active.append(k)
        while True:
            Aa = At[active]
            G = Aa @ Aa.T
            try:
                lam = np.linalg.solve(G, b[active])
            except np.linalg.LinAlgError:
                return None
            # z = Aa^T lam; KKT multipliers mu = -lam must be >= 0.
            if np.all(lam <= 1e-12) or len(active) == 1:
                break
            j = int(np.argmax(lam))
            active.pop(j)
        z = Aa.T @ lam
    return None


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
        dyn, terms: this context's scratch for the calculation (a pinned-stance dynamics object
            with its own plant context, and its terms): overwritten by each calculation before
            being read, never carried from one calculation to the next.
    A clone of the context (``copy.deepcopy`` of this value) copies the result and gets
    scratch of its own.
    """

    __slots__ = ("tau", "diagnostics", "dyn", "terms", "_plant")

    def __init__(self, plant: MultibodyPlant) -> None:
        self._plant = plant
        self.tau = np.zeros(model.NU)
        self.diagnostics = np.zeros(4)
        self.dyn = PinnedStanceDynamics(plant)
        self.terms = PinnedTerms()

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
        self._use_com = cfg.height_task == "com" or (
            lip_model.point == "com" and cfg.phase_in_jacobian
        )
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
        self._law = self.DeclareCacheEntry(
            "control_law",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(ControlLawValue(plant)), calc=self._calc_law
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
        ``dyn``'s last compute (world frame)."""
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
        ``dyn`` and ``terms`` as scratch."""
        # 4- and 5-vectors are Python lists of floats where only element-wise arithmetic is
        # done (the same IEEE operations in the same order as on numpy arrays, with far fewer
        # numpy calls per tick); matrix products stay numpy.
        cfg = self._cfg
        xs = self._state_in.Eval(context)
        plan = PlanState(self._plan_in.Eval(context).tolist())  # Python floats: the same values
        raw = self._tgt_in.Eval(context)
        tgt = TaskTargets(raw.tolist())  # Python floats (blocks are lists)
        tgt_np = TaskTargets(raw)  # the same as numpy (blocks are array views)
        q, v = xs[:7], xs[7:]
        stance = int(plan.stance)
        t = dyn.compute(q, v, stance, terms)
        P, J, Jdv, qd = t.P.tolist(), t.J.copy(), t.Jdv.tolist(), t.qd
        pd, vd, ad = tgt.P_des, tgt.Pdot_des, tgt.Pddot_des
        foot_z = q[model.Q_Z] - P[1]
        if self._use_com:
            c, Jc, bc = self._com_rows(dyn, t)
            if cfg.height_task == "com":
                P[1], J[1], Jdv[1] = c[1] - foot_z, Jc[1], bc[1]
        if cfg.mode == "paper":
            return self._paper(
                dyn,
                t,
                np.array(P),
                J,
                np.array(Jdv),
                qd,
                tgt_np.P_des,
                tgt_np.Pdot_des,
                tgt_np.Pddot_des,
            )
        kp, kd = self._kp_l, self._kd_l
        e = [a - b for a, b in zip(P, pd)]
        if cfg.phase_in_jacobian:
            if self._lip_point == "com":
                Jx, Jdvx = Jc[0], bc[0]
            else:
                Jx, Jdvx = t.T[model.Q_X], t.Tdv[model.Q_X]
            d1, d2 = tgt.dP_dx, tgt.d2P_dx2
            xd = Jx @ qd
            J = J - tgt_np.dP_dx[:, None] * Jx  # np.outer(d1, Jx)
            guard = tgt.landing_guard
            if guard[0] != 0.0:  # landing guard: the y_sw target depends on x_sw(q)
                xsd = t.J[2] @ qd
                J[3] -= guard[0] * t.J[2]
                Jdv[3] -= guard[1] * xsd * xsd + guard[0] * t.Jdv[2]
            # pd already is P_des(x); the slope terms replace vd, ad.
            ed = (J @ qd).tolist()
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
            ed = (J @ qd).tolist()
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
        sh = None  # the terms of J shared by every family of this J (_shared)
        if in_transfer and cfg.transfer_qp and forces is not None and forces[3 - 2 * stance] < 1.0:
            sh = self._shared(t, J)
            ta, _, la, _ = self._family(t, J, sh, cmd, np.zeros(4))
            if self._infeasible(ta, la, fz_meas):
                tau, diag = self._qp(t, J, sh, cmd, fz_meas, False)
                return tau, (-1.0, *diag[1:])
        if sh is None:
            sh = self._shared(t, J)
        if cfg.feasibility == "qp":
            return self._qp(t, J, sh, cmd, fz_meas, in_transfer)
        ta, tb, la, lb = self._family(t, J, sh, ra, rb)
        beta = 1.0 if in_transfer else self._beta(ta, tb, la, lb, fz_meas)
        if beta < 1.0 and cfg.coast_swing and cfg.phase_in_jacobian:
            # The phase-coupled swing row keeps the foot locked to the LIP point's progress even
            # at beta = 0. Coasting instead scales the foot's own horizontal acceleration,
            # x_sw_ddot = beta (Pdd_des,x - kp e - kd edot) with Pdd_des,x from x_ddot = g x/z0.
            J2 = J.copy()
            J2[2] = t.J[2]
            ra2 = list(ra)
            ra2[2] = -t.Jdv[2]
            rb2 = [0.0] * 4
            rb2[2] = (
                tgt_np.Pddot_des_x_swing
                - kp[2] * e[2]
                - kd[2] * (t.J[2] @ qd - tgt_np.Pdot_des_x_swing)
            )
            f2 = self._family(t, J2, self._shared(t, J2), ra2, rb2)
            b2 = self._beta(*f2, fz_meas)
            ta, tb, la, lb = f2
            beta = b2
        if cfg.feasibility == "beta_qp" and not in_transfer and beta <= 0.0:
            # beta = 0 may itself be infeasible (the unscaled rows alone): then the nearest
            # feasible whole task acceleration to the beta = 0 command, ra.
            if self._infeasible(ta, la, fz_meas):
                tau, diag = self._qp(t, J, sh, ra, fz_meas, False)
                return tau, (-1.0, *diag[1:])
        tau = [a + beta * b for a, b in zip(ta.tolist(), tb.tolist())]
        lam = [a + beta * b for a, b in zip(la.tolist(), lb.tolist())]
        return tau[:4], (beta, lam[0], lam[1], tau[UNACTUATED])

    def _infeasible(self, ta, la, fz_meas: float) -> bool:
        cfg = self._cfg
        if cfg.torque_scaling and max(map(abs, ta[:4].tolist())) > self._lim:
            return True
        if self._mu_limit is not None:
            fz = min(la[1], fz_meas)
            return abs(la[0]) > self._mu_limit * fz
        return False

    def _qp(self, t: PinnedTerms, J, sh, cmd, fz_meas: float, in_transfer: bool) -> tuple:
        """(torques (4, paper order) [N m], diagnostics (4)) of the feasible task acceleration
        nearest to ``cmd`` (feasibility = "qp"); diagnostics[0] is 0 if the QP changed it."""
        cfg = self._cfg
        tc, tB, lc, lB = self._family(t, J, sh, cmd, np.eye(4))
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
            A, b = np.array(rows), np.array(rhs)
            if A.size and np.any(b < 0.0):
                w = np.array(cfg.qp_weights)
                d = _nearest_feasible(A, b, w)
                if d is None and n_fric:  # friction alone
                    d = _nearest_feasible(A[:n_fric], b[:n_fric], w)
                if d is not None:
                    tc = tc + tB @ d
                    lc = lc + lB @ d
                    flag = 0.0
        return tc[:4], (flag, lc[0], lc[1], tc[UNACTUATED])

    def _shared(self, t: PinnedTerms, J: np.ndarray) -> tuple:
        """What every :meth:`_family` of task Jacobian ``J`` shares: (J J^T, the null vector n of
        J (None without ``null_space``), M_5 (row 5 of M), M_5 n, h = C qdot + G)."""
        M5 = t.M[UNACTUATED]
        n = null_vector(J) if self._cfg.null_space else None
        return J @ J.T, n, M5, (M5 @ n if n is not None else None), t.Cv + t.G

    def _family(self, t: PinnedTerms, J: np.ndarray, sh: tuple, ra, rb):
        """Torques and ground force affine in beta: (tau_a, tau_b, lambda_a, lambda_b).

        qdd = J# (ra + beta rb) (+ the null-space term that balances the unactuated row),
        tau = M qdd + C qdot + G (paper order, 5 rows; the 5th is the residual). ``sh`` is
        :meth:`_shared` of ``J``.
        """
        multi = isinstance(rb, np.ndarray) and rb.ndim > 1  # rb: the QP's unit directions
        A, n, M5, m5n, h = sh
        sol = np.linalg.solve(A, np.column_stack((ra, rb)) if multi else np.array((ra, rb)).T)
        qa = J.T @ sol[:, 0]
        qb = J.T @ sol[:, 1:] if multi else J.T @ sol[:, 1]
        M = t.M
        if n is not None:
            qa = qa - ((M5 @ qa + h[UNACTUATED]) / m5n) * n
            if multi:  # several columns (the QP's unit directions)
                qb = qb - np.multiply.outer(n, M5 @ qb / m5n)
            else:
                qb = qb - ((M5 @ qb) / m5n) * n
        ta = M @ qa + h
        tb = M @ qb
        la = PinnedStanceDynamics.ground_force(t, qa)
        lb = t.M_full[0:2] @ (t.T @ qb)
        return ta, tb, la, lb

    def _beta(self, ta, tb, la, lb, fz_meas: float) -> float:
        """Largest beta in [0, 1] within the torque limit and the friction margin."""
        cfg = self._cfg
        beta = 1.0
        # Scalar rows as Python floats (the same IEEE operations as on the arrays, faster).
        if cfg.torque_scaling:
            lim = self._lim
            ta4, tb4 = ta[:4].tolist(), tb[:4].tolist()
            beta = min(
                beta,
                _beta_limit(
                    [a - lim for a in ta4] + [-a - lim for a in ta4],
                    tb4 + [-b for b in tb4],
                ),
            )
        if self._mu_limit is not None:
            mu = self._mu_limit
            # The rigid pinned model cannot foresee the contact's own vertical oscillation
            # after touchdown, so the measured normal force also bounds the cone.
            la0, la1 = la[0:2].tolist()
            lb0, lb1 = lb[0:2].tolist()
            fz_a, fz_b = la1, lb1
            if fz_meas < la1:
                fz_a, fz_b = fz_meas, 0.0
            beta = min(
                beta,
                _beta_limit(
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
