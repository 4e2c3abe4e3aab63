<?xml version="1.0"?>
<!-- hextilt-arm5: a robot of uam's own design (hextilt-arm5.toml holds its rotors; the parallel
     twin hex-arm5-parallel.toml uses this URDF too).

     A hexarotor base of 1.03 kg (frame, electronics and battery 1.0 kg, an arm mount 0.03 kg)
     whose rotors sit 0.392 m from its centre, and a light five-joint arm hanging under it:
     yaw, shoulder pitch, elbow pitch, wrist roll, wrist pitch, and a gripper (the end
     effector, its frame at the fingertips). At q = 0 the arm hangs straight down along -z
     of the base, every centre of mass on that line (no joint carries a gravity torque).

     Inertias: the base's are estimated from its parts (0.5 kg centre box, six 0.025 kg arms,
     six 0.05 kg motors with propellers at 0.39 m, a battery); the arm's links are solid
     boxes and cylinders of their size and mass (box a x b x c: Ixx = m (b^2 + c^2) / 12 ...;
     cylinder r, h about its axis z: Izz = m r^2 / 2, Ixx = Iyy = m (3 r^2 + h^2) / 12).
     Masses: kg; lengths: m; inertias: kg m^2 about the centre of mass; efforts: N m;
     damping: N m s/rad (its choice and the stability computation: hextilt-arm5.toml). -->
<robot name="hextilt-arm5">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0275" ixy="0" ixz="0" iyy="0.0275" iyz="0" izz="0.052"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.18 0.18 0.05"/></geometry>
    </visual>
    <visual> <!-- arm 1, towards rotor 1 -->
      <origin xyz="0.195399 0.014969 -0.035" rpy="0 1.5707963267948966 0.0765"/>
      <geometry><cylinder radius="0.009" length="0.39"/></geometry>
    </visual>
    <visual> <!-- arm 2, towards rotor 2 -->
      <origin xyz="0.110662 0.161736 -0.035" rpy="0 1.5707963267948966 0.9707"/>
      <geometry><cylinder radius="0.009" length="0.39"/></geometry>
    </visual>
    <visual> <!-- arm 3, towards rotor 3 -->
      <origin xyz="-0.110662 0.161736 -0.035" rpy="0 1.5707963267948966 2.1709"/>
      <geometry><cylinder radius="0.009" length="0.39"/></geometry>
    </visual>
    <visual> <!-- arm 4, towards rotor 4 -->
      <origin xyz="-0.195399 0.014969 -0.035" rpy="0 1.5707963267948966 3.0651"/>
      <geometry><cylinder radius="0.009" length="0.39"/></geometry>
    </visual>
    <visual> <!-- arm 5, towards rotor 5 -->
      <origin xyz="-0.084736 -0.176704 -0.035" rpy="0 1.5707963267948966 -2.0179"/>
      <geometry><cylinder radius="0.009" length="0.39"/></geometry>
    </visual>
    <visual> <!-- arm 6, towards rotor 6 -->
      <origin xyz="0.084736 -0.176704 -0.035" rpy="0 1.5707963267948966 -1.1237"/>
      <geometry><cylinder radius="0.009" length="0.39"/></geometry>
    </visual>
  </link>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_mount"/>
    <origin xyz="0 0 -0.025" rpy="0 0 0"/>
  </joint>
  <link name="arm_mount"> <!-- a bracket, box 0.05 x 0.05 x 0.02 -->
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="7.25e-6" ixy="0" ixz="0" iyy="7.25e-6" iyz="0" izz="1.25e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.02"/></geometry>
    </visual>
  </link>
  <joint name="arm_yaw" type="revolute">
    <parent link="arm_mount"/>
    <child link="arm_link1"/>
    <origin xyz="0 0 -0.02" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.67" upper="1.67" effort="1" velocity="6"/>
    <dynamics damping="0.01"/>
  </joint>
  <link name="arm_link1"> <!-- the shoulder housing: cylinder r 0.02, h 0.04 -->
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="1.87e-5" ixy="0" ixz="0" iyy="1.87e-5" iyz="0" izz="1.6e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.04"/></geometry>
    </visual>
  </link>
  <joint name="arm_shoulder" type="revolute">
    <parent link="arm_link1"/>
    <child link="arm_link2"/>
    <origin xyz="0 0 -0.04" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.67" upper="1.67" effort="1" velocity="6"/>
    <dynamics damping="0.01"/>
  </joint>
  <link name="arm_link2"> <!-- the upper arm: box 0.03 x 0.03 x 0.16 -->
    <inertial>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="2.65e-4" ixy="0" ixz="0" iyy="2.65e-4" iyz="0" izz="1.8e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.16"/></geometry>
    </visual>
  </link>
  <joint name="arm_elbow" type="revolute">
    <parent link="arm_link2"/>
    <child link="arm_link3"/>
    <origin xyz="0 0 -0.16" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.67" upper="1.67" effort="0.3" velocity="6"/>
    <dynamics damping="0.005"/>
  </joint>
  <link name="arm_link3"> <!-- the forearm: box 0.025 x 0.025 x 0.12 -->
    <inertial>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="8.76e-5" ixy="0" ixz="0" iyy="8.76e-5" iyz="0" izz="7.29e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <geometry><box size="0.025 0.025 0.12"/></geometry>
    </visual>
  </link>
  <joint name="arm_wrist_roll" type="revolute">
    <parent link="arm_link3"/>
    <child link="arm_link4"/>
    <origin xyz="0 0 -0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.67" upper="1.67" effort="0.3" velocity="8"/>
    <dynamics damping="0.002"/>
  </joint>
  <link name="arm_link4"> <!-- the wrist: cylinder r 0.018, h 0.03 -->
    <inertial>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="4.68e-6" ixy="0" ixz="0" iyy="4.68e-6" iyz="0" izz="4.86e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
    </visual>
  </link>
  <joint name="arm_wrist_pitch" type="revolute">
    <parent link="arm_link4"/>
    <child link="arm_link5"/>
    <origin xyz="0 0 -0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.67" upper="1.67" effort="0.3" velocity="8"/>
    <dynamics damping="0.002"/>
  </joint>
  <link name="arm_link5"> <!-- the hand: box 0.05 x 0.03 x 0.04 -->
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="8.33e-6" ixy="0" ixz="0" iyy="1.37e-5" iyz="0" izz="1.13e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.05 0.03 0.04"/></geometry>
    </visual>
  </link>
  <joint name="gripper_joint" type="fixed">
    <parent link="arm_link5"/>
    <child link="gripper"/>
    <origin xyz="0 0 -0.07" rpy="0 0 0"/>
  </joint>
  <link name="gripper"> <!-- two fingers, as one box 0.06 x 0.02 x 0.03 above the fingertips -->
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.025"/>
      <inertia ixx="2.71e-6" ixy="0" ixz="0" iyy="9.37e-6" iyz="0" izz="8.33e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.06 0.02 0.03"/></geometry>
    </visual>
  </link>
</robot>
