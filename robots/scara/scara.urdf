<?xml version="1.0"?>
<!--
  The reference SCARA of voltarm (RRP + locked wrist), as specified in docs/scara.md.
  World frame at the base, z up. Units: m, kg, kg m^2, rad, N m (N), rad/s (m/s).
  Inertias are those of uniform thin rods along x (Iyy = Izz = m a^2 / 12 about the COM, Ixx = 0);
  only Izz enters the dynamics, because joints 1 and 2 both turn about z.
-->
<robot name="scara">
  <material name="column_grey"><color rgba="0.35 0.35 0.40 1.0"/></material>
  <material name="link1_orange"><color rgba="0.95 0.45 0.05 1.0"/></material>
  <material name="link2_blue"><color rgba="0.10 0.40 0.85 1.0"/></material>
  <material name="quill_steel"><color rgba="0.75 0.75 0.78 1.0"/></material>
  <material name="tool_red"><color rgba="0.85 0.10 0.10 1.0"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.5"/></geometry>
      <material name="column_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="650" velocity="1.5"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.35 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.408333333333333333" iyz="0.0" izz="0.408333333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.35 0 0.03" rpy="0 0 0"/>
      <geometry><box size="0.78 0.10 0.06"/></geometry>
      <material name="link1_orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.7 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="650" velocity="1.5"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.125" iyz="0.0" izz="0.125"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0.09" rpy="0 0 0"/>
      <geometry><box size="0.58 0.08 0.05"/></geometry>
      <material name="link2_blue"/>
    </visual>
  </link>

  <joint name="joint3" type="prismatic">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.0" upper="0.4" effort="650" velocity="1.5"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.44"/></geometry>
      <material name="quill_steel"/>
    </visual>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="650" velocity="1.5"/>
  </joint>

  <link name="link4">
    <visual>
      <origin xyz="0 0 -0.30" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="tool_red"/>
    </visual>
  </link>

  <joint name="tool0_joint" type="fixed">
    <parent link="link4"/>
    <child link="tool0"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
  </joint>

  <link name="tool0"/>
</robot>
