"""Small dense linear algebra of the controller's tick: compiled kernels, and the QP in numpy.

At the controller's sizes (a 4 x 5 task Jacobian, a 4 x 4 J J^T) each numpy call costs more in
overhead than the arithmetic: the kernels here are compiled (numba, no fast-math: the IEEE
operations in the order written) and called from the compiled control law
(:mod:`lipwalk_drake.control.law`; numba functions are callable from Python too). The one
numpy routine,
:func:`nearest_feasible`, runs only on the rare ticks that need the QP.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Relative size [-] below which a row's beta coefficient is rounding noise, not an effect of
#: the swing command: a swing row commanded ~0 comes out as +1e-29 or -4e-14 N against rows of
#: ~20 N (the first tick, before any contact force is measured), and the sign of that noise
#: must not decide beta.
BETA_NOISE = 1e-12


@numba.njit(cache=True)
def beta_limit(g0, g1) -> float:
    """Largest beta in [0, 1] with g0 + beta g1 <= 0 for every row that holds at beta = 0; a
    row the swing does not move (``g1`` within :data:`BETA_NOISE` of zero, relative to ``g0``)
    does not limit beta. ``g0``, ``g1``: tuples (or arrays) of the same length.

    Compiled (numba); ``min``/``max`` with Python's semantics (the first argument unless the
    second is strictly smaller / larger)."""
    beta = 1.0
    for i in range(len(g0)):
        a, b = g0[i], g1[i]
        if b > BETA_NOISE * abs(a) and a + b > 0.0:
            c = -a / b
            if not (c > 0.0):
                c = 0.0
            if c < beta:
                beta = c
    return beta


@numba.njit(cache=True)
def dot5(a, b) -> float:
    """Dot product of two 5-sequences of floats (tuples or arrays), in this order."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]


@numba.njit(cache=True)
def chol4_factor(J: np.ndarray) -> tuple:
    """(ok, the Cholesky factor of A = J J^T, lower triangle by rows) for J (4, 5) float64;
    ok is False (and the factor zeros) when A is not numerically positive definite."""
    j0, j1, j2, j3 = J[0], J[1], J[2], J[3]
    a00, a10, a20, a30 = dot5(j0, j0), dot5(j1, j0), dot5(j2, j0), dot5(j3, j0)
    a11, a21, a31 = dot5(j1, j1), dot5(j2, j1), dot5(j3, j1)
    a22, a32, a33 = dot5(j2, j2), dot5(j3, j2), dot5(j3, j3)
    fail = (False, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    if a00 <= 0.0:
        return fail
    l00 = math.sqrt(a00)
    l10, l20, l30 = a10 / l00, a20 / l00, a30 / l00
    d = a11 - l10 * l10
    if d <= 0.0:
        return fail
    l11 = math.sqrt(d)
    l21, l31 = (a21 - l20 * l10) / l11, (a31 - l30 * l10) / l11
    d = a22 - l20 * l20 - l21 * l21
    if d <= 0.0:
        return fail
    l22 = math.sqrt(d)
    l32 = (a32 - l30 * l20 - l31 * l21) / l22
    d = a33 - l30 * l30 - l31 * l31 - l32 * l32
    if d <= 0.0:
        return fail
    return (True, (l00, l10, l11, l20, l21, l22, l30, l31, l32, math.sqrt(d)))


@numba.njit(cache=True)
def solve4(chol: tuple, r0: float, r1: float, r2: float, r3: float) -> tuple:
    """x with (J J^T) x = r from :func:`chol4_factor`'s factor (forward, then back
    substitution)."""
    l00, l10, l11, l20, l21, l22, l30, l31, l32, l33 = chol
    y0 = r0 / l00
    y1 = (r1 - l10 * y0) / l11
    y2 = (r2 - l20 * y0 - l21 * y1) / l22
    y3 = (r3 - l30 * y0 - l31 * y1 - l32 * y2) / l33
    x3 = y3 / l33
    x2 = (y2 - l32 * x3) / l22
    x1 = (y1 - l21 * x2 - l31 * x3) / l11
    x0 = (y0 - l10 * x1 - l20 * x2 - l30 * x3) / l00
    return (x0, x1, x2, x3)


@numba.njit(cache=True)
def null5(J: np.ndarray) -> tuple:
    """Null vector of a rank-4 (4, 5) float64 matrix by cofactors: n_i = (-1)^i det(J without
    column i), each 4 x 4 determinant a Laplace expansion in the 2 x 2 minors of rows (0, 1)
    and (2, 3)."""
    r00, r01, r02, r03, r04 = J[0, 0], J[0, 1], J[0, 2], J[0, 3], J[0, 4]
    r10, r11, r12, r13, r14 = J[1, 0], J[1, 1], J[1, 2], J[1, 3], J[1, 4]
    a01, a02, a03, a04 = (
        r00 * r11 - r01 * r10,
        r00 * r12 - r02 * r10,
        r00 * r13 - r03 * r10,
        r00 * r14 - r04 * r10,
    )
    a12, a13, a14 = r01 * r12 - r02 * r11, r01 * r13 - r03 * r11, r01 * r14 - r04 * r11
    a23, a24, a34 = r02 * r13 - r03 * r12, r02 * r14 - r04 * r12, r03 * r14 - r04 * r13
    r20, r21, r22, r23, r24 = J[2, 0], J[2, 1], J[2, 2], J[2, 3], J[2, 4]
    r30, r31, r32, r33, r34 = J[3, 0], J[3, 1], J[3, 2], J[3, 3], J[3, 4]
    b01, b02, b03, b04 = (
        r20 * r31 - r21 * r30,
        r20 * r32 - r22 * r30,
        r20 * r33 - r23 * r30,
        r20 * r34 - r24 * r30,
    )
    b12, b13, b14 = r21 * r32 - r22 * r31, r21 * r33 - r23 * r31, r21 * r34 - r24 * r31
    b23, b24, b34 = r22 * r33 - r23 * r32, r22 * r34 - r24 * r32, r23 * r34 - r24 * r33
    return (
        a12 * b34 - a13 * b24 + a14 * b23 + a23 * b14 - a24 * b13 + a34 * b12,
        -(a02 * b34 - a03 * b24 + a04 * b23 + a23 * b04 - a24 * b03 + a34 * b02),
        a01 * b34 - a03 * b14 + a04 * b13 + a13 * b04 - a14 * b03 + a34 * b01,
        -(a01 * b24 - a02 * b14 + a04 * b12 + a12 * b04 - a14 * b02 + a24 * b01),
        a01 * b23 - a02 * b13 + a03 * b12 + a12 * b03 - a13 * b02 + a23 * b01,
    )


def nearest_feasible(A: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray | None:
    """argmin 0.5 d^T diag(w) d subject to A d <= b (small dense problem), or None.

    Primal active set on z = sqrt(w) d: add the most violated constraint, project 0 onto the
    active constraints' affine set, drop any with a negative multiplier; at most 4 active.
    """
    iw = 1.0 / np.sqrt(w)
    At = A * iw  # A W^-1/2
    active: list[int] = []
    z = np.zeros(A.shape[1])
    for _ in range(12):
        viol = At @ z - b
        k = int(np.argmax(viol))
        if viol[k] <= 1e-9 * (1.0 + abs(b[k])):
            return iw * z
        if k in active or len(active) >= A.shape[1]:
            return None
        active.append(k)
        while True:
            Aa = At[active]
            G = Aa @ Aa.T
            try:
                lam = np.linalg.solve(G, b[active])
            except np.linalg.LinAlgError:
                return None
            # z = Aa^T lam; KKT multipliers mu = -lam must be >= 0.
            if np.all(lam <= 1e-12) or len(active) == 1:
                break
            j = int(np.argmax(lam))
            active.pop(j)
        z = Aa.T @ lam
    return None
