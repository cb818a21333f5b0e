<?xml version="1.0"?>
<!-- Generated from leg.yaml by `python main.py urdf`. Do not edit:
     change the YAML file and regenerate. Units: metres, radians, kg. -->
<robot name="leg">
  <link name="base_link">
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.16489591520162103"/>
      <inertia ixx="3.1165327973106366e-05" ixy="0" ixz="0" iyy="3.1165327973106366e-05" iyz="0" izz="2.6713138262662604e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.036"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.036"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0.07009419152276297 0 0" rpy="0 0 0"/>
      <mass value="0.6483870245890903"/>
      <inertia ixx="8.555807777919664e-05" ixy="0" ixz="0" iyy="0.0020757183631277478" iyz="0" izz="0.002071266173417304"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.036"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.036"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.09400000000000001 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.15200000000000002"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.09400000000000001 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.15200000000000002"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="0.09743614931237723 0 -0.0007956777996070726" rpy="0 0 0"/>
      <mass value="0.647623617574268"/>
      <inertia ixx="7.543638288084744e-05" ixy="0" ixz="-5.0208821920582e-05" iyy="0.0023705777020024874" iyz="0" izz="0.0023713999543497786"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.015"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.015"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.10900000000000001 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.18200000000000002"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.10900000000000001 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.18200000000000002"/></geometry>
    </collision>
  </link>
  <link name="flange">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <link name="tool0">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="hip_roll" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="10.471975511965978" effort="44.0"/>
  </joint>
  <joint name="hip_pitch" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="1.5" velocity="10.471975511965978" effort="39.0"/>
  </joint>
  <joint name="knee_pitch" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="0" velocity="10.471975511965978" effort="7.1"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <parent link="link_3"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="tool0_joint" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
</robot>
