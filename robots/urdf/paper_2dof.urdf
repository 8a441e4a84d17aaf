<?xml version="1.0"?>
<!--
  The 2-DOF arm of the paper's simulation (Ge et al., "Adaptive neural network control of robotic
  manipulators", Sec. 3.6.1): two links moving in the vertical x-z plane, q = 0 horizontal.
  m1 = 2 kg, m2 = 0.85 kg, l1 = 0.35 m, l2 = 0.31 m, centres of mass at l_i / 2,
  I_i = m_i l_i^2 / 4 about the centre of mass (about the joint axis direction).
  Joint axes point along -y, so a positive angle lifts the link against gravity (-z).
-->
<robot name="paper_2dof">
  <material name="blue"><color rgba="0.20 0.40 0.80 1.0"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.15 1.0"/></material>
  <material name="grey"><color rgba="0.50 0.50 0.50 1.0"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="50" velocity="10"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <!-- iyy = m1 l1^2 / 4; a slender rod along x, so ixx is small and izz = iyy -->
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.06125" iyz="0" izz="0.06125"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.35 0.04 0.04"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.35 0.04 0.04"/></geometry>
    </collision>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="50" velocity="10"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.155 0 0" rpy="0 0 0"/>
      <mass value="0.85"/>
      <!-- iyy = m2 l2^2 / 4 -->
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.02042125" iyz="0" izz="0.02042125"/>
    </inertial>
    <visual>
      <origin xyz="0.155 0 0" rpy="0 0 0"/>
      <geometry><box size="0.31 0.03 0.03"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0.155 0 0" rpy="0 0 0"/>
      <geometry><box size="0.31 0.03 0.03"/></geometry>
    </collision>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.31 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
