<?xml version="1.0"?>
<!--
  Planar two-link arm (the two-link example of Wu & Lin 1996, IFAC, Fig. 1).

  The paper does not tabulate the physical parameters, so the values here
  are a documented GUESS, chosen to be simple and textbook-like:
    l1 = l2 = 0.5 m, each link a uniform thin rod of m = 1 kg,
    centre of mass at mid-link (lc = 0.25 m),
    Izz = m l^2 / 12 = 0.25/12 kg m^2 about the centre of mass,
    Iyy = Izz, Ixx = m r^2 / 2 with r = 0.01 m (only Izz matters for planar
    motion; Ixx, Iyy just make the rigid body physically valid).
  Both joints are revolute about +z; the links extend along their own +x,
  so zero joint angles = arm stretched along +x of 'base'.  The arm moves in
  the base x-y plane (gravity along -z produces no joint torques).
  Frame 'tip' (massless) sits at the end of link 2.
  Visual geometry: primitives only, no collision geometry.
-->
<robot name="planar_2link">

  <material name="p2_dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="p2_blue"><color rgba="0.20 0.45 0.85 1"/></material>
  <material name="p2_orange"><color rgba="0.95 0.55 0.15 1"/></material>

  <link name="base">
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.04"/></geometry>
      <material name="p2_dark"/>
    </visual>
  </link>

  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="5e-05" iyy="0.020833333333333332" izz="0.020833333333333332" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.04 0.02"/></geometry>
      <material name="p2_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.03"/></geometry>
      <material name="p2_dark"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="100"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="5e-05" iyy="0.020833333333333332" izz="0.020833333333333332" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.5 0.04 0.02"/></geometry>
      <material name="p2_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.055"/></geometry>
      <material name="p2_dark"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="100"/>
  </joint>

  <link name="tip">
    <visual>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="p2_dark"/>
    </visual>
  </link>
  <joint name="tip_weld" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>

</robot>
