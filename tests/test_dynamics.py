"""Pinned-stance dynamics (lipwalk_drake.dynamics) against the floating plant and finite
differences."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from lipwalk_drake import model
from lipwalk_drake.dynamics import PAPER_TO_PLANT, UNACTUATED, PinnedStanceDynamics


@pytest.fixture(scope="module")
def plant() -> MultibodyPlant:
    p = MultibodyPlant(0.0)
    parser = Parser(p)
    parser.package_map().AddPackageXml(str(model.models_dir() / "package.xml"))
    parser.AddModels(url=model.MODEL_URL)
    p.Finalize()
    return p


@pytest.fixture(scope="module")
def dyn(plant) -> PinnedStanceDynamics:
    return PinnedStanceDynamics(plant)


def _foot_jacobian(plant, ctx, stance: int) -> np.ndarray:
    """(3, 7) world translational Jacobian of the stance foot point (shank tip) w.r.t. v."""
    foot = plant.GetBodyByName(model.SHANK_BODIES[stance]).body_frame()
    return plant.CalcJacobianTranslationalVelocity(
        ctx,
        JacobianWrtVariable.kV,
        foot,
        np.array([[0.0], [0.0], [-0.4]]),
        plant.world_frame(),
        plant.world_frame(),
    )


def _random_state(rng: np.random.Generator, stance: int, dyn: PinnedStanceDynamics):
    q_e = np.array([0.7, -0.35, -0.48, 0.95, 0.0]) + rng.uniform(-0.3, 0.3, 5)
    qd_e = rng.uniform(-2.0, 2.0, 5)
    q = dyn.plant_positions(q_e, stance, np.array([0.3, 0.01]))
    return q, q_e, qd_e


def _constrained_v(dyn, q, qd_e, stance):
    t = dyn.compute(q, np.zeros(7), stance, dynamics=False)
    return t.T @ qd_e


@pytest.mark.parametrize("stance", [model.RIGHT, model.LEFT])
def test_kinetic_energy_and_task_match_floating_plant(plant, dyn, stance):
    rng = np.random.default_rng(1 + stance)  # fixed seed: deterministic test
    ctx = plant.CreateDefaultContext()
    for _ in range(5):
        q, q_e, qd_e = _random_state(rng, stance, dyn)
        v = _constrained_v(dyn, q, qd_e, stance)
        # The constrained velocity keeps the stance foot still.
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        J = _foot_jacobian(plant, ctx, stance)
        assert np.allclose(J @ v, 0.0, atol=1e-12)
        ke_float = plant.CalcKineticEnergy(ctx)
        t = dyn.compute(q, v, stance)
        ke_pinned = 0.5 * qd_e @ t.M @ qd_e
        assert ke_pinned == pytest.approx(ke_float, rel=1e-10, abs=1e-12)
        # Task positions against closed-form kinematics of model.py.
        feet = model.foot_points(q)
        expect = [
            q[model.Q_PITCH],
            q[model.Q_Z] - feet[stance, 1],
            feet[1 - stance, 0] - feet[stance, 0],
            feet[1 - stance, 1] - feet[stance, 1],
        ]
        assert np.allclose(t.P, expect, atol=1e-12)
        # Gravity: G = dV/dq_e with V the potential energy of the floating plant.
        eps = 1e-6
        G_fd = np.empty(5)
        for i in range(5):
            d = np.zeros(5)
            d[i] = eps
            qp = dyn.plant_positions(q_e + d, stance, np.array([0.3, 0.01]))
            qm = dyn.plant_positions(q_e - d, stance, np.array([0.3, 0.01]))
            plant.SetPositions(ctx, qp)
            vp = plant.CalcPotentialEnergy(ctx)
            plant.SetPositions(ctx, qm)
            vm = plant.CalcPotentialEnergy(ctx)
            G_fd[i] = (vp - vm) / (2 * eps)
        assert np.allclose(t.G, G_fd, atol=1e-5)


@pytest.mark.parametrize("stance", [model.RIGHT, model.LEFT])
def test_table2_task_position(dyn, stance):
    q = model.table2_positions()
    if stance == model.LEFT:  # mirror the legs so the left leg stands as the right did
        q[[model.Q_RHIP, model.Q_LHIP]] = q[[model.Q_LHIP, model.Q_RHIP]]
        q[[model.Q_RKNEE, model.Q_LKNEE]] = q[[model.Q_LKNEE, model.Q_RKNEE]]
    P = dyn.task_position(q, stance)
    assert np.allclose(P, [0.0, 0.75, 0.0, 0.04], atol=1e-4)


@pytest.mark.parametrize("stance", [model.RIGHT, model.LEFT])
def test_jacobian_and_jdot_qdot_against_finite_differences(dyn, stance):
    rng = np.random.default_rng(7 + stance)
    foot = np.array([0.3, 0.01])
    for _ in range(5):
        q, q_e, qd_e = _random_state(rng, stance, dyn)
        v = np.zeros(7)
        v[PAPER_TO_PLANT] = qd_e
        t = dyn.compute(q, v, stance)
        J, Jdv = t.J.copy(), t.Jdv.copy()
        eps = 1e-6
        J_fd = np.empty((4, 5))
        for i in range(5):
            d = np.zeros(5)
            d[i] = eps
            fp = dyn.task_position(dyn.plant_positions(q_e + d, stance, foot), stance)
            fm = dyn.task_position(dyn.plant_positions(q_e - d, stance, foot), stance)
            J_fd[:, i] = (fp - fm) / (2 * eps)
        assert np.allclose(J, J_fd, atol=1e-7)
        # d/dt (J qd) along q_e(t) = q_e + t qd_e, qd_e constant: equals Jdot qd.
        h = 1e-5
        vp = v.copy()
        tp = dyn.compute(
            dyn.plant_positions(q_e + h * qd_e, stance, foot), vp, stance, dynamics=False
        )
        Pd_p = tp.J @ qd_e
        tm = dyn.compute(
            dyn.plant_positions(q_e - h * qd_e, stance, foot), vp, stance, dynamics=False
        )
        Pd_m = tm.J @ qd_e
        assert np.allclose(Jdv, (Pd_p - Pd_m) / (2 * h), atol=1e-5)


def test_pinned_dynamics_match_floating_plant_with_constraint(plant, dyn):
    """M_e qdd + C_e qd + G_e = S^T tau reproduces the floating plant's joint accelerations."""
    rng = np.random.default_rng(3)
    stance = model.RIGHT
    q, q_e, qd_e = _random_state(rng, stance, dyn)
    v = _constrained_v(dyn, q, qd_e, stance)
    t = dyn.compute(q, v, stance)
    tau_paper = rng.uniform(-20, 20, 4)
    rhs = np.append(tau_paper, 0.0) - t.Cv - t.G
    qdd = np.linalg.solve(t.M, rhs)  # test only: the controller never inverts M
    lam = dyn.ground_force(t, qdd)
    # Floating plant: M vdot + Cv - tau_g = B tau + J_st^T lambda at vdot = T qdd + Tdot qd.
    vdot = t.T @ qdd + t.Tdv
    lhs = t.M_full @ vdot + t.Cv_full - t.tau_g_full
    ctx = dyn.context
    J_st = _foot_jacobian(plant, ctx, stance)[0::2]
    B = plant.MakeActuationMatrix()
    tau_act = tau_paper[[1, 0, 2, 3]]
    assert np.allclose(lhs, B @ tau_act + J_st.T @ lam, atol=1e-8)
    assert UNACTUATED == 4
