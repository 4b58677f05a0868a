"""The controller's small active-set QP (transfer_qp / feasibility "qp") against Drake's solver."""

from __future__ import annotations

import numpy as np
from pydrake.solvers import MathematicalProgram, Solve

from lipwalk_drake.control.small_linalg import nearest_feasible


def _reference(A: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray | None:
    prog = MathematicalProgram()
    d = prog.NewContinuousVariables(A.shape[1])
    prog.AddQuadraticCost(np.diag(w), np.zeros(A.shape[1]), d)
    prog.AddLinearConstraint(A, np.full(len(b), -np.inf), b, d)
    result = Solve(prog)
    return result.GetSolution(d) if result.is_success() else None


def test_nearest_feasible_matches_a_general_qp_solver():
    """argmin 0.5 d^T diag(w) d s.t. A d <= b, 4 variables, 2-10 rows: whenever the active set
    returns an answer it is the QP's solution, and it gives up (None) on few problems."""
    rng = np.random.default_rng(0)
    answered = solved = 0
    for _ in range(200):
        m = int(rng.integers(2, 11))
        A, b = rng.normal(size=(m, 4)), rng.normal(size=m) + 0.3
        w = rng.uniform(0.5, 100.0, size=4)
        ref = _reference(A, b, w)
        if ref is None:
            continue
        solved += 1
        ours = nearest_feasible(A, b, w)
        if ours is None:
            continue
        answered += 1
        assert np.all(A @ ours <= b + 1e-7)
        np.testing.assert_allclose(ours, ref, atol=1e-5)
    assert solved > 150
    assert answered >= 0.95 * solved


def test_nearest_feasible_keeps_a_feasible_command():
    A = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0]])
    b = np.array([1.0, 2.0])  # d = 0 satisfies both
    np.testing.assert_array_equal(nearest_feasible(A, b, np.ones(4)), np.zeros(4))


def test_nearest_feasible_single_constraint_closed_form():
    """One violated row a.d <= c (c < 0): d = c W^-1 a / (a^T W^-1 a)."""
    a, c, w = np.array([1.0, 2.0, -1.0, 0.5]), -3.0, np.array([1.0, 4.0, 2.0, 10.0])
    d = nearest_feasible(a[None, :], np.array([c]), w)
    np.testing.assert_allclose(d, c * (a / w) / (a @ (a / w)), rtol=1e-12)
