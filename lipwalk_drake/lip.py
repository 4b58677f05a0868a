"""2D linear inverted pendulum (LIP) math of paper sections 2.1-2.2 and appendices A, B.

All positions are in the stance-foot frame: origin at the point foot, x forward (m), the
point mass at constant height ``y0`` (m) above the ground. Velocities are m/s, times s,
orbit energies J/kg (i.e. m^2/s^2, energy per unit mass). ``g`` is the gravitational
acceleration in m/s^2.

Scalar functions use :mod:`math` (they run in a 1 kHz control loop); only :func:`lip_state`
and :func:`simulate_steps` return numpy arrays. The ones the planner needs every tick
(:func:`orbit_energy`, :func:`step_length_core`, :func:`plan_step_core`, :func:`time_to_reach`,
:func:`reach_distance`, :func:`lip_state_at`, :func:`catch_foothold`) are compiled (numba, no
fast-math: the same IEEE arithmetic as in Python floats, libm's sqrt, log, cosh, sinh, pow;
Python's ``min``/``max`` as :func:`py_min`/:func:`py_max`), so that the planner's compiled update
(:mod:`lipwalk_drake.control.planner_law`) calls these very functions.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numba
import numpy as np

GRAVITY = 9.81
"""Default gravitational acceleration, m/s^2."""

LO = 0.6
"""Lower foot-placement clamp of eq (18), as a fraction of X."""

HI = 1.6
"""Upper foot-placement clamp of eq (18), as a fraction of X."""


@numba.njit(cache=True)
def py_max(a: float, b: float) -> float:
    """Python's max(a, b): the first unless the second is larger."""
    return b if b > a else a


@numba.njit(cache=True)
def py_min(a: float, b: float) -> float:
    """Python's min(a, b): the first unless the second is smaller."""
    return b if b < a else a


@numba.njit(cache=True)
def orbit_energy(x: float, xdot: float, y0: float, g: float = GRAVITY) -> float:
    """Orbit energy E = xdot^2/2 - g x^2 / (2 y0), eq (3).

    ``x`` is the point-mass position relative to the stance foot (m), ``xdot`` its velocity
    (m/s), ``y0`` the pendulum height (m). Returns J/kg.
    """
    return 0.5 * xdot * xdot - 0.5 * g / y0 * x * x


def step_trigger(mu: float, y0: float, ratio: float = 0.5) -> float:
    """Step-trigger distance X = ratio * mu * y0 (m), eq (11) (paper: ratio = 0.5).

    ``mu`` is the friction coefficient (-), ``y0`` the pendulum height (m). A step is taken
    when the hip reaches x = X in the stance-foot frame; eq (10) requires |x| < mu y0.
    """
    return ratio * mu * y0


def time_constant(y0: float, g: float = GRAVITY) -> float:
    """LIP time constant Tc = sqrt(y0 / g) (s), defined below eq (45)."""
    return math.sqrt(y0 / g)


def xdot_max(X: float, t_min: float, y0: float, g: float = GRAVITY) -> float:
    """Maximum permitted hip velocity at x = +-X (m/s), eq (48).

    It is the speed with which the LIP travels from -X to X (m) in exactly ``t_min`` (s),
    eq (47). ``t_min`` is the shortest permitted stance duration.
    """
    tc = math.sqrt(y0 / g)
    r = math.exp(-t_min / tc)  # e^(-T/Tc): the same ratio as printed, without overflow
    return (1.0 + r) * X / ((1.0 - r) * tc)


def e_max(X: float, t_min: float, y0: float, g: float = GRAVITY) -> float:
    """Upper limit of the orbit energy (J/kg), eq (12) = eq (49).

    E_max = 2 g X^2 e^(t_min/Tc) / (y0 (e^(t_min/Tc) - 1)^2); it is the orbit energy (3) of
    the state (X, xdot_max) of eq (48). ``X`` in m, ``t_min`` in s, ``y0`` in m.
    """
    r = math.exp(-t_min / math.sqrt(y0 / g))  # e^(-T/Tc): eq (12) times e^(-2T/Tc) / e^(-2T/Tc)
    return 2.0 * g * X * X * r / (y0 * (1.0 - r) ** 2)


def energy_change(X: float, L: float, y0: float, g: float = GRAVITY) -> float:
    """Orbit-energy change of an instantaneous step, dE = g (X^2 - L^2) / (2 y0), eq (6).

    ``X`` is the hip position relative to the old foot at the step (m), ``L`` the distance
    from the hip to the new foot (m, new foot ahead of the hip). Returns J/kg.
    """
    return 0.5 * g / y0 * (X * X - L * L)


def ea(E_minus: float, X: float, E_des: float, y0: float, g: float = GRAVITY) -> float:
    """E_a of eq (15) (m^2): the squared foot distance that would give E+ = E_des.

    E_a = (2 y0 / g) (E^- + g X^2 / (2 y0) - E_des), where by eq (13)
    E^- = xdot(x=0)^2 / 2 is the orbit energy (J/kg) of the current stance. ``X`` in m.
    """
    return 2.0 * y0 / g * (E_minus - E_des) + X * X


def foot_placement_from_energy(
    E_minus: float,
    X: float,
    E_des: float,
    y0: float,
    g: float = GRAVITY,
    lo: float = LO,
    hi: float = HI,
) -> float:
    """Desired foot distance ahead of the hip L_des (m), eqs (15) and (18).

    ``E_minus`` is the current orbit energy (J/kg, eq 4/13), ``X`` the step trigger (m),
    ``E_des`` the desired orbit energy (J/kg). Cases of eq (18): lo X if E_a <= 0 or
    sqrt(E_a) <= lo X; hi X if sqrt(E_a) >= hi X; sqrt(E_a) otherwise.
    """
    a = 2.0 * y0 / g * (E_minus - E_des) + X * X
    if a <= 0.0:
        return lo * X
    return min(max(math.sqrt(a), lo * X), hi * X)


def foot_placement(
    xdot_c: float,
    X: float,
    E_des: float,
    y0: float,
    g: float = GRAVITY,
    lo: float = LO,
    hi: float = HI,
) -> float:
    """Desired foot distance L_des (m) from the hip velocity at x = X, eqs (13), (15), (18).

    ``xdot_c`` is the hip velocity (m/s) when it reaches the trigger ``X`` (m); the current
    orbit energy is E^- = xdot_c^2/2 - g X^2/(2 y0) (eq 4 = eq 13).
    """
    e_minus = 0.5 * xdot_c * xdot_c - 0.5 * g / y0 * X * X
    return foot_placement_from_energy(e_minus, X, E_des, y0, g, lo, hi)


def transit_time(
    x0: float,
    xdot0: float,
    x1: float,
    xdot1: float,
    y0: float,
    g: float = GRAVITY,
    rtol: float = 1e-6,
    atol: float = 1e-9,
) -> float:
    """Time (s) for the LIP to go from state (x0, xdot0) to (x1, xdot1), eq (45).

    t = Tc ln((x1 + Tc xdot1) / (x0 + Tc xdot0)); positions in m (stance-foot frame),
    velocities in m/s. Both states must have the same orbit energy, eq (46): raises
    ValueError if |E0 - E1| > atol + rtol max(|E0|, |E1|) (J/kg), or if the logarithm's
    argument is not positive (the states are not on one LIP trajectory branch). A negative
    result means state 1 precedes state 0 on the trajectory.
    """
    e0 = 0.5 * xdot0 * xdot0 - 0.5 * g / y0 * x0 * x0
    e1 = 0.5 * xdot1 * xdot1 - 0.5 * g / y0 * x1 * x1
    if abs(e0 - e1) > atol + rtol * max(abs(e0), abs(e1)):
        raise ValueError(
            f"transit_time: states have different orbit energies (eq 46): "
            f"E0={e0:.9g} J/kg, E1={e1:.9g} J/kg"
        )
    tc = math.sqrt(y0 / g)
    num = x1 + tc * xdot1
    den = x0 + tc * xdot0
    if den == 0.0 or num / den <= 0.0:
        raise ValueError(
            f"transit_time: log argument (x1+Tc*xdot1)/(x0+Tc*xdot0) = {num!r}/{den!r} "
            "is not positive (eq 45); the states are not on one LIP trajectory"
        )
    return tc * math.log(num / den)


@numba.njit(cache=True)
def reach_distance(t: float, v0: float, a_max: float) -> float:
    """Farthest distance [m] ahead a point at velocity ``v0`` [m/s] can cover and be at rest
    within ``t`` [s], its acceleration bounded by ``a_max`` [m/s^2]: full acceleration for
    t1 = (t - v0 / a_max) / 2, then full braking (a_max t^2 / 4 from rest). If it cannot stop
    within ``t`` (t1 < 0), its stopping distance v0^2 / (2 a_max)."""
    t1 = 0.5 * (t - v0 / a_max)
    if t1 < 0.0:
        return 0.5 * v0 * abs(v0) / a_max
    v1 = v0 + a_max * t1
    return v0 * t1 + 0.5 * a_max * t1 * t1 + 0.5 * v1 * v1 / a_max


@numba.njit(cache=True)
def time_to_reach(x0: float, xdot0: float, x1: float, y0: float, g: float = GRAVITY) -> float:
    """Time [s] until the LIP from (x0 [m], xdot0 [m/s]) first reaches x1 > x0 [m] (closed
    form of eq 2: x(t) = A e^(t/Tc) + B e^(-t/Tc), A, B = (x0 +- Tc xdot0) / 2); inf if it
    never does (it turns back first)."""
    tc = math.sqrt(y0 / g)
    A = 0.5 * (x0 + tc * xdot0)
    B = 0.5 * (x0 - tc * xdot0)
    disc = x1 * x1 - 4.0 * A * B
    if A <= 0.0 or disc < 0.0:
        return math.inf
    u = (x1 + math.sqrt(disc)) / (2.0 * A)
    return tc * math.log(u) if u > 0.0 else math.inf


def lip_state(
    x0: float, xdot0: float, t: float | np.ndarray, y0: float, g: float = GRAVITY
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form solution of eq (2), xddot = g x / y0, vectorised over ``t`` (s).

    x(t) = x0 cosh(t/Tc) + Tc xdot0 sinh(t/Tc) (m),
    xdot(t) = (x0/Tc) sinh(t/Tc) + xdot0 cosh(t/Tc) (m/s), Tc = sqrt(y0/g).
    Returns arrays with the shape of ``t`` (0-d for a scalar ``t``).
    """
    tc = math.sqrt(y0 / g)
    tau = np.asarray(t, dtype=float) / tc
    c = np.cosh(tau)
    s = np.sinh(tau)
    return x0 * c + tc * xdot0 * s, (x0 / tc) * s + xdot0 * c


@numba.njit(cache=True)
def lip_state_at(
    x0: float, xdot0: float, t: float, y0: float, g: float = GRAVITY
) -> tuple[float, float]:
    """:func:`lip_state` at one time ``t`` [s], in Python floats with libm's cosh and sinh
    (numpy's differ from them in the last bit for about a third of the arguments; the
    planner's compiled update, control.planner_law, computes with libm's). Returns (x [m],
    xdot [m/s])."""
    tc = math.sqrt(y0 / g)
    u = t / tc
    c, s = math.cosh(u), math.sinh(u)
    return x0 * c + tc * xdot0 * s, (x0 / tc) * s + xdot0 * c


def step_to_step(
    E: float,
    X: float,
    E_des: float,
    y0: float,
    g: float = GRAVITY,
    lo: float = LO,
    hi: float = HI,
) -> tuple[float, float]:
    """One step of the LIP step-to-step map of Theorem 1 (appendix A).

    ``E`` is the orbit energy (J/kg) before the step; the hip arrives at x = X (m) with
    xdot_c = sqrt(2 E + g X^2 / y0) (eq 4). The foot is placed at L_des (eq 18) and the
    new orbit energy is E+ = xdot_c^2/2 - g L_des^2/(2 y0) (eq 5). Returns (L_des, E_plus).
    Raises ValueError if E < -g X^2 / (2 y0) (the hip can never be at x = X).
    """
    xdot_c_sq = 2.0 * E + g / y0 * X * X
    if xdot_c_sq < 0.0:
        raise ValueError(f"step_to_step: E={E!r} J/kg < -g X^2/(2 y0); the hip cannot reach x = X")
    L = foot_placement_from_energy(E, X, E_des, y0, g, lo, hi)
    return L, 0.5 * xdot_c_sq - 0.5 * g / y0 * L * L


@dc.dataclass(frozen=True)
class LipModel:
    """The LIP one walking controller plans with (eqs 2, 3, 11, 18), SI units.

    Derived from the planner's settings by :func:`lipwalk_drake.control_config.lip_model`;
    positions in the stance-foot frame S (origin at the stance foot point, x forward).
    """

    point: str  # the point modelled as the LIP: "hip" (the paper) or "com" (whole-body COM)
    z0: float  # LIP height [m] (y0 of eq 2)
    X: float  # step trigger [m] (eq 11)
    lo: float  # lower clamp of L_des as a multiple of X (eq 18) [-]
    hi: float  # upper clamp [-]
    mu: float  # friction the plan counts on, mu_plan = min(floor mu, mu_design) [-]
    g: float = GRAVITY  # [m/s^2]


def plan_step(
    E: float,
    x: float,
    e_target: float,
    lip: LipModel,
    trigger_min: float | None = None,
    xd: float = 0.0,
    t_left: float = 0.0,
) -> tuple[float, float]:
    """(X_step, L_des) [m] for the current stance from its orbit energy E [J/kg] (eqs 15, 18).

    L_des is eq (15) with target ``e_target`` [J/kg], clamped by eq (18) (lo X, hi X) with the
    trigger X of ``lip``. Adaptive trigger (``trigger_min``, a multiple of X; None: off, the
    paper): when even the longest step hi X cannot bring E down to the target, the trigger is
    moved closer, X_step = sqrt((hi X)^2 - 2 z0/g (E - E_target)) >= trigger_min X, since
    eq (6) removes g/(2 z0) (X_step^2 - L^2): a step taken earlier removes more energy. X_step
    stays ahead of the LIP point's current position x by 2 cm, and (``t_left`` > 0) no closer
    than where the LIP, from its current state (x, xd) [m, m/s], gets in ``t_left`` seconds
    (closed-form LIP solution): the swing needs that long to get there.
    """
    tm = math.nan if trigger_min is None else trigger_min
    return plan_step_core(E, x, e_target, lip.z0, lip.g, lip.X, lip.lo, lip.hi, tm, xd, t_left, 2.0)


@numba.njit(cache=True)
def plan_step_core(
    E: float,
    x: float,
    e_target: float,
    z0: float,
    g: float,
    X: float,
    lo: float,
    hi: float,
    trigger_min: float,
    xd: float,
    t_left: float,
    two: float,
) -> tuple[float, float]:
    """:func:`plan_step` on the LIP's numbers (z0 [m], g [m/s^2], X [m], the clamps lo and hi),
    ``trigger_min`` NaN for None. ``two`` = 2.0: (trigger_min X) squared is libm's pow with it,
    as Python's ``y ** 2`` is (not always y * y to the last bit); an exponent that is not a
    constant keeps LLVM from folding it into y * y."""
    a = 2.0 * z0 / g * (E - e_target)
    L_max = hi * X
    X_step = X
    if trigger_min == trigger_min and a + X * X > L_max * L_max:
        X_step = math.sqrt(py_max(L_max * L_max - a, math.pow(trigger_min * X, two)))
        X_step = py_max(X_step, x + 0.02)
        if t_left > 0.0:
            tc = math.sqrt(z0 / g)
            u = t_left / tc
            X_step = py_max(X_step, x * math.cosh(u) + tc * xd * math.sinh(u))
        X_step = py_min(X, X_step)
    return X_step, step_length_core(E, X_step, e_target, z0, g, X, lo, hi)


def step_length(E: float, X_step: float, e_target: float, lip: LipModel) -> float:
    """L_des [m] for a step at X_step [m] from the orbit energy E [J/kg]: eq (15) toward
    ``e_target`` [J/kg], clamped by eq (18) to [lo X, hi X] (X the LIP's trigger); lo X when the
    target is out of reach below (b <= 0). The one home of the foot placement law."""
    return step_length_core(E, X_step, e_target, lip.z0, lip.g, lip.X, lip.lo, lip.hi)


@numba.njit(cache=True)
def step_length_core(
    E: float, X_step: float, e_target: float, z0: float, g: float, X: float, lo: float, hi: float
) -> float:
    """:func:`step_length` on the LIP's numbers (z0 [m], g [m/s^2], X [m], clamps lo, hi)."""
    b = 2.0 * z0 / g * (E - e_target) + X_step * X_step
    return lo * X if b <= 0.0 else py_min(py_max(math.sqrt(b), lo * X), hi * X)


def simulate_steps(
    E0: float,
    X: float,
    E_des: float,
    y0: float,
    n: int,
    g: float = GRAVITY,
    lo: float = LO,
    hi: float = HI,
) -> np.ndarray:
    """Iterate :func:`step_to_step` ``n`` times from orbit energy ``E0`` (J/kg).

    Returns an array of n + 1 orbit energies (J/kg): E0 followed by the energy after each
    step (Theorem 1, appendix A, eqs 37-43).
    """
    out = np.empty(n + 1)
    out[0] = e = E0
    for k in range(1, n + 1):
        e = step_to_step(e, X, E_des, y0, g, lo, hi)[1]
        out[k] = e
    return out


# --- catch step (completion beyond the paper: a step behind the COM after a backward push) ---


def capture_point(x: float, xdot: float, y0: float, g: float = GRAVITY) -> float:
    """Divergent component xi = x + Tc xdot of the LIP (m, stance-foot frame), Tc = sqrt(y0/g).

    By eq (2) xi obeys xi_dot = xi / Tc: with xi < 0 the point mass ends up moving backward
    away from the foot whatever its present direction (E < 0 with x < 0: it turns before the
    foot; E > 0 with xdot < 0: it passes over the foot backward), so no forward step is ever
    reached and only a foot placed behind it can stop it.
    """
    return x + math.sqrt(y0 / g) * xdot


@numba.njit(cache=True)
def catch_foothold(
    x: float,
    xdot: float,
    tau: float,
    e_catch: float,
    l_max: float,
    y0: float,
    g: float = GRAVITY,
) -> tuple[float, float]:
    """Catch foothold for a touchdown ``tau`` seconds from the LIP state (x, xdot) (m, m/s).

    The state at touchdown (x_t, xdot_t) is the closed-form solution of eq (2) (``lip_state``);
    the new foot goes a distance L_b behind it such that the orbit energy about the new foot,
    eq (3) with the point L_b ahead of it, is ``e_catch`` (J/kg, < 0): xdot_t^2 / 2 -
    g L_b^2 / (2 y0) = e_catch, i.e. L_b = sqrt(y0/g (xdot_t^2 - 2 e_catch)) -- eq (15) with
    the target below zero, so the point mass stops at sqrt(-2 y0 e_catch / g) ahead of the new
    foot and walks forward again. L_b is at most ``l_max`` (m; friction |x| < mu y0 at the
    touchdown, eq 10, and the leg's reach); then the energy about the foot is higher than
    ``e_catch`` and, if positive, a further catch step follows.
    Returns (foothold x in the stance-foot frame, L_b) [m].
    """
    x_t, xd_t = lip_state_at(x, xdot, py_max(tau, 0.0), y0, g)
    l_b = py_min(math.sqrt(y0 / g) * math.sqrt(xd_t * xd_t - 2.0 * e_catch), l_max)
    return x_t - l_b, l_b
