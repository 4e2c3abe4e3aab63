<?xml version="1.0"?>
<!-- [P]'s aerial manipulator: the quadrotor base and its pitch-pitch arm, from the
     parameter set params/default.toml. Written by the example write_paper_robot of
     uam-config (cargo run): do not edit by hand. The rotors
     are in paper.toml (a URDF cannot describe them). Each link points along -z of its
     frame; the cylinders are for the view only. `velocity` is not used by uam (URDF
     requires the attribute). -->
<robot name="paper">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0124" ixy="0" ixz="0" iyy="0.0124" iyz="0" izz="0.0248"/>
    </inertial>
  </link>
  <joint name="eta1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="1" velocity="1000"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.00009375" ixy="0" ixz="0" iyy="0.00009375" iyz="0" izz="0.000001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.005" length="0.15"/></geometry>
    </visual>
  </link>
  <joint name="eta2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 -0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="1" velocity="1000"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.000010416666666666666" ixy="0" ixz="0" iyy="0.000010416666666666666" iyz="0" izz="0.000001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.005" length="0.05"/></geometry>
    </visual>
  </link>
  <joint name="end_effector_joint" type="fixed">
    <parent link="link2"/>
    <child link="end_effector"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
  </joint>
  <link name="end_effector"/>
</robot>
