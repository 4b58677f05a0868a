"""Tests of lipwalk_drake.swing: boundary conditions (21)-(26), eqs (27)/(28), chain rule."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lipwalk_drake import swing

G = 9.81
Y0 = 0.75
X = 0.3
H_CLR = 0.05
# (L_prev, L_des): asymmetric, L' L = X^2, and the period-1 gait L' = L = X
CASES = [(0.25, 0.4), (0.2, 0.45), (X, X), (0.45, 0.18)]
SHAPES = {"paper": swing.swing_paper, "smooth": swing.swing_smooth}


def _pos(f, xh: float, lp: float, ld: float) -> tuple[float, float]:
    r = f(xh, lp, ld, X, H_CLR)
    return r[0], r[3]


@pytest.mark.parametrize("lp,ld", CASES)
@pytest.mark.parametrize("shape", SHAPES)
def test_end_conditions_21_22_25_26(shape: str, lp: float, ld: float) -> None:
    f = SHAPES[shape]
    x, dx, _, y, dy, _ = f(-lp, lp, ld, X, H_CLR)
    assert x == pytest.approx(-(lp + X), abs=1e-14) and y == pytest.approx(0.0, abs=1e-14)  # (21)
    assert dx == pytest.approx(0.0, abs=1e-12) and dy == pytest.approx(0.0, abs=1e-12)  # (22)
    x, dx, _, y, dy, _ = f(X, lp, ld, X, H_CLR)
    assert x == pytest.approx(X + ld, abs=1e-14) and y == pytest.approx(0.0, abs=1e-14)  # (25)
    assert dx == pytest.approx(0.0, abs=1e-12) and dy == pytest.approx(0.0, abs=1e-12)  # (26)


@pytest.mark.parametrize("lp,ld", CASES)
def test_paper_mid_conditions_23_24(lp: float, ld: float) -> None:
    x, dx_left, _, y, dy, d2y_left = swing.swing_paper(0.0, lp, ld, X, H_CLR)
    assert x == 0.0 and y == pytest.approx(H_CLR, abs=1e-15)  # (23)
    assert dy == pytest.approx(0.0, abs=1e-15)  # (24), vertical
    # (24) horizontal: v > 0, but one-sided slopes are those of the two sine pieces
    assert dx_left == pytest.approx(math.pi * (lp + X) / (2 * lp), rel=1e-14)
    dx_right = swing.swing_paper(1e-12, lp, ld, X, H_CLR)[1]
    assert dx_right == pytest.approx(math.pi * (ld + X) / (2 * X), rel=1e-9)
    assert dx_left > 0 and dx_right > 0
    if math.isclose(lp * ld, X * X):
        assert dx_left == pytest.approx(dx_right, rel=1e-9)  # v single-valued only here
    else:
        assert abs(dx_left - dx_right) > 0.1  # the horizontal velocity jumps at x_hip = 0
    # vertical curvature jumps at 0 unless L' = X
    d2y_right = swing.swing_paper(1e-12, lp, ld, X, H_CLR)[5]
    assert d2y_left == pytest.approx(-H_CLR / 2 * (math.pi / lp) ** 2, rel=1e-12)
    assert d2y_right == pytest.approx(-H_CLR / 2 * (math.pi / X) ** 2, rel=1e-9)
    # y = h is the maximum of the curve
    ys = [swing.swing_paper(xh, lp, ld, X, H_CLR)[3] for xh in np.linspace(-lp, X, 301)]
    assert max(ys) <= H_CLR + 1e-15 and min(ys) >= -1e-15


@pytest.mark.parametrize("lp,ld", CASES)
def test_paper_end_accelerations_nonzero(lp: float, ld: float) -> None:
    d2x0 = swing.swing_paper(-lp, lp, ld, X, H_CLR)[2]
    d2x1 = swing.swing_paper(X, lp, ld, X, H_CLR)[2]
    assert d2x0 == pytest.approx((lp + X) * (math.pi / (2 * lp)) ** 2, rel=1e-12)
    assert d2x1 == pytest.approx(-(ld + X) * (math.pi / (2 * X)) ** 2, rel=1e-12)


def test_paper_matches_printed_equations() -> None:
    lp, ld = 0.25, 0.4
    for xh in np.linspace(-lp, X, 57):
        x, _, _, y, _, _ = swing.swing_paper(float(xh), lp, ld, X, H_CLR)
        if xh <= 0:
            xe = (lp + X) * math.sin(math.pi * xh / (2 * lp))
            ye = H_CLR / 2 + H_CLR / 2 * math.cos(math.pi * xh / lp)
        else:
            xe = (ld + X) * math.sin(math.pi * xh / (2 * X))
            ye = H_CLR / 2 + H_CLR / 2 * math.cos(math.pi * xh / X)
        assert x == pytest.approx(xe, abs=1e-14) and y == pytest.approx(ye, abs=1e-14)


@pytest.mark.parametrize("lp,ld", CASES)
def test_smooth_mid_conditions(lp: float, ld: float) -> None:
    x, dx, _, y, dy, _ = swing.swing_smooth(0.0, lp, ld, X, H_CLR)
    if lp == ld == X:  # period-1 gait: (23), (24) hold
        assert x == pytest.approx(0.0, abs=1e-15) and y == pytest.approx(H_CLR, rel=1e-14)
        assert dy == pytest.approx(0.0, abs=1e-14) and dx > 0
    else:  # in general they do not
        assert abs(x) > 1e-3 or abs(y - H_CLR) > 1e-4
    # peak h at s = 1/2, i.e. x_hip = (X - L')/2, and x monotone
    xs_peak = swing.swing_smooth((X - lp) / 2, lp, ld, X, H_CLR)
    assert xs_peak[3] == pytest.approx(H_CLR, rel=1e-14) and xs_peak[4] == pytest.approx(0.0)
    grid = np.linspace(-lp, X, 301)
    pts = np.array([swing.swing_smooth(float(g), lp, ld, X, H_CLR) for g in grid])
    assert np.all(np.diff(pts[:, 0]) > 0)
    assert pts[:, 3].max() <= H_CLR + 1e-15 and pts[:, 3].min() >= -1e-15


@pytest.mark.parametrize("lp,ld", CASES)
@pytest.mark.parametrize("shape", SHAPES)
def test_derivatives_against_finite_differences(shape: str, lp: float, ld: float) -> None:
    f = SHAPES[shape]
    e = 1e-5
    pts = np.concatenate([np.linspace(-lp, 0, 13)[1:-1], np.linspace(0, X, 13)[1:-1]])
    for xh in pts:
        r = f(float(xh), lp, ld, X, H_CLR)
        rp = f(float(xh) + e, lp, ld, X, H_CLR)
        rm = f(float(xh) - e, lp, ld, X, H_CLR)
        for i in (0, 3):  # x and y
            d1 = (rp[i] - rm[i]) / (2 * e)
            d2 = (rp[i] - 2 * r[i] + rm[i]) / (e * e)
            assert r[i + 1] == pytest.approx(d1, rel=1e-6, abs=1e-8)
            assert r[i + 2] == pytest.approx(d2, rel=1e-3, abs=2e-3)
            # second derivative against a difference of the analytic first derivative
            assert r[i + 2] == pytest.approx((rp[i + 1] - rm[i + 1]) / (2 * e), rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("shape", SHAPES)
def test_clamped_outside_stance(shape: str) -> None:
    f = SHAPES[shape]
    lp, ld = 0.25, 0.4
    assert f(-lp - 0.1, lp, ld, X, H_CLR) == (-(lp + X), 0.0, 0.0, 0.0, 0.0, 0.0)
    assert f(X + 0.1, lp, ld, X, H_CLR) == (ld + X, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_chain_rule_polynomial() -> None:
    # p(xh) = xh^3, xh(t) = sin t -> pdot = 3 sin^2 cos, pddot = 6 sin cos^2 - 3 sin^3
    t = 0.7
    s, c = math.sin(t), math.cos(t)
    pd, pdd = swing.chain_rule(3 * s**2, 6 * s, c, -s)
    assert pd == pytest.approx(3 * s**2 * c, rel=1e-14)
    assert pdd == pytest.approx(6 * s * c**2 - 3 * s**3, rel=1e-14)


@pytest.mark.parametrize("shape", SHAPES)
def test_swing_target_time_derivatives_on_lip_motion(shape: str) -> None:
    lp, ld = 0.25, 0.4
    tc = math.sqrt(Y0 / G)
    x0, xd0 = -lp, 0.9  # hip starts the stance at -L' (LIP motion, eq 2)

    def hip(t: float) -> tuple[float, float, float]:
        x = x0 * math.cosh(t / tc) + tc * xd0 * math.sinh(t / tc)
        xd = x0 / tc * math.sinh(t / tc) + xd0 * math.cosh(t / tc)
        return x, xd, G / Y0 * x

    def tgt(t: float) -> swing.SwingTarget:
        return swing.swing_target(*hip(t), lp, ld, X, H_CLR, shape=shape)

    dt = 1e-5
    n_checked = 0
    for t in np.linspace(0.01, 0.5, 50):
        xh = hip(float(t))[0]
        if not (-lp + 1e-3 < xh < X - 1e-3) or abs(xh) < 1e-3:
            continue  # stay inside one smooth piece
        a, p, m = tgt(float(t)), tgt(float(t) + dt), tgt(float(t) - dt)
        assert a.dx == pytest.approx((p.x - m.x) / (2 * dt), rel=1e-6, abs=1e-8)
        assert a.dy == pytest.approx((p.y - m.y) / (2 * dt), rel=1e-6, abs=1e-8)
        assert a.ddx == pytest.approx((p.dx - m.dx) / (2 * dt), rel=1e-5, abs=1e-6)
        assert a.ddy == pytest.approx((p.dy - m.dy) / (2 * dt), rel=1e-5, abs=1e-6)
        assert a.ddx == pytest.approx((p.x - 2 * a.x + m.x) / dt**2, rel=1e-3, abs=1e-2)
        n_checked += 1
    assert n_checked > 20


def test_swing_target_dispatch_and_types() -> None:
    r = swing.swing_smooth(0.05, 0.25, 0.4, X, H_CLR)
    st = swing.swing_target(0.05, 1.2, 3.0, 0.25, 0.4, X, H_CLR, shape="smooth")
    assert (st.x, st.y) == (r[0], r[3])
    assert st.dx == pytest.approx(r[1] * 1.2) and st.ddy == pytest.approx(r[5] * 1.44 + r[4] * 3)
    r = swing.swing_paper(0.05, 0.25, 0.4, X, H_CLR)
    st = swing.swing_target(0.05, 1.2, 3.0, 0.25, 0.4, X, H_CLR)
    assert (st.x, st.y) == (r[0], r[3])
    with pytest.raises(ValueError):
        swing.swing_target(0.05, 1.2, 3.0, 0.25, 0.4, X, H_CLR, shape="bogus")  # type: ignore[arg-type]
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.x = 1.0  # type: ignore[misc]


def test_posture_target_eq20() -> None:
    p = swing.posture_target(0.75)
    assert tuple(p) == (0.0, 0.0, 0.0, 0.75, 0.0, 0.0)
    assert p.y_hip == 0.75 and p.theta == 0.0


# --- catch step's time-parameterised swing (completion) ---------------------------------------


@pytest.mark.parametrize(
    "p0,v0,p1,v1", [(0.0, 0.0, 1.0, 0.0), (-0.3, 0.4, -0.1, 0.0), (0.02, -0.1, 0.0, -0.05)]
)
def test_quintic_meets_its_boundary_conditions(p0, v0, p1, v1) -> None:
    assert swing.quintic(p0, v0, p1, v1, 0.0) == pytest.approx((p0, v0, 0.0), abs=1e-12)
    assert swing.quintic(p0, v0, p1, v1, 1.0) == pytest.approx((p1, v1, 0.0), abs=1e-12)
    h = 1e-6
    for s in (0.1, 0.37, 0.8):
        p, d1, d2 = swing.quintic(p0, v0, p1, v1, s)
        pp, dp, _ = swing.quintic(p0, v0, p1, v1, s + h)
        pm, dm, _ = swing.quintic(p0, v0, p1, v1, s - h)
        assert (pp - pm) / (2 * h) == pytest.approx(d1, abs=1e-6)
        assert (dp - dm) / (2 * h) == pytest.approx(d2, abs=1e-5)
    # rest to rest: the minimum-jerk curve 10 s^3 - 15 s^4 + 6 s^5
    assert swing.quintic(0.0, 0.0, 1.0, 0.0, 0.3)[0] == pytest.approx(
        10 * 0.3**3 - 15 * 0.3**4 + 6 * 0.3**5
    )


def test_catch_swing_starts_from_the_foot_and_lands_on_the_foothold() -> None:
    T, x0, vx0, y0, vy0, xe, h, v_land = 0.25, -0.3, 0.5, 0.02, 0.1, -0.18, 0.03, 0.1
    args = (T, x0, vx0, y0, vy0, xe, h, 0.0, v_land)
    x, vx, ax, y, vy, ay = swing.catch_swing(0.0, *args)
    assert (x, vx, y, vy) == pytest.approx((x0, vx0, y0, vy0))
    x, vx, ax, y, vy, ay = swing.catch_swing(T, *args)
    assert (x, vx, y, vy) == pytest.approx((xe, 0.0, 0.0, -v_land), abs=1e-12)
    # after T it holds xe and keeps descending at v_land
    assert swing.catch_swing(T + 0.1, *args)[3] == pytest.approx(-0.01)
    # time derivatives by central differences
    dt = 1e-6
    for t in (0.03, 0.12, 0.2):
        c = swing.catch_swing(t, *args)
        cp, cm = swing.catch_swing(t + dt, *args), swing.catch_swing(t - dt, *args)
        for i in (0, 3):
            assert (cp[i] - cm[i]) / (2 * dt) == pytest.approx(c[i + 1], abs=1e-6)
            assert (cp[i + 1] - cm[i + 1]) / (2 * dt) == pytest.approx(c[i + 2], abs=1e-4)
    # the clearance bump lifts it above the straight descent at mid-swing
    assert swing.catch_swing(0.5 * T, *args)[3] > 0.5 * h
