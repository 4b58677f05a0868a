<?xml version="1.0"?>
<!-- Registers this folder as the ROS-style package "lipwalk_drake", so that the
     model loads as package://lipwalk_drake/biped.urdf with no network access. -->
<package format="2">
  <name>lipwalk_drake</name>
  <version>0.1.0</version>
  <description>Planar 5-link point-foot biped of Table 1 (lipwalk_drake).</description>
  <maintainer email="lipwalk@example.invalid">lipwalk_drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
