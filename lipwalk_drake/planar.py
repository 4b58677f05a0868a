"""Closed-form pinned-stance dynamics of the Table 1 biped, compiled with numba (no Drake).

The same quantities as :class:`lipwalk_drake.dynamics.PinnedStanceDynamics` (which computes them
through Drake's ``MultibodyPlant`` and is the reference they are tested against,
``tests/test_planar.py``), written for the controller's tick: a 5-link planar chain has few
enough terms to write out, and compiled scalar arithmetic is far cheaper than the ~15 Drake and
~60 numpy calls the general route costs (``benchmarks/controller_cost.py``).

Coordinates. Paper order ``q_e = [theta_1r, theta_2r, theta_2l, theta_1l, theta]`` (right knee,
right hip, left hip, left knee, torso pitch) [rad], as in :mod:`lipwalk_drake.dynamics`. The
chain is written in the absolute link angles ``phi = [stance shank, stance thigh, torso, swing
thigh, swing shank]`` [rad], each a sum of entries of ``q_e`` (``phi = E q_e``, E of 0s and 1s):
``phi_T = theta``, ``phi_s1 = theta + hip_s``, ``phi_s2 = phi_s1 + knee_s``, the same for the
swing leg. A point at signed distances ``d_k`` along the links from the stance foot point sits
at ``sum_k d_k (sin phi_k, cos phi_k)`` (world x, z relative to the stance foot, m), which gives
with ``A_kl = sum_i m_i d_ik d_il`` and ``B_k = sum_i m_i d_ik`` over the five bodies i (Table 1
masses, COMs, inertias I_k)::

    W_kl  = A_kl cos(phi_k - phi_l) + I_k delta_kl              (inertia in phi)
    C_k   = sum_l A_kl sin(phi_k - phi_l) phi_dot_l^2           (Coriolis/centrifugal in phi)
    G_k   = -g B_k sin(phi_k)                                   (gravity in phi)
    M_e = E^T W E,  C_e q_e_dot = E^T C,  G_e = E^T G           (E constant: no Edot terms)

The ground force on the stance foot is Newton's law for the whole body, ``lambda = m c_ddot -
m g_vec`` with ``c_ddot = J_c q_e_ddot + Jdot_c q_e_dot`` (world x, z, N); the task map is eq
(19): ``[theta, y_hip, x_swing, y_swing]`` in the stance-foot frame S (axes of the world).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lipwalk_drake import model
from lipwalk_drake.lip import GRAVITY

_L = model.LINK_LENGTH
_C = model.LINK_COM  # from the proximal joint
_CT = model.TORSO_COM
_ML, _MT = model.LINK_MASS, model.TORSO_MASS
#: bodies in phi order: stance shank, stance thigh, torso, swing thigh, swing shank: mass [kg]
#: and the signed distances d_ik [m] of each body's COM along the links phi_k from the stance
#: foot point.
_BODY_MASS = (_ML, _ML, _MT, _ML, _ML)
_BODY_D = (
    (_L - _C, 0.0, 0.0, 0.0, 0.0),  # stance shank COM
    (_L, _L - _C, 0.0, 0.0, 0.0),  # stance thigh COM
    (_L, _L, _CT, 0.0, 0.0),  # torso COM (above the hip)
    (_L, _L, 0.0, -_C, 0.0),  # swing thigh COM
    (_L, _L, 0.0, -_L, -_C),  # swing shank COM
)
#: link inertias about their COMs [kg m^2], phi order.
_INERTIA = (
    model.LINK_INERTIA,
    model.LINK_INERTIA,
    model.TORSO_INERTIA,
    model.LINK_INERTIA,
    model.LINK_INERTIA,
)
#: A_kl [kg m^2] and B_k [kg m] (module docstring).
_A = tuple(
    tuple(sum(m * d[k] * d[j] for m, d in zip(_BODY_MASS, _BODY_D, strict=True)) for j in range(5))
    for k in range(5)
)
_B = tuple(sum(m * d[k] for m, d in zip(_BODY_MASS, _BODY_D, strict=True)) for k in range(5))
#: the diagonal of W (phi): A_kk + I_k [kg m^2].
_WDIAG = tuple(_A[k][k] + _INERTIA[k] for k in range(5))
_MASS = sum(_BODY_MASS)
_MG = _MASS * GRAVITY
#: plant velocity index of (stance hip, stance knee, swing hip, swing knee) per stance.
_PLANT_IDX = np.array(
    (
        (model.Q_RHIP, model.Q_RKNEE, model.Q_LHIP, model.Q_LKNEE),
        (model.Q_LHIP, model.Q_LKNEE, model.Q_RHIP, model.Q_RKNEE),
    ),
    dtype=np.int64,
)
_QP, _NQ = model.Q_PITCH, model.NQ


class PlanarTerms:
    """Pinned-stance terms at one state, Python floats (lists), paper order, SI units.

    Attributes:
        M: 5 rows of 5: M_e(q_e) [kg m^2].
        h: (5) C_e q_e_dot + G_e [N m].
        P: (4) task position [theta rad, y_hip m, x_swing m, y_swing m] in S.
        J: 4 rows of 5: J_tsk.
        Jdv: (4) Jdot_tsk q_e_dot [rad/s^2, m/s^2].
        hip_x, hip_x_dv: the hip's x row in S (5) and its Jdot q_e_dot [m/s^2].
        com, com_J, com_dv: whole-body COM (x, z) in S [m], its 2 Jacobian rows (5) and their
            Jdot q_e_dot (2) [m/s^2].
        LF, lf0: the ground force on the stance foot, world x, z [N], is ``LF q_e_ddot + lf0``
            (LF 2 rows of 5).
        qd: (5) q_e_dot [rad/s].
        stance: 0 right, 1 left.
    """

    __slots__ = (
        "M",
        "h",
        "P",
        "J",
        "Jdv",
        "hip_x",
        "hip_x_dv",
        "com",
        "com_J",
        "com_dv",
        "LF",
        "lf0",
        "qd",
        "stance",
    )


@numba.njit(cache=True)
def _order(left: bool, a, b, c, d, e):
    """u -> q_e: the identity for the right stance; for the left stance [stance knee, stance
    hip, swing hip, swing knee] are [left knee, left hip, right hip, right knee], q_e's first
    four reversed."""
    if left:
        return (d, c, b, a, e)
    return (a, b, c, d, e)


@numba.njit(cache=True)
def terms_tuple(x: np.ndarray, stance: int) -> tuple:
    """The pinned-stance terms at plant state ``x`` = [q (7), v (7)] (float64) with leg
    ``stance`` (0 right, 1 left) pinned at its foot point, as a tuple of tuples of floats:
    (M (5 rows of 5), h (5), P (4), J (4 rows of 5), Jdv (4), hip_x (5), hip_x_dv, com (2),
    com_J (2 rows of 5), com_dv (2), LF (2 rows of 5), lf0 (2), qd (5)); the meaning of each as
    in :class:`PlanarTerms`. Only the angle rates of v are read (the pinned foot fixes the
    base's velocity).

    Compiled (numba, no fast-math: IEEE arithmetic in the order written, the libm sin and cos,
    so the values are those of the same expressions in Python floats, bit for bit). Written
    out by hand: everything is formed in the chain coordinates u = [stance knee, stance hip,
    swing hip, swing knee, theta] (u = q_e for the right stance; for the left stance the first
    four reversed), from the 5 phi and the 8 of their differences whose A_kl is not zero (A_23
    = A_24 = 0: only the torso has a distance along phi_T).
    """
    idx = _PLANT_IDX[stance]
    ih, ik, jh, jk = idx[0], idx[1], idx[2], idx[3]
    th, dth = x[_QP], x[_NQ + _QP]
    hs, ks, hw, kw = x[ih], x[ik], x[jh], x[jk]
    vhs, vks, vhw, vkw = x[_NQ + ih], x[_NQ + ik], x[_NQ + jh], x[_NQ + jk]
    p1 = th + hs
    p3 = th + hw
    p0 = p1 + ks
    p4 = p3 + kw
    d1 = dth + vhs
    d3 = dth + vhw
    d0 = d1 + vks
    d4 = d3 + vkw
    w0, w1, w2, w3, w4 = d0 * d0, d1 * d1, dth * dth, d3 * d3, d4 * d4
    sin, cos = math.sin, math.cos
    s0, s1, s2, s3, s4 = sin(p0), sin(p1), sin(th), sin(p3), sin(p4)
    c0, c1, c2, c3, c4 = cos(p0), cos(p1), cos(th), cos(p3), cos(p4)
    # cos and sin of phi_k - phi_l for the pairs with A_kl != 0.
    a = _A
    W01, S01 = a[0][1] * cos(p0 - p1), a[0][1] * sin(p0 - p1)
    W02, S02 = a[0][2] * cos(p0 - th), a[0][2] * sin(p0 - th)
    W03, S03 = a[0][3] * cos(p0 - p3), a[0][3] * sin(p0 - p3)
    W04, S04 = a[0][4] * cos(p0 - p4), a[0][4] * sin(p0 - p4)
    W12, S12 = a[1][2] * cos(p1 - th), a[1][2] * sin(p1 - th)
    W13, S13 = a[1][3] * cos(p1 - p3), a[1][3] * sin(p1 - p3)
    W14, S14 = a[1][4] * cos(p1 - p4), a[1][4] * sin(p1 - p4)
    W34, S34 = a[3][4] * cos(p3 - p4), a[3][4] * sin(p3 - p4)
    W00, W11, W22, W33, W44 = _WDIAG
    # Row sums of W (phi) and the inertia in u = E^T W E (E: u0 in {phi0}, u1 in {phi0, phi1},
    # u2 in {phi3, phi4}, u3 in {phi4}, u4 in all).
    r0 = W00 + W01 + W02 + W03 + W04
    r1 = W01 + W11 + W12 + W13 + W14
    r2 = W02 + W12 + W22
    r3 = W03 + W13 + W33 + W34
    r4 = W04 + W14 + W34 + W44
    m00 = W00
    m01 = W00 + W01
    m11 = W00 + 2.0 * W01 + W11
    m02 = W03 + W04
    m03 = W04
    m12 = W03 + W04 + W13 + W14
    m13 = W04 + W14
    m22 = W33 + 2.0 * W34 + W44
    m23 = W34 + W44
    m33 = W44
    m04 = r0
    m14 = r0 + r1
    m24 = r3 + r4
    m34 = r4
    m44 = r0 + r1 + r2 + r3 + r4
    # Coriolis (S_kl antisymmetric) plus gravity, in phi, then in u.
    g = GRAVITY
    b = _B
    h0 = S01 * w1 + S02 * w2 + S03 * w3 + S04 * w4 - g * b[0] * s0
    h1 = -S01 * w0 + S12 * w2 + S13 * w3 + S14 * w4 - g * b[1] * s1
    h2 = -S02 * w0 - S12 * w1 - g * b[2] * s2
    h3 = -S03 * w0 - S13 * w1 + S34 * w4 - g * b[3] * s3
    h4 = -S04 * w0 - S14 * w1 - S34 * w3 - g * b[4] * s4
    lt = stance == 1  # u -> q_e order: _order(lt, ...)
    hu = _order(lt, h0, h0 + h1, h3 + h4, h4, h0 + h1 + h2 + h3 + h4)
    L = _L
    # Task rows in u. Hip relative to the stance foot: L (sin, cos) of phi0 and phi1.
    hz0, hz1 = -L * s0, -L * s1
    hx0, hx1 = L * c0, L * c1
    # Swing foot: distances (L, L, 0, -L, -L).
    fx1, fx2 = L * c0 + L * c1, -L * c3 - L * c4
    fz1, fz2 = -L * s0 - L * s1, L * s3 + L * s4
    fx = _order(lt, L * c0, fx1, fx2, -L * c4, fx1 + fx2)
    fz = _order(lt, -L * s0, fz1, fz2, L * s4, fz1 + fz2)
    # COM times the mass: B_k (cos, -sin) phi_k.
    bx0, bx1, bx2, bx3, bx4 = b[0] * c0, b[1] * c1, b[2] * c2, b[3] * c3, b[4] * c4
    bz0, bz1, bz2, bz3, bz4 = -b[0] * s0, -b[1] * s1, -b[2] * s2, -b[3] * s3, -b[4] * s4
    LFx = _order(lt, bx0, bx0 + bx1, bx3 + bx4, bx4, bx0 + bx1 + bx2 + bx3 + bx4)
    LFz = _order(lt, bz0, bz0 + bz1, bz3 + bz4, bz4, bz0 + bz1 + bz2 + bz3 + bz4)
    f0x = bz0 * w0 + bz1 * w1 + bz2 * w2 + bz3 * w3 + bz4 * w4
    f0z = -(bx0 * w0 + bx1 * w1 + bx2 * w2 + bx3 * w3 + bx4 * w4)
    Mu = _order(
        lt,
        _order(lt, m00, m01, m02, m03, m04),
        _order(lt, m01, m11, m12, m13, m14),
        _order(lt, m02, m12, m22, m23, m24),
        _order(lt, m03, m13, m23, m33, m34),
        _order(lt, m04, m14, m24, m34, m44),
    )
    Jhz = _order(lt, hz0, hz0 + hz1, 0.0, 0.0, hz0 + hz1)
    Jhx = _order(lt, hx0, hx0 + hx1, 0.0, 0.0, hx0 + hx1)
    qd = _order(lt, vks, vhs, vhw, vkw, dth)
    P = (
        th,
        L * c0 + L * c1,
        L * s0 + L * s1 - L * s3 - L * s4,
        L * c0 + L * c1 - L * c3 - L * c4,
    )
    J = ((0.0, 0.0, 0.0, 0.0, 1.0), Jhz, fx, fz)
    Jdv = (
        0.0,
        -L * c0 * w0 - L * c1 * w1,
        -L * s0 * w0 - L * s1 * w1 + L * s3 * w3 + L * s4 * w4,
        -L * c0 * w0 - L * c1 * w1 + L * c3 * w3 + L * c4 * w4,
    )
    hip_x_dv = -L * s0 * w0 - L * s1 * w1
    # Whole-body COM and the ground force (Newton: lambda = m c_ddot + (0, m g)).
    im = 1.0 / _MASS
    com = (
        (b[0] * s0 + b[1] * s1 + b[2] * s2 + b[3] * s3 + b[4] * s4) * im,
        (b[0] * c0 + b[1] * c1 + b[2] * c2 + b[3] * c3 + b[4] * c4) * im,
    )
    com_J = (
        (LFx[0] * im, LFx[1] * im, LFx[2] * im, LFx[3] * im, LFx[4] * im),
        (LFz[0] * im, LFz[1] * im, LFz[2] * im, LFz[3] * im, LFz[4] * im),
    )
    com_dv = (f0x * im, f0z * im)
    return (Mu, hu, P, J, Jdv, Jhx, hip_x_dv, com, com_J, com_dv, (LFx, LFz), (f0x, f0z + _MG), qd)


def pinned_terms(q, v, stance: int) -> PlanarTerms:
    """All pinned-stance terms at plant positions ``q`` (7) and velocities ``v`` (7), Python
    floats or anything indexable, with leg ``stance`` (0 right, 1 left) pinned at its foot
    point, as :class:`PlanarTerms` (Python lists): :func:`terms_tuple`."""
    x = np.empty(2 * _NQ)
    x[:_NQ] = q
    x[_NQ:] = v
    (M, h, P, J, Jdv, hip_x, hip_x_dv, com, com_J, com_dv, LF, lf0, qd) = terms_tuple(x, stance)
    t = PlanarTerms()
    t.M = [list(r) for r in M]
    t.h, t.P, t.J, t.Jdv = list(h), list(P), [list(r) for r in J], list(Jdv)
    t.hip_x, t.hip_x_dv = list(hip_x), hip_x_dv
    t.com, t.com_J, t.com_dv = list(com), [list(r) for r in com_J], list(com_dv)
    t.LF, t.lf0, t.qd, t.stance = [list(r) for r in LF], list(lf0), list(qd), stance
    return t


_QX, _QZ, _TI, _LI = model.Q_X, model.Q_Z, model.TORSO_INERTIA, model.LINK_INERTIA
_LEG_Q = tuple(tuple(p) for p in model.LEG_Q)


@numba.njit(cache=True)
def com_momentum_x(x: np.ndarray, px: float, pz: float) -> tuple[float, float, float, float, float]:
    """Whole-body COM and angular momentum of the floating biped at plant state ``x`` = [q (7),
    v (7)] (float64; every velocity counts, the base's too): (c_x, c_z [m], cdot_x, cdot_z
    [m/s], L_y [kg m^2/s]), world frame, L_y about the world point (px, pz) [m] (y component of
    sum m_i (r_i - p) x v_i + I_i omega_i, so positive about +y, the pitch direction of
    :mod:`lipwalk_drake.model`). Compiled as :func:`terms_tuple` (IEEE, in the order written)."""
    x0, z0, th = x[_QX], x[_QZ], x[_QP]
    vx0, vz0, dth = x[_NQ + _QX], x[_NQ + _QZ], x[_NQ + _QP]
    sin, cos = math.sin, math.cos
    st, ct = sin(th), cos(th)
    # torso COM (above the hip): position, velocity, moment of m r x v about the origin
    bx, bz = x0 + _CT * st, z0 + _CT * ct
    bvx, bvz = vx0 + _CT * ct * dth, vz0 - _CT * st * dth
    mx, mz, mvx, mvz = _MT * bx, _MT * bz, _MT * bvx, _MT * bvz
    lo = _MT * (bz * bvx - bx * bvz) + _TI * dth
    for leg in _LEG_Q:
        ih, ik = leg[0], leg[1]
        a1 = th + x[ih]
        a2 = a1 + x[ik]
        d1 = dth + x[_NQ + ih]
        d2 = d1 + x[_NQ + ik]
        s1, c1, s2, c2 = sin(a1), cos(a1), sin(a2), cos(a2)
        # thigh COM: hip - c (sin a1, cos a1); knee: hip - L (...); shank COM: knee - c (a2)
        tx, tz = x0 - _C * s1, z0 - _C * c1
        tvx, tvz = vx0 - _C * c1 * d1, vz0 + _C * s1 * d1
        kx, kz = x0 - _L * s1, z0 - _L * c1
        kvx, kvz = vx0 - _L * c1 * d1, vz0 + _L * s1 * d1
        sx, sz = kx - _C * s2, kz - _C * c2
        svx, svz = kvx - _C * c2 * d2, kvz + _C * s2 * d2
        mx += _ML * (tx + sx)
        mz += _ML * (tz + sz)
        mvx += _ML * (tvx + svx)
        mvz += _ML * (tvz + svz)
        lo += _ML * (tz * tvx - tx * tvz + sz * svx - sx * svz)
        lo += _LI * (d1 + d2)
    im = 1.0 / _MASS
    # about p: L_p = L_O - (p x m cdot)_y = L_O - (pz m cdot_x - px m cdot_z)
    return mx * im, mz * im, mvx * im, mvz * im, lo - (pz * mvx - px * mvz)


def com_momentum(q, v, px: float, pz: float) -> tuple[float, float, float, float, float]:
    """:func:`com_momentum_x` at plant positions ``q`` (7) and velocities ``v`` (7), Python
    floats or anything indexable."""
    x = np.empty(2 * _NQ)
    x[:_NQ] = q
    x[_NQ:] = v
    return com_momentum_x(x, float(px), float(pz))
