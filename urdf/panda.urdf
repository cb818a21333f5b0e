<?xml version="1.0"?>
<!-- Generated from panda.yaml by `python main.py urdf`. Do not edit:
     change the YAML file and regenerate. Units: metres, radians, kg. -->
<robot name="Panda">
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.12362397418675126" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04617418164503711" length="0.24724794837350253"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.12362397418675126" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04617418164503711" length="0.24724794837350253"/></geometry>
    </collision>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.851054736155526"/>
      <inertia ixx="0.005946864250085019" ixy="0" ixz="0" iyy="0.005946864250085019" iyz="0" izz="0.005097312214358589"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.051451230975898495" length="0.10290246195179699"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.051451230975898495" length="0.10290246195179699"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0 -0.08566703510973896 0" rpy="0 0 0"/>
      <mass value="7.368123429592382"/>
      <inertia ixx="0.05731435432132735" ixy="0" ixz="0" iyy="0.007383901788320994" iyz="0" izz="0.0567450041527169"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04749344397775245" length="0.0949868879555049"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04749344397775245" length="0.0949868879555049"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.14546700783920422 0" rpy="0 1.5707963267948966 -1.5707963267948966"/>
      <geometry><cylinder radius="0.03957786998146038" length="0.1959471277229035"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 -0.14546700783920422 0" rpy="0 1.5707963267948966 -1.5707963267948966"/>
      <geometry><cylinder radius="0.03957786998146038" length="0.1959471277229035"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.333069573883934"/>
      <inertia ixx="0.002579494992742772" ixy="0" ixz="0" iyy="0.002579494992742772" iyz="0" izz="0.0022109957080652335"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.043535656979606416" length="0.08707131395921283"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.043535656979606416" length="0.08707131395921283"/></geometry>
    </collision>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="-0.06105865492275423 0.10942683984113682 0" rpy="0 0 0"/>
      <mass value="7.405198908857985"/>
      <inertia ixx="0.09001951983073102" ixy="0.01737451187451687" ixz="0" iyy="0.013427831315904986" iyz="0" izz="0.09854262429457106"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03957786998146038" length="0.07915573996292076"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03957786998146038" length="0.07915573996292076"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.061038934990730195 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03298155831788365" length="0.042922130018539624"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="-0.061038934990730195 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03298155831788365" length="0.042922130018539624"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.0825 0.16231659751390473 0" rpy="0 -1.5707963267948966 -1.5707963267948966"/>
      <geometry><cylinder radius="0.03298155831788365" length="0.32463319502780946"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="-0.0825 0.16231659751390473 0" rpy="0 -1.5707963267948966 -1.5707963267948966"/>
      <geometry><cylinder radius="0.03298155831788365" length="0.32463319502780946"/></geometry>
    </collision>
  </link>
  <link name="link_5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.2778420130438677"/>
      <inertia ixx="0.0009457662468812235" ixy="0" ixz="0" iyy="0.0009457662468812235" iyz="0" izz="0.0008106567830410487"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03562008298331434" length="0.07124016596662867"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03562008298331434" length="0.07124016596662867"/></geometry>
    </collision>
  </link>
  <link name="link_6">
    <inertial>
      <origin xyz="0.0036847124075947628 0 0" rpy="0 0 0"/>
      <mass value="0.9974989840179184"/>
      <inertia ixx="0.0005596524763239623" ixy="0" ixz="0" iyy="0.0006646133609292469" iyz="0" izz="0.0005896372070381588"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0316622959851683" length="0.0633245919703366"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0316622959851683" length="0.0633245919703366"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.0367440571700656 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02638524665430692" length="0.010163522369794592"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.0367440571700656 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02638524665430692" length="0.010163522369794592"/></geometry>
    </collision>
  </link>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 0.04404585446375306" rpy="0 0 0"/>
      <mass value="0.848029968753457"/>
      <inertia ixx="0.001550603367014226" ixy="0" ixz="0" iyy="0.001550603367014226" iyz="0" izz="0.00025538188697202876"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.011543545411259277" rpy="0 0 0"/>
      <geometry><cylinder radius="0.027704508987022265" length="0.023087090822518554"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.011543545411259277" rpy="0 0 0"/>
      <geometry><cylinder radius="0.027704508987022265" length="0.023087090822518554"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.06735225449351112" rpy="0 0 0"/>
      <geometry><cylinder radius="0.023087090822518554" length="0.07929549101297773"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.06735225449351112" rpy="0 0 0"/>
      <geometry><cylinder radius="0.023087090822518554" length="0.07929549101297773"/></geometry>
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
  <joint name="panda_joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.897300663517399" upper="2.897300663517399" velocity="2.1749996432380496" effort="1559.7"/>
  </joint>
  <joint name="panda_joint2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.762799997806793" upper="1.762799997806793" velocity="2.1749996432380496" effort="1220.6"/>
  </joint>
  <joint name="panda_joint3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.897300663517399" upper="2.897300663517399" velocity="2.1749996432380496" effort="648.0"/>
  </joint>
  <joint name="panda_joint4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.071800427461044" upper="-0.06979920744575722" velocity="2.1749996432380496" effort="526.0"/>
  </joint>
  <joint name="panda_joint5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.897300663517399" upper="2.897300663517399" velocity="2.6100002700173603" effort="133.6"/>
  </joint>
  <joint name="panda_joint6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.01750041640974714" upper="3.7524997796898565" velocity="2.6100002700173603" effort="125.6"/>
  </joint>
  <joint name="panda_joint7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.897300663517399" upper="2.897300663517399" velocity="2.6100002700173603" effort="76.2"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <parent link="link_7"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="tool0_joint" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
</robot>
