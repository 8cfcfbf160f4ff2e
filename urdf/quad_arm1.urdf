<?xml version="1.0"?>
<!-- quad_arm1: an X quadrotor (1.5 kg, rotors 0.2 m from the centre, 8-inch props) carrying a
     one-joint arm (a pitch joint under the hub; the arm hangs straight down at q = 0 and swings
     forward for q > 0) and a small gripper; the tool frame is `ee`.
     Body axes: x forward, y left, z up; base_link's origin is the CoM of the hub with its motors
     (the hub link's own CoM sits 4 mm lower to balance the motors above it). SI units. -->
<robot name="quad_arm1">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="ccw"><color rgba="0.2 0.3 0.8 0.6"/></material>
  <material name="cw"><color rgba="0.8 0.2 0.2 0.6"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 -0.004" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.018"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.14 0.14 0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.070711 0.070711 0" rpy="0 1.570796 0.785398"/>
      <geometry><cylinder radius="0.008" length="0.2"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.070711 0.070711 0" rpy="0 1.570796 2.356194"/>
      <geometry><cylinder radius="0.008" length="0.2"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.070711 -0.070711 0" rpy="0 1.570796 -2.356194"/>
      <geometry><cylinder radius="0.008" length="0.2"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0.070711 -0.070711 0" rpy="0 1.570796 -0.785398"/>
      <geometry><cylinder radius="0.008" length="0.2"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- prop_front_left: azimuth 45 deg, spin +1; frame z = thrust axis (up) -->
  <link name="prop_front_left">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="6.2e-06" ixy="0" ixz="0" iyy="6.2e-06" iyz="0" izz="4.9e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1016" length="0.004"/></geometry>
      <material name="ccw"/>
    </visual>
  </link>
  <joint name="prop_front_left_mount" type="fixed">
    <parent link="base_link"/>
    <child link="prop_front_left"/>
    <origin xyz="0.141421 0.141421 0.03" rpy="0 0 0"/>
  </joint>
  <!-- prop_rear_left: azimuth 135 deg, spin -1; frame z = thrust axis (up) -->
  <link name="prop_rear_left">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="6.2e-06" ixy="0" ixz="0" iyy="6.2e-06" iyz="0" izz="4.9e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1016" length="0.004"/></geometry>
      <material name="cw"/>
    </visual>
  </link>
  <joint name="prop_rear_left_mount" type="fixed">
    <parent link="base_link"/>
    <child link="prop_rear_left"/>
    <origin xyz="-0.141421 0.141421 0.03" rpy="0 0 0"/>
  </joint>
  <!-- prop_rear_right: azimuth 225 deg, spin +1; frame z = thrust axis (up) -->
  <link name="prop_rear_right">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="6.2e-06" ixy="0" ixz="0" iyy="6.2e-06" iyz="0" izz="4.9e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1016" length="0.004"/></geometry>
      <material name="ccw"/>
    </visual>
  </link>
  <joint name="prop_rear_right_mount" type="fixed">
    <parent link="base_link"/>
    <child link="prop_rear_right"/>
    <origin xyz="-0.141421 -0.141421 0.03" rpy="0 0 0"/>
  </joint>
  <!-- prop_front_right: azimuth 315 deg, spin -1; frame z = thrust axis (up) -->
  <link name="prop_front_right">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="6.2e-06" ixy="0" ixz="0" iyy="6.2e-06" iyz="0" izz="4.9e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1016" length="0.004"/></geometry>
      <material name="cw"/>
    </visual>
  </link>
  <joint name="prop_front_right_mount" type="fixed">
    <parent link="base_link"/>
    <child link="prop_front_right"/>
    <origin xyz="0.141421 -0.141421 0.03" rpy="0 0 0"/>
  </joint>
  <!-- the arm: hangs along -z at q = 0; q > 0 swings it forward (about -y) -->
  <joint name="shoulder_pitch" type="revolute">
    <parent link="base_link"/>
    <child link="arm_link"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="1.8" effort="3" velocity="5"/>
  </joint>
  <link name="arm_link">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="0.22"/>
      <inertia ixx="0.001064" ixy="0" ixz="0" iyy="0.001064" iyz="0" izz="1.584e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.24"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="gripper_mount" type="fixed">
    <parent link="arm_link"/>
    <child link="gripper"/>
    <origin xyz="0 0 -0.24" rpy="0 0 0"/>
  </joint>
  <link name="gripper">
    <inertial>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="1.667e-05" ixy="0" ixz="0" iyy="3e-05" iyz="0" izz="3.467e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><box size="0.06 0.04 0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="gripper"/>
    <child link="ee"/>
    <origin xyz="0 0 -0.03" rpy="0 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
