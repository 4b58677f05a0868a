"""The closed-form pinned terms (lipwalk_drake.planar) against Drake's (lipwalk_drake.dynamics),
and the controller's small float linear algebra against numpy."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from lipwalk_drake import model, planar
from lipwalk_drake.control.small_linalg import chol4_factor, null5, solve4
from lipwalk_drake.dynamics import PinnedStanceDynamics

#: Drake and the closed form agree to rounding: relative to the size of each quantity.
RTOL = 1e-12


@pytest.fixture(scope="module")
def plant(plant_and_context) -> MultibodyPlant:
    return plant_and_context[0]


def _close(drake, closed, name: str) -> None:
    a, b = np.asarray(drake, float), np.asarray(closed, float)
    assert a.shape == b.shape, name
    scale = 1.0 + np.max(np.abs(a))
    assert np.max(np.abs(a - b)) <= RTOL * scale, (name, a, b)


@pytest.mark.parametrize("stance", [model.RIGHT, model.LEFT])
def test_closed_form_terms_equal_drakes(plant, stance):
    """M, C qdot + G, the task map and its Jacobian rows, the COM rows and the ground force of
    the closed form equal Drake's at random states far from the gait (angles up to 1.5 rad,
    rates up to 5 rad/s), for either stance."""
    dyn = PinnedStanceDynamics(plant)
    rng = np.random.default_rng(7 + stance)
    W, kV = plant.world_frame(), JacobianWrtVariable.kV
    for _ in range(25):
        q, v = rng.uniform(-1.5, 1.5, 7), rng.uniform(-5.0, 5.0, 7)
        t = dyn.compute(q, v, stance)
        p = planar.pinned_terms(q.tolist(), v.tolist(), stance)
        ctx = dyn.context
        c = plant.CalcCenterOfMassPositionInWorld(ctx)[0::2] - dyn.foot_position(stance)
        Jc = plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, kV, W, W)[0::2]
        bc = plant.CalcBiasCenterOfMassTranslationalAcceleration(ctx, kV, W, W)[0::2]
        qdd = rng.normal(size=5)
        _close(t.M, p.M, "M")
        _close(t.Cv + t.G, p.h, "C qdot + G")
        _close(t.qd, p.qd, "qd")
        _close(t.P, p.P, "P")
        _close(t.J, p.J, "J")
        _close(t.Jdv, p.Jdv, "Jdot qdot")
        _close(t.T[model.Q_X], p.hip_x, "hip x row")
        _close(t.Tdv[model.Q_X], p.hip_x_dv, "hip x bias")
        _close(c, p.com, "COM")
        _close(Jc @ t.T, p.com_J, "COM Jacobian")
        _close(Jc @ t.Tdv + bc, p.com_dv, "COM bias")
        _close(dyn.ground_force(t, qdd), np.array(p.LF) @ qdd + p.lf0, "ground force")


def test_inertia_is_symmetric_positive_definite():
    rng = np.random.default_rng(3)
    for stance in (0, 1):
        M = np.array(planar.pinned_terms(rng.uniform(-2, 2, 7), np.zeros(7), stance).M)
        assert np.array_equal(M, M.T)
        assert np.all(np.linalg.eigvalsh(M) > 0.0)


def test_float_linear_algebra_matches_numpy():
    """The controller's Cholesky solve of J J^T and cofactor null vector, on random 4 x 5."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        J = rng.normal(size=(4, 5))
        r = rng.normal(size=4)
        ok, chol = chol4_factor(J)
        assert ok
        x = solve4(chol, *r.tolist())
        np.testing.assert_allclose(x, np.linalg.solve(J @ J.T, r), rtol=1e-9, atol=1e-12)
        n = np.array(null5(J))
        assert np.linalg.norm(J @ n) <= 1e-12 * np.linalg.norm(n) * np.linalg.norm(J)
        # the cofactor vector's scale: |n| = sqrt(det(J J^T)) (Cauchy-Binet)
        np.testing.assert_allclose(np.linalg.norm(n), np.sqrt(np.linalg.det(J @ J.T)), rtol=1e-9)


def test_a_singular_task_jacobian_has_no_cholesky_factor():
    J = [[1.0, 0.0, 0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0]]
    J.append([0.0, 0.0, 0.0, 1.0, 0.0])
    ok, _ = chol4_factor(np.array(J))
    assert not ok  # the law then raises LinAlgError (tests/test_law.py)


def test_com_and_momentum_equal_drakes(plant):
    """The floating COM, its velocity and the angular momentum about a point (every velocity,
    the base's too) equal Drake's."""
    ctx = plant.CreateDefaultContext()
    rng = np.random.default_rng(5)
    for _ in range(25):
        q, v, p = rng.uniform(-1.5, 1.5, 7), rng.uniform(-4.0, 4.0, 7), rng.uniform(-1, 1, 2)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        c = plant.CalcCenterOfMassPositionInWorld(ctx)[0::2]
        cd = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx)[0::2]
        pt = np.array([p[0], 0.0, p[1]])
        h = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, pt).rotational()[1]
        r = planar.com_momentum(q.tolist(), v.tolist(), p[0], p[1])
        _close([*c, *cd, h], r, "COM, COM velocity, L_y")


def test_a_plant_that_is_not_table1_is_refused():
    """A model with another torso mass is caught by the check the walking diagram runs."""
    from lipwalk_drake.dynamics import check_closed_form

    text = (model.models_dir() / "biped.urdf").read_text()
    assert '<mass value="18.84"/>' in text
    p = MultibodyPlant(0.0)
    parser = Parser(p)
    parser.package_map().AddPackageXml(str(model.models_dir() / "package.xml"))
    parser.AddModelsFromString(
        text.replace('<mass value="18.84"/>', '<mass value="20.0"/>'), "urdf"
    )
    p.Finalize()
    with pytest.raises(ValueError, match="not the Table 1 biped.*inertia M"):
        check_closed_form(p)


def test_the_model_file_passes_the_check(plant):
    from lipwalk_drake.dynamics import check_closed_form

    check_closed_form(plant)
