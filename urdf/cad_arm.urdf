<?xml version="1.0" encoding="utf-8"?>
<!-- This URDF was automatically created by SolidWorks to URDF Exporter! Originally created by Stephen Brawner (brawner@gmail.com)
     Commit Version: 1.6.0-4-g7f85cfe  Build Version: 1.6.7995.38578
     For more information, please see http://wiki.ros.org/sw_urdf_exporter -->
<!-- cad_arm (an uar-pin example robot, written in the style a CAD exporter writes): a wide-X quadrotor
     (1.95 kg, 10-inch props at x = +-0.15 m, y = +-0.22 m, 0.045 m above the CoM; the motors are part of
     Body_Link) with a 2-joint pitch-pitch arm mounted 0.04 m ahead of the CoM, hanging down at q = 0 and
     swinging forward for q > 0; the tool frame is Gripper_TCP_Link. As exporters do: the root link is
     not base_link, every inertia is given in a rotated (principal) frame, the joint frames are rotated,
     the meshes are package:// files (not shipped: dynamics do not need them) and the URDF has no rotor
     frames: cad_arm.toml gives the rotors as poses. Body_Link's origin is the body's CoM; its axes are
     x forward, y left, z up. SI units. -->
<robot
  name="my_uav_description">
  <link
    name="Body_Link">
    <inertial>
      <origin
        xyz="0 0 0"
        rpy="0.0087266 -0.017453 1.5795" />
      <mass
        value="1.65" />
      <inertia
        ixx="0.011"
        ixy="-2.1E-05"
        ixz="1.3E-05"
        iyy="0.015"
        iyz="-4.0E-06"
        izz="0.0245" />
    </inertial>
    <visual>
      <origin
        xyz="0 0 0"
        rpy="0 0 0" />
      <geometry>
        <mesh
          filename="package://my_uav_description/meshes/Body_Link.STL" />
      </geometry>
      <material
        name="">
        <color
          rgba="0.298039215686275 0.298039215686275 0.298039215686275 1" />
      </material>
    </visual>
    <collision>
      <origin
        xyz="0 0 0"
        rpy="0 0 0" />
      <geometry>
        <mesh
          filename="package://my_uav_description/meshes/Body_Link_collision.STL" />
      </geometry>
    </collision>
  </link>
  <link
    name="Shoulder_Servo_Bracket_Assembly_Link">
    <inertial>
      <origin
        xyz="0.00012 -0.08 0.0003"
        rpy="-1.5533 0.021468 0.0087266" />
      <mass
        value="0.14" />
      <inertia
        ixx="0.00031"
        ixy="0"
        ixz="0"
        iyy="0.00030"
        iyz="0"
        izz="1.6E-05" />
    </inertial>
    <visual>
      <origin
        xyz="0 0 0"
        rpy="0 0 0" />
      <geometry>
        <mesh
          filename="package://my_uav_description/meshes/Shoulder_Servo_Bracket_Assembly_Link.STL" />
      </geometry>
      <material
        name="">
        <color
          rgba="0.898039215686275 0.917647058823529 0.929411764705882 1" />
      </material>
    </visual>
    <collision>
      <origin
        xyz="0 0 0"
        rpy="0 0 0" />
      <geometry>
        <mesh
          filename="package://my_uav_description/meshes/Shoulder_Servo_Bracket_Assembly_Link.STL" />
      </geometry>
    </collision>
  </link>
  <joint
    name="Body_Link_to_Shoulder_Servo_Bracket_Revolute_1"
    type="revolute">
    <origin
      xyz="0.04 0 -0.055"
      rpy="1.5707963267949 0 0" />
    <parent
      link="Body_Link" />
    <child
      link="Shoulder_Servo_Bracket_Assembly_Link" />
    <axis
      xyz="0 0 1" />
    <limit
      lower="-0.35"
      upper="1.75"
      effort="6"
      velocity="6" />
  </joint>
  <link
    name="Forearm_CarbonTube_D12_Assembly_Link">
    <inertial>
      <origin
        xyz="-0.0002 0.07 0"
        rpy="1.5708 0.034907 -0.012217" />
      <mass
        value="0.1" />
      <inertia
        ixx="0.00017"
        ixy="0"
        ixz="0"
        iyy="0.00017"
        iyz="0"
        izz="9.0E-06" />
    </inertial>
    <visual>
      <origin
        xyz="0 0 0"
        rpy="0 0 0" />
      <geometry>
        <mesh
          filename="package://my_uav_description/meshes/Forearm_CarbonTube_D12_Assembly_Link.STL" />
      </geometry>
      <material
        name="">
        <color
          rgba="0.1 0.1 0.1 1" />
      </material>
    </visual>
    <collision>
      <origin
        xyz="0 0 0"
        rpy="0 0 0" />
      <geometry>
        <mesh
          filename="package://my_uav_description/meshes/Forearm_CarbonTube_D12_Assembly_Link.STL" />
      </geometry>
    </collision>
  </link>
  <joint
    name="Shoulder_Servo_Bracket_to_Forearm_Revolute_2"
    type="revolute">
    <origin
      xyz="0 -0.16 0"
      rpy="0 0 3.14159265358979" />
    <parent
      link="Shoulder_Servo_Bracket_Assembly_Link" />
    <child
      link="Forearm_CarbonTube_D12_Assembly_Link" />
    <axis
      xyz="0 0 1" />
    <limit
      lower="-1.9"
      upper="1.9"
      effort="2.5"
      velocity="6" />
  </joint>
  <link
    name="Gripper_Jaw_Assembly_v3_Link">
    <inertial>
      <origin
        xyz="0.0004 0.025 0.001"
        rpy="0.17453 -0.087266 0.26180" />
      <mass
        value="0.06" />
      <inertia
        ixx="2.1E-05"
        ixy="1.0E-07"
        ixz="0"
        iyy="1.7E-05"
        iyz="-2.0E-07"
        izz="1.4E-05" />
    </inertial>
    <visual>
      <origin
        xyz="0 0 0"
        rpy="0 0 0" />
      <geometry>
        <mesh
          filename="package://my_uav_description/meshes/Gripper_Jaw_Assembly_v3_Link.STL" />
      </geometry>
      <material
        name="">
        <color
          rgba="0.792156862745098 0.819607843137255 0.933333333333333 1" />
      </material>
    </visual>
    <collision>
      <origin
        xyz="0 0 0"
        rpy="0 0 0" />
      <geometry>
        <mesh
          filename="package://my_uav_description/meshes/Gripper_Jaw_Assembly_v3_Link.STL" />
      </geometry>
    </collision>
  </link>
  <joint
    name="Forearm_to_Gripper_Jaw_Fixed_3"
    type="fixed">
    <origin
      xyz="0 0.14 0"
      rpy="0 0 0" />
    <parent
      link="Forearm_CarbonTube_D12_Assembly_Link" />
    <child
      link="Gripper_Jaw_Assembly_v3_Link" />
    <axis
      xyz="0 0 0" />
  </joint>
  <link
    name="Gripper_TCP_Link" />
  <joint
    name="Gripper_Jaw_to_TCP_Fixed_4"
    type="fixed">
    <origin
      xyz="0 0.065 0"
      rpy="-1.5707963267949 0 0" />
    <parent
      link="Gripper_Jaw_Assembly_v3_Link" />
    <child
      link="Gripper_TCP_Link" />
    <axis
      xyz="0 0 0" />
  </joint>
</robot>
