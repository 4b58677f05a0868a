"""The compiled control law (lipwalk_drake.control.law) against the physics it must satisfy.

The pinned terms are tested against Drake in test_planar.py; here the law's output is checked
against those terms with numpy's linear algebra: the commanded task acceleration is the one
the torques produce, the unactuated row balances, the ground force is Newton's, and the swing
scale beta stops exactly at the limit it names.
"""

from __future__ import annotations

import numpy as np
import pytest

from lipwalk_drake import planar
from lipwalk_drake.control import law

KP, KD = 400.0, 40.0


def _state(rng: np.random.Generator) -> np.ndarray:
    """A walking-like posture: knees bent, hips apart, moderate rates."""
    q = np.zeros(7)
    q[2] = rng.uniform(-0.2, 0.2)  # pitch
    q[3], q[4] = rng.uniform(-0.5, 0.5), rng.uniform(-1.2, -0.3)  # right hip, knee
    q[5], q[6] = rng.uniform(-0.5, 0.5), rng.uniform(-1.2, -0.3)  # left hip, knee
    v = rng.uniform(-1.5, 1.5, 7)
    return np.concatenate([q, v])


def _call(x, tgt, *, lim=1e9, mu=np.nan, feasibility=law.FEAS_BETA, null_space=1, forces=None):
    prm = np.zeros(law.PRM_SIZE)
    prm[law.P_KP : law.P_KP + 4] = KP
    prm[law.P_KD : law.P_KD + 4] = KD
    prm[law.P_LIM], prm[law.P_MU], prm[law.P_TRANSFER] = lim, mu, 0.03
    flags = np.zeros(law.FLAGS_SIZE, dtype=np.int64)
    flags[law.F_FEASIBILITY] = feasibility
    flags[law.F_NULL] = null_space
    flags[law.F_TORQUE] = 1
    flags[law.F_ORDER : law.F_ORDER + 4] = [1, 0, 2, 3]
    out = np.zeros(law.OUT_SIZE)
    has = forces is not None
    f = np.asarray(forces if has else np.zeros(4), dtype=float)
    code = law.completed_law(x, 0, -1.0, 0.0, 1.0, tgt, f, has, np.full(8, np.nan), prm, flags, out)
    return code, out


def _targets(rng: np.random.Generator) -> np.ndarray:
    tgt = np.zeros(26)
    tgt[0:4] = rng.normal(0.0, 0.05, 4) + [0.0, 0.8, 0.1, 0.05]
    tgt[4:8] = rng.normal(0.0, 0.2, 4)
    tgt[8:12] = rng.normal(0.0, 0.5, 4)
    return tgt


def test_the_torques_produce_the_commanded_task_acceleration():
    """Without limits: M qdd + h = tau has J qdd = cmd (eq 33's task), the unactuated row's
    residual is zero (null-space completion), and lambda = LF qdd + lf0."""
    rng = np.random.default_rng(21)
    for _ in range(40):
        x, tgt = _state(rng), _targets(rng)
        code, out = _call(x, tgt)
        assert code == law.DONE
        t = planar.pinned_terms(x[:7], x[7:], 0)
        M, h, J = np.array(t.M), np.array(t.h), np.array(t.J)
        tau = out[law.O_TAU : law.O_TAU + 5]
        qdd = np.linalg.solve(M, tau - h)
        e = np.array(t.P) - tgt[0:4]
        ed = J @ np.array(t.qd) - tgt[4:8]
        cmd = tgt[8:12] - KP * e - KD * ed - np.array(t.Jdv)
        np.testing.assert_allclose(J @ qdd, cmd, rtol=1e-8, atol=1e-8)
        assert abs(tau[4]) <= 1e-8 * (1.0 + np.abs(tau).max())
        lam = np.array(t.LF) @ qdd + np.array(t.lf0)
        np.testing.assert_allclose(out[law.O_LAM : law.O_LAM + 2], lam, rtol=1e-9, atol=1e-8)
        assert out[law.O_BETA] == 1.0
        # the outputs: saturated (not here) torques in plant order, then the diagnostics
        np.testing.assert_array_equal(out[law.O_ACT : law.O_ACT + 4], tau[[1, 0, 2, 3]])
        assert out[law.O_DIAG + 3] == tau[4]


def _swing_free(x: np.ndarray, tgt: np.ndarray) -> np.ndarray:
    """The unlimited law's result with the swing-x row's command at zero (beta = 0)."""
    t = planar.pinned_terms(x[:7], x[7:], 0)
    J = np.array(t.J)
    tgt0 = tgt.copy()
    e2 = t.P[2] - tgt[2]
    ed2 = J[2] @ np.array(t.qd) - tgt[6]
    tgt0[10] = KP * e2 + KD * ed2 + t.Jdv[2]  # cmd_2 = 0
    return _call(x, tgt0)[1]


def test_beta_stops_at_the_torque_limit():
    """A limit the swing-free torques meet and the full command breaks: beta in (0, 1) puts
    one torque exactly at the limit and none beyond it."""
    rng = np.random.default_rng(22)
    found = 0
    for _ in range(80):
        x, tgt = _state(rng), _targets(rng)
        tgt[10] += rng.choice([-1.0, 1.0]) * 40.0  # a hard swing-x command
        full = np.abs(_call(x, tgt)[1][law.O_TAU : law.O_TAU + 4]).max()
        free = np.abs(_swing_free(x, tgt)[law.O_TAU : law.O_TAU + 4]).max()
        if not free < full:
            continue
        lim = 0.5 * (free + full)
        code, out = _call(x, tgt, lim=lim)
        assert code == law.DONE
        beta = out[law.O_BETA]
        assert 0.0 < beta < 1.0
        found += 1
        tau = np.abs(out[law.O_TAU : law.O_TAU + 4]).max()
        assert tau == pytest.approx(lim, rel=1e-9)
    assert found >= 10


def test_beta_stops_at_the_friction_cone():
    """The same for the cone: |Fx| = mu Fz exactly at the returned beta."""
    rng = np.random.default_rng(23)
    found = 0
    for _ in range(80):
        x, tgt = _state(rng), _targets(rng)
        tgt[10] += rng.choice([-1.0, 1.0]) * 40.0
        fx1, fz1 = _call(x, tgt)[1][law.O_LAM : law.O_LAM + 2]
        fx0, fz0 = _swing_free(x, tgt)[law.O_LAM : law.O_LAM + 2]
        if fz0 <= 0.0 or fz1 <= 0.0 or not abs(fx0) / fz0 < abs(fx1) / fz1:
            continue
        mu = 0.5 * (abs(fx0) / fz0 + abs(fx1) / fz1)
        code, out = _call(x, tgt, mu=mu)
        assert code == law.DONE
        assert 0.0 < out[law.O_BETA] < 1.0
        found += 1
        fx, fz = out[law.O_LAM : law.O_LAM + 2]
        assert abs(fx) == pytest.approx(mu * fz, rel=1e-9)
    assert found >= 10


def test_qp_codes_hand_back_the_jacobian_and_the_command():
    rng = np.random.default_rng(24)
    x, tgt = _state(rng), _targets(rng)
    code, out = _call(x, tgt, feasibility=law.FEAS_QP)
    assert code == law.QP_ALWAYS
    t = planar.pinned_terms(x[:7], x[7:], 0)
    np.testing.assert_array_equal(out[law.O_J : law.O_J + 20].reshape(4, 5), np.array(t.J))
    # every torque beyond a tiny limit, whatever beta: the QP is asked for
    code, out = _call(x, tgt, lim=1e-6, feasibility=law.FEAS_BETA_QP)
    assert code == law.QP_BETA


def test_a_singular_task_jacobian_raises():
    x = np.zeros(14)  # straight legs, zero rates: the hip-height row loses rank with the knee
    x[4] = x[6] = 0.0
    tgt = np.zeros(26)
    tgt[12:16] = [0.0, 0.0, 0.0, 0.0]
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        # J rows: theta, hip height (zero at straight legs), swing x, swing y
        _call(x, tgt, null_space=0)


def test_the_normal_force_lookahead_bounds_fz_along_its_last_change():
    """Fz bound = min(Fz, Fz + (Fz - Fz_prev) * lookahead/dt): falling, it is extrapolated;
    rising, the measured value; no earlier sample (NaN), the measured value."""
    rng = np.random.default_rng(25)
    x, tgt = _state(rng), _targets(rng)
    prm = np.zeros(law.PRM_SIZE)
    prm[law.P_KP : law.P_KP + 4], prm[law.P_KD : law.P_KD + 4] = KP, KD
    prm[law.P_LIM], prm[law.P_MU], prm[law.P_TRANSFER], prm[law.P_AHEAD] = 1e9, 0.4, 0.03, 2.0
    flags = np.zeros(law.FLAGS_SIZE, dtype=np.int64)
    flags[law.F_FZ_RATE] = flags[law.F_NULL] = flags[law.F_TORQUE] = 1
    flags[law.F_ORDER : law.F_ORDER + 4] = [1, 0, 2, 3]
    forces = np.array([5.0, 300.0, 0.0, 0.0])  # right foot (stance 0) carries 300 N
    for fz_prev, bound in ((320.0, 260.0), (280.0, 300.0), (np.nan, 300.0)):
        out = np.zeros(law.OUT_SIZE)
        prev = np.array([5.0, fz_prev, 0.0, 0.0])
        law.completed_law(x, 0, -1.0, 0.0, 1.0, tgt, forces, True, prev, prm, flags, out)
        assert out[law.O_FZ] == bound


def test_warm_up_compiles_what_the_controller_calls():
    """law.warm_up (called when the walking diagram is built) compiles the argument types the
    controller passes: a run adds no signature (no second compilation inside the first step)."""
    from lipwalk_drake.scenario import load_scenario
    from lipwalk_drake.simulate import run

    law.warm_up()
    before = set(law.completed_law.signatures), set(planar.com_momentum_x.signatures)
    run(load_scenario("paper_edes05", ["output.meshcat=false", "duration=0.05"]), progress=False)
    after = set(law.completed_law.signatures), set(planar.com_momentum_x.signatures)
    assert after == before
