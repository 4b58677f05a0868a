"""The Table 1 biped: model file, plant indices, sign conventions and the Table 2 state.

World frame W: x forward, z up, y to the robot's left. All motion is in the x-z plane; every
joint rotates about +y, so a positive angle swings the distal (-z) end of a link toward -x.

Generalized positions ``q`` (plant order, 7):
    0 base_x      hip horizontal position in W [m]
    1 base_z      hip height above the ground plane z = 0 [m]
    2 base_pitch  torso pitch, paper ``theta`` [rad]; positive tips the torso top forward
    3 right_hip   right thigh relative to torso, paper ``theta_2r`` [rad]
    4 right_knee  right shank relative to thigh, paper ``theta_1r`` [rad]
    5 left_hip    paper ``theta_2l`` [rad]
    6 left_knee   paper ``theta_1l`` [rad]
Generalized velocities ``v`` are the time derivatives of ``q`` in the same order (7).
Actuation ``tau`` (4, N*m): right_hip, right_knee, left_hip, left_knee.

The "foot point" of a leg is the shank tip, which is also the centre of the 1 cm collision
sphere; standing on flat ground it sits ``FOOT_RADIUS`` above z = 0.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from lipwalk_drake.resources import data_dir

# --- Table 1 ---------------------------------------------------------------------------------
TORSO_MASS = 18.84  # kg
TORSO_LENGTH = 0.3  # m
TORSO_INERTIA = 0.2041  # kg m^2 about the COM
TORSO_COM = 0.1  # m above the hip
LINK_MASS = 5.024  # kg, thigh and shank alike
LINK_LENGTH = 0.4  # m
LINK_INERTIA = 0.06766  # kg m^2 about the COM
LINK_COM = 0.2  # m from the proximal joint
TOTAL_MASS = TORSO_MASS + 4 * LINK_MASS  # 38.936 kg
LEG_LENGTH = 2 * LINK_LENGTH  # 0.8 m, fully stretched
FOOT_RADIUS = 0.01  # m, radius of the collision sphere at each shank tip

MODEL_URL = "package://lipwalk_drake/biped.urdf"

# Moment of inertia of one stretched leg (thigh + shank) about its hip joint [kg m^2]:
# 2 * 0.06766 + 5.024 * (0.2^2 + 0.6^2) = 2.145 (parallel-axis theorem on Table 1).
LEG_INERTIA_HIP = 2 * LINK_INERTIA + LINK_MASS * (LINK_COM**2 + (LINK_LENGTH + LINK_COM) ** 2)


def swing_accel_bound(torque_limit: float) -> float:
    """Largest horizontal acceleration [m/s^2] the hip torque limit ``torque_limit`` [N m] can
    give the tip of a stretched leg swinging about its hip: torque_limit * LEG_LENGTH /
    LEG_INERTIA_HIP (56 m/s^2 at 150 N m). An upper bound: the swing foot's measured peak
    acceleration with the hips saturated at lift-off is 45-52 m/s^2 (docs/tuning.md)."""
    return torque_limit * LEG_LENGTH / LEG_INERTIA_HIP


def leg_reach(hip_height: float) -> float:
    """How far ahead of (or behind) the hip [m] the stretched leg (:data:`LEG_LENGTH`) reaches
    the ground from a hip height ``hip_height`` [m]: sqrt(LEG_LENGTH^2 - H^2). The one home of
    the leg-reach bound (scenario validation; the planner's longest step)."""
    return math.sqrt(LEG_LENGTH**2 - hip_height**2)


# --- plant indices (checked against the parsed plant in tests/test_model.py) ------------------
Q_X, Q_Z, Q_PITCH, Q_RHIP, Q_RKNEE, Q_LHIP, Q_LKNEE = range(7)
NQ = 7
NV = 7
NU = 4
JOINT_NAMES = (
    "base_x",
    "base_z",
    "base_pitch",
    "right_hip",
    "right_knee",
    "left_hip",
    "left_knee",
)
ACTUATOR_NAMES = ("right_hip_motor", "right_knee_motor", "left_hip_motor", "left_knee_motor")
RIGHT, LEFT = 0, 1  # stance codes used in logs: 0 right, 1 left
#: (hip, knee) position indices of each leg, indexed by RIGHT / LEFT.
LEG_Q = ((Q_RHIP, Q_RKNEE), (Q_LHIP, Q_LKNEE))
#: (hip, knee) actuator indices of each leg.
LEG_U = ((0, 1), (2, 3))
SHANK_BODIES = ("right_shank", "left_shank")
TORSO_BODY = "torso"

# --- Table 2 (right leg in stance) -----------------------------------------------------------
TABLE2_RIGHT_KNEE = 0.7108  # theta_1r [rad]
TABLE2_RIGHT_HIP = -0.3554  # theta_2r [rad]
TABLE2_LEFT_KNEE = 0.9578  # theta_1l [rad]
TABLE2_LEFT_HIP = -0.4789  # theta_2l [rad]


def models_dir() -> Path:
    """The ``models/`` folder (holds ``package.xml`` and ``biped.urdf``).

    The checkout's ``models/`` or, in a non-editable install, the copy the wheel carries (see
    :func:`lipwalk_drake.resources.data_dir`); the environment variable ``LIPWALK_MODELS_DIR``
    points elsewhere when set.

    Raises:
        FileNotFoundError: naming the path looked at, when the folder or a file is missing.
    """
    env = os.environ.get("LIPWALK_MODELS_DIR")
    d = Path(env) if env else data_dir("models")
    for name in ("package.xml", "biped.urdf"):
        if not (d / name).is_file():
            raise FileNotFoundError(
                f"model file {d / name} is missing: lipwalk_drake loads the biped from the "
                "models/ folder (set LIPWALK_MODELS_DIR to a folder with both files)"
            )
    return d


def table2_positions(foot_radius: float = FOOT_RADIUS) -> np.ndarray:
    """Table 2 as plant positions ``q`` (7), right leg in stance.

    The hip is put at x = 0 over the right foot point, at the height where the right foot's
    collision sphere just touches the ground: z_hip = 0.8 cos(0.3554) + foot_radius = 0.75 +
    radius [m].
    """
    q = np.zeros(NQ)
    q[Q_RHIP] = TABLE2_RIGHT_HIP
    q[Q_RKNEE] = TABLE2_RIGHT_KNEE
    q[Q_LHIP] = TABLE2_LEFT_HIP
    q[Q_LKNEE] = TABLE2_LEFT_KNEE
    # Stance foot point relative to the hip.
    _, dz = leg_foot_offset(q[Q_PITCH], q[Q_RHIP], q[Q_RKNEE])
    q[Q_Z] = -dz + foot_radius
    return q


def leg_foot_offset(pitch: float, hip: float, knee: float) -> tuple[float, float]:
    """Foot point minus hip, world x and z [m], for one leg (planar forward kinematics)."""
    a1 = pitch + hip  # thigh absolute angle
    a2 = a1 + knee  # shank absolute angle
    dx = -LINK_LENGTH * (math.sin(a1) + math.sin(a2))
    dz = -LINK_LENGTH * (math.cos(a1) + math.cos(a2))
    return dx, dz


def foot_heights(q: list[float]) -> tuple[float, float]:
    """World z of the right and left foot points [m] from positions ``q`` (7, Python floats or
    an array): the z column of :func:`foot_points` (:func:`leg_foot_offset` of each leg), as a
    tuple of floats without an array (the fall monitor's per-step test)."""
    z, pitch = q[Q_Z], q[Q_PITCH]
    _, rdz = leg_foot_offset(pitch, q[Q_RHIP], q[Q_RKNEE])
    _, ldz = leg_foot_offset(pitch, q[Q_LHIP], q[Q_LKNEE])
    return z + rdz, z + ldz


def foot_points(q: np.ndarray) -> np.ndarray:
    """World (x, z) of both foot points [m] as a (2, 2) array indexed [RIGHT/LEFT, x/z]."""
    q = q.tolist() if isinstance(q, np.ndarray) else q  # Python floats: the same arithmetic
    x, z, pitch = q[Q_X], q[Q_Z], q[Q_PITCH]
    rdx, rdz = leg_foot_offset(pitch, q[Q_RHIP], q[Q_RKNEE])
    ldx, ldz = leg_foot_offset(pitch, q[Q_LHIP], q[Q_LKNEE])
    return np.array([[x + rdx, z + rdz], [x + ldx, z + ldz]])


def swing_foot_x(q, stance: int) -> float:
    """x of the swing foot point relative to the stance foot point [m] (world) from positions
    ``q`` (7), leg ``stance`` (RIGHT / LEFT) standing: the difference of :func:`foot_points`'
    x column, with the same arithmetic and no array."""
    q = q.tolist() if isinstance(q, np.ndarray) else q
    x, pitch = q[Q_X], q[Q_PITCH]
    rdx, _ = leg_foot_offset(pitch, q[Q_RHIP], q[Q_RKNEE])
    ldx, _ = leg_foot_offset(pitch, q[Q_LHIP], q[Q_LKNEE])
    right, left = x + rdx, x + ldx
    return right - left if stance == LEFT else left - right


def com_position(q: np.ndarray) -> tuple[float, float]:
    """Whole-body centre of mass, world x and z [m] (closed-form planar kinematics)."""
    th = q[Q_PITCH]
    mx = TORSO_MASS * (q[Q_X] + TORSO_COM * math.sin(th))
    mz = TORSO_MASS * (q[Q_Z] + TORSO_COM * math.cos(th))
    for ih, ik in LEG_Q:
        a1 = th + q[ih]
        a2 = a1 + q[ik]
        kx = q[Q_X] - LINK_LENGTH * math.sin(a1)
        kz = q[Q_Z] - LINK_LENGTH * math.cos(a1)
        mx += LINK_MASS * (q[Q_X] - LINK_COM * math.sin(a1) + kx - LINK_COM * math.sin(a2))
        mz += LINK_MASS * (q[Q_Z] - LINK_COM * math.cos(a1) + kz - LINK_COM * math.cos(a2))
    return mx / TOTAL_MASS, mz / TOTAL_MASS
