"""Pre-push states and initial guesses for the push-basin optimization (:mod:`.basin`).

* :func:`prepush_state` reads the pre-push state out of an unpushed simulation's arrays.
* :func:`reference_motion`: the unpushed motion itself from the onset on (the state the real
  controller would be in, and what it would do without the push), time-scaled onto the
  optimization's four segments.
* :func:`lip_motion`: a LIP / capture-point plan (hip as the point mass at its current height):
  the push integrated on the LIP, a step timed by the planner's trigger (:func:`hip_trigger`)
  and placed by the energy rule of eq (15) (forward) or behind the capture point (when the push
  makes the COM fall back), joint angles by planar inverse kinematics, torques and ground force
  by least squares on the dynamics.
"""

from __future__ import annotations

import math

import numpy as np

from lipwalk_drake import lip, model
from lipwalk_drake.analysis.basin_model import (
    LEG_E,
    M_TOT,
    PITCH_E,
    BasinLimits,
    Motion,
    PrePush,
    Segment,
    _contact_gen_force,
    _plants,
    plant_state,
)
from lipwalk_drake.dynamics import PAPER_TO_PLANT

__all__ = [
    "default_guesses",
    "fill_dynamics",
    "hip_trigger",
    "leg_angles",
    "lip_motion",
    "prepush_state",
    "reference_motion",
    "time_to_reach",
    "touchdowns",
]

G = lip.GRAVITY


def leg_angles(dx: float, dz: float) -> tuple[float, float]:
    """(hip, knee) angles [rad] of a leg whose foot point is (dx, dz) [m] from the hip, with the
    torso upright (planar two-link inverse kinematics; knee bent forward, positive)."""
    ell = min(math.hypot(dx, dz), 2.0 * model.LINK_LENGTH - 1e-9)
    c = ell * ell / (2.0 * model.LINK_LENGTH**2) - 1.0
    knee = math.acos(max(-1.0, min(1.0, c)))
    phi = math.atan2(-dx, -dz)
    return phi - 0.5 * knee, knee


def time_to_reach(x: float, xdot: float, x_target: float, y0: float, g: float = G) -> float:
    """Time [s] for the LIP at (x, xdot) [m, m/s] to reach ``x_target`` [m] on its own orbit
    (eq 3, 45): 0 when ``x_target <= x``, ``math.inf`` when it never gets there (it turns back
    first, or its divergent component x + Tc xdot is not positive)."""
    if x_target <= x:
        return 0.0
    w2 = g / y0
    tc = math.sqrt(y0 / g)
    e2 = xdot * xdot - w2 * x * x  # 2 E
    den = x + tc * xdot
    v2 = e2 + w2 * x_target * x_target
    if den <= 0.0 or v2 < 0.0 or (x < 0.0 and e2 < 0.0 and x_target > 0.0):
        return math.inf
    return tc * math.log((x_target + tc * math.sqrt(v2)) / den)


def touchdowns(arrays: dict) -> np.ndarray:
    """Times [s] at which the logged stance changes."""
    st = np.asarray(arrays["stance"]).astype(int)
    return np.asarray(arrays["t"])[np.nonzero(np.diff(st))[0] + 1]


def prepush_state(arrays: dict, t_on: float) -> PrePush:
    """The logged state at the first sample at or after ``t_on`` [s]."""
    t = np.asarray(arrays["t"])
    k = min(int(np.searchsorted(t, t_on - 1e-9)), len(t) - 1)
    q, v = np.array(arrays["q"][k], dtype=float), np.array(arrays["v"][k], dtype=float)
    st = int(arrays["stance"][k])
    td = touchdowns(arrays)
    before = td[td <= t[k] + 1e-9]
    elapsed = float(t[k] - before[-1]) if len(before) else float(t[k])
    foot = model.foot_points(q)[st]
    return PrePush(q, v, st, elapsed, (float(foot[0]), float(foot[1])), float(t[k]))


def _smooth_rates(t: np.ndarray, x: np.ndarray, window: float = 0.01) -> np.ndarray:
    """Central differences over +-window/2 [s] (robust to 1 ms contact noise)."""
    out = np.empty_like(x)
    for i in range(len(t)):
        a = np.searchsorted(t, t[i] - window / 2)
        b = min(np.searchsorted(t, t[i] + window / 2), len(t) - 1)
        a = min(a, b - 1)
        out[i] = (x[b] - x[a]) / (t[b] - t[a])
    return out


def reference_motion(
    arrays: dict, t_on: float, duration: float, lim: BasinLimits, elapsed: float, n: int = 41
) -> Motion:
    """The unpushed motion from ``t_on`` [s] over the next three touchdowns, mapped onto the
    four segments (the first two time-scaled onto [t_on, first touchdown])."""
    t = np.asarray(arrays["t"])
    td = touchdowns(arrays)
    td = td[td > t_on + 1e-6][:3]
    if len(td) < 3:
        raise ValueError(f"the reference has fewer than 3 touchdowns after {t_on} s")
    post_max = max(lim.t_stance_max - elapsed - duration, 0.0)
    t1 = min(max(td[0] - t_on - duration, 0.02), post_max)
    sigma = (td[0] - t_on) / (duration + t1)
    qdd_all = _smooth_rates(t, np.asarray(arrays["v"]))
    spans = [
        (t_on, t_on + sigma * duration, duration),
        (t_on + sigma * duration, td[0], t1),
        (td[0], td[1], td[1] - td[0]),
        (td[1], td[2], td[2] - td[1]),
    ]
    segs = []
    for a, b, dur in spans:
        tr = np.linspace(a, b - 1e-4, n)
        scale = (b - a) / dur if dur > 0 else 1.0
        k = np.clip(np.searchsorted(t, tr), 0, len(t) - 1)
        st = int(np.round(np.median(np.asarray(arrays["stance"])[k])))
        qs = np.array([np.interp(tr, t, arrays["q"][:, j]) for j in range(7)]).T
        vs = np.array([np.interp(tr, t, arrays["v"][:, j]) for j in range(7)]).T
        acc = np.array([np.interp(tr, t, qdd_all[:, j]) for j in range(7)]).T
        tau = np.asarray(arrays["tau"])[k]
        force = np.asarray(arrays["force_right" if st == model.RIGHT else "force_left"])[k]
        segs.append(
            Segment(
                np.linspace(0.0, dur, n),
                qs[:, PAPER_TO_PLANT],
                scale * vs[:, PAPER_TO_PLANT],
                scale * scale * acc[:, PAPER_TO_PLANT],
                np.nan_to_num(tau),
                np.nan_to_num(force),
                st,
            )
        )
    return Motion(segs, [np.zeros(2), np.zeros(2)], 0.0)


def fill_dynamics(seg: Segment, push: float, torque_limit: float) -> Segment:
    """Torques and ground force [N m, N] that best (least squares) explain the motion."""
    plant, ctx, forces = _plants()[float]
    u = np.zeros((len(seg.t), 4))
    lam = np.zeros((len(seg.t), 2))
    hip, knee = model.LEG_Q[seg.stance]
    for i in range(len(seg.t)):
        q, v, vd = plant_state(seg.qe[i], seg.qd[i], seg.qdd[i], seg.stance)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        r = plant.CalcInverseDynamics(ctx, vd, forces) - plant.CalcGravityGeneralizedForces(ctx)
        r[0] -= push
        r[2] -= model.TORSO_COM * push * math.cos(seg.qe[i, PITCH_E])
        A = np.zeros((7, 6))
        A[3:7, 0:4] = np.eye(4)
        for j, unit in enumerate(([1.0, 0.0], [0.0, 1.0])):
            cx, cz, ct, ch, ck = _contact_gen_force(seg.qe[i], unit, seg.stance)
            A[[0, 1, 2, hip, knee], 4 + j] = [cx, cz, ct, ch, ck]
        sol = np.linalg.lstsq(A, r, rcond=None)[0]
        u[i] = np.clip(sol[:4], -torque_limit, torque_limit)
        lam[i] = [sol[4], max(sol[5], 0.0)]
    return Segment(seg.t, seg.qe, seg.qd, seg.qdd, u, lam, seg.stance)


def _ik(
    hip_rel_foot: tuple[float, float],
    foot_rel_hip_sw: tuple[float, float],
    stance: int,
    pitch: float,
) -> np.ndarray:
    """q_e with the stance foot at -hip_rel_foot and the swing foot at foot_rel_hip_sw."""
    qe = np.zeros(5)
    qe[PITCH_E] = pitch
    for leg, (dx, dz) in (
        (stance, (-hip_rel_foot[0], -hip_rel_foot[1])),
        (1 - stance, foot_rel_hip_sw),
    ):
        h, k = leg_angles(dx, dz)
        qe[LEG_E[leg][0]] = h - pitch
        qe[LEG_E[leg][1]] = k
    return qe


def hip_trigger(pre: PrePush, lim: BasinLimits) -> float:
    """The hip's distance [m] past the stance foot at which the planner steps: its trigger X
    (``lim.x_trigger``, :func:`.measures.lip_geometry`), less the COM's lead over the hip at
    ``pre`` when X is the COM's (the guess's point mass is the hip)."""
    if lim.trigger_point != "com":
        return lim.x_trigger
    q = np.asarray(pre.q, dtype=float)
    return lim.x_trigger - (model.com_position(q)[0] - float(q[model.Q_X]))


def lip_motion(
    pre: PrePush,
    push: float,
    direction: float,
    duration: float,
    lim: BasinLimits,
    e_target: float,
    x_trigger: float | None = None,
    clearance: float = 0.05,
    n: int = 41,
) -> Motion:
    """A LIP / capture-point guess (module docstring) for a push of ``push`` [N] in
    ``direction`` (+1 / -1) lasting ``duration`` [s], its steps placed for the energy
    ``e_target`` [J/kg]. A step is taken when the hip is ``x_trigger`` [m] past the stance foot;
    by default where the planner steps (:func:`hip_trigger`)."""
    if x_trigger is None:
        x_trigger = hip_trigger(pre, lim)
    st = pre.stance
    H = float(pre.q[model.Q_Z] - pre.foot[1])
    tc = math.sqrt(H / G)
    x, v = float(pre.q[model.Q_X] - pre.foot[0]), float(pre.v[model.Q_X])
    a_push = direction * push / M_TOT
    push_x = [x]
    steps = max(int(round(duration / 1e-3)), 1)
    for _ in range(steps):  # the push on the LIP (semi-implicit Euler, ~1 ms)
        v += duration / steps * (G / H * x + a_push)
        x += duration / steps * v
        push_x.append(x)
    post_min = max(lim.t_stance_min - pre.elapsed - duration, 0.0)
    post_max = max(lim.t_stance_max - pre.elapsed - duration, 0.0)
    tmin, tmax = lim.t_stance_min, lim.t_stance_max

    def reach(x0: float, v0: float) -> float:
        t = time_to_reach(x0, v0, x_trigger, H)
        return 0.45 if not math.isfinite(t) else t

    def place(xs: float, vs: float) -> float:
        """Hip minus new foot [m] after a step at (xs, vs)."""
        if xs + tc * vs <= 0.02:  # falls back: step behind the capture point
            return 0.05 - tc * vs
        return -min(max(math.sqrt(max(vs * vs - 2.0 * e_target, 0.0) * H / G), 0.05), 0.35)

    forward = x + tc * v > 0.02
    t1 = min(max(reach(x, v) if forward else 0.05, post_min), post_max)
    xs, vs = (float(a) for a in lip.lip_state(x, v, t1, H))
    x_b = place(xs, vs)
    foot_b = pre.foot[0] + xs - x_b
    t2 = min(max(reach(x_b, vs), tmin), tmax)
    xs2, vs2 = (float(a) for a in lip.lip_state(x_b, vs, t2, H))
    x_c = place(xs2, vs2)
    foot_c = foot_b + xs2 - x_c
    t3 = min(max(reach(x_c, vs2), tmin), tmax)
    sw0 = model.foot_points(pre.q)[1 - st]
    sw0 = (float(sw0[0]), float(sw0[1] - pre.foot[1]))
    # per segment: stance leg, stance foot x, hip start (x, v) rel foot, duration, swing
    # start (x, z), swing target x, time into the swing at the start, swing time
    spec = [
        (st, pre.foot[0], None, duration, sw0, foot_b, 0.0, duration + t1),
        (st, pre.foot[0], (x, v), t1, sw0, foot_b, duration, duration + t1),
        (1 - st, foot_b, (x_b, vs), t2, (pre.foot[0], 0.0), foot_c, 0.0, t2),
        (st, foot_c, (x_c, vs2), t3, (foot_b, 0.0), 2 * foot_c - foot_b, 0.0, t3),
    ]
    segs = []
    offset = None
    for i, (stance, foot, x0v0, dur, sf, to, tau0, span) in enumerate(spec):
        tt = np.linspace(0.0, dur, n)
        if x0v0 is None:
            xh = np.interp(tt, np.linspace(0.0, dur, len(push_x)), push_x)
        else:
            xh = np.asarray(lip.lip_state(x0v0[0], x0v0[1], tt, H)[0])
        qe = np.zeros((n, 5))
        for m, tm in enumerate(tt):
            s = min((tau0 + tm) / span, 1.0) if span > 0 else 1.0
            sm = 3 * s * s - 2 * s**3
            swx = sf[0] + (to - sf[0]) * sm
            swz = sf[1] * (1 - s) + 4 * clearance * s * (1 - s)
            hipx = foot + xh[m]
            pitch = pre.qe[PITCH_E] * max(0.0, 1.0 - (tau0 + tm) / 0.15) if i < 2 else 0.0
            qe[m] = _ik((xh[m], H), (swx - hipx, swz - H), stance, pitch)
        if i < 2:  # blend into the given initial state over the first 0.15 s
            offset = pre.qe - qe[0] if offset is None else offset
            qe = qe + np.maximum(0.0, 1.0 - (tau0 + tt) / 0.15)[:, None] * offset
        qd = np.gradient(qe, tt, axis=0) if dur > 1e-6 else np.zeros_like(qe)
        qdd = np.gradient(qd, tt, axis=0) if dur > 1e-6 else np.zeros_like(qe)
        if i == 0:
            qd[0] = pre.qde
        seg = Segment(tt, qe, qd, qdd, np.zeros((n, 4)), np.zeros((n, 2)), stance)
        segs.append(fill_dynamics(seg, direction * push if i == 0 else 0.0, lim.torque_limit))
    return Motion(segs, [np.zeros(2), np.zeros(2)], push)


def default_guesses(
    pre: PrePush,
    arrays: dict | None,
    push: float,
    direction: float,
    duration: float,
    lim: BasinLimits,
    e_target: float,
    warm: list[tuple[str, Motion]] | None = None,
) -> list[tuple[str, Motion]]:
    """The guesses tried in turn: ``warm`` ones first (e.g. a motion recovered from a smaller
    push), then the LIP / capture-point plan, then the unpushed motion when ``arrays`` (the
    reference run's log) are given."""
    out = list(warm or [])
    out.append(("lip", lip_motion(pre, push, direction, duration, lim, e_target)))
    if arrays is not None:
        try:
            out.append(("reference", reference_motion(arrays, pre.t, duration, lim, pre.elapsed)))
        except ValueError:
            pass
    return out
