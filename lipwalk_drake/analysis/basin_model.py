"""The robot model of the push-basin optimization (:mod:`lipwalk_drake.analysis.basin`).

The limits and mesh of the program (:class:`BasinLimits`, :class:`Discretization`), the plain
data of a motion, pinned-stance kinematics in closed form (float, AutoDiffXd and symbolic
alike), the three Drake evaluations the program needs -- the knot dynamics, the touchdown impact
and the terminal COM state -- and the discretization check (:func:`check_motion`), which
integrates a found motion with :class:`lipwalk_drake.dynamics.PinnedStanceDynamics` (Drake's
Jacobians, not the closed forms the program uses).

Coordinates: q_e = [knee_r, hip_r, hip_l, knee_l, theta] [rad] (eq 29,
:mod:`lipwalk_drake.dynamics`), the stance foot point pinned at the world origin (the dynamics are
invariant to translation; x forward, z up, the ground under the foot point at z = -FOOT_RADIUS).
Torques ``u`` are in the plant's actuator order (right_hip, right_knee, left_hip, left_knee)
[N m]; ground forces world x, z [N]; impulses [N s].
"""

from __future__ import annotations

import dataclasses as dc
import functools
import math

import numpy as np
import pydrake.symbolic as sym
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces, MultibodyForces_

from lipwalk_drake import lip, model
from lipwalk_drake.analysis.measures import FZ_LOADED  # near lift-off |F_x| / F_z means nothing
from lipwalk_drake.dynamics import PAPER_TO_PLANT, PinnedStanceDynamics

__all__ = [
    "BasinLimits",
    "Discretization",
    "Motion",
    "PrePush",
    "Segment",
    "check_motion",
    "dynamics_residual",
    "forward_dynamics",
    "foot_offset",
    "impact_residual",
    "integrate_segment",
    "plant_state",
    "swing_rel_stance",
    "terminal_values",
]

L = model.LINK_LENGTH
G = lip.GRAVITY
M_TOT = model.TOTAL_MASS
#: (hip, knee) index of each leg in q_e = [knee_r, hip_r, hip_l, knee_l, theta].
LEG_E = ((1, 0), (2, 3))
PITCH_E = 4
KNEES_E = (0, 3)
# Variable scales: q_e'' [rad/s^2], u is u / torque_limit, lambda [N], impulse [N s], push [N],
# dynamics residual [N or N m].
A_S, LAM_S, IMP_S, F_S, RES_S = 10.0, M_TOT * G, 10.0, 100.0, 100.0
NSEG = 4


@dc.dataclass(frozen=True)
class BasinLimits:
    """The physical limits and the success criterion (SI units; see the module docstring)."""

    mu: float = 0.4
    torque_limit: float = 150.0  # [N m]
    t_stance_min: float = 0.1  # [s]
    t_stance_max: float = 0.8  # [s]
    max_pitch: float = 0.8  # [rad], scenario.FallConfig
    min_hip_height: float = 0.6  # [m], scenario.FallConfig
    knee_range: tuple[float, float] = (0.0, 2.6)  # [rad]
    # The COM LIP of the terminal set and of the guesses' step timing; the defaults are
    # paper_edes05's, limits_for takes them from the scenario (measures.lip_geometry):
    z0: float = 0.61  # [m], LIP height of the COM
    x_trigger: float = 0.1952  # [m], the planner's step trigger X (0.8 mu z0 at paper_edes05)
    trigger_point: str = "com"  # what x_trigger is measured for: "com" (else "hip")
    e_max: float = 0.65  # [J/kg], terminal orbit energy bound
    e_min: float = -np.inf  # [J/kg], terminal orbit energy lower bound (none: see docstring)
    l_cm_max: float = 5.0  # [kg m^2/s], terminal |L about the COM|
    dz_max: float = 0.05  # [m], terminal |z_c - z0|
    vz_max: float = 0.25  # [m/s], terminal |z_c'|
    terminal_pitch: float = 0.2  # [rad]
    terminal_pitch_rate: float = 1.0  # [rad/s]
    # Touchdowns: rigid plastic impacts (True), or soft landings -- the swing foot at rest when
    # it lands, no impulse, the body velocity continuous (False).
    impacts: bool = True
    max_rate: float = 30.0  # [rad/s], bound on every |q_e'| (keeps the solver in a sane box)
    # The discretization check (check_motion): a found motion counts only when every collocation
    # interval, integrated from its first knot with the optimized torques (1 ms RK4), ends within
    # acc_q [rad] and acc_qd [rad/s] of the optimized knot, the swing foot lands within
    # acc_landing [m] of the ground, the terminal energy is within acc_energy [J/kg] and the
    # integrated ground force needs a friction coefficient of at most mu + acc_mu where it is
    # loaded (F_z >= FZ_LOADED) and leaves the cone by at most acc_force [N] where it is not;
    # at the program's own points the cone must hold to the solver's tolerance (acc_knot [N]).
    # (An absolute 19 N allowance passed motions that needed mu = 0.56 between knots.) What each
    # allows (Table 2, m = 38.9 kg, m g = 382 N; intervals of 17-97 ms in docs/basin.md's run):
    #
    # 0.01 rad at an interval's end: at most 7 mm of the COM and 8 mm of the swing foot (the
    # stance hip moves both by 0.65 and 0.75 m/rad, the most of any joint) -- a local error that
    # feedback corrects, small against 0.15-0.4 m steps and the terminal 5 cm COM band; the 41
    # motions recovered in docs/basin.md's run have 1.5e-3 rad (median), 4.2e-3 rad at most.
    acc_q: float = 0.01
    # 0.2 rad/s: on the swing knee 5 mm/s of COM velocity (0.023 m/rad) and, over a 30 ms
    # interval, a mean acceleration error of 7 rad/s^2, about 2 N m (M = 0.27 kg m^2, 1.2 % of
    # the 150 N m limit); on the stance hip 0.13 m/s of COM velocity (0.13 J/kg at 1 m/s),
    # which the terminal energy check (acc_energy) bounds where it matters, at the end.
    acc_qd: float = 0.2
    # 3 mm: the simulated point contact's own scale (it sinks ~2 mm under the robot's weight,
    # SwingConfig.clearance), a tenth of the 0.03 m swing clearance; that run's motions land
    # within 0.3 mm.
    acc_landing: float = 0.003
    # 0.02 J/kg: 13 % of the 0.15 J/kg margin of the terminal energy bound (ENERGY_TOL); at the
    # gait's ~1 m/s it is 0.02 m/s of the LIP velocity (dE = v dv).
    acc_energy: float = 0.02
    # 0.01: mu + 0.01 = 0.41 at mu = 0.4 (2.5 %), at full load 3.8 N of tangential force past
    # the cone: the error of the torques interpolated linearly between the program's points
    # (the points themselves hold the cone to acc_knot); edge motions need 0.400-0.409.
    acc_mu: float = 0.01
    # 2 N (0.5 % of the weight) where F_z < FZ_LOADED = 20 N, near lift-off and touchdown,
    # where the cone is at most 8 N wide and |F_x| / F_z means nothing.
    acc_force: float = 2.0
    # 0.05 N: the solver's own feasibility on the cone rows (tol = 1e-4 of LAM_S = 382 N is
    # 0.038 N, rounded up): the program's points hold the cone as exactly as any constraint.
    acc_knot: float = 0.05


@dc.dataclass(frozen=True)
class Discretization:
    """Intervals per segment: the push, the rest of the current stance, stances 2 and 3."""

    n_push: int = 4
    n_post: int = 5
    n_step: int = 8

    def counts(self) -> tuple[int, int, int, int]:
        return (self.n_push, self.n_post, self.n_step, self.n_step)

    def points(self) -> tuple[int, ...]:
        """Collocation points per segment: knots and Hermite-Simpson midpoints, 2 n + 1."""
        return tuple(2 * n + 1 for n in self.counts())

    def refined(self, factor: int = 2) -> Discretization:
        return Discretization(*(factor * n for n in (self.n_push, self.n_post, self.n_step)))


@dc.dataclass
class PrePush:
    """The robot at the push onset: plant ``q``, ``v`` (7 each), the stance leg (0 right,
    1 left), ``elapsed`` [s] since the stance began, the stance foot point ``foot`` (world x, z
    [m]) and the onset time ``t`` [s] (for the record)."""

    q: np.ndarray
    v: np.ndarray
    stance: int
    elapsed: float
    foot: tuple[float, float]
    t: float = 0.0

    @property
    def qe(self) -> np.ndarray:
        return np.asarray(self.q, dtype=float)[PAPER_TO_PLANT]

    @property
    def qde(self) -> np.ndarray:
        return np.asarray(self.v, dtype=float)[PAPER_TO_PLANT]


@dc.dataclass
class Segment:
    """One segment of a motion on its own clock (0 at its start): knot times ``t`` [s] (n,),
    ``qe``, ``qd``, ``qdd`` (n, 5) [rad, rad/s, rad/s^2], ``u`` (n, 4) [N m, actuator order],
    ``lam`` (n, 2) ground force on the stance foot, world x, z [N]; ``stance`` leg."""

    t: np.ndarray
    qe: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    stance: int

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def at(self, t: np.ndarray) -> Segment:
        """The segment resampled (linearly) at times ``t`` [s]."""
        t = np.asarray(t, dtype=float)

        def f(a: np.ndarray) -> np.ndarray:
            if len(self.t) < 2 or self.t[-1] <= 0:
                return np.repeat(a[:1], len(t), axis=0)
            return np.stack([np.interp(t, self.t, a[:, j]) for j in range(a.shape[1])], axis=1)

        return Segment(t, f(self.qe), f(self.qd), f(self.qdd), f(self.u), f(self.lam), self.stance)


@dc.dataclass
class Motion:
    """Four segments (push, rest of the stance, stance 2, stance 3), the two touchdown
    impulses (world x, z [N s]) and the push magnitude [N]."""

    segments: list[Segment]
    impulses: list[np.ndarray]
    push: float

    def resampled(self, points: tuple[int, ...]) -> Motion:
        """The motion with ``points[i]`` equally spaced samples in segment i."""
        segs = [s.at(np.linspace(0.0, s.duration, n)) for s, n in zip(self.segments, points)]
        return Motion(segs, [np.array(i, dtype=float) for i in self.impulses], self.push)


# --- kinematics (float, AutoDiffXd or symbolic alike) -------------------------------------------


def _trig(qe, leg: int):
    h, k = LEG_E[leg]
    a1 = qe[PITCH_E] + qe[h]
    a2 = a1 + qe[k]
    if isinstance(a1, (sym.Variable, sym.Expression)):
        return sym.sin(a1), sym.cos(a1), sym.sin(a2), sym.cos(a2)
    return np.sin(a1), np.cos(a1), np.sin(a2), np.cos(a2)


def foot_offset(qe, leg: int):
    """Foot point of ``leg`` minus the hip, world (x, z) [m]."""
    s1, c1, s2, c2 = _trig(qe, leg)
    return -L * (s1 + s2), -L * (c1 + c2)


def swing_rel_stance(qe, stance: int):
    """Swing foot point minus stance foot point, world (x, z) [m]."""
    sx, sz = foot_offset(qe, 1 - stance)
    tx, tz = foot_offset(qe, stance)
    return sx - tx, sz - tz


def plant_state(qe, qd, qdd, stance: int):
    """Plant q, v, v' (7 each) with the ``stance`` foot point pinned at the world origin."""
    h, k = LEG_E[stance]
    s1, c1, s2, c2 = _trig(qe, stance)
    w1 = qd[PITCH_E] + qd[h]
    w2 = w1 + qd[k]
    b1 = qdd[PITCH_E] + qdd[h]
    b2 = b1 + qdd[k]
    base_q = [L * (s1 + s2), L * (c1 + c2)]
    base_v = [L * (c1 * w1 + c2 * w2), -L * (s1 * w1 + s2 * w2)]
    base_a = [
        L * (c1 * b1 - s1 * w1 * w1 + c2 * b2 - s2 * w2 * w2),
        -L * (s1 * b1 + c1 * w1 * w1 + s2 * b2 + c2 * w2 * w2),
    ]

    def full(base, e):
        return np.array([*base, e[4], e[1], e[0], e[2], e[3]])

    return full(base_q, qe), full(base_v, qd), full(base_a, qdd)


def _contact_gen_force(qe, lam, leg: int) -> list:
    """J_foot^T lambda as plant rows (x, z, pitch, hip, knee) of ``leg``."""
    s1, c1, s2, c2 = _trig(qe, leg)
    jt = -L * (c1 + c2) * lam[0] + L * (s1 + s2) * lam[1]
    jk = -L * c2 * lam[0] + L * s2 * lam[1]
    return [lam[0], lam[1], jt, jt, jk]


# --- Drake evaluators ---------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def _plants():
    from lipwalk_drake.diagram import add_biped

    plant = MultibodyPlant(0.0)
    add_biped(plant)
    plant.Finalize()
    ad = plant.ToAutoDiffXd()
    return {
        float: (plant, plant.CreateDefaultContext(), MultibodyForces(plant)),
        object: (ad, ad.CreateDefaultContext(), MultibodyForces_[AutoDiffXd](ad)),
    }


def _plant_for(x: np.ndarray):
    return _plants()[object if x.dtype == object else float]


def dynamics_residual(x: np.ndarray, stance: int, sign: float, torque_limit: float):
    """Scaled residual (7) of the knot dynamics; x = [q_e, q_e', q_e''/A_S, u/limit,
    lambda/LAM_S, push/F_S] (22); ``sign`` +1 forward push, -1 backward, 0 none."""
    qe, qd, qdd = x[0:5], x[5:10], A_S * x[10:15]
    u, lam, f = torque_limit * x[15:19], LAM_S * x[19:21], F_S * sign * x[21]
    q, v, vd = plant_state(qe, qd, qdd, stance)
    plant, ctx, forces = _plant_for(x)
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, v)
    # Gravity is a uniform field: -tau_g = M e_z g, the base lifted at g (one call, not two).
    vd[1] = vd[1] + G
    r = plant.CalcInverseDynamics(ctx, vd, forces)
    cx, cz, ct, chip, cknee = _contact_gen_force(qe, lam, stance)
    hip, knee = model.LEG_Q[stance]
    r[3:7] = r[3:7] - u
    r[0] = r[0] - cx - f
    r[1] = r[1] - cz
    r[2] = r[2] - ct - model.TORSO_COM * f * np.cos(qe[PITCH_E])
    r[hip] = r[hip] - chip
    r[knee] = r[knee] - cknee
    return r / RES_S


def impact_residual(x: np.ndarray, old: int):
    """Plastic impact of the old swing leg: x = [q_e, q_e'-, q_e'+, Lambda/IMP_S] (17).
    Returns 7 scaled rows of M (v+ - v-) - J_new^T Lambda and the old foot's vertical velocity
    after the impact [m/s] (must be >= 0)."""
    new = 1 - old
    qe, qdm, qdp, imp = x[0:5], x[5:10], x[10:15], IMP_S * x[15:17]
    zero = np.zeros(5)
    q, vm, _ = plant_state(qe, qdm, zero, old)
    _, vp, _ = plant_state(qe, qdp, zero, new)
    plant, ctx, _ = _plant_for(x)
    plant.SetPositions(ctx, q)
    r = plant.CalcMassMatrix(ctx) @ (vp - vm)
    cx, cz, ct, chip, cknee = _contact_gen_force(qe, imp, new)
    hip, knee = model.LEG_Q[new]
    r[0] = r[0] - cx
    r[1] = r[1] - cz
    r[2] = r[2] - ct
    r[hip] = r[hip] - chip
    r[knee] = r[knee] - cknee
    h, k = LEG_E[old]
    s1, c1, s2, c2 = _trig(qe, old)
    w1 = qdp[PITCH_E] + qdp[h]
    w2 = w1 + qdp[k]
    vz_old = vp[1] + L * (s1 * w1 + s2 * w2)
    return np.concatenate([r / IMP_S, [vz_old]])


def terminal_values(x: np.ndarray, stance: int, z0: float):
    """At state x = [q_e, q_e'] (10): [x_c + Tc v_L, v_L, E_L, x_c, L about the COM, z_c,
    z_c', swing foot ahead of the COM] with (x_c, z_c) [m] the COM from the stance foot point,
    v_L = L_foot / (m z0) [m/s] and E_L [J/kg]."""
    qe, qd = x[0:5], x[5:10]
    q, v, _ = plant_state(qe, qd, np.zeros(5), stance)
    plant, ctx, _ = _plant_for(x)
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, v)
    c = plant.CalcCenterOfMassPositionInWorld(ctx)
    cv = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx)
    l_cm = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, c).rotational()[1]
    l_foot = l_cm + M_TOT * (c[2] * cv[0] - c[0] * cv[2])
    vl = l_foot / (M_TOT * z0)
    e = 0.5 * vl * vl - 0.5 * G / z0 * c[0] * c[0]
    ahead = swing_rel_stance(qe, stance)[0] - c[0]
    return np.array([c[0] + math.sqrt(z0 / G) * vl, vl, e, c[0], l_cm, c[2], cv[2], ahead])


# --- the discretization check -------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def _pinned() -> PinnedStanceDynamics:
    return PinnedStanceDynamics(_plants()[float][0])


def forward_dynamics(qe, qd, u, stance: int, push: float):
    """q_e'' and the ground force [N] of the pinned dynamics (Drake Jacobians)."""
    dyn = _pinned()
    q, v, _ = plant_state(qe, qd, np.zeros(5), stance)
    t = dyn.compute(q, v, stance)
    J = dyn.foot_jacobian(stance)
    B = np.zeros(7)
    B[[3, 4, 5, 6]] = u
    B[0] += push
    B[2] += model.TORSO_COM * push * math.cos(qe[PITCH_E])
    A = np.hstack([t.M_full @ t.T, -J.T])
    sol = np.linalg.solve(A, B + t.tau_g_full - t.Cv_full - t.M_full @ t.Tdv)
    return sol[:5], sol[5:]


def integrate_segment(
    seg: Segment, push: float, mu: float, dt: float = 1e-3
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """RK4 of the pinned dynamics over ``seg`` from its first point, the torques linearly
    interpolated between its points, a constant push ``push`` [N]. Returns the end q_e, q_e',
    the largest excess of the ground force over the friction cone, max(|F_x| - mu F_z) [N], and
    the least F_z [N] on the way."""
    qe, qd, excess, fz, _ = _integrate(seg, push, mu, dt)
    return qe, qd, excess, fz


def _integrate(seg: Segment, push: float, mu: float, dt: float):
    """:func:`integrate_segment`, and the largest |F_x| / F_z [-] where F_z >= FZ_LOADED."""
    T = seg.duration
    steps = max(int(math.ceil(T / dt)), 1)
    h = T / steps
    qe, qd = seg.qe[0].copy(), seg.qd[0].copy()
    excess, fz, ratio = -math.inf, math.inf, 0.0

    def f(t: float, qe_: np.ndarray, qd_: np.ndarray):
        u = np.array([np.interp(t, seg.t, seg.u[:, j]) for j in range(4)])
        a, lam = forward_dynamics(qe_, qd_, u, seg.stance, push)
        return qd_, a, lam

    for k in range(steps if T > 1e-9 else 0):
        t = k * h
        k1 = f(t, qe, qd)
        k2 = f(t + h / 2, qe + h / 2 * k1[0], qd + h / 2 * k1[1])
        k3 = f(t + h / 2, qe + h / 2 * k2[0], qd + h / 2 * k2[1])
        k4 = f(t + h, qe + h * k3[0], qd + h * k3[1])
        qe = qe + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        excess = max(excess, abs(k1[2][0]) - mu * k1[2][1])
        fz = min(fz, k1[2][1])
        if k1[2][1] >= FZ_LOADED:
            ratio = max(ratio, abs(k1[2][0]) / k1[2][1])
    return qe, qd, excess, fz, ratio


def check_motion(motion: Motion, lim: BasinLimits, direction: float, dt: float = 1e-3) -> dict:
    """The discretization check. Each collocation interval (knot, midpoint, knot) is integrated
    from its first knot with the interpolated torques (:func:`integrate_segment`) and compared
    with the optimized knot that ends it -- the local error of the transcription, which feedback
    would correct; integrating a whole segment open loop would rather measure the instability of
    the walking robot. Returns the largest local ``q_err`` [rad] and ``qd_err`` [rad/s], the
    swing foot's largest |height| at a planned touchdown ``landing_gap`` [m], the terminal
    ``e_err`` [J/kg], ``cone_excess`` max(|F_x| - mu F_z) [N], ``mu_needed`` max |F_x| / F_z
    [-] (where F_z >= FZ_LOADED) and ``min_fz`` [N] along the integrated intervals,
    ``knot_cone_excess`` max(|lambda_x| - mu lambda_z) [N] at the program's own points,
    ``drift`` the largest open-loop gap at a segment's end [rad] (for
    information), and ``accurate`` (all within the ``acc_*`` tolerances of ``lim``)."""
    out: dict = {"q_err": 0.0, "qd_err": 0.0, "landing_gap": 0.0, "cone_excess": -math.inf}
    out.update(min_fz=math.inf, drift=0.0, e_err=0.0, mu_needed=0.0)
    # the program's own ground forces, at its collocation points (constrained to the cone)
    knots = [np.abs(s.lam[:, 0]) - lim.mu * s.lam[:, 1] for s in motion.segments]
    out["knot_cone_excess"] = float(max(np.max(k) for k in knots))
    for i, seg in enumerate(motion.segments):
        push = direction * motion.push if i == 0 else 0.0
        qe_end, _, _, _ = integrate_segment(seg, push, lim.mu, dt)
        out["drift"] = max(out["drift"], float(np.max(np.abs(qe_end - seg.qe[-1]))))
        for k in range(0, len(seg.t) - 2, 2):
            sub = Segment(
                seg.t[k : k + 3] - seg.t[k],
                *(a[k : k + 3] for a in (seg.qe, seg.qd, seg.qdd, seg.u, seg.lam)),
                seg.stance,
            )
            qe, qd, excess, fz, ratio = _integrate(sub, push, lim.mu, dt)
            out["cone_excess"] = max(out["cone_excess"], excess)
            out["mu_needed"] = max(out["mu_needed"], ratio)
            out["min_fz"] = min(out["min_fz"], fz)
            out["q_err"] = max(out["q_err"], float(np.max(np.abs(qe - seg.qe[k + 2]))))
            out["qd_err"] = max(out["qd_err"], float(np.max(np.abs(qd - seg.qd[k + 2]))))
        if i in (1, 2, 3) and len(seg.t) >= 3:
            gap = abs(float(swing_rel_stance(qe, seg.stance)[1]))
            out["landing_gap"] = max(out["landing_gap"], gap)
        if i == 3 and len(seg.t) >= 3:
            e_sim = float(terminal_values(np.r_[qe, qd], seg.stance, lim.z0)[2])
            x = np.r_[seg.qe[-1], seg.qd[-1]]
            out["e_err"] = e_sim - float(terminal_values(x, seg.stance, lim.z0)[2])
    out["accurate"] = bool(
        out["q_err"] <= lim.acc_q
        and out["qd_err"] <= lim.acc_qd
        and out["landing_gap"] <= lim.acc_landing
        and abs(out["e_err"]) <= lim.acc_energy
        and out["cone_excess"] <= lim.acc_force
        and out["mu_needed"] <= lim.mu + lim.acc_mu
        and out["knot_cone_excess"] <= lim.acc_knot
    )
    return out
