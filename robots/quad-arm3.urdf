<?xml version="1.0"?>
<!-- quad-arm3: a robot of uam's own design (quad-arm3.toml holds its rotors).

     A quadrotor base of 1.55 kg in the X layout (frame, electronics and a 4S battery 1.5 kg,
     an arm mount 0.05 kg), its rotors 0.25 m from its centre, and a three-joint arm hanging
     under it: a turret (yaw), a shoulder and an elbow (pitch), and a gripper (the end
     effector, its frame at the fingertips). At q = 0 the arm hangs straight down along -z
     of the base, every centre of mass on that line (no joint carries a gravity torque).

     Inertias: the base's are estimated from its parts (a 1.0 kg centre box 0.2 x 0.12 x 0.08,
     four 0.04 kg arms, four 0.08 kg motors with propellers at 0.25 m); the arm's links are
     solid boxes and cylinders of their size and mass (box a x b x c: Ixx = m (b^2 + c^2) / 12
     ...; cylinder r, h about its axis z: Izz = m r^2 / 2, Ixx = Iyy = m (3 r^2 + h^2) / 12).
     Masses: kg; lengths: m; inertias: kg m^2 about the centre of mass; efforts: N m;
     damping: N m s/rad (its choice and the stability computation: quad-arm3.toml). -->
<robot name="quad-arm3">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0134" ixy="0" ixz="0" iyy="0.0155" iyz="0" izz="0.028"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.12 0.08"/></geometry>
    </visual>
    <visual> <!-- arm 1, towards rotor 1 -->
      <origin xyz="0.088388 0.088388 0.01" rpy="0 1.5707963267948966 0.785398"/>
      <geometry><cylinder radius="0.011" length="0.25"/></geometry>
    </visual>
    <visual> <!-- arm 2, towards rotor 2 -->
      <origin xyz="-0.088388 0.088388 0.01" rpy="0 1.5707963267948966 2.356194"/>
      <geometry><cylinder radius="0.011" length="0.25"/></geometry>
    </visual>
    <visual> <!-- arm 3, towards rotor 3 -->
      <origin xyz="-0.088388 -0.088388 0.01" rpy="0 1.5707963267948966 -2.356194"/>
      <geometry><cylinder radius="0.011" length="0.25"/></geometry>
    </visual>
    <visual> <!-- arm 4, towards rotor 4 -->
      <origin xyz="0.088388 -0.088388 0.01" rpy="0 1.5707963267948966 -0.785398"/>
      <geometry><cylinder radius="0.011" length="0.25"/></geometry>
    </visual>
  </link>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_mount"/>
    <origin xyz="0 0 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="arm_mount"> <!-- a bracket, box 0.06 x 0.06 x 0.02 -->
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.67e-5" ixy="0" ixz="0" iyy="1.67e-5" iyz="0" izz="3e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.06 0.06 0.02"/></geometry>
    </visual>
  </link>
  <joint name="turret_yaw" type="revolute">
    <parent link="arm_mount"/>
    <child link="turret"/>
    <origin xyz="0 0 -0.02" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="2" velocity="5"/>
    <dynamics damping="0.02"/>
  </joint>
  <link name="turret"> <!-- cylinder r 0.035, h 0.05 -->
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="7.72e-5" ixy="0" ixz="0" iyy="7.72e-5" iyz="0" izz="9.19e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.05"/></geometry>
    </visual>
  </link>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9" upper="1.9" effort="2" velocity="5"/>
    <dynamics damping="0.03"/>
  </joint>
  <link name="upper_arm"> <!-- box 0.035 x 0.035 x 0.25 -->
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="1.06e-3" ixy="0" ixz="0" iyy="1.06e-3" iyz="0" izz="4.08e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><box size="0.035 0.035 0.25"/></geometry>
    </visual>
  </link>
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.2" upper="2.2" effort="1" velocity="6"/>
    <dynamics damping="0.02"/>
  </joint>
  <link name="forearm"> <!-- box 0.03 x 0.03 x 0.2 -->
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="4.09e-4" ixy="0" ixz="0" iyy="4.09e-4" iyz="0" izz="1.8e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.2"/></geometry>
    </visual>
  </link>
  <joint name="gripper_joint" type="fixed">
    <parent link="forearm"/>
    <child link="gripper"/>
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
  </joint>
  <link name="gripper"> <!-- box 0.08 x 0.03 x 0.05 above the fingertips -->
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="2.27e-5" ixy="0" ixz="0" iyy="5.93e-5" iyz="0" izz="4.87e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.08 0.03 0.05"/></geometry>
    </visual>
  </link>
</robot>
