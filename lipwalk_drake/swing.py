"""Task-space targets of paper section 3: posture, eq (20), and swing foot, eqs (21)-(28).

Frame: the stance-foot frame (origin at the stance point foot, x forward, y up), m.
The swing-foot curves are parameterised by the hip horizontal position ``x_hip`` (m, same
frame), which runs from -L_prev (start of stance, L_prev = L'_des of the previous step) to
X (the step trigger, eq 11). Symbols: ``L_prev`` = L'_des (m), ``L_des`` (m, eq 18),
``X`` (m), ``h`` the maximum swing-foot clearance (m).

Shape functions return (x, dx/dxh, d2x/dxh2, y, dy/dxh, d2y/dxh2) -- derivatives with
respect to x_hip (dimensionless and 1/m); :func:`swing_target` converts them to time
derivatives with the chain rule.

The curves the walking systems evaluate every tick (:func:`swing_paper`,
:func:`swing_smooth_from`, :func:`landing_guard`, :func:`quintic`, :func:`catch_swing`) are
compiled (numba, no fast-math: the same IEEE arithmetic as in Python floats, libm's sin and cos),
so that the swing source's compiled targets (:mod:`lipwalk_drake.control.swing_law`) call these
very functions; from Python they are called as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numba

#: Peak of |d^2 b / ds^2| of the horizontal swing profile b(s) = 3 s^2 - 2 s^3 (eqs 27/28 and the
#: smooth curve alike): 6, at lift-off and at landing. A swing of travel D [m] in T [s] asks its
#: foot for up to 6 D / T^2 [m/s^2] (with a uniform phase rate), which sets the shortest step
#: the leg can make (control_config.step_time_min).
PEAK_ACCEL_FACTOR = 6.0

_HALF_PI = 0.5 * math.pi


@dataclass(frozen=True, slots=True)
class SwingTarget:
    """Desired swing-foot state in the stance-foot frame.

    x, y in m; dx, dy in m/s; ddx, ddy in m/s^2 (derivatives with respect to time).
    """

    x: float
    y: float
    dx: float
    dy: float
    ddx: float
    ddy: float


class PostureTarget(NamedTuple):
    """Torso pitch and hip height targets of eq (20).

    theta in rad, theta_dot rad/s, theta_ddot rad/s^2; y_hip in m (stance-foot frame),
    y_hip_dot m/s, y_hip_ddot m/s^2.
    """

    theta: float
    theta_dot: float
    theta_ddot: float
    y_hip: float
    y_hip_dot: float
    y_hip_ddot: float


def posture_target(H: float) -> PostureTarget:
    """Eq (20): upright torso (theta = 0, rad) and constant hip height y_hip = H (m)."""
    return PostureTarget(0.0, 0.0, 0.0, H, 0.0, 0.0)


@numba.njit(cache=True)
def swing_paper(
    x_hip: float, L_prev: float, L_des: float, X: float, h: float
) -> tuple[float, float, float, float, float, float]:
    """Swing-foot curve exactly as printed in eqs (27) and (28).

    For x_hip in [-L', 0] (L' = ``L_prev``):
        x = (L' + X) sin(pi xh / (2 L')),   y = h/2 + h/2 cos(pi xh / L');
    for x_hip in (0, X]:
        x = (L_des + X) sin(pi xh / (2 X)), y = h/2 + h/2 cos(pi xh / X).
    ``x_hip`` is clamped to [-L', X]; outside that interval the position is held and all
    derivatives are zero. At x_hip = 0 the left piece is used (one-sided derivatives).
    Returns (x, dx/dxh, d2x/dxh2, y, dy/dxh, d2y/dxh2) in m, -, 1/m, m, -, 1/m.

    Boundary conditions actually satisfied (derivatives w.r.t. x_hip; time velocities are
    these times xdot_hip, so a zero slope is a zero velocity):

    * (21) start, x_hip = -L': x = -(L' + X), y = 0 -- satisfied.
    * (22) start velocity: dx/dxh = 0 (cos(-pi/2) = 0) and dy/dxh = 0 -- satisfied.
    * (23) mid, x_hip = 0: x = 0, y = h -- satisfied; y = h is the peak.
    * (24) mid velocity: dy/dxh = 0 -- satisfied; dx/dxh > 0 (so v > 0), but the slope
      from the left, pi (L' + X) / (2 L'), differs from the slope from the right,
      pi (L_des + X) / (2 X), unless L' L_des = X^2 (e.g. the period-1 gait L' = L_des = X),
      so "v" is not single-valued: the horizontal velocity jumps at x_hip = 0.
    * (25) end, x_hip = X: x = X + L_des, y = 0 -- satisfied.
    * (26) end velocity: dx/dxh = 0 and dy/dxh = 0 -- satisfied.

    Not required by (21)-(26) and not satisfied: d2x/dxh2 is non-zero at both ends
    ((L'+X)(pi/(2L'))^2 at the start, -(L_des+X)(pi/(2X))^2 at the end), and d2y/dxh2 jumps
    at x_hip = 0 (-h/2 (pi/L')^2 vs -h/2 (pi/X)^2) unless L' = X.
    """
    if x_hip < -L_prev:
        return -(L_prev + X), 0.0, 0.0, 0.0, 0.0, 0.0
    if x_hip > X:
        return L_des + X, 0.0, 0.0, 0.0, 0.0, 0.0
    if x_hip <= 0.0:
        span, amp = L_prev, L_prev + X
    else:
        span, amp = X, L_des + X
    kx = _HALF_PI / span  # horizontal wave number, 1/m
    ky = math.pi / span  # vertical wave number, 1/m
    sx, cx = math.sin(kx * x_hip), math.cos(kx * x_hip)
    sy, cy = math.sin(ky * x_hip), math.cos(ky * x_hip)
    hh = 0.5 * h
    return (
        amp * sx,
        amp * kx * cx,
        -amp * kx * kx * sx,
        hh + hh * cy,
        -hh * ky * sy,
        -hh * ky * ky * cy,
    )


def swing_smooth(
    x_hip: float, L_prev: float, L_des: float, X: float, h: float
) -> tuple[float, float, float, float, float, float]:
    """Alternative one-piece swing curve over the whole stance (not in the paper).

    Phase s = (x_hip + L') / (L' + X) in [0, 1] (L' = ``L_prev``), clamped; outside the
    interval the position is held and all derivatives are zero. With D = L' + 2 X + L_des:
        x = -(L' + X) + D (3 s^2 - 2 s^3),   y = 16 h s^2 (1 - s)^2.
    Returns (x, dx/dxh, d2x/dxh2, y, dy/dxh, d2y/dxh2) in m, -, 1/m, m, -, 1/m.

    Satisfies (21), (22), (25), (26) (positions and zero slopes at both ends) and is C1 in
    x and y over the whole stance. The peak y = h is at s = 1/2, i.e. at x_hip = (X - L')/2,
    so (23)/(24) (x = 0, y = h, dy = 0, v > 0 at x_hip = 0) hold only when L' = L_des = X.
    """
    span = L_prev + X
    if x_hip < -L_prev:
        return -span, 0.0, 0.0, 0.0, 0.0, 0.0
    if x_hip > X:
        return L_des + X, 0.0, 0.0, 0.0, 0.0, 0.0
    s = (x_hip + L_prev) / span
    inv = 1.0 / span  # ds/dxh, 1/m
    d = span + X + L_des
    u = 1.0 - s
    return (
        -span + d * s * s * (3.0 - 2.0 * s),
        d * 6.0 * s * u * inv,
        d * (6.0 - 12.0 * s) * inv * inv,
        16.0 * h * s * s * u * u,
        32.0 * h * s * u * (1.0 - 2.0 * s) * inv,
        32.0 * h * (1.0 - 6.0 * s + 6.0 * s * s) * inv * inv,
    )


@numba.njit(cache=True)
def swing_smooth_from(
    x: float,
    x_start: float,
    X: float,
    L_des: float,
    h: float,
    xs0: float,
    ys0: float,
    depth: float,
    slope: float,
) -> tuple[float, float, float, float, float, float]:
    """One-curve swing target from the actual lift-off position (completion of eqs 27/28).

    With the phase s = (x - x_start)/(X - x_start), b(s) = 3 s^2 - 2 s^3 and span = X - x_start:
        x_sw = xs0 + (X + L_des - xs0) b(s),
        y_sw = ys0 + (-depth - ys0) b(s) + 16 h s^2 (1 - s)^2 + slope span s^2 (1 - s)
    for s in [0, 1]: the foot arrives at X + L_des descending with dy_sw/dx = -slope, so it
    lands at s ~ 1 whatever a small tracking error. For s > 1 it is held at X + L_des and keeps
    descending, y_sw = -depth - slope (x - X), until touchdown switches the stance; for s < 0
    the start is held. ``xs0``, ``ys0`` are the swing foot's position in S at lift-off [m].
    Returns (x_sw, dx_sw/dx, d2x_sw/dx2, y_sw, dy_sw/dx, d2y_sw/dx2), x the LIP point's
    position in S [m, -, 1/m].
    """
    span = X - x_start
    xe = X + L_des
    if x <= x_start:
        return xs0, 0.0, 0.0, ys0, 0.0, 0.0
    if x >= X:
        return xe, 0.0, 0.0, -depth - slope * (x - X), -slope, 0.0
    s = (x - x_start) / span
    inv = 1.0 / span
    u = 1.0 - s
    b, b1, b2 = s * s * (3.0 - 2.0 * s), 6.0 * s * u, 6.0 - 12.0 * s
    dx = xe - xs0
    dy = -depth - ys0
    bump = 16.0 * h
    k = slope * span
    return (
        xs0 + dx * b,
        dx * b1 * inv,
        dx * b2 * inv * inv,
        ys0 + dy * b + bump * s * s * u * u + k * s * s * u,
        (dy * b1 + bump * 2.0 * s * u * (1.0 - 2.0 * s) + k * (2.0 * s - 3.0 * s * s)) * inv,
        (dy * b2 + bump * 2.0 * (1.0 - 6.0 * s + 6.0 * s * s) + k * (2.0 - 6.0 * s)) * inv * inv,
    )


def chain_rule(
    dp_dxh: float, d2p_dxh2: float, xh_dot: float, xh_ddot: float
) -> tuple[float, float]:
    """Time derivatives of p(x_hip(t)) (section 3, used with eqs 27/28).

    pdot = p' xh_dot, pddot = p'' xh_dot^2 + p' xh_ddot, with p' = dp/dxh, p'' = d2p/dxh2,
    xh_dot in m/s, xh_ddot in m/s^2.
    """
    return dp_dxh * xh_dot, d2p_dxh2 * xh_dot * xh_dot + dp_dxh * xh_ddot


def swing_target(
    x_hip: float,
    xdot_hip: float,
    xddot_hip: float,
    L_prev: float,
    L_des: float,
    X: float,
    h: float,
    shape: Literal["paper", "smooth"] = "paper",
) -> SwingTarget:
    """Swing-foot target in the stance-foot frame with time derivatives, eqs (27)/(28).

    ``x_hip`` (m), ``xdot_hip`` (m/s), ``xddot_hip`` (m/s^2) are the hip horizontal state in
    the stance-foot frame; ``shape`` selects :func:`swing_paper` or :func:`swing_smooth`.
    """
    if shape == "paper":
        x, x1, x2, y, y1, y2 = swing_paper(x_hip, L_prev, L_des, X, h)
    elif shape == "smooth":
        x, x1, x2, y, y1, y2 = swing_smooth(x_hip, L_prev, L_des, X, h)
    else:
        raise ValueError(f"swing_target: unknown shape {shape!r} (use 'paper' or 'smooth')")
    v2 = xdot_hip * xdot_hip
    return SwingTarget(
        x=x,
        y=y,
        dx=x1 * xdot_hip,
        dy=y1 * xdot_hip,
        ddx=x2 * v2 + x1 * xddot_hip,
        ddy=y2 * v2 + y1 * xddot_hip,
    )


@numba.njit(cache=True)
def quintic(p0: float, v0: float, p1: float, v1: float, s: float) -> tuple[float, float, float]:
    """Quintic p(s) on s in [0, 1] with p(0) = p0, p'(0) = v0, p(1) = p1, p'(1) = v1 and
    p''(0) = p''(1) = 0 (the minimum-jerk curve for v0 = v1 = 0). Returns (p, p', p'') in the
    units of p per 1, per 1^2 (''' = d/ds)."""
    d = p1 - p0 - v0
    e = v1 - v0
    a3, a4, a5 = 10.0 * d - 4.0 * e, -15.0 * d + 7.0 * e, 6.0 * d - 3.0 * e
    s2 = s * s
    return (
        p0 + v0 * s + (a3 + (a4 + a5 * s) * s) * s2 * s,
        v0 + (3.0 * a3 + (4.0 * a4 + 5.0 * a5 * s) * s) * s2,
        (6.0 * a3 + (12.0 * a4 + 20.0 * a5 * s) * s) * s,
    )


@numba.njit(cache=True)
def catch_swing(
    t: float,
    T: float,
    x0: float,
    vx0: float,
    y0: float,
    vy0: float,
    xe: float,
    h: float,
    depth: float,
    v_land: float,
) -> tuple[float, float, float, float, float, float]:
    """Time-parameterised swing of a catch step (completion; the LIP point's x is not monotone
    then, so the curves of eqs 27/28 in x cannot be used).

    From the swing foot's state at the catch's start, position (x0, y0) [m] and velocity
    (vx0, vy0) [m/s] in the stance-foot frame, to the foothold xe [m] in ``T`` [s], with
    sigma = t / T (``t`` [s] since the start): x = quintic(x0, vx0 T; xe, 0), y =
    quintic(y0, vy0 T; -depth, -v_land T) + 16 h sigma^2 (1 - sigma)^2 (the clearance bump of
    the smooth swing); for t > T the foot stays at xe and keeps descending at ``v_land``
    [m/s] until the touchdown. Returns (x, xdot, xddot, y, ydot, yddot) [m, m/s, m/s^2].
    """
    if t >= T:
        return xe, 0.0, 0.0, -depth - v_land * (t - T), -v_land, 0.0
    sg = max(t, 0.0) / T
    x, x1, x2 = quintic(x0, vx0 * T, xe, 0.0, sg)
    y, y1, y2 = quintic(y0, vy0 * T, -depth, -v_land * T, sg)
    u = 1.0 - sg
    bump = 16.0 * h
    y += bump * sg * sg * u * u
    y1 += bump * 2.0 * sg * u * (1.0 - 2.0 * sg)
    y2 += bump * 2.0 * (1.0 - 6.0 * sg + 6.0 * sg * sg)
    it = 1.0 / T
    return x, x1 * it, x2 * it * it, y, y1 * it, y2 * it * it


@numba.njit(cache=True)
def landing_guard(
    x_sw: float, xs0: float, xe: float, height: float, start: float
) -> tuple[float, float]:
    """Least swing-foot height [m] and its slope d/dx_sw at horizontal position x_sw [m].

    The foot may not come below ``height`` (1 - sigma)/(1 - start) while its own horizontal
    progress sigma = (x_sw - xs0)/(xe - xs0) is in [start, 1) (``height`` before ``start``),
    so a foot that lags behind its horizontal target lands only when it gets there, with little
    horizontal speed, instead of scuffing down short of it. (The swing source applies it only
    until the LIP point reaches the trigger: past it the foot must land wherever it is.)
    """
    span = xe - xs0
    if span <= 1e-6:
        return 0.0, 0.0
    sigma = (x_sw - xs0) / span
    if sigma >= 1.0:
        return 0.0, 0.0
    if sigma <= start:
        return height, 0.0
    k = height / ((1.0 - start) * span)
    return height * (1.0 - sigma) / (1.0 - start), -k
