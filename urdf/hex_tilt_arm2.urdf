<?xml version="1.0"?>
<!-- hex_tilt_arm2: a hexarotor (3.36 kg; rotors 0.3 m from the centre at azimuth 0, 60, ..., 300 deg,
     10-inch props) whose rotors are tilted alternately +20 and -20 deg about their radial arm axis:
     each thrust has a tangential component (sin 20 = 34 %) that cancels over the six at equal
     thrusts, and a yaw lever l sin 20 = 0.103 m that, with the spins chosen, adds to the drag moment.
     Rotor frames rotor_1 ... rotor_6: rpy = (tilt, 0, azimuth), so z is the tilted thrust axis.
     Carries a 2-joint pitch-pitch arm under the hub (hangs down at q = 0) and a gripper (`ee`).
     Body axes: x forward, y left, z up; base_link's origin is the CoM of the hub with its motors
     (the hub link's own CoM sits 5 mm lower). SI units. -->
<robot name="hex_tilt_arm2">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="ccw"><color rgba="0.2 0.3 0.8 0.6"/></material>
  <material name="cw"><color rgba="0.8 0.2 0.2 0.6"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <mass value="2.52"/>
      <inertia ixx="0.035" ixy="0" ixz="0" iyy="0.035" iyz="0" izz="0.05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.2 0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.01" length="0.3"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0.075 0.129904 0" rpy="0 1.570796 1.047198"/>
      <geometry><cylinder radius="0.01" length="0.3"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.075 0.129904 0" rpy="0 1.570796 2.094395"/>
      <geometry><cylinder radius="0.01" length="0.3"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.15 0 0" rpy="0 1.570796 3.141593"/>
      <geometry><cylinder radius="0.01" length="0.3"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.075 -0.129904 0" rpy="0 1.570796 -2.094395"/>
      <geometry><cylinder radius="0.01" length="0.3"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0.075 -0.129904 0" rpy="0 1.570796 -1.047198"/>
      <geometry><cylinder radius="0.01" length="0.3"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- rotor_1: azimuth 0 deg, tilt +20 deg about the radial axis, spin -1 -->
  <link name="rotor_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.092e-05" ixy="0" ixz="0" iyy="1.092e-05" iyz="0" izz="1.134e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.017" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.127" length="0.004"/></geometry>
      <material name="cw"/>
    </visual>
  </link>
  <joint name="motor_mount_1" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_1"/>
    <origin xyz="0.3 0 0.03" rpy="0.349065850398866 0 0"/>
  </joint>
  <!-- rotor_2: azimuth 60 deg, tilt -20 deg about the radial axis, spin +1 -->
  <link name="rotor_2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.092e-05" ixy="0" ixz="0" iyy="1.092e-05" iyz="0" izz="1.134e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.017" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.127" length="0.004"/></geometry>
      <material name="ccw"/>
    </visual>
  </link>
  <joint name="motor_mount_2" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_2"/>
    <origin xyz="0.15 0.259807621135332 0.03" rpy="-0.349065850398866 0 1.047197551196598"/>
  </joint>
  <!-- rotor_3: azimuth 120 deg, tilt +20 deg about the radial axis, spin -1 -->
  <link name="rotor_3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.092e-05" ixy="0" ixz="0" iyy="1.092e-05" iyz="0" izz="1.134e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.017" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.127" length="0.004"/></geometry>
      <material name="cw"/>
    </visual>
  </link>
  <joint name="motor_mount_3" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_3"/>
    <origin xyz="-0.15 0.259807621135332 0.03" rpy="0.349065850398866 0 2.094395102393195"/>
  </joint>
  <!-- rotor_4: azimuth 180 deg, tilt -20 deg about the radial axis, spin +1 -->
  <link name="rotor_4">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.092e-05" ixy="0" ixz="0" iyy="1.092e-05" iyz="0" izz="1.134e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.017" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.127" length="0.004"/></geometry>
      <material name="ccw"/>
    </visual>
  </link>
  <joint name="motor_mount_4" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_4"/>
    <origin xyz="-0.3 0 0.03" rpy="-0.349065850398866 0 3.141592653589793"/>
  </joint>
  <!-- rotor_5: azimuth 240 deg, tilt +20 deg about the radial axis, spin -1 -->
  <link name="rotor_5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.092e-05" ixy="0" ixz="0" iyy="1.092e-05" iyz="0" izz="1.134e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.017" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.127" length="0.004"/></geometry>
      <material name="cw"/>
    </visual>
  </link>
  <joint name="motor_mount_5" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_5"/>
    <origin xyz="-0.15 -0.259807621135332 0.03" rpy="0.349065850398866 0 4.188790204786391"/>
  </joint>
  <!-- rotor_6: azimuth 300 deg, tilt -20 deg about the radial axis, spin +1 -->
  <link name="rotor_6">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.092e-05" ixy="0" ixz="0" iyy="1.092e-05" iyz="0" izz="1.134e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.017" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.127" length="0.004"/></geometry>
      <material name="ccw"/>
    </visual>
  </link>
  <joint name="motor_mount_6" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_6"/>
    <origin xyz="0.15 -0.259807621135332 0.03" rpy="-0.349065850398866 0 5.235987755982989"/>
  </joint>
  <!-- the arm: shoulder and elbow about -y (q > 0 swings forward); hangs down at q = 0 -->
  <joint name="shoulder_pitch" type="revolute">
    <parent link="base_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 -0.07" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.4" upper="1.6" effort="5" velocity="4"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="0.18"/>
      <inertia ixx="0.0006065" ixy="0" ixz="0" iyy="0.0006065" iyz="0" izz="1.296e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.6" upper="1.6" effort="3" velocity="5"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <mass value="0.14"/>
      <inertia ixx="0.0003815" ixy="0" ixz="0" iyy="0.0003815" iyz="0" izz="7e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.18"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="gripper_mount" type="fixed">
    <parent link="forearm"/>
    <child link="gripper"/>
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
  </joint>
  <link name="gripper">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="3.417e-05" ixy="0" ixz="0" iyy="4.333e-05" iyz="0" izz="5.083e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.06 0.05 0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="gripper"/>
    <child link="ee"/>
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
