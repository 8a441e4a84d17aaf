<?xml version="1.0"?>
<!-- A heavy industrial arm: links of tens to hundreds of kg, kN m joints. -->
<robot name="heavy_industrial">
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
      <origin xyz="0 0 0.3" rpy="0 0 0"/>
      <mass value="250"/>
      <inertia ixx="11.41" ixy="0" ixz="0" iyy="11.41" iyz="0" izz="7.812"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.3" rpy="0 0 0"/>
      <geometry><cylinder radius="0.25" length="0.6"/></geometry>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="8000" velocity="2.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.55" rpy="0 0 0"/>
      <mass value="180"/>
      <inertia ixx="19.61" ixy="0" ixz="0" iyy="19.61" iyz="0" izz="2.916"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.55" rpy="0 0 0"/>
      <geometry><cylinder radius="0.18" length="1.1"/></geometry>
    </visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="9000" velocity="1.8"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="120"/>
      <inertia ixx="10.67" ixy="0" ixz="0" iyy="10.67" iyz="0" izz="1.35"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <geometry><cylinder radius="0.15" length="1"/></geometry>
    </visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 1.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="5000" velocity="2.0"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <mass value="40"/>
      <inertia ixx="0.5083" ixy="0" ixz="0" iyy="0.5083" iyz="0" izz="0.2"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.35"/></geometry>
    </visual>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="1200" velocity="3.0"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="30"/>
      <inertia ixx="0.2858" ixy="0" ixz="0" iyy="0.2858" iyz="0" izz="0.1215"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.3"/></geometry>
    </visual>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.35" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="1000" velocity="3.0"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0.031" ixy="0" ixz="0" iyy="0.031" iyz="0" izz="0.0245"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.15"/></geometry>
    </visual>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="500" velocity="4.0"/>
  </joint>
</robot>
