<?xml version="1.0"?>
<!--
  Planar four-link arm (the redundant four-link example of Sciavicco &
  Siciliano), link lengths l1 = l2 = l3 = l4 = 0.3 m, all joints revolute
  about +z.

  FOR KINEMATIC USE ONLY.  The masses are nominal (uniform 1 kg rods,
  Izz = m l^2/12 about the centre of mass at mid-link, Iyy = Izz,
  Ixx = m r^2/2 with r = 0.01 m) and exist only so that Drake accepts a
  physically valid model; they are not taken from any source.

  CONVENTION AND MAPPING FROM THE PAPER
  This URDF uses the usual x-axis convention: every link extends along its
  own +x, so zero joint angles = arm stretched along +x of 'base', and with
  psi_i = q1 + ... + qi (URDF angles)
      p_tip = sum_i l_i [cos psi_i, sin psi_i].
  The paper measures the relative joint angles from the y-axis instead:
  with phi_i = q1 + ... + qi (paper angles)
      p_tip = sum_i l_i [sin phi_i, cos phi_i].
  The two agree iff psi_i = 90 deg - phi_i for every i, i.e.
      q1_urdf = 90 deg - q1_paper,
      qi_urdf = -qi_paper          for i = 2, 3, 4.
  Example: the paper's initial posture q(0) = (180, -30, -90, -30) deg,
  tip at (0.5598, -0.15) m, is (-90, 30, 90, 30) deg here.  (The mapping is
  a reflection about the line x = y, so angular quantities change sign
  apart from the 90 deg offset on joint 1; it is checked numerically in
  tests/test_robot_models.py.)

  Massless frames link1_end, link2_end, link3_end and tip (= end of link 4)
  are welded at the distal end of each link.
  Visual geometry: primitives only (drawn at stacked heights z = 0 ... 0.06 m).
  Collision geometry: one capsule per link, radius 0.005 m, along the link
  axis from its joint to its end, in the plane z = 0 (for obstacle-distance
  queries, systems/constraints.py).
-->
<robot name="planar_4link">

  <material name="p4_dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="p4_blue"><color rgba="0.20 0.45 0.85 1"/></material>
  <material name="p4_orange"><color rgba="0.95 0.55 0.15 1"/></material>

  <link name="base">
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.04"/></geometry>
      <material name="p4_dark"/>
    </visual>
  </link>

  <!-- link 1 -->
  <link name="link1">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="5e-05" iyy="0.0075" izz="0.0075" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.03 0.015"/></geometry>
      <material name="p4_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.025"/></geometry>
      <material name="p4_dark"/>
    </visual>
    <collision>
      <!-- the link axis, joint to link end: Drake capsules lie along their
           local z, turned onto the link's +x by +90 deg about y -->
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.005" length="0.3"/></geometry>
    </collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="1000" velocity="100"/>
  </joint>
  <link name="link1_end"/>
  <joint name="link1_end_weld" type="fixed">
    <parent link="link1"/>
    <child link="link1_end"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>

  <!-- link 2 -->
  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="5e-05" iyy="0.0075" izz="0.0075" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.3 0.03 0.015"/></geometry>
      <material name="p4_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.045"/></geometry>
      <material name="p4_dark"/>
    </visual>
    <collision>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.005" length="0.3"/></geometry>
    </collision>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="1000" velocity="100"/>
  </joint>
  <link name="link2_end"/>
  <joint name="link2_end_weld" type="fixed">
    <parent link="link2"/>
    <child link="link2_end"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>

  <!-- link 3 -->
  <link name="link3">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="5e-05" iyy="0.0075" izz="0.0075" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0.04" rpy="0 0 0"/>
      <geometry><box size="0.3 0.03 0.015"/></geometry>
      <material name="p4_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.045"/></geometry>
      <material name="p4_dark"/>
    </visual>
    <collision>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.005" length="0.3"/></geometry>
    </collision>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="1000" velocity="100"/>
  </joint>
  <link name="link3_end"/>
  <joint name="link3_end_weld" type="fixed">
    <parent link="link3"/>
    <child link="link3_end"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>

  <!-- link 4 -->
  <link name="link4">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="5e-05" iyy="0.0075" izz="0.0075" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0.06" rpy="0 0 0"/>
      <geometry><box size="0.3 0.03 0.015"/></geometry>
      <material name="p4_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.045"/></geometry>
      <material name="p4_dark"/>
    </visual>
    <collision>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.005" length="0.3"/></geometry>
    </collision>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="1000" velocity="100"/>
  </joint>
  <link name="tip">
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="p4_dark"/>
    </visual>
  </link>
  <joint name="tip_weld" type="fixed">
    <parent link="link4"/>
    <child link="tip"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>

</robot>
