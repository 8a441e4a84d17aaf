<?xml version="1.0"?>
<!-- A 5-joint arm whose joint axes are mixed and not orthogonal. -->
<robot name="mixed_axes">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.0004333" ixy="0" ixz="0" iyy="0.0004333" iyz="0" izz="0.00045"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.02437" ixy="0" ixz="0" iyy="0.02437" iyz="0" izz="0.00375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.3"/></geometry>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="150" velocity="3"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.02679" ixy="0" ixz="0" iyy="0.02679" iyz="0" izz="0.002531"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.35"/></geometry>
    </visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.8" upper="1.8" effort="150" velocity="3"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.01422" ixy="0" ixz="0" iyy="0.01422" iyz="0" izz="0.00144"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.3"/></geometry>
    </visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.35" rpy="0 0 0"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-2.2" upper="2.2" effort="80" velocity="3"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.003276" ixy="0" ixz="0" iyy="0.003276" iyz="0" izz="0.0005513"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0.8 0 0.6"/>
    <limit lower="-2.0" upper="2.0" effort="40" velocity="4"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004233" ixy="0" ixz="0" iyy="0.0004233" iyz="0" izz="0.00018"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.1"/></geometry>
    </visual>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="5"/>
  </joint>
</robot>
