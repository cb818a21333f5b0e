<?xml version="1.0"?>
<!-- Generated from er50.yaml by `python main.py urdf`. Do not edit:
     change the YAML file and regenerate. Units: metres, radians, kg. -->
<robot name="ER50-C20">
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.20655999230428065" rpy="0 0 0"/>
      <geometry><cylinder radius="0.10357091748623928" length="0.4131199846085613"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.20655999230428065" rpy="0 0 0"/>
      <geometry><cylinder radius="0.10357091748623928" length="0.4131199846085613"/></geometry>
    </collision>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="41.810360101905225"/>
      <inertia ixx="0.31656414167932834" ixy="0" ixz="0" iyy="0.31656414167932834" iyz="0" izz="0.2713406928679957"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1139280092348632" length="0.2278560184697264"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1139280092348632" length="0.2278560184697264"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0.2894358700693248 0 0" rpy="0 0 0"/>
      <mass value="98.92503067877593"/>
      <inertia ixx="0.44801973293548014" ixy="0" ixz="0" iyy="6.4904138414220345" iyz="0" izz="6.462333637752804"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.10357091748623928" length="0.20714183497247857"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.10357091748623928" length="0.20714183497247857"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.4241072706284402 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0863090979051994" length="0.6410727062844018"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.4241072706284402 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0863090979051994" length="0.6410727062844018"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="-0.12238336269816875 -0.31211498876702887 0" rpy="0 0 0"/>
      <mass value="102.46059621135753"/>
      <inertia ixx="8.724207621539907" ixy="-1.2029607950089962" ixz="0" iyy="0.7972290216901903" iyz="0" izz="9.148757296318726"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09321382573761536" length="0.18642765147523072"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09321382573761536" length="0.18642765147523072"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.12660691286880768 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry><cylinder radius="0.07767818811467947" length="0.06678617426238465"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="-0.12660691286880768 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry><cylinder radius="0.07767818811467947" length="0.06678617426238465"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.16 -0.4329527216758405 0" rpy="0 1.5707963267948966 -1.5707963267948966"/>
      <geometry><cylinder radius="0.07767818811467947" length="0.865905443351681"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="-0.16 -0.4329527216758405 0" rpy="0 1.5707963267948966 -1.5707963267948966"/>
      <geometry><cylinder radius="0.07767818811467947" length="0.865905443351681"/></geometry>
    </collision>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="16.083324096300146"/>
      <inertia ixx="0.06440924796833454" ixy="0" ixz="0" iyy="0.06440924796833454" iyz="0" izz="0.05520792683000104"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08285673398899145" length="0.1657134679779829"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08285673398899145" length="0.1657134679779829"/></geometry>
    </collision>
  </link>
  <link name="link_5">
    <inertial>
      <origin xyz="0 -0.01622211005079332 0" rpy="0 0 0"/>
      <mass value="13.015642861551843"/>
      <inertia ixx="0.0519007549110001" ixy="0" ixz="0" iyy="0.03712618979955746" iyz="0" izz="0.04718131508031252"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07249964224036749" length="0.14499928448073499"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07249964224036749" length="0.14499928448073499"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.0942143623770641 0" rpy="0 1.5707963267948966 -1.5707963267948966"/>
      <geometry><cylinder radius="0.060416368533639575" length="0.04342944027339321"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 -0.0942143623770641 0" rpy="0 1.5707963267948966 -1.5707963267948966"/>
      <geometry><cylinder radius="0.060416368533639575" length="0.04342944027339321"/></geometry>
    </collision>
  </link>
  <link name="link_6">
    <inertial>
      <origin xyz="0 0 -0.02589272937155982" rpy="0 0 0"/>
      <mass value="2.827146813802758"/>
      <inertia ixx="0.003361200379206907" ixy="0" ixz="0" iyy="0.003361200379206907" iyz="0" izz="0.005458791593298436"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02589272937155982" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06214255049174357" length="0.05178545874311964"/></geometry>
      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02589272937155982" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06214255049174357" length="0.05178545874311964"/></geometry>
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
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.603" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="2.9670597283903604" effort="30238.8"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.22 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="2.6179938779914944" effort="21927.1"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.9 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="1.4835298641951802" upper="4.363323129985824" velocity="2.9670597283903604" effort="6977.3"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="-0.16 -1.004 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="4.363323129985824" effort="393.9"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.007128639793479" upper="2.007128639793479" velocity="4.363323129985824" effort="273.4"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 -0.2195 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="6.283185307179586" effort="56.5"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <parent link="link_6"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="tool0_joint" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
