"""The Table 1 model as parsed by Drake, and the Table 2 initial state."""

import math

import numpy as np
import pytest

from lipwalk_drake import model


def test_joint_and_actuator_order(plant_and_context):
    plant, _ = plant_and_context
    assert plant.num_positions() == model.NQ == 7
    assert plant.num_velocities() == model.NV == 7
    assert plant.num_actuators() == model.NU == 4
    for i, name in enumerate(model.JOINT_NAMES):
        joint = plant.GetJointByName(name)
        assert joint.position_start() == i
        assert joint.velocity_start() == i
    for i, name in enumerate(model.ACTUATOR_NAMES):
        actuator = plant.GetJointActuatorByName(name)
        assert int(actuator.index()) == i
        assert actuator.joint().name() == name.removesuffix("_motor")
    # Every rotation is about +y, the base translates along x and z.
    assert np.allclose(plant.GetJointByName("base_x").translation_axis(), [1, 0, 0])
    assert np.allclose(plant.GetJointByName("base_z").translation_axis(), [0, 0, 1])
    for name in model.JOINT_NAMES[2:]:
        assert np.allclose(plant.GetJointByName(name).revolute_axis(), [0, 1, 0])


@pytest.mark.parametrize(
    "body, mass, inertia, com",
    [
        ("torso", 18.84, 0.2041, [0, 0, 0.1]),
        ("right_thigh", 5.024, 0.06766, [0, 0, -0.2]),
        ("left_thigh", 5.024, 0.06766, [0, 0, -0.2]),
        ("right_shank", 5.024, 0.06766, [0, 0, -0.2]),
        ("left_shank", 5.024, 0.06766, [0, 0, -0.2]),
    ],
)
def test_table1_inertias(plant_and_context, body, mass, inertia, com):
    plant, context = plant_and_context
    b = plant.GetBodyByName(body)
    m = b.default_mass()
    assert m == pytest.approx(mass)
    spatial = b.CalcSpatialInertiaInBodyFrame(context)
    assert np.allclose(spatial.get_com(), com)
    # Rotational inertia about the COM, about the pitch axis y.
    about_com = spatial.Shift(spatial.get_com()).CalcRotationalInertia()
    assert about_com.get_moments()[1] == pytest.approx(inertia)


def test_total_mass_and_link_lengths(plant_and_context):
    plant, context = plant_and_context
    assert plant.CalcTotalMass(context) == pytest.approx(38.936)
    for side in ("right", "left"):
        knee = plant.GetJointByName(f"{side}_knee")
        assert np.allclose(
            knee.frame_on_parent().GetFixedPoseInBodyFrame().translation()[[0, 2]], [0, -0.4]
        )


def _plant_with_scene_graph():
    from pydrake.geometry import SceneGraph
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.systems.framework import DiagramBuilder

    from lipwalk_drake.diagram import add_biped

    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(0.001))
    scene_graph = builder.AddSystem(SceneGraph())
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_biped(plant)
    plant.Finalize()
    return plant, scene_graph


def test_only_the_feet_collide_and_never_with_each_other():
    plant, scene_graph = _plant_with_scene_graph()
    bodies = ("torso", "right_thigh", "left_thigh", "right_shank", "left_shank")
    colliding = [n for n in bodies if plant.GetCollisionGeometriesForBody(plant.GetBodyByName(n))]
    assert colliding == ["right_shank", "left_shank"]
    ids = [plant.GetCollisionGeometriesForBody(plant.GetBodyByName(n)) for n in colliding]
    assert [len(i) for i in ids] == [1, 1]
    inspector = scene_graph.model_inspector()
    assert inspector.CollisionFiltered(ids[0][0], ids[1][0])
    # The foot is a sphere of FOOT_RADIUS centred on the shank tip.
    shape = inspector.GetShape(ids[0][0])
    assert shape.radius() == pytest.approx(model.FOOT_RADIUS)
    assert np.allclose(inspector.GetPoseInFrame(ids[0][0]).translation(), [0, 0, -0.4])


def _table2_context(plant_and_context):
    plant, context = plant_and_context
    q = model.table2_positions()
    plant.SetPositions(context, q)
    return plant, context


def _foot_point(plant, context, shank):
    pose = plant.GetFrameByName(shank).CalcPoseInWorld(context)
    return pose.translation() + pose.rotation().matrix() @ np.array([0, 0, -0.4])


def test_table2_hip_height_over_stance_foot(plant_and_context):
    plant, context = _table2_context(plant_and_context)
    hip = plant.GetFrameByName("torso").CalcPoseInWorld(context).translation()
    right = _foot_point(plant, context, "right_shank")
    assert hip[2] - right[2] == pytest.approx(0.8 * math.cos(0.3554), abs=1e-9)
    assert hip[2] - right[2] == pytest.approx(0.75, abs=1e-4)
    # The stance foot sphere just touches the ground.
    assert right[2] == pytest.approx(model.FOOT_RADIUS, abs=1e-12)


def test_table2_swing_foot_height_and_feet_under_hip(plant_and_context):
    plant, context = _table2_context(plant_and_context)
    hip = plant.GetFrameByName("torso").CalcPoseInWorld(context).translation()
    right = _foot_point(plant, context, "right_shank")
    left = _foot_point(plant, context, "left_shank")
    assert left[2] - right[2] == pytest.approx(0.04, abs=1e-3)
    assert right[0] == pytest.approx(hip[0], abs=1e-9)
    assert left[0] == pytest.approx(hip[0], abs=1e-9)
    # Knees bent forward: both knees ahead of the hip.
    for side in ("right", "left"):
        knee = plant.GetFrameByName(f"{side}_shank").CalcPoseInWorld(context).translation()
        assert knee[0] > hip[0] + 0.1


def test_table2_com_ahead_of_stance_foot(plant_and_context):
    plant, context = _table2_context(plant_and_context)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    right = _foot_point(plant, context, "right_shank")
    assert com[0] - right[0] == pytest.approx(0.042, abs=1e-3)


def test_closed_form_kinematics_match_plant(plant_and_context):
    plant, context = plant_and_context
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, model.NQ)
        plant.SetPositions(context, q)
        feet = model.foot_points(q)
        for leg, shank in enumerate(model.SHANK_BODIES):
            p = _foot_point(plant, context, shank)
            assert np.allclose(feet[leg], p[[0, 2]], atol=1e-12)
        com = plant.CalcCenterOfMassPositionInWorld(context)
        assert np.allclose(model.com_position(q), com[[0, 2]], atol=1e-12)


def test_foot_heights_by_hand():
    """World z of each foot point: hip height minus the two links' vertical extents, 0.4 m each
    times the cosine of its absolute angle (pitch + hip, then + knee)."""
    q = [0.0] * model.NQ
    q[model.Q_Z] = 1.0
    # right: thigh at 60 deg, shank back to vertical -> 0.4 (cos 60 + cos 0) = 0.6 m below
    q[model.Q_RHIP], q[model.Q_RKNEE] = math.pi / 3, -math.pi / 3
    # left: straight down -> 0.8 m below
    assert model.foot_heights(q) == pytest.approx((0.4, 0.2), abs=1e-15)
    # a torso pitch of 90 deg turns the straight left leg horizontal (its foot at hip height),
    # the right thigh to 150 deg and its shank to 90: the foot 0.4 sin 60 = 0.346 m above the hip
    q[model.Q_PITCH] = math.pi / 2
    right, left = model.foot_heights(q)
    assert right == pytest.approx(1.0 + 0.4 * math.sqrt(3) / 2, abs=1e-12)
    assert left == pytest.approx(1.0, abs=1e-12)
    # the z column of foot_points, bit for bit, at any posture
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, model.NQ)
        assert model.foot_heights(q.tolist()) == tuple(model.foot_points(q)[:, 1])


def test_missing_model_folder_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv("LIPWALK_MODELS_DIR", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="package.xml"):
        model.models_dir()


def test_leg_reach_is_the_stretched_leg_over_the_ground():
    from lipwalk_drake import model

    # a leg of 0.8 m from a hip 0.75 m up touches the ground 0.278 m ahead (Pythagoras)
    assert model.leg_reach(0.75) == pytest.approx(0.2784, abs=1e-4)
    assert model.leg_reach(model.LEG_LENGTH) == 0.0


def test_swing_accel_bound_from_the_parsed_legs_inertia(plant_and_context):
    """model.swing_accel_bound: torque * 0.8 m / I, I the stretched leg's (thigh + shank)
    moment of inertia about its hip joint, here from the parsed plant (both legs straight at
    the default state: knee 0) with Drake's composite spatial inertia about the thigh frame's
    origin (the hip joint)."""
    plant, context = plant_and_context
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, np.zeros(plant.num_positions()))
    thigh = plant.GetBodyByName("right_thigh")
    bodies = [thigh.index(), plant.GetBodyByName("right_shank").index()]
    assert np.allclose(thigh.body_frame().CalcPoseInWorld(ctx).translation()[[0, 2]], [0, 0])
    inertia = plant.CalcSpatialInertia(ctx, thigh.body_frame(), bodies)
    i_hip = inertia.CalcRotationalInertia().get_moments()[1]
    assert i_hip == pytest.approx(model.LEG_INERTIA_HIP, rel=1e-9)
    assert model.swing_accel_bound(150.0) == pytest.approx(150.0 * 0.8 / i_hip, rel=1e-9)
