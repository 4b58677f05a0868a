"""Pinned-stance dynamics of the biped in the paper's coordinates, computed through Drake.

Paper coordinates (eq 29), the same order for either stance leg::

    q_e = [theta_1r, theta_2r, theta_2l, theta_1l, theta]
        = [right_knee, right_hip, left_hip, left_knee, torso pitch]   [rad]

With the stance foot point (the shank tip, centre of the foot sphere) held fixed, the floating
plant's generalized velocities follow from q_e_dot as ``v = T(q) q_e_dot`` (plant order, see
:mod:`lipwalk_drake.model`): the five angle rows of ``T`` are a permutation and the base x, z
rows are minus the stance foot's Jacobian, so the foot does not move. The pinned dynamics (30)

    M_e q_e_ddot + C_e q_e_dot + G_e = S^T tau,   S = [I_4 0]

are ``M_e = T^T M T``, ``C_e q_e_dot = T^T (M Tdot q_e_dot + C v)``, ``G_e = -T^T tau_g`` with
Drake's floating ``M``, ``C v`` and ``tau_g``; the constraint force drops out because
``J_st T = 0``. ``tau`` is in the paper's order ``[knee_r, hip_r, hip_l, knee_l]`` here (see
:data:`PAPER_TO_ACTUATOR`). The task map of eq (19), in the stance-foot frame S (origin at the
stance foot point, x forward, y up, axes parallel to the world's), is

    P_tsk = f(q_e) = [theta, y_hip, x_swing, y_swing]   [rad, m, m, m]

with ``J_tsk = df/dq_e`` and ``Jdot_tsk q_e_dot``. The ground force on the stance foot implied
by an acceleration, ``lambda_W = (M vdot + C v - tau_g)[base x, z]``, is offered for the
controller's friction check (no inverse of any inertia matrix is formed anywhere).
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from lipwalk_drake import model

#: plant position/velocity index of each paper coordinate q_e[i].
PAPER_TO_PLANT = np.array([model.Q_RKNEE, model.Q_RHIP, model.Q_LHIP, model.Q_LKNEE, model.Q_PITCH])
#: paper-order torque index of each actuator (plant actuation order rhip, rknee, lhip, lknee):
#: tau_actuation[k] = tau_paper[PAPER_TO_ACTUATOR[k]].
PAPER_TO_ACTUATOR = np.array([1, 0, 2, 3])
#: index of the unactuated paper coordinate (torso pitch theta).
UNACTUATED = 4
_FOOT_OFFSET = np.array([[0.0], [0.0], [-model.LINK_LENGTH]])  # foot point in the shank frame


def paper_from_plant(x: np.ndarray) -> np.ndarray:
    """q_e (or q_e_dot) from plant-order positions (or velocities) of length 7."""
    return np.asarray(x)[PAPER_TO_PLANT]


class PinnedTerms:
    """Pinned-stance terms at one state (arrays are overwritten by the next ``compute``).

    Attributes (paper order, units SI, frames: ``_W`` world, ``_S`` stance-foot frame):
        M: (5, 5) inertia matrix M(q_e) [kg m^2].
        Cv: (5,) C(q_e, q_e_dot) q_e_dot [N m].
        G: (5,) gravity term G(q_e) [N m].
        P: (4,) task position [theta rad, y_hip m, x_swing m, y_swing m] in S.
        J: (4, 5) task Jacobian J_tsk.
        Jdv: (4,) Jdot_tsk q_e_dot.
        T: (7, 5) plant velocity map v = T q_e_dot.
        Tdv: (7,) Tdot q_e_dot (plant order).
        M_full, Cv_full, tau_g_full: floating-plant M (7, 7), C v (7,), tau_g (7,).
        v: (7,) the constrained plant velocity T q_e_dot [plant order].
        qd: (5,) q_e_dot.
    """

    __slots__ = (
        "M",
        "Cv",
        "G",
        "P",
        "J",
        "Jdv",
        "T",
        "Tdv",
        "M_full",
        "Cv_full",
        "tau_g_full",
        "v",
        "qd",
        "stance",
    )


class PinnedStanceDynamics:
    """Pinned-stance M, C q_dot, G, task map, J_tsk and Jdot_tsk q_dot through a floating plant.

    Owns one private context of ``plant`` (created once) so it can be called every control
    tick without allocation of Drake objects.
    """

    def __init__(self, plant: MultibodyPlant) -> None:
        self._plant = plant
        self._ctx = plant.CreateDefaultContext()
        self._world = plant.world_frame()
        self._foot_frames = [plant.GetBodyByName(n).body_frame() for n in model.SHANK_BODIES]
        self._T = np.zeros((7, 5))
        self._T[PAPER_TO_PLANT, np.arange(5)] = 1.0
        self._kV = JacobianWrtVariable.kV

    @property
    def context(self):
        """The private plant context, at the state of the last :meth:`compute`."""
        return self._ctx

    def set_plant_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set the private context to plant positions ``q`` (7) and velocities ``v`` (7)."""
        self._plant.SetPositions(self._ctx, q)
        self._plant.SetVelocities(self._ctx, v)

    def foot_jacobian(self, leg: int) -> np.ndarray:
        """(2, 7) world x, z Jacobian of a foot point w.r.t. v at the context's state."""
        J = self._plant.CalcJacobianTranslationalVelocity(
            self._ctx, self._kV, self._foot_frames[leg], _FOOT_OFFSET, self._world, self._world
        )
        return J[0::2]

    def foot_bias(self, leg: int) -> np.ndarray:
        """(2,) world x, z bias acceleration Jdot v of a foot point [m/s^2]."""
        b = self._plant.CalcBiasTranslationalAcceleration(
            self._ctx, self._kV, self._foot_frames[leg], _FOOT_OFFSET, self._world, self._world
        )
        return b[0::2, 0]

    def foot_position(self, leg: int) -> np.ndarray:
        """(2,) world x, z of a foot point [m]."""
        p = self._plant.CalcPointsPositions(
            self._ctx, self._foot_frames[leg], _FOOT_OFFSET, self._world
        )
        return p[0::2, 0]

    def compute(
        self,
        q: np.ndarray,
        v: np.ndarray,
        stance: int,
        out: PinnedTerms | None = None,
        *,
        dynamics: bool = True,
    ) -> PinnedTerms:
        """All pinned-stance terms at plant state (q, v) with leg ``stance`` (0 right, 1 left).

        The joint rates of ``v`` give q_e_dot; the base velocity in ``v`` is ignored and replaced
        by the one the pinned foot implies. ``dynamics=False`` skips M, C v and G.
        """
        t = out if out is not None else PinnedTerms()
        plant, ctx, world, kV = self._plant, self._ctx, self._world, self._kV
        f_st, f_sw = self._foot_frames[stance], self._foot_frames[1 - stance]
        plant.SetPositions(ctx, q)
        # Velocity map at q (independent of v): rows x, z = minus the stance foot's Jacobian.
        J_st = plant.CalcJacobianTranslationalVelocity(ctx, kV, f_st, _FOOT_OFFSET, world, world)
        T = self._T.copy()
        T[0:2] = -J_st[0::2].take(PAPER_TO_PLANT, axis=1)
        qd = np.asarray(v).take(PAPER_TO_PLANT)
        vc = T @ qd
        plant.SetVelocities(ctx, vc)
        b_st = plant.CalcBiasTranslationalAcceleration(ctx, kV, f_st, _FOOT_OFFSET, world, world)
        Tdv = np.zeros(7)
        Tdv[0] = -b_st[0, 0]
        Tdv[1] = -b_st[2, 0]
        p_st = plant.CalcPointsPositions(ctx, f_st, _FOOT_OFFSET, world)
        p_sw = plant.CalcPointsPositions(ctx, f_sw, _FOOT_OFFSET, world)
        J_sw = plant.CalcJacobianTranslationalVelocity(ctx, kV, f_sw, _FOOT_OFFSET, world, world)[
            0::2
        ]
        b_sw = plant.CalcBiasTranslationalAcceleration(ctx, kV, f_sw, _FOOT_OFFSET, world, world)
        # Task map (eq 19) in S (Python floats: the same IEEE operations, fewer numpy calls).
        (x_st,), _, (z_st,) = p_st.tolist()
        (x_sw,), _, (z_sw,) = p_sw.tolist()
        P = np.array([q[model.Q_PITCH], q[model.Q_Z] - z_st, x_sw - x_st, z_sw - z_st])
        J = np.empty((4, 5))
        J[0] = T[model.Q_PITCH]
        J[1] = T[model.Q_Z]
        J[2:4] = J_sw @ T
        # Pdd = J_P vdot + Jdot_P v with vdot = T qdd + Tdv, J_P rows relative to the stance foot.
        # The stance foot's own acceleration J_st vdot + b_st is zero under the constraint, so
        # the rows reduce to those of the hip height and the swing foot point.
        jx, jz = (J_sw @ Tdv).tolist()
        Jdv = np.array([0.0, Tdv[model.Q_Z], jx + b_sw[0, 0], jz + b_sw[2, 0]])
        t.P, t.J, t.Jdv, t.T, t.Tdv, t.v, t.qd, t.stance = P, J, Jdv, T, Tdv, vc, qd, stance
        if dynamics:
            Mf = plant.CalcMassMatrix(ctx)
            Cvf = plant.CalcBiasTerm(ctx)
            tg = plant.CalcGravityGeneralizedForces(ctx)
            Tt = T.T
            TtM = Tt @ Mf
            t.M = TtM @ T
            t.Cv = TtM @ Tdv + Tt @ Cvf
            t.G = -(Tt @ tg)
            t.M_full, t.Cv_full, t.tau_g_full = Mf, Cvf, tg
        return t

    def task_position(self, q: np.ndarray, stance: int) -> np.ndarray:
        """f(q_e) of eq (19) at plant positions ``q`` [theta rad, y_hip, x_sw, y_sw m] in S."""
        self._plant.SetPositions(self._ctx, q)
        p_st = self.foot_position(stance)
        p_sw = self.foot_position(1 - stance)
        return np.array(
            [q[model.Q_PITCH], q[model.Q_Z] - p_st[1], p_sw[0] - p_st[0], p_sw[1] - p_st[1]]
        )

    def plant_positions(self, q_e: np.ndarray, stance: int, foot_xz_W: np.ndarray) -> np.ndarray:
        """Plant positions q (7) with angles ``q_e`` and the stance foot point at ``foot_xz_W``."""
        q = np.zeros(model.NQ)
        q[PAPER_TO_PLANT] = q_e
        hip, knee = model.LEG_Q[stance]
        dx, dz = model.leg_foot_offset(q[model.Q_PITCH], q[hip], q[knee])
        q[model.Q_X] = foot_xz_W[0] - dx
        q[model.Q_Z] = foot_xz_W[1] - dz
        return q

    @staticmethod
    def ground_force(t: PinnedTerms, qdd_e: np.ndarray) -> np.ndarray:
        """World x, z force of the ground on the stance foot [N] implied by q_e_ddot.

        From the base rows of the floating dynamics, whose constraint Jacobian block is I.
        """
        vdot = t.T @ qdd_e + t.Tdv
        return t.M_full[0:2] @ vdot + t.Cv_full[0:2] - t.tau_g_full[0:2]


def check_closed_form(plant: MultibodyPlant, rtol: float = 1e-9) -> None:
    """Check that the closed form of :mod:`lipwalk_drake.planar` (Table 1 written out, what the
    completed controller, the planner and the swing source compute with) describes ``plant``.

    Compares, for either stance at the Table 2 posture with non-zero rates, the inertia, C qdot
    + G, the task Jacobian, the COM and the angular momentum with Drake's, relative to each
    quantity's size.

    Raises:
        ValueError: naming the quantity and the difference, when ``plant`` is not the Table 1
            biped (e.g. an edited ``models/biped.urdf``).
    """
    from lipwalk_drake import planar  # the closed form (no Drake inside)

    dyn = PinnedStanceDynamics(plant)
    q = model.table2_positions()
    v = np.array([0.3, -0.1, 0.2, -1.1, 1.7, 0.9, -0.6])
    for stance in (model.RIGHT, model.LEFT):
        t = dyn.compute(q, v, stance)
        p = planar.pinned_terms(q.tolist(), v.tolist(), stance)
        ctx = dyn.context
        plant.SetVelocities(ctx, v)  # the floating state itself, for the momentum
        h = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, np.zeros(3)).rotational()[1]
        c = plant.CalcCenterOfMassPositionInWorld(ctx)
        cm = planar.com_momentum(q.tolist(), v.tolist(), 0.0, 0.0)
        pairs = {
            "inertia M": (t.M, p.M),
            "C qdot + G": (t.Cv + t.G, p.h),
            "task Jacobian": (t.J, p.J),
            "COM": (c[0::2], cm[:2]),
            "angular momentum": ([h], [cm[4]]),
        }
        for name, (ref, closed) in pairs.items():
            ref, closed = np.asarray(ref, float), np.asarray(closed, float)
            err = float(np.max(np.abs(ref - closed)))
            if err > rtol * (1.0 + float(np.max(np.abs(ref)))):
                raise ValueError(
                    f"the plant is not the Table 1 biped that lipwalk_drake.planar writes out: "
                    f"{name} differs from Drake's by {err:.3g} (stance {stance}); the completed "
                    f"controller, the planner and the swing source compute with the closed "
                    f"form, so a changed {model.MODEL_URL} needs lipwalk_drake/planar.py changed "
                    "with it"
                )
