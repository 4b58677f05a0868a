"""The completed task-space control law of one tick, compiled (numba; no Drake).

:class:`~lipwalk_drake.systems.controller.TaskSpaceController` in mode "completed" is a thin
Drake system around :func:`completed_law`: it reads its four input ports as float64 vectors,
calls the law once, and saturates the torques. The law is the controller's documented
completion of eq (36) (see the controller's module docstring for each switch): the pinned
terms in closed form (:func:`lipwalk_drake.planar.terms_tuple`), the task command with the
phase (and landing guard) in the Jacobian, the null-space completion that balances the
unactuated row, the swing scale beta in closed form within the torque limit and the friction
cone, the coast family, and which ticks need the nearest-feasible QP. The QP itself (rare
ticks, numpy) stays in Python: the law then returns the task Jacobian and the command the QP is
to make feasible.

Compiled without fast-math (IEEE operations in the order written, libm's sin and cos): the
values are those of the same expressions evaluated in Python floats, bit for bit (checked on
whole logs by ``benchmarks/log_identity.py``); ``tests/test_law.py`` checks the law against the
physics it must satisfy.

Argument layout (float64 / int64 vectors, so that one call passes everything):

* ``x`` (14): plant q, v; ``tgt`` (26): the swing source's targets, blocks at
  :data:`TGT_BLOCKS` (the order of :data:`lipwalk_drake.systems.ports.TASK_TARGET_BLOCKS`,
  checked by the controller at import);
* ``forces`` (4): measured [right Fx, Fz, left Fx, Fz] [N] (``has_forces`` False: none);
  ``prev`` (4): the measured forces one plant step earlier (NaN or absent: none; used with
  ``F_FZ_RATE``);
* ``prm`` (:data:`PRM_SIZE`): kp (4), kd (4), torque limit [N m], |Fx|/Fz limit (NaN: none),
  weight-transfer time [s], normal-force lookahead in ticks [-];
* ``flags`` (:data:`FLAGS_SIZE`): the switches, indices ``F_*``.

The result goes into ``out`` (:data:`OUT_SIZE`): torques (5, paper order, the 5th the
unactuated residual) [N m], ground force (2) [N], beta, the Fz bound used [N], the task
Jacobian the QP would use (20, rows of 5) and its command (4); the return value says what the
caller does with it (``DONE`` or one of the ``QP_*`` codes).
"""

from __future__ import annotations

import time

import numba
import numpy as np

from lipwalk_drake import model
from lipwalk_drake.control.small_linalg import beta_limit, chol4_factor, dot5, null5, solve4
from lipwalk_drake.planar import com_momentum_x, terms_tuple

#: Offsets of the target blocks in ``tgt``: P_des, Pdot_des, Pddot_des, dP_dx, d2P_dx2 (4
#: each), landing_guard, swing_dt, swing_dt2 (2 each).
TGT_BLOCKS = (
    ("P_des", 0, 4),
    ("Pdot_des", 4, 4),
    ("Pddot_des", 8, 4),
    ("dP_dx", 12, 4),
    ("d2P_dx2", 16, 4),
    ("landing_guard", 20, 2),
    ("swing_dt", 22, 2),
    ("swing_dt2", 24, 2),
)
_PD, _VD, _AD, _D1, _D2, _GU, _VT, _AT = (b[1] for b in TGT_BLOCKS)

#: ``prm`` layout.
P_KP, P_KD, P_LIM, P_MU, P_TRANSFER, P_AHEAD = 0, 4, 8, 9, 10, 11
PRM_SIZE = 12
#: ``flags`` layout (0 / 1, feasibility 0 "beta", 1 "qp", 2 "beta_qp").
(
    F_HEIGHT_COM,
    F_PHASE,
    F_LIP_COM,
    F_SCALE_VERTICAL,
    F_FZ_RATE,
    F_TRANSFER_QP,
    F_FEASIBILITY,
    F_COAST,
    F_NULL,
    F_TORQUE,
    F_ORDER,  # 4 entries: actuation[k] = tau[flags[F_ORDER + k]] (paper -> plant order)
) = range(11)
FLAGS_SIZE = 14
FEAS_BETA, FEAS_QP, FEAS_BETA_QP = 0, 1, 2

#: ``out`` layout: the actuation (4, saturated, plant order) and the diagnostics (4) the system
#: outputs, then tau (5), lambda (2), beta, fz bound, J (20), r (4).
O_ACT, O_DIAG, O_TAU, O_LAM, O_BETA, O_FZ, O_J, O_R = 0, 4, 8, 13, 15, 16, 17, 37
OUT_SIZE = 41
#: Return codes: the result is final (diagnostics flag beta); the QP of the weight transfer
#: (flag -1); feasibility "qp" (the QP's own flag), in or out of the transfer; "beta_qp" after
#: the beta scaling (flag -1).
DONE, QP_TRANSFER, QP_ALWAYS, QP_ALWAYS_TRANSFER, QP_BETA = 0, 1, 2, 3, 4

_SINGULAR = "J J^T is singular: the task Jacobian lost rank"
_UNACT = 4  # q_e index of the unactuated torso pitch row


@numba.njit(cache=True)
def _shared(J: np.ndarray, M5, null_space: bool):
    """(ok, Cholesky factor of J J^T, null vector n of J, M_5 n) for task Jacobian J (4, 5)."""
    ok, chol = chol4_factor(J)
    if null_space:
        n = null5(J)
        return ok, chol, n, dot5(M5, n)
    return ok, chol, (0.0, 0.0, 0.0, 0.0, 0.0), 1.0


@numba.njit(cache=True)
def _family(J, chol, n, m5n, null_space, M, h, LF, lf0, ra, rb):
    """Torques and ground force affine in beta: (tau_a, tau_b, lambda_a, lambda_b).

    qdd = J# (ra + beta rb) (+ the null-space term that balances the unactuated row),
    tau = M qdd + h (paper order, 5 rows; the 5th is the residual), lambda = LF qdd + lf0."""
    a0, a1, a2, a3 = solve4(chol, ra[0], ra[1], ra[2], ra[3])
    b0, b1, b2, b3 = solve4(chol, rb[0], rb[1], rb[2], rb[3])
    qa = np.empty(5)
    qb = np.empty(5)
    for k in range(5):
        qa[k] = J[0, k] * a0 + J[1, k] * a1 + J[2, k] * a2 + J[3, k] * a3
        qb[k] = J[0, k] * b0 + J[1, k] * b1 + J[2, k] * b2 + J[3, k] * b3
    if null_space:
        M5 = M[_UNACT]
        ca = (dot5(M5, qa) + h[_UNACT]) / m5n
        cb = dot5(M5, qb) / m5n
        for k in range(5):
            qa[k] = qa[k] - ca * n[k]
            qb[k] = qb[k] - cb * n[k]
    ta = np.empty(5)
    tb = np.empty(5)
    for i in range(5):
        m = M[i]
        ta[i] = m[0] * qa[0] + m[1] * qa[1] + m[2] * qa[2] + m[3] * qa[3] + m[4] * qa[4] + h[i]
        tb[i] = m[0] * qb[0] + m[1] * qb[1] + m[2] * qb[2] + m[3] * qb[3] + m[4] * qb[4]
    LFx, LFz = LF
    la = (dot5(LFx, qa) + lf0[0], dot5(LFz, qa) + lf0[1])
    lb = (dot5(LFx, qb), dot5(LFz, qb))
    return ta, tb, la, lb


@numba.njit(cache=True)
def _beta(ta, tb, la, lb, fz_meas, lim, mu, torque, has_mu):
    """Largest beta in [0, 1] within the torque limit and the friction margin."""
    beta = 1.0
    if torque:
        c = beta_limit(
            (
                ta[0] - lim,
                ta[1] - lim,
                ta[2] - lim,
                ta[3] - lim,
                -ta[0] - lim,
                -ta[1] - lim,
                -ta[2] - lim,
                -ta[3] - lim,
            ),
            (tb[0], tb[1], tb[2], tb[3], -tb[0], -tb[1], -tb[2], -tb[3]),
        )
        if c < beta:
            beta = c
    if has_mu:
        # The rigid pinned model cannot foresee the contact's own vertical oscillation after
        # touchdown, so the measured normal force also bounds the cone.
        la0, la1 = la[0], la[1]
        lb0, lb1 = lb[0], lb[1]
        fz_a, fz_b = la1, lb1
        if fz_meas < la1:
            fz_a, fz_b = fz_meas, 0.0
        c = beta_limit(
            (la0 - mu * fz_a, -la0 - mu * fz_a),
            (lb0 - mu * fz_b, -lb0 - mu * fz_b),
        )
        if c < beta:
            beta = c
    return beta


@numba.njit(cache=True)
def _infeasible(ta, la, fz_meas, lim, mu, torque, has_mu) -> bool:
    """Whether torques ``ta`` (5, paper order) or ground force ``la`` (2) break a limit."""
    if torque:
        m = abs(ta[0])
        for k in (1, 2, 3):
            if abs(ta[k]) > m:
                m = abs(ta[k])
        if m > lim:
            return True
    if has_mu:
        fz = la[1]
        if fz_meas < fz:
            fz = fz_meas
        return abs(la[0]) > mu * fz
    return False


@numba.njit(cache=True)
def _put(out, J, r, fz_meas):
    out[O_FZ] = fz_meas
    for i in range(4):
        for k in range(5):
            out[O_J + 5 * i + k] = J[i, k]
        out[O_R + i] = r[i]


@numba.njit(cache=True)
def completed_law(
    x: np.ndarray,
    stance: int,
    t_touchdown: float,
    transfer_hold: float,
    now: float,
    tgt: np.ndarray,
    forces: np.ndarray,
    has_forces: bool,
    prev: np.ndarray,
    prm: np.ndarray,
    flags: np.ndarray,
    out: np.ndarray,
) -> int:
    """One tick of mode "completed" (module docstring for the argument and ``out`` layouts);
    the planner's stance leg, last touchdown time [s] and transfer hold, the time ``now`` [s].

    Returns DONE (``out`` holds the actuation and diagnostics outputs, the torques, the
    ground force and beta) or a QP_* code (``out``
    holds the Fz bound, the Jacobian and the command the caller's QP is to make feasible)."""
    (M, h, P, Jt, Jdv0, hip_x, hip_x_dv, com, com_J, com_dv, LF, lf0, qd) = terms_tuple(x, stance)
    kp, kd = prm[P_KP : P_KP + 4], prm[P_KD : P_KD + 4]
    null_space = flags[F_NULL] != 0
    J = np.empty((4, 5))
    for i in range(4):
        for k in range(5):
            J[i, k] = Jt[i][k]
    Pv = np.empty(4)
    Jdv = np.empty(4)
    for i in range(4):
        Pv[i] = P[i]
        Jdv[i] = Jdv0[i]
    if flags[F_HEIGHT_COM] != 0:
        Pv[1], Jdv[1] = com[1], com_dv[1]
        for k in range(5):
            J[1, k] = com_J[1][k]
    e = np.empty(4)
    for i in range(4):
        e[i] = Pv[i] - tgt[_PD + i]
    cmd = np.empty(4)
    ed = np.empty(4)
    if flags[F_PHASE] != 0:
        if flags[F_LIP_COM] != 0:
            Jx, Jdvx = com_J[0], com_dv[0]
        else:
            Jx, Jdvx = hip_x, hip_x_dv
        xd = dot5(Jx, qd)
        for i in range(4):
            di = tgt[_D1 + i]
            if di != 0.0:
                for k in range(5):
                    J[i, k] = J[i, k] - di * Jx[k]
        g0 = tgt[_GU]
        if g0 != 0.0:  # landing guard: the y_sw target depends on x_sw(q)
            xsd = dot5(Jt[2], qd)
            for k in range(5):
                J[3, k] = J[3, k] - g0 * Jt[2][k]
            Jdv[3] = Jdv[3] - (tgt[_GU + 1] * xsd * xsd + g0 * Jdv0[2])
        # P_des already is P_des(x); the slope terms replace Pdot_des, Pddot_des.
        for i in range(4):
            ed[i] = dot5(J[i], qd)
        xx = xd * xd
        for i in range(4):
            cmd[i] = (
                -kp[i] * e[i] - kd[i] * ed[i] - (Jdv[i] - tgt[_D2 + i] * xx - tgt[_D1 + i] * Jdvx)
            )
        vt0, vt1, at0, at1 = tgt[_VT], tgt[_VT + 1], tgt[_AT], tgt[_AT + 1]
        if vt0 != 0.0 or vt1 != 0.0 or at0 != 0.0 or at1 != 0.0:
            # Swing targets that are functions of time too (a catch step).
            cmd[2] += at0 + kd[2] * vt0
            cmd[3] += at1 + kd[3] * vt1
    else:
        for i in range(4):
            ed[i] = dot5(J[i], qd)
        for i in range(4):
            cmd[i] = tgt[_AD + i] - kp[i] * e[i] - kd[i] * (ed[i] - tgt[_VD + i]) - Jdv[i]
    # Split the command into the swing row(s) (b), scaled by beta, and the rest (a).
    ra = cmd.copy()
    ra[2] = 0.0
    if flags[F_SCALE_VERTICAL] != 0:
        ra[3] = 0.0
    rb = cmd - ra
    in_transfer = (t_touchdown >= 0.0 and now - t_touchdown < prm[P_TRANSFER]) or (
        transfer_hold > 0.0
    )
    fz_meas = forces[2 * stance + 1] if has_forces else np.inf
    if flags[F_FZ_RATE] != 0 and has_forces:
        fz_prev = prev[2 * stance + 1]
        if fz_prev == fz_prev:  # not NaN (no earlier step)
            ahead = fz_meas + (fz_meas - fz_prev) * prm[P_AHEAD]
            if ahead < fz_meas:
                fz_meas = ahead
    lim, mu = prm[P_LIM], prm[P_MU]
    has_mu = mu == mu
    torque = flags[F_TORQUE] != 0
    ok, chol, n, m5n = _shared(J, M[_UNACT], null_space)
    zero4 = np.zeros(4)
    if in_transfer and flags[F_TRANSFER_QP] != 0 and has_forces and forces[3 - 2 * stance] < 1.0:
        if not ok:
            raise np.linalg.LinAlgError(_SINGULAR)
        ta, _, la, _ = _family(J, chol, n, m5n, null_space, M, h, LF, lf0, cmd, zero4)
        if _infeasible(ta, la, fz_meas, lim, mu, torque, has_mu):
            _put(out, J, cmd, fz_meas)
            return QP_TRANSFER
    if flags[F_FEASIBILITY] == FEAS_QP:
        _put(out, J, cmd, fz_meas)
        return QP_ALWAYS_TRANSFER if in_transfer else QP_ALWAYS
    if not ok:
        raise np.linalg.LinAlgError(_SINGULAR)
    ta, tb, la, lb = _family(J, chol, n, m5n, null_space, M, h, LF, lf0, ra, rb)
    beta = 1.0 if in_transfer else _beta(ta, tb, la, lb, fz_meas, lim, mu, torque, has_mu)
    Jf, raf, rbf = J, ra, rb  # the family the torques below are of
    if beta < 1.0 and flags[F_COAST] != 0 and flags[F_PHASE] != 0:
        # Coasting: the foot's own horizontal acceleration scaled instead of the phase row.
        J2 = J.copy()
        for k in range(5):
            J2[2, k] = Jt[2][k]
        ra2 = ra.copy()
        ra2[2] = -Jdv0[2]
        rb2 = np.zeros(4)
        rb2[2] = tgt[_AD + 2] - kp[2] * e[2] - kd[2] * (dot5(Jt[2], qd) - tgt[_VD + 2])
        ok2, chol2, n2, m5n2 = _shared(J2, M[_UNACT], null_space)
        if not ok2:
            raise np.linalg.LinAlgError(_SINGULAR)
        ta, tb, la, lb = _family(J2, chol2, n2, m5n2, null_space, M, h, LF, lf0, ra2, rb2)
        beta = _beta(ta, tb, la, lb, fz_meas, lim, mu, torque, has_mu)
        Jf, raf, rbf = J2, ra2, rb2
    tau = np.empty(5)
    for i in range(5):
        tau[i] = ta[i] + beta * tb[i]
    lam = (la[0] + beta * lb[0], la[1] + beta * lb[1])
    if (
        flags[F_FEASIBILITY] == FEAS_BETA_QP
        and not in_transfer
        and _infeasible(tau, lam, fz_meas, lim, mu, torque, has_mu)
    ):
        # Rows the swing scale cannot fix: the nearest feasible whole task acceleration to
        # ra + beta rb, so every command sent is feasible whenever one is.
        r = np.empty(4)
        for i in range(4):
            r[i] = raf[i] + beta * rbf[i]
        _put(out, Jf, r, fz_meas)
        return QP_BETA
    for i in range(5):
        out[O_TAU + i] = tau[i]
    out[O_LAM], out[O_LAM + 1] = lam[0], lam[1]
    out[O_BETA] = beta
    out[O_FZ] = fz_meas
    for k in range(4):  # saturated as min(max(tau, -lim), lim) with Python's min and max
        v = tau[flags[F_ORDER + k]]
        if -lim > v:
            v = -lim
        if lim < v:
            v = lim
        out[O_ACT + k] = v
    out[O_DIAG], out[O_DIAG + 1], out[O_DIAG + 2], out[O_DIAG + 3] = (
        beta,
        lam[0],
        lam[1],
        tau[_UNACT],
    )
    return DONE


def warm_up() -> float:
    """Compile the law and the closed-form kernels for the argument types the walking systems
    pass (or load them from numba's cache beside the sources), so that it happens when the
    diagram is built and not inside the first simulated step. Returns the time taken [s]
    (~12 s on the first run of a checkout, ~0.1 s from the cache)."""
    t0 = time.perf_counter()
    x = np.zeros(2 * model.NQ)
    x[: model.NQ] = model.table2_positions()
    prm = np.zeros(PRM_SIZE)
    prm[P_LIM] = 1.0
    flags = np.zeros(FLAGS_SIZE, dtype=np.int64)
    flags[F_ORDER : F_ORDER + 4] = (1, 0, 2, 3)
    out = np.zeros(OUT_SIZE)
    forces = np.zeros(4)
    completed_law(x, 0, -1.0, 0.0, 0.0, np.zeros(26), forces, True, forces, prm, flags, out)
    terms_tuple(x, 0)
    com_momentum_x(x, 0.0, 0.0)
    return time.perf_counter() - t0
