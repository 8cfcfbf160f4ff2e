<?xml version="1.0"?>
<!-- x8_arm3: a coaxial X8 octorotor (5.0 kg; four arms 0.35 m long at 45, 135, 225, 315 deg, each
     with an upper and a lower 15-inch rotor 0.12 m apart, spinning opposite ways) carrying a
     3-joint yaw-pitch-pitch arm under the hub (a turret about z, then shoulder and elbow pitch
     about -y; the arm hangs straight down at q = 0) and a gripper; the tool frame is `ee`.
     Rotor frames rotor_1 ... rotor_8 (odd: upper, even: lower), z = thrust axis (both push up).
     Body axes: x forward, y left, z up; base_link's origin is the hub's CoM (the motors are
     symmetric about it). SI units. -->
<robot name="x8_arm3">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="ccw"><color rgba="0.2 0.3 0.8 0.6"/></material>
  <material name="cw"><color rgba="0.8 0.2 0.2 0.6"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.3"/>
      <inertia ixx="0.045" ixy="0" ixz="0" iyy="0.045" iyz="0" izz="0.075"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.25 0.25 0.12"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.123744 0.123744 0" rpy="0 1.570796 0.785398"/>
      <geometry><cylinder radius="0.012" length="0.35"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.123744 0.123744 0" rpy="0 1.570796 2.356194"/>
      <geometry><cylinder radius="0.012" length="0.35"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.123744 -0.123744 0" rpy="0 1.570796 -2.356194"/>
      <geometry><cylinder radius="0.012" length="0.35"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0.123744 -0.123744 0" rpy="0 1.570796 -0.785398"/>
      <geometry><cylinder radius="0.012" length="0.35"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- rotor_1: arm at azimuth 45 deg, upper rotor, spin +1 -->
  <link name="rotor_1">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.583e-05" ixy="0" ixz="0" iyy="2.583e-05" iyz="0" izz="3.125e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.035"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.005"/></geometry>
      <material name="ccw"/>
    </visual>
  </link>
  <joint name="mount_1_upper" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_1"/>
    <origin xyz="0.247487 0.247487 0.06" rpy="0 0 0"/>
  </joint>
  <!-- rotor_2: arm at azimuth 45 deg, lower rotor, spin -1 -->
  <link name="rotor_2">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.583e-05" ixy="0" ixz="0" iyy="2.583e-05" iyz="0" izz="3.125e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.035"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.005"/></geometry>
      <material name="cw"/>
    </visual>
  </link>
  <joint name="mount_2_lower" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_2"/>
    <origin xyz="0.247487 0.247487 -0.06" rpy="0 0 0"/>
  </joint>
  <!-- rotor_3: arm at azimuth 135 deg, upper rotor, spin -1 -->
  <link name="rotor_3">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.583e-05" ixy="0" ixz="0" iyy="2.583e-05" iyz="0" izz="3.125e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.035"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.005"/></geometry>
      <material name="cw"/>
    </visual>
  </link>
  <joint name="mount_3_upper" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_3"/>
    <origin xyz="-0.247487 0.247487 0.06" rpy="0 0 0"/>
  </joint>
  <!-- rotor_4: arm at azimuth 135 deg, lower rotor, spin +1 -->
  <link name="rotor_4">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.583e-05" ixy="0" ixz="0" iyy="2.583e-05" iyz="0" izz="3.125e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.035"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.005"/></geometry>
      <material name="ccw"/>
    </visual>
  </link>
  <joint name="mount_4_lower" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_4"/>
    <origin xyz="-0.247487 0.247487 -0.06" rpy="0 0 0"/>
  </joint>
  <!-- rotor_5: arm at azimuth 225 deg, upper rotor, spin +1 -->
  <link name="rotor_5">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.583e-05" ixy="0" ixz="0" iyy="2.583e-05" iyz="0" izz="3.125e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.035"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.005"/></geometry>
      <material name="ccw"/>
    </visual>
  </link>
  <joint name="mount_5_upper" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_5"/>
    <origin xyz="-0.247487 -0.247487 0.06" rpy="0 0 0"/>
  </joint>
  <!-- rotor_6: arm at azimuth 225 deg, lower rotor, spin -1 -->
  <link name="rotor_6">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.583e-05" ixy="0" ixz="0" iyy="2.583e-05" iyz="0" izz="3.125e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.035"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.005"/></geometry>
      <material name="cw"/>
    </visual>
  </link>
  <joint name="mount_6_lower" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_6"/>
    <origin xyz="-0.247487 -0.247487 -0.06" rpy="0 0 0"/>
  </joint>
  <!-- rotor_7: arm at azimuth 315 deg, upper rotor, spin -1 -->
  <link name="rotor_7">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.583e-05" ixy="0" ixz="0" iyy="2.583e-05" iyz="0" izz="3.125e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.035"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.005"/></geometry>
      <material name="cw"/>
    </visual>
  </link>
  <joint name="mount_7_upper" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_7"/>
    <origin xyz="0.247487 -0.247487 0.06" rpy="0 0 0"/>
  </joint>
  <!-- rotor_8: arm at azimuth 315 deg, lower rotor, spin +1 -->
  <link name="rotor_8">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.583e-05" ixy="0" ixz="0" iyy="2.583e-05" iyz="0" izz="3.125e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.035"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.005"/></geometry>
      <material name="ccw"/>
    </visual>
  </link>
  <joint name="mount_8_lower" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_8"/>
    <origin xyz="0.247487 -0.247487 -0.06" rpy="0 0 0"/>
  </joint>
  <!-- the arm: a turret about the hub's z axis, then two pitch joints about -y -->
  <joint name="arm_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 -0.09" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="4" velocity="4"/>
  </joint>
  <link name="turret">
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.0001521" ixy="0" ixz="0" iyy="0.0001521" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.05"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="arm_shoulder" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.3" upper="1.6" effort="10" velocity="3"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.001889" ixy="0" ixz="0" iyy="0.001889" iyz="0" izz="2.812e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.3"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="arm_elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.5" upper="1.5" effort="4" velocity="4"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.001049" ixy="0" ixz="0" iyy="0.001049" iyz="0" izz="1.44e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.25"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="gripper_mount" type="fixed">
    <parent link="forearm"/>
    <child link="gripper"/>
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
  </joint>
  <link name="gripper">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001667" ixy="0" ixz="0" iyy="0.0002133" iyz="0" izz="0.0001667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><box size="0.08 0.06 0.08"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="gripper"/>
    <child link="ee"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
