<?xml version="1.0"?>
<!--
  Planar 5-link point-foot biped of Table 1 of "Online biped walking pattern generation with
  contact consistency". World frame: x forward, z up, y to the robot's left; all motion is in the
  x-z (sagittal) plane and every rotation is about +y (positive = the link's -z end swings
  toward -x; for the torso, positive pitch tips its top forward).

  Generalized positions (plant order, see lipwalk_drake/model.py):
    base_x      [m]   hip (torso frame origin) horizontal position
    base_z      [m]   hip height above the ground plane z = 0
    base_pitch  [rad] torso pitch (paper theta), 0 = upright
    right_hip, right_knee, left_hip, left_knee [rad]
  Actuators (plant actuation order): right_hip_motor, right_knee_motor, left_hip_motor,
  left_knee_motor; no effort limit here: the scenario's torque limit is applied by the controller.
  The base is free in the sagittal plane through two massless prismatic links and one revolute
  joint, all inside this file.
-->
<robot name="lipwalk_biped">
  <link name="world"/>
  <link name="base_x_link"/>
  <link name="base_z_link"/>
  <joint name="base_x" type="prismatic">
    <parent link="world"/>
    <child link="base_x_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="1000"/>
  </joint>
  <joint name="base_z" type="prismatic">
    <parent link="base_x_link"/>
    <child link="base_z_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="1000"/>
  </joint>
  <link name="torso">
    <!-- Table 1: 18.84 kg, 0.3 m long, I = 0.2041 kg m^2 about its COM, COM 0.1 m above the hip.
         The link frame is at the hip joint. -->
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="18.84"/>
      <inertia ixx="0.2041" ixy="0" ixz="0" iyy="0.2041" iyz="0" izz="0.2041"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15"/>
      <geometry><box size="0.08 0.2 0.3"/></geometry>
      <material name="torso_color"><color rgba="0.55 0.6 0.7 1"/></material>
    </visual>
  </link>
  <joint name="base_pitch" type="continuous">
    <parent link="base_z_link"/>
    <child link="torso"/>
    <axis xyz="0 1 0"/>
  </joint>
  <!-- Feet never collide with each other. -->
  <drake:collision_filter_group name="feet">
    <drake:member link="left_shank"/>
    <drake:member link="right_shank"/>
    <drake:ignored_collision_filter_group name="feet"/>
  </drake:collision_filter_group>

  <!-- ============ right leg (drawn at y = -0.06 m; the offset has no dynamic effect) ===== -->
  <link name="right_thigh">
    <!-- Table 1: 5.024 kg, 0.4 m, I = 0.06766 kg m^2 about the COM, COM 0.2 m below the hip. -->
    <inertial>
      <origin xyz="0 0 -0.2"/>
      <mass value="5.024"/>
      <inertia ixx="0.06766" ixy="0" ixz="0" iyy="0.06766" iyz="0" izz="0.06766"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2"/>
      <geometry><box size="0.04 0.03 0.4"/></geometry>
      <material name="right_color"><color rgba="0.85 0.35 0.3 1"/></material>
    </visual>
  </link>
  <link name="right_shank">
    <!-- Table 1: 5.024 kg, 0.4 m, I = 0.06766 kg m^2 about the COM, COM 0.2 m below the knee. -->
    <inertial>
      <origin xyz="0 0 -0.2"/>
      <mass value="5.024"/>
      <inertia ixx="0.06766" ixy="0" ixz="0" iyy="0.06766" iyz="0" izz="0.06766"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2"/>
      <geometry><box size="0.035 0.03 0.4"/></geometry>
      <material name="right_color"><color rgba="0.85 0.35 0.3 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 -0.4"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="foot_color"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <!-- The point foot: a 1 cm sphere centred on the shank tip, the robot's only collision
         geometry. Contact model, stiffness, friction and hydroelastic modulus are given by the
         scenario (lipwalk_drake.diagram applies them as default proximity properties). -->
    <collision name="right_foot">
      <origin xyz="0 0 -0.4"/>
      <geometry><sphere radius="0.01"/></geometry>
    </collision>
  </link>
  <joint name="right_hip" type="continuous">
    <!-- Hip: thigh relative to torso (paper theta_2). Positive = rotation about +y, which swings
         the foot BACKWARD (-x); Table 2 hips are negative (thigh forward). -->
    <parent link="torso"/>
    <child link="right_thigh"/>
    <origin xyz="0 -0.06 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="right_knee" type="continuous">
    <!-- Knee: shank relative to thigh (paper theta_1). Positive = rotation about +y, shank swings
         backward, i.e. the knee bends forward as a human knee does; Table 2 knees are positive. -->
    <parent link="right_thigh"/>
    <child link="right_shank"/>
    <origin xyz="0 0 -0.4"/>
    <axis xyz="0 1 0"/>
  </joint>
  <transmission name="right_hip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_hip"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_hip_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="right_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_knee_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>

  <!-- ============ left leg (drawn at y = 0.06 m; the offset has no dynamic effect) ===== -->
  <link name="left_thigh">
    <!-- Table 1: 5.024 kg, 0.4 m, I = 0.06766 kg m^2 about the COM, COM 0.2 m below the hip. -->
    <inertial>
      <origin xyz="0 0 -0.2"/>
      <mass value="5.024"/>
      <inertia ixx="0.06766" ixy="0" ixz="0" iyy="0.06766" iyz="0" izz="0.06766"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2"/>
      <geometry><box size="0.04 0.03 0.4"/></geometry>
      <material name="left_color"><color rgba="0.3 0.5 0.85 1"/></material>
    </visual>
  </link>
  <link name="left_shank">
    <!-- Table 1: 5.024 kg, 0.4 m, I = 0.06766 kg m^2 about the COM, COM 0.2 m below the knee. -->
    <inertial>
      <origin xyz="0 0 -0.2"/>
      <mass value="5.024"/>
      <inertia ixx="0.06766" ixy="0" ixz="0" iyy="0.06766" iyz="0" izz="0.06766"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2"/>
      <geometry><box size="0.035 0.03 0.4"/></geometry>
      <material name="left_color"><color rgba="0.3 0.5 0.85 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 -0.4"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="foot_color"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <!-- The point foot: a 1 cm sphere centred on the shank tip, the robot's only collision
         geometry. Contact model, stiffness, friction and hydroelastic modulus are given by the
         scenario (lipwalk_drake.diagram applies them as default proximity properties). -->
    <collision name="left_foot">
      <origin xyz="0 0 -0.4"/>
      <geometry><sphere radius="0.01"/></geometry>
    </collision>
  </link>
  <joint name="left_hip" type="continuous">
    <!-- Hip: thigh relative to torso (paper theta_2). Positive = rotation about +y, which swings
         the foot BACKWARD (-x); Table 2 hips are negative (thigh forward). -->
    <parent link="torso"/>
    <child link="left_thigh"/>
    <origin xyz="0 0.06 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="left_knee" type="continuous">
    <!-- Knee: shank relative to thigh (paper theta_1). Positive = rotation about +y, shank swings
         backward, i.e. the knee bends forward as a human knee does; Table 2 knees are positive. -->
    <parent link="left_thigh"/>
    <child link="left_shank"/>
    <origin xyz="0 0 -0.4"/>
    <axis xyz="0 1 0"/>
  </joint>
  <transmission name="left_hip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_hip"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_hip_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="left_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_knee_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
