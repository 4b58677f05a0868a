"""A physical bound for the push basin: can ANY motion of the robot recover from a push?

Issue 11, item 6. The LIP bound (eq 12) ignores the legs' mass, which sets the friction load.
This module asks the robot's own rigid-body dynamics instead, by trajectory optimization with
Drake's ``MathematicalProgram``, independently of any walking controller.

*Model* (:mod:`.basin_model`). The planar 5-link biped with a point stance foot pinned to the
ground (eq 30), q_e = [knee_r, hip_r, hip_l, knee_l, theta] [rad]. At every collocation point
the floating plant's inverse dynamics (Drake, AutoDiffXd) must equal actuation + stance-foot
force + push::

    M v' + C v - tau_g = B u + J_st^T lambda + J_push^T F        (7 rows, world x-z)

so the torso-pitch row is balanced by physics alone (no actuation at the foot) and ``lambda``
is the ground force [N]. Limits: |u| <= torque_limit [N m] (4 actuators); lambda_z >= 0 and
|lambda_x| <= mu lambda_z (no slip); torso pitch within +-max_pitch [rad]; hip at least
min_hip_height [m] above the stance foot point (``scenario.FallConfig``); swing foot point not
below the stance foot point (flat ground); knees in [0, 2.6] rad (no hyperextension).

*Contact sequence.* The current stance from the push onset (the push: a horizontal force at the
torso COM, 0.1 m above the hip, for ``duration`` s; then the rest of that stance), then two more
steps ("two steps is enough", Zaytsev et al.). Stance durations are decision variables in
[t_stance_min, t_stance_max] (the current one counted from its touchdown; the swing foot does
not land during the push). A step ends when the swing foot point reaches the ground, at any x
(ahead of or behind the stance foot), in a rigid plastic impact: M (v+ - v-) = J_new^T Lambda,
the impulse Lambda [N s] in the friction cone, the new foot at rest after it, the old foot
released (its vertical velocity after the impact >= 0). Double support is instantaneous.

*Success (the terminal set)*, at the end of the third stance, with the whole-body COM at
(x_c, z_c) [m] from the stance foot point, L [kg m^2/s] the angular momentum about it,
v_L = L / (m z0) and Tc = sqrt(z0 / g):

- orbit energy E_L = v_L^2 / 2 - g x_c^2 / (2 z0) (eq 3) <= ``e_max`` (the planner's tracked
  energy + 0.15 J/kg, the walking target's tolerance :data:`.measures.ENERGY_TOL`). E_L uses L
  because L about the foot obeys dL/dt = m g x_c exactly whatever the limbs do: in steady
  walking it stays within 0.04 J/kg over a stance while the COM-velocity energy swings by
  0.35 J/kg with the swing leg;
- the COM walks on forward: v_L >= 0 and x_c + Tc v_L >= 0 (it passes over the foot);
- x_c <= mu z0: a LIP farther ahead cannot be held without slipping (eq 10);
- a touchdown: the third stance ends as every stance of a gait does, the swing foot on the
  ground ahead of the COM (its landing is the next step, not counted);
- a LIP: |z_c - z0| <= 0.05 m, |z_c'| <= 0.25 m/s; upright: |theta| <= 0.2 rad, |theta'| <=
  1 rad/s; no more internal motion than the steady gait has, |L about the COM| <= ``l_cm_max``
  (5 kg m^2/s, the unpushed gait's peak) -- so the energy is not merely parked in the limbs.

There is no lower bound on E_L: a slower gait is still a gait (the LIP can always gain energy
with a shorter step).

*Transcription.* Four segments (push, rest of the current stance, stance 2, stance 3) of N
intervals each; Hermite-Simpson collocation on (q_e, q_e') with q_e'', u and lambda at knots and
midpoints; the segment durations are variables (the push's is fixed). Pure feasibility (no cost)
in :func:`solve_recovery`; the push magnitude maximized in :func:`max_push`. Solver: SNOPT
(IPOPT when asked: as fast on the cases tried). Boxes that keep the solver in a sane region (not
physical limits; they may bind only for the largest pushes of :func:`max_push`): |q_e'| <= 30
rad/s, |q_e''| <= 2000 rad/s^2, lambda_z <= 5 m g, touchdown impulses <= 100 N s. Every motion
found is checked by integrating it (:func:`.basin_model.check_motion`) and re-solved on a finer
mesh when the check fails.

*What a result means.* ``recovered``: a motion satisfying every constraint was found and the
integrated dynamics confirm it. ``inaccurate``: the solver's motion holds only on its mesh.
``not_found``: no guess led to a feasible motion. An NLP solver proves nothing: ``not_found`` is
NOT a proof that the push is unrecoverable, and the largest push of :func:`max_push` is a lower
bound on the basin's edge (a local optimum).
"""

from __future__ import annotations

import dataclasses as dc
import functools
import math
import time

import numpy as np
from pydrake.math import eq
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

from lipwalk_drake.analysis.basin_model import (
    A_S,
    F_S,
    IMP_S,
    KNEES_E,
    LAM_S,
    NSEG,
    PITCH_E,
    BasinLimits,
    Discretization,
    L,
    Motion,
    PrePush,
    Segment,
    _trig,
    check_motion,
    dynamics_residual,
    impact_residual,
    swing_rel_stance,
    terminal_values,
)
from lipwalk_drake.analysis.measures import FZ_LOADED

__all__ = [
    "CAP_TOL",
    "PUSH_MAX",
    "TOL",
    "BasinLimits",
    "Discretization",
    "Recovery",
    "build_program",
    "max_push",
    "solve_recovery",
]


#: A solver's motion is taken when every constraint holds within TOL in the program's scaled
#: units (``result.GetInfeasibleConstraintNames``): 0.01 N (N m) on the knot dynamics (residual
#: / RES_S = 100 N), 1e-3 N s on the touchdown impacts (/ IMP_S = 10 N s), 0.04 N on the friction
#: cone and the ground-force boxes (/ LAM_S = m g = 382 N), 0.015 N m on the torque limit
#: (/ 150 N m), 1e-4 rad and rad/s on the collocation defects (0.08 mm at the 0.8 m leg),
#: 0.1 mm on the touchdown and hip heights and on x_c, 1e-4 J/kg on the terminal energy: each
#: far below what the discretization check allows (:class:`.basin_model.BasinLimits` acc_*), so
#: the check, not the solver, decides. The solvers are asked for 1e-6 (SNOPT's major
#: feasibility tolerance, IPOPT's constr_viol_tol), so a converged motion meets TOL with room.
TOL = 1e-4

#: The cap of the largest-push search [N]: :func:`max_push` maximizes the magnitude up to it. A
#: bound on the search, not on the robot: 600 N for 0.1 s is 60 N s, a 1.5 m/s change of the
#: 38.9 kg robot's COM velocity -- more than its walking speed (about 1 m/s at paper_edes05) and
#: six times the paper's 100 N push. A result at the cap is a lower bound ">= 600 N"
#: (``Recovery.at_cap``).
PUSH_MAX = 600.0
#: A maximized magnitude within CAP_TOL [N] of the cap counts as at the cap: the search's own
#: resolution (a maximum less than 1 N above the best push counts as no gain, ``basin_map``).
CAP_TOL = 1.0


@dc.dataclass
class Recovery:
    """The answer for one push: ``status`` "recovered", "inaccurate" or "not_found" (never
    "infeasible": an NLP solver proves nothing); the motion found (or None), the guess and
    solver that produced it, the push magnitude [N], the terminal orbit energy E_L [J/kg], the
    segment durations [s], the peak friction use max |lambda_x| / (mu lambda_z) and torque use
    max |u| / limit, the discretization check (:func:`.basin_model.check_motion`), the mesh
    (intervals per segment), wall time [s] and one line per solver attempt; ``at_cap``: the
    magnitude of a maximization is at its cap (:data:`PUSH_MAX`): the search looked no higher,
    so the edge is at least that."""

    status: str
    motion: Motion | None
    guess: str = ""
    solver: str = ""
    push: float = math.nan
    e_end: float = math.nan
    durations: tuple[float, ...] = ()
    friction_use: float = math.nan
    torque_use: float = math.nan
    check: dict = dc.field(default_factory=dict)
    mesh: tuple[int, ...] = ()
    wall_time: float = 0.0
    attempts: list[str] = dc.field(default_factory=list)
    at_cap: bool = False

    @property
    def recovered(self) -> bool:
        return self.status == "recovered"


@dc.dataclass
class _Vars:
    qe: list[np.ndarray]
    qd: list[np.ndarray]
    qdd: list[np.ndarray]
    u: list[np.ndarray]
    lam: list[np.ndarray]
    T: list[object]
    imp: list[np.ndarray]
    f: object


def _stances(pre: PrePush) -> tuple[int, int, int, int]:
    s = int(pre.stance)
    return (s, s, 1 - s, s)


def _new_segment(prog: MathematicalProgram, V: _Vars, i: int, points: int) -> None:
    for name, dim in (("qe", 5), ("qd", 5), ("qdd", 5), ("u", 4), ("lam", 2)):
        getattr(V, name).append(prog.NewContinuousVariables(points, dim, f"{name}{i}"))
    V.T.append(prog.NewContinuousVariables(1, f"T{i}")[0])


def build_program(
    pre: PrePush,
    push: float | tuple[float, float],
    direction: float,
    duration: float,
    lim: BasinLimits,
    disc: Discretization,
    maximize: bool = False,
) -> tuple[MathematicalProgram, _Vars]:
    """The recovery program (module docstring) for a push of ``push`` [N] -- or a magnitude
    range (lo, hi), maximized when ``maximize`` -- in ``direction`` (+1 forward, -1 backward)
    lasting ``duration`` [s], from the state ``pre``."""
    with np.errstate(invalid="ignore"):  # numpy's checks on symbolic object arrays
        return _build(pre, push, direction, duration, lim, disc, maximize)


def _build(pre, push, direction, duration, lim, disc, maximize):
    prog = MathematicalProgram()
    stances = _stances(pre)
    lo, hi = (push, push) if np.isscalar(push) else push
    f = prog.NewContinuousVariables(1, "f")[0]
    prog.AddBoundingBoxConstraint(lo / F_S, hi / F_S, f)
    V = _Vars([], [], [], [], [], [], [], f)
    post = (
        max(lim.t_stance_min - pre.elapsed - duration, 0.0),
        max(lim.t_stance_max - pre.elapsed - duration, 0.0),
    )
    t_bounds = [(duration, duration), post] + [(lim.t_stance_min, lim.t_stance_max)] * 2
    for i, (n, st) in enumerate(zip(disc.counts(), stances)):
        P = 2 * n + 1
        _new_segment(prog, V, i, P)
        qe, qd, qdd, u, lam, T = V.qe[i], V.qd[i], V.qdd[i], V.u[i], V.lam[i], V.T[i]
        prog.AddBoundingBoxConstraint(*t_bounds[i], T)
        prog.AddBoundingBoxConstraint(-lim.max_pitch, lim.max_pitch, qe[:, PITCH_E])
        for j in KNEES_E:
            prog.AddBoundingBoxConstraint(*lim.knee_range, qe[:, j])
        prog.AddBoundingBoxConstraint(-lim.max_rate, lim.max_rate, qd.ravel())
        prog.AddBoundingBoxConstraint(-200.0, 200.0, qdd.ravel())
        prog.AddBoundingBoxConstraint(-1.0, 1.0, u.ravel())
        prog.AddBoundingBoxConstraint(np.tile([-5.0, 0.0], (P, 1)), np.full((P, 2), 5.0), lam)
        dyn = functools.partial(
            dynamics_residual,
            stance=st,
            sign=direction if i == 0 else 0.0,
            torque_limit=lim.torque_limit,
        )
        for m in range(P):
            prog.AddLinearConstraint(lam[m, 0] - lim.mu * lam[m, 1] <= 0.0)
            prog.AddLinearConstraint(-lam[m, 0] - lim.mu * lam[m, 1] <= 0.0)
            xs = np.concatenate([qe[m], qd[m], qdd[m], u[m], lam[m], [f]])
            prog.AddConstraint(dyn, np.zeros(7), np.zeros(7), xs, description=f"dyn{i}_{m}")
            if i == 0 and m == 0:
                continue  # the given initial state
            _, c1, _, c2 = _trig(qe[m], st)
            prog.AddConstraint(L * (c1 + c2), lim.min_hip_height, np.inf)
            lands = m == P - 1 and i in (1, 2, 3)
            prog.AddConstraint(swing_rel_stance(qe[m], st)[1], 0.0, 0.0 if lands else np.inf)
        h = T / n
        z5 = np.zeros(5)
        for k in range(n):
            a, c, b = 2 * k, 2 * k + 1, 2 * k + 2
            prog.AddConstraint(eq(qe[c] - 0.5 * (qe[a] + qe[b]) - h / 8 * (qd[a] - qd[b]), z5))
            prog.AddConstraint(
                eq(qd[c] - 0.5 * (qd[a] + qd[b]) - A_S * h / 8 * (qdd[a] - qdd[b]), z5)
            )
            prog.AddConstraint(eq(qe[b] - qe[a] - h / 6 * (qd[a] + 4 * qd[c] + qd[b]), z5))
            prog.AddConstraint(eq(qd[b] - qd[a] - A_S * h / 6 * (qdd[a] + 4 * qdd[c] + qdd[b]), z5))
    prog.AddBoundingBoxConstraint(pre.qe, pre.qe, V.qe[0][0])
    prog.AddBoundingBoxConstraint(pre.qde, pre.qde, V.qd[0][0])
    # junctions: the push ends (continuous), then two touchdowns (plastic impacts)
    for i in range(NSEG - 1):
        prog.AddLinearEqualityConstraint(V.qe[i + 1][0] - V.qe[i][-1], np.zeros(5))
        if i == 0:
            prog.AddLinearEqualityConstraint(V.qd[1][0] - V.qd[0][-1], np.zeros(5))
            continue
        imp = prog.NewContinuousVariables(2, f"imp{i}")
        V.imp.append(imp)
        cap = 10.0 if lim.impacts else 0.0  # soft landing: no impulse, the foot lands at rest
        prog.AddBoundingBoxConstraint([-cap, 0.0], [cap, cap], imp)
        prog.AddLinearConstraint(imp[0] - lim.mu * imp[1] <= 0.0)
        prog.AddLinearConstraint(-imp[0] - lim.mu * imp[1] <= 0.0)
        prog.AddConstraint(
            functools.partial(impact_residual, old=stances[i]),
            np.zeros(8),
            np.r_[np.zeros(7), np.inf],
            np.concatenate([V.qe[i][-1], V.qd[i][-1], V.qd[i + 1][0], imp]),
            description=f"impact{i}",
        )
    qe_T, qd_T = V.qe[-1][-1], V.qd[-1][-1]
    prog.AddBoundingBoxConstraint(-lim.terminal_pitch, lim.terminal_pitch, qe_T[PITCH_E])
    prog.AddBoundingBoxConstraint(-lim.terminal_pitch_rate, lim.terminal_pitch_rate, qd_T[PITCH_E])
    z0, dz = lim.z0, lim.dz_max
    prog.AddConstraint(
        functools.partial(terminal_values, stance=stances[-1], z0=z0),
        np.array([0.0, 0.0, lim.e_min, -np.inf, -lim.l_cm_max, z0 - dz, -lim.vz_max, 0.0]),
        np.r_[np.inf, np.inf, lim.e_max, lim.mu * z0, lim.l_cm_max, z0 + dz, lim.vz_max, np.inf],
        np.concatenate([qe_T, qd_T]),
        description="terminal",
    )
    if maximize:
        prog.AddLinearCost(-1.0 * f)
    return prog, V


def set_guess(
    prog: MathematicalProgram, V: _Vars, guess: Motion, disc: Discretization, lim: BasinLimits
) -> None:
    """Load a motion (resampled onto the mesh of ``disc``) as the initial guess."""
    g = guess.resampled(disc.points())
    for i, s in enumerate(g.segments):
        prog.SetInitialGuess(V.qe[i], s.qe)
        prog.SetInitialGuess(V.qd[i], s.qd)
        prog.SetInitialGuess(V.qdd[i], np.clip(s.qdd / A_S, -200.0, 200.0))
        prog.SetInitialGuess(V.u[i], np.clip(s.u / lim.torque_limit, -1.0, 1.0))
        prog.SetInitialGuess(V.lam[i], s.lam / LAM_S)
        prog.SetInitialGuess(V.T[i], s.duration)
    for v, imp in zip(V.imp, g.impulses):
        prog.SetInitialGuess(v, np.asarray(imp) / IMP_S)
    prog.SetInitialGuess(V.f, g.push / F_S)


def decode(result, V: _Vars, pre: PrePush, lim: BasinLimits) -> Motion:
    """The motion of a solver result, in physical units."""
    segs = []
    for i, st in enumerate(_stances(pre)):
        T = float(result.GetSolution(V.T[i]))
        segs.append(
            Segment(
                np.linspace(0.0, T, V.qe[i].shape[0]),
                result.GetSolution(V.qe[i]),
                result.GetSolution(V.qd[i]),
                A_S * result.GetSolution(V.qdd[i]),
                lim.torque_limit * result.GetSolution(V.u[i]),
                LAM_S * result.GetSolution(V.lam[i]),
                st,
            )
        )
    imps = [IMP_S * result.GetSolution(v) for v in V.imp]
    return Motion(segs, imps, F_S * float(result.GetSolution(V.f)))


def _solver(name: str, iterations: int):
    opts = SolverOptions()
    if name == "snopt":
        s = SnoptSolver()
        opts.SetOption(s.id(), "Major iterations limit", iterations)
        opts.SetOption(s.id(), "Iterations limit", 50 * iterations)
        opts.SetOption(s.id(), "Major feasibility tolerance", 1e-6)
        opts.SetOption(s.id(), "Major optimality tolerance", 1e-4)
    else:
        s = IpoptSolver()
        opts.SetOption(s.id(), "max_iter", iterations)
        opts.SetOption(s.id(), "tol", 1e-4)
        opts.SetOption(s.id(), "constr_viol_tol", 1e-6)
        opts.SetOption(s.id(), "print_level", 0)
    return s, opts


def _attempt(
    pre: PrePush,
    push: float | tuple[float, float],
    direction: float,
    duration: float,
    lim: BasinLimits,
    disc: Discretization,
    guess: Motion,
    solver: str,
    iterations: int,
    tol: float,
    maximize: bool,
) -> tuple[Motion | None, str]:
    """One solve; the motion when every constraint holds within ``tol`` (scaled units)."""
    ts = time.perf_counter()
    prog, V = build_program(pre, push, direction, duration, lim, disc, maximize)
    lo = push if np.isscalar(push) else push[0]
    set_guess(prog, V, dc.replace(guess, push=max(guess.push, lo)), disc, lim)
    s, opts = _solver(solver, iterations)
    result = s.Solve(prog, None, opts)
    x = result.GetSolution()
    bad = result.GetInfeasibleConstraintNames(prog, tol) if np.all(np.isfinite(x)) else ["nan"]
    note = f"{result.get_solution_result().name}, {len(bad)} violated"
    note += f", {time.perf_counter() - ts:.1f} s"
    return (None if bad else decode(result, V, pre, lim)), note


def solve_recovery(
    pre: PrePush,
    push: float,
    direction: float,
    duration: float,
    lim: BasinLimits,
    disc: Discretization,
    guesses: list[tuple[str, Motion]],
    solvers: tuple[str, ...] = ("snopt",),
    iterations: int = 200,
    tol: float = TOL,
    maximize: bool = False,
    push_max: float = PUSH_MAX,
    refine: int = 1,
) -> Recovery:
    """Search a recovery from ``pre`` for a push of ``push`` [N] in ``direction`` (+1 / -1)
    lasting ``duration`` [s], from each guess in turn with each solver, until a motion is
    feasible (every constraint within ``tol``, scaled units) and passes the discretization check
    -- when it fails, the motion is re-solved on a mesh twice as fine, up to ``refine`` times.
    With ``maximize`` the magnitude is a variable in [push, push_max] [N] and the largest one
    found is returned (:func:`max_push`), ``at_cap`` when it is within :data:`CAP_TOL` of
    ``push_max``."""
    t0 = time.perf_counter()
    rng = (push, push_max) if maximize else push
    attempts: list[str] = []
    best: Recovery | None = None
    for gname, guess in guesses:
        for sname in solvers:
            mesh, found = disc, None  # found: the last (motion, check, mesh) the solver gave
            for level in range(refine + 1):
                start = guess if found is None else found[0]
                motion, note = _attempt(
                    pre, rng, direction, duration, lim, mesh, start, sname, iterations, tol,
                    maximize,
                )  # fmt: skip
                attempts.append(f"{gname}/{sname}/{mesh.counts()}: {note}")
                if motion is None:  # a refinement that finds nothing keeps the coarse motion
                    break
                found = (motion, check_motion(motion, lim, direction), mesh)
                if found[1]["accurate"] or level == refine:
                    break
                mesh = mesh.refined()
            if found is None:
                continue
            rec = _recovery(*found[:2], lim, gname, sname, found[2])
            if best is None or _better(rec, best, maximize):
                best = rec
            if best.recovered and not maximize:
                break
        if best is not None and best.recovered and not maximize:
            break
    if best is None:
        best = Recovery("not_found", None, push=push)
    best.wall_time = time.perf_counter() - t0
    best.attempts = attempts
    best.at_cap = bool(maximize and best.motion is not None and best.push >= push_max - CAP_TOL)
    return best


def _better(a: Recovery, b: Recovery, maximize: bool) -> bool:
    if a.recovered != b.recovered:
        return a.recovered
    return maximize and a.push > b.push + 1e-6


def _recovery(
    motion: Motion, check: dict, lim: BasinLimits, guess: str, solver: str, mesh: Discretization
) -> Recovery:
    last = motion.segments[-1]
    e_end = float(terminal_values(np.r_[last.qe[-1], last.qd[-1]], last.stance, lim.z0)[2])
    # |F_x| / (mu F_z) at the knots where the foot is loaded (near lift-off the ratio means
    # nothing), not capped: above 1 is outside the cone.
    fr = max(
        (
            float(np.max(np.abs(s.lam[ok, 0]) / (lim.mu * s.lam[ok, 1])))
            for s in motion.segments
            if (ok := s.lam[:, 1] >= FZ_LOADED).any()
        ),
        default=0.0,
    )
    tu = max(float(np.max(np.abs(s.u))) for s in motion.segments) / lim.torque_limit
    return Recovery(
        "recovered" if check["accurate"] else "inaccurate",
        motion,
        guess,
        solver,
        motion.push,
        e_end,
        tuple(s.duration for s in motion.segments),
        fr,
        tu,
        check,
        mesh.counts(),
    )


def max_push(
    pre: PrePush,
    direction: float,
    duration: float,
    lim: BasinLimits,
    disc: Discretization,
    guesses: list[tuple[str, Motion]],
    push_min: float = 0.0,
    **kw,
) -> Recovery:
    """The largest push magnitude [N] (at least ``push_min``) for which a recovery was found,
    the magnitude maximized as a decision variable from each guess (a motion recovered at
    ``push_min`` is the natural one), up to ``push_max`` (default :data:`PUSH_MAX`; the result
    says ``at_cap`` when it got there). A local optimum: a lower bound on the basin's edge."""
    return solve_recovery(
        pre, push_min, direction, duration, lim, disc, guesses, maximize=True, **kw
    )
