"""Tests of lipwalk_drake.lip against the paper's closed forms (eqs 3-18, 37-49)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lipwalk_drake import lip

G = 9.81
Y0 = 0.75  # paper: H = 0.75 m
MU = 0.8
X = 0.5 * MU * Y0  # eq (11): 0.3 m
T_MIN = 0.3
TC = math.sqrt(Y0 / G)
D1 = 0.32 * G * X**2 / Y0  # eq (37)
D2 = 0.78 * G * X**2 / Y0  # eq (40)


def e3(x: float, xd: float, y0: float = Y0, g: float = G) -> float:
    """Eq (3), written out independently of the package."""
    return 0.5 * xd**2 - g / (2.0 * y0) * x**2


def test_constants_and_simple_forms() -> None:
    assert lip.GRAVITY == 9.81
    assert lip.orbit_energy(0.1, 0.5, Y0) == pytest.approx(0.125 - 9.81 / 1.5 * 0.01, rel=1e-15)
    assert lip.orbit_energy(0.1, 0.5, Y0, g=1.62) == pytest.approx(0.125 - 1.62 / 1.5 * 0.01)
    assert lip.step_trigger(MU, Y0) == pytest.approx(0.3)
    assert lip.step_trigger(MU, Y0, ratio=0.25) == pytest.approx(0.15)
    assert lip.time_constant(Y0, G) == pytest.approx(math.sqrt(0.75 / 9.81))
    assert lip.time_constant(Y0, g=1.62) == pytest.approx(math.sqrt(0.75 / 1.62))


@pytest.mark.parametrize("x0,xd0", [(-0.3, 1.2), (0.0, 0.0), (0.05, 0.0), (-0.2, 0.3), (0.1, -2)])
def test_energy_conserved_along_lip_state(x0: float, xd0: float) -> None:
    t = np.linspace(-0.5, 1.0, 401)
    x, xd = lip.lip_state(x0, xd0, t, Y0)
    e = np.array([lip.orbit_energy(float(a), float(b), Y0) for a, b in zip(x, xd)])
    np.testing.assert_allclose(e, e3(x0, xd0), rtol=1e-9, atol=1e-14)
    assert np.ptp(x) > 0.01 or x0 == xd0 == 0.0  # the state really moves


def test_lip_state_solves_eq2() -> None:
    x0, xd0 = -0.25, 0.9
    t = np.linspace(0.0, 0.6, 61)
    x, xd = lip.lip_state(x0, xd0, t, Y0)
    # initial conditions
    assert x[0] == pytest.approx(x0) and xd[0] == pytest.approx(xd0)
    # exponential form x = A e^{t/Tc} + B e^{-t/Tc}
    a = 0.5 * (x0 + TC * xd0)
    b = 0.5 * (x0 - TC * xd0)
    np.testing.assert_allclose(x, a * np.exp(t / TC) + b * np.exp(-t / TC), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(xd, (a * np.exp(t / TC) - b * np.exp(-t / TC)) / TC, rtol=1e-12)
    # xddot = g x / y0 (eq 2), by finite difference of xdot in time
    dt = 1e-6
    xp = lip.lip_state(x0, xd0, t + dt, Y0)[1]
    xm = lip.lip_state(x0, xd0, t - dt, Y0)[1]
    np.testing.assert_allclose((xp - xm) / (2 * dt), G / Y0 * x, rtol=1e-6, atol=1e-8)


def test_lip_state_scalar_and_g() -> None:
    x, xd = lip.lip_state(0.1, 0.2, 0.3, Y0, g=3.0)
    tc = math.sqrt(Y0 / 3.0)
    assert np.ndim(x) == 0 and np.ndim(xd) == 0
    assert float(x) == pytest.approx(0.1 * math.cosh(0.3 / tc) + tc * 0.2 * math.sinh(0.3 / tc))
    assert float(xd) == pytest.approx(0.1 / tc * math.sinh(0.3 / tc) + 0.2 * math.cosh(0.3 / tc))
    assert lip.lip_state(0.1, 0.2, np.zeros((3, 2)), Y0)[0].shape == (3, 2)


@pytest.mark.parametrize("xdot_c", [0.9, 1.3, 2.0])
@pytest.mark.parametrize("L", [0.18, 0.3, 0.41, 0.48])
def test_energy_change_eq6_matches_eq4_eq5(xdot_c: float, L: float) -> None:
    e_minus = 0.5 * xdot_c**2 - G / (2 * Y0) * X**2  # eq (4)
    e_plus = 0.5 * xdot_c**2 - G / (2 * Y0) * L**2  # eq (5)
    assert lip.energy_change(X, L, Y0) == pytest.approx(e_plus - e_minus, rel=1e-12, abs=1e-15)
    # sign rule below eq (6)
    if L < X:
        assert lip.energy_change(X, L, Y0) > 0
    elif L > X:
        assert lip.energy_change(X, L, Y0) < 0


def test_energy_change_g_keyword() -> None:
    assert lip.energy_change(0.3, 0.2, 0.75, g=2.0) == pytest.approx(2.0 / 1.5 * (0.09 - 0.04))


def test_foot_placement_bounds_and_cases() -> None:
    n_case = [0, 0, 0]
    for xdot_c in np.linspace(0.0, 4.0, 81):
        e_minus = 0.5 * xdot_c**2 - G / (2 * Y0) * X**2  # eq (4)
        for e_des in np.linspace(-0.4, 3.0, 69):
            L = lip.foot_placement(xdot_c, X, e_des, Y0)
            assert 0.6 * X - 1e-15 <= L <= 1.6 * X + 1e-15  # eq (44)
            assert L <= 0.8 * MU * Y0 + 1e-15  # eq (44) right-hand side
            assert L == pytest.approx(lip.foot_placement_from_energy(e_minus, X, e_des, Y0))
            # E_a of eq (15) from 0.5 xdot(x=0)^2 = E^- (eq 13)
            half_xd0_sq = e_minus
            e_a = 2 * Y0 / G * (half_xd0_sq + G / (2 * Y0) * X**2 - e_des)
            assert lip.ea(e_minus, X, e_des, Y0) == pytest.approx(e_a, rel=1e-12, abs=1e-14)
            if e_a <= 0 or math.sqrt(e_a) <= 0.6 * X:
                assert L == pytest.approx(0.6 * X, rel=1e-15)
                n_case[0] += 1
            elif math.sqrt(e_a) >= 1.6 * X:
                assert L == pytest.approx(1.6 * X, rel=1e-15)
                n_case[1] += 1
            else:
                assert L == pytest.approx(math.sqrt(e_a), rel=1e-14)
                e_plus = 0.5 * xdot_c**2 - G / (2 * Y0) * L**2  # eq (5)
                assert e_plus == pytest.approx(e_des, rel=0, abs=1e-12)  # eqs (14), (43)
                n_case[2] += 1
    assert min(n_case) > 100  # the grid exercises all three cases of eq (18)


def test_foot_placement_custom_clamps_and_steady_state() -> None:
    # current energy equal to desired -> L_des = X (appendix A, after eq 43)
    for e in (0.0, 0.2, 0.5):
        assert lip.foot_placement_from_energy(e, X, e, Y0) == pytest.approx(X, rel=1e-14)
    assert lip.foot_placement_from_energy(-5.0, X, 0.5, Y0, lo=0.5, hi=2.0) == pytest.approx(0.15)
    assert lip.foot_placement_from_energy(50.0, X, 0.0, Y0, lo=0.5, hi=2.0) == pytest.approx(0.6)
    # g keyword is used: with g -> larger, E_a = 2 y0/g (E- - E_des) + X^2 changes
    assert lip.ea(0.3, X, 0.2, Y0, g=2.0) == pytest.approx(2 * Y0 / 2.0 * 0.1 + X**2)


def test_e_max_and_xdot_max_appendix_b() -> None:
    xd = lip.xdot_max(X, T_MIN, Y0, G)
    ex = math.exp(T_MIN / TC)
    assert xd == pytest.approx((ex + 1) * X / ((ex - 1) * TC), rel=1e-14)  # eq (48)
    em = lip.e_max(X, T_MIN, Y0)
    assert em == pytest.approx(2 * G * X**2 * ex / (Y0 * (ex - 1) ** 2), rel=1e-14)  # eq (12)
    assert em == pytest.approx(e3(X, xd), rel=1e-12)  # eq (49) from eq (3)
    assert em == pytest.approx(e3(-X, xd), rel=1e-12)
    # LIP from (-X, xd) reaches (X, xd) after exactly T_min (eq 47)
    x1, xd1 = lip.lip_state(-X, xd, T_MIN, Y0)
    assert float(x1) == pytest.approx(X, rel=1e-12)
    assert float(xd1) == pytest.approx(xd, rel=1e-12)
    assert lip.transit_time(-X, xd, X, xd, Y0) == pytest.approx(T_MIN, rel=1e-12)
    # a faster hip crosses in less time than T_min
    assert lip.transit_time(-X, 1.1 * xd, X, 1.1 * xd, Y0) < T_MIN


@pytest.mark.parametrize("x0,xd0", [(-0.3, 1.2), (0.05, 0.1), (-0.2, 0.4), (0.0, 0.7)])
@pytest.mark.parametrize("t", [-0.2, 0.05, 0.3, 0.7])
def test_transit_time_agrees_with_lip_state(x0: float, xd0: float, t: float) -> None:
    x1, xd1 = lip.lip_state(x0, xd0, t, Y0)
    assert lip.transit_time(x0, xd0, float(x1), float(xd1), Y0) == pytest.approx(t, abs=1e-10)


def test_transit_time_errors() -> None:
    with pytest.raises(ValueError, match="orbit energ"):
        lip.transit_time(-0.3, 1.0, 0.3, 1.1, Y0)
    # same orbit energy, but x + Tc xdot has opposite signs: not on one trajectory
    with pytest.raises(ValueError, match="log argument"):
        lip.transit_time(0.1, 1.0, -0.1, -1.0, Y0)
    # x0 + Tc xdot0 = 0 (on the converging eigen-direction): undefined
    with pytest.raises(ValueError, match="log argument"):
        lip.transit_time(0.1, -0.1 / TC, 0.05, -0.05 / TC, Y0)


def test_step_to_step_eq4_eq5() -> None:
    for e in (-0.3, 0.0, 0.4, 1.2):
        for e_des in (0.0, 0.5):
            L, e_plus = lip.step_to_step(e, X, e_des, Y0)
            xdot_c = math.sqrt(2 * e + G / Y0 * X**2)  # eq (4)
            assert L == pytest.approx(lip.foot_placement(xdot_c, X, e_des, Y0))
            assert e_plus == pytest.approx(0.5 * xdot_c**2 - G / (2 * Y0) * L**2, abs=1e-12)
    with pytest.raises(ValueError):
        lip.step_to_step(-G / (2 * Y0) * X**2 - 0.01, X, 0.0, Y0)


@pytest.mark.parametrize("e_des", [0.0, 0.25, 0.5, 1.0])
def test_theorem1_convergence_with_case_bounds(e_des: float) -> None:
    em = lip.e_max(X, T_MIN, Y0)
    assert em > 1.0
    e_min = -G / (2 * Y0) * X**2  # lowest energy with which the hip is at x = X
    n_case = [0, 0, 0]
    for e0 in np.linspace(e_min, em, 97):
        n = 40
        es = lip.simulate_steps(float(e0), X, e_des, Y0, n)
        assert es.shape == (n + 1,) and es[0] == e0
        hit = np.flatnonzero(np.abs(es - e_des) < 1e-9)
        assert hit.size, f"no convergence from E0={e0}"
        k_conv = int(hit[0])
        # finitely many steps, bounded by the constant per-step changes (37), (40)
        bound = math.ceil(max(e_des - e0, 0) / D1) + math.ceil(max(e0 - e_des, 0) / D2) + 1
        assert k_conv <= bound
        np.testing.assert_allclose(es[k_conv:], e_des, rtol=0, atol=1e-9)  # stays there
        for k in range(k_conv):
            e, e_next = es[k], es[k + 1]
            de = e_next - e
            if e_des - e > D1 + 1e-12:  # case 1 strictly: sqrt(E_a) < 0.6 X
                assert de == pytest.approx(D1, rel=1e-9)  # eq (37)
                n_case[0] += 1
            elif e - e_des > D2 + 1e-12:  # case 2 strictly: sqrt(E_a) > 1.6 X
                assert de == pytest.approx(-D2, rel=1e-9)  # eq (40)
                n_case[1] += 1
            elif abs(e_des - e - D1) > 1e-12 and abs(e - e_des - D2) > 1e-12:
                assert e_next == pytest.approx(e_des, abs=1e-12)  # case 3, eq (43)
                n_case[2] += 1
            # monotone approach, no overshoot (eqs 38, 41), up to round-off on landing
            assert (e_des - e_next) * np.sign(e_des - e) >= -1e-12
            assert abs(e_des - e_next) < abs(e_des - e)
        # eqs (38)/(39) and (41)/(42): the state just before the final step
        if k_conv >= 1:
            e_last = es[k_conv - 1]
            sq = math.sqrt(2 * Y0 / G * (e_last - e_des) + X**2)
            if e_last < e_des:
                assert 0 <= e_des - e_last <= D1 + 1e-12
                assert 0.6 * X - 1e-12 <= sq <= X + 1e-12
            else:
                assert -D2 - 1e-12 <= e_des - e_last <= 0
                assert X - 1e-12 <= sq <= 1.6 * X + 1e-12
    assert n_case[0] + n_case[1] > 0 and n_case[2] > 0


def test_simulate_steps_known_sequence() -> None:
    # starting D1 * 2.5 below E_des: two case-1 steps of +D1, then one case-3 step
    e_des = 0.5
    es = lip.simulate_steps(e_des - 2.5 * D1, X, e_des, Y0, 4)
    np.testing.assert_allclose(
        es, [e_des - 2.5 * D1, e_des - 1.5 * D1, e_des - 0.5 * D1, e_des, e_des], atol=1e-12
    )
    es = lip.simulate_steps(e_des + 2.5 * D2, X, e_des, Y0, 4)
    np.testing.assert_allclose(
        es, [e_des + 2.5 * D2, e_des + 1.5 * D2, e_des + 0.5 * D2, e_des, e_des], atol=1e-12
    )


# --- catch step (completion) ------------------------------------------------------------------


@pytest.mark.parametrize("x,xd", [(-0.1, 0.2), (-0.05, -0.1), (0.05, -0.5), (-0.2, 0.5)])
def test_capture_point_sign_says_where_the_lip_ends_up(x: float, xd: float) -> None:
    """xi = x + Tc xdot < 0: the point mass ends moving backward, xi > 0: forward."""
    xi = lip.capture_point(x, xd, Y0)
    assert xi == pytest.approx(x + TC * xd)
    xs, xds = lip.lip_state(x, xd, np.array([3.0]), Y0)
    assert np.sign(xds[0]) == np.sign(xi) and np.sign(xs[0]) == np.sign(xi)
    # xi_dot = xi / Tc (eq 2)
    dt = 1e-6
    a, b = lip.lip_state(x, xd, dt, Y0)
    assert (lip.capture_point(float(a), float(b), Y0) - xi) / dt == pytest.approx(xi / TC, rel=1e-4)


@pytest.mark.parametrize("x,xd,tau", [(-0.1, 0.2, 0.0), (-0.08, -0.1, 0.2), (0.03, -0.4, 0.1)])
def test_catch_foothold_gives_the_target_energy_and_the_point_turns(x, xd, tau) -> None:
    e_c, l_max = -0.05, 1.0
    p, l_b = lip.catch_foothold(x, xd, tau, e_c, l_max, Y0)
    xt, xdt = (float(v) for v in lip.lip_state(x, xd, tau, Y0))
    assert p == pytest.approx(xt - l_b)
    # about the new foot the point is L_b ahead with the touchdown velocity: energy e_c (eq 3)
    assert e3(xt - p, xdt) == pytest.approx(e_c, abs=1e-12)
    assert lip.capture_point(xt - p, xdt, Y0) > 0.0  # it walks forward again
    # ... turning (or, moving forward already, staying) ahead of the foot at sqrt(-2 y0 e_c/g)
    t = np.linspace(0.0, 2.0, 2001)
    xs, _ = lip.lip_state(xt - p, xdt, t, Y0)
    assert xs.min() == pytest.approx(
        math.sqrt(-2.0 * Y0 * e_c / G) if xdt < 0 else xt - p, rel=1e-3
    )


def test_catch_foothold_is_bounded_by_the_longest_step() -> None:
    p, l_b = lip.catch_foothold(-0.1, -1.5, 0.0, -0.05, 0.2, Y0)
    assert l_b == 0.2 and p == pytest.approx(-0.3)
    assert e3(0.2, -1.5) > -0.05  # the bound leaves more energy than the target


def test_plan_step_moves_the_trigger_closer_only_when_asked():
    """lip.plan_step: without the adaptive trigger (None, the paper) the trigger is X and L_des
    eq (15) clamped by eq (18); with it, an energy the longest step hi X cannot bring down moves
    the trigger to sqrt((hi X)^2 - 2 z0/g (E - E_t)), where that longest step lands the target
    exactly, but no closer than trigger_min X nor than 2 cm ahead of the point."""
    m = lip.LipModel("com", z0=0.61, X=0.2, lo=0.6, hi=1.1, mu=0.4)
    a = 2 * 0.61 / lip.GRAVITY * (0.6 - 0.5)
    assert a + 0.2**2 > (1.1 * 0.2) ** 2  # beyond the longest step
    assert lip.plan_step(0.6, 0.0, 0.5, m) == (0.2, pytest.approx(1.1 * 0.2, rel=1e-15))
    x_step, l_des = lip.plan_step(0.6, 0.0, 0.5, m, trigger_min=0.6)
    assert x_step == pytest.approx(math.sqrt((1.1 * 0.2) ** 2 - a), rel=1e-12)
    assert l_des == pytest.approx(1.1 * 0.2, rel=1e-12)
    assert lip.plan_step(5.0, 0.0, 0.5, m, trigger_min=0.6)[0] == pytest.approx(0.6 * 0.2)
    assert lip.plan_step(5.0, 0.15, 0.5, m, trigger_min=0.6)[0] == pytest.approx(0.17)
    # within reach of the longest step, nothing moves: eq (15)
    x_step, l_des = lip.plan_step(0.52, 0.0, 0.5, m, trigger_min=0.6)
    assert x_step == 0.2
    assert l_des == pytest.approx(math.sqrt(2 * 0.61 / lip.GRAVITY * 0.02 + 0.04), rel=1e-12)


@pytest.mark.parametrize("t, v0", [(0.1, 0.0), (0.2, 1.5), (0.15, -0.5), (0.02, 2.0)])
def test_reach_distance_is_the_farthest_stop_of_a_bang_bang_point(t, v0):
    """reach_distance: numerically, the farthest point a double integrator |a| <= a_max at v0
    can be at rest at within t -- the best switch time of accelerate-then-brake found by a
    scan of 20001 switch times; when it cannot stop in t, its stopping distance."""
    a = 50.0
    if v0 > a * t:
        assert lip.reach_distance(t, v0, a) == pytest.approx(v0 * v0 / (2 * a), rel=1e-12)
        return
    best = -math.inf
    for ts in np.linspace(0.0, t, 20001):
        # accelerate for ts, then brake until at rest (must be by t)
        v1 = v0 + a * ts
        t_stop = ts + v1 / a
        if t_stop > t + 1e-12:
            continue
        d = v0 * ts + 0.5 * a * ts * ts + 0.5 * v1 * v1 / a
        best = max(best, d)
    # the scan's switch-time step t / 20000 moves d by at most 2 v1 t / 20000 (< 1e-4 m here)
    assert lip.reach_distance(t, v0, a) == pytest.approx(best, abs=1e-4)
    assert lip.reach_distance(t, v0, a) >= best - 1e-12
    if v0 == 0.0:
        assert lip.reach_distance(t, 0.0, a) == pytest.approx(a * t * t / 4, rel=1e-12)


@pytest.mark.parametrize("x0, xd0, x1", [(-0.1, 0.8, 0.15), (0.02, 0.3, 0.2), (-0.2, 1.5, -0.1)])
def test_time_to_reach_lands_the_lip_on_x1(x0, xd0, x1):
    """time_to_reach: the closed-form LIP (lip_state) is at x1 at that time, and short of it a
    little before."""
    y0 = 0.61
    t = lip.time_to_reach(x0, xd0, x1, y0)
    assert 0.0 < t < math.inf
    x, _ = lip.lip_state(x0, xd0, t, y0)
    assert float(x) == pytest.approx(x1, abs=1e-12)
    assert float(lip.lip_state(x0, xd0, 0.99 * t, y0)[0]) < x1


def test_time_to_reach_is_inf_when_the_lip_turns_back_first():
    """E < 0 about the foot: the LIP stops short of x = 0 and falls back, so x1 = 0.1 is never
    reached."""
    assert lip.orbit_energy(-0.2, 0.3, 0.61) < 0
    assert lip.time_to_reach(-0.2, 0.3, 0.1, 0.61) == math.inf
