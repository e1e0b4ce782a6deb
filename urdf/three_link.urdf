<?xml version="1.0"?>
<!--
  RECONSTRUCTION of Tosunoglu's 3-link spatial arm (S. Tosunoglu, "Adaptive
  control of robotic manipulators", PhD dissertation, University of Florida, 1986,
  section 6.2).  The thesis' tables for this arm are on pages missing from the
  scan; THESE ARE NOT TOSUNOGLU'S NUMBERS.  By a choice of this project (not of
  the thesis) the arm is rebuilt as the regional structure (joints/links 1-3) of
  the Cincinnati Milacron T3-776 of t3_776.urdf (same dissertation, section 6.3,
  tables 6.6-6.8), with the wrist links lumped into link 3.

  * Joints 1-3, links 1-2, base, frame conventions, units, joint limits, visuals
    and the link-1 / link-2 inertia fixes: identical to t3_776.urdf (see its
    header: Duffy's notation, ^(j-1)T_j = Rot_x(alpha) Trans_x(a) Rot_z(theta)
    Trans_z(S); 1 in = 0.0254 m, 1 lbm = 0.45359237 kg,
    10^3 lbm in^2 = 0.29263965343 kg m^2, 1 lbm ft^2 = 0.04214011009 kg m^2).
  * Link 3 = T3-776 link 3 (1000 lbm, centroid (4, -7, 0) in, principal moments
    (170, 26, 170) x 10^3 lbm in^2 in F_3) plus the wrist links 4-6 as ONE POINT
    MASS m4 + m5 + m6 = 150 + 80 + 60 = 290 lbm (131.5418 kg) at the wrist centre
    w = (0, -55, 0) in in F_3.  Total 1290 lbm = 585.1341573 kg; centroid
    c = (1000 (4, -7, 0) + 290 w) / 1290 = (3.10078, -17.79070, 0) in
      = (0.0787597, -0.451884, 0) m;
    inertia about c (parallel-axis theorem for both parts, kg m^2):
      Ixx 201.3225, Iyy 8.6612, Izz 202.3751, Ixy -12.6311, Ixz = Iyz = 0.
    The wrist links' own rotational inertia and their centroid offsets from the
    wrist centre (link 4: 20 in back along the forearm, link 6: 2 in beyond) are
    dropped: the lump is exact for mass and, for gravity, exactly equals a T3-776
    whose wrist-link centroids sit at the wrist centre
    (tests/test_adaptive_robot_models.py).
  * Total mass = sum of the six T3-776 link masses (3490 lbm = 1583.0374 kg).
  * Frames: 'base' (as in t3_776.urdf), 'tip' = the wrist centre, fixed to link3
    exactly like t3_776.urdf's 'wrist_center' (F_4 at theta_4 = 0).
  * Actuators motor1..3: the T3-776's plant actuators 1-3 (table 6.8, k = 2, see
    t3_776.urdf): J = (421.401, 210.701, 210.701) kg m^2, gear ratio 1.
    J / M_jj at (0, 50, 10) deg: (0.40, 0.14, 0.65).
  * Effort/velocity limits are placeholders that must never bind.
-->
<robot name="three_link" xmlns:drake="http://drake.mit.edu">

  <material name="t3_grey"><color rgba="0.78 0.78 0.80 1"/></material>
  <material name="t3_dark"><color rgba="0.22 0.22 0.25 1"/></material>
  <material name="t3_red"><color rgba="0.80 0.18 0.12 1"/></material>

  <!-- Root: as in t3_776.urdf (mounting surface, 32 in below the shoulder). -->
  <link name="base">
    <visual>
      <origin xyz="0 0 0.2032" rpy="0 0 0"/>
      <geometry><cylinder radius="0.3556" length="0.4064"/></geometry>
      <material name="t3_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.0127" rpy="0 0 0"/>
      <geometry><box size="1.016 1.016 0.0254"/></geometry>
      <material name="t3_dark"/>
    </visual>
  </link>

  <!-- Link 1 (rotating column).  Table 6.7 gives Ixx = Iyy = 0 (not a valid body); see header. -->
  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.4318" rpy="0 0 0"/>
      <mass value="317.514659"/>
      <inertia ixx="29.26396534292" iyy="29.26396534292" izz="29.26396534292" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2286" rpy="0 0 0"/>
      <geometry><cylinder radius="0.3048" length="0.3556"/></geometry>
      <material name="t3_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.254" length="0.6096"/></geometry>
      <material name="t3_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <!-- alpha_01 = 0 deg, a_01 = 0 in, S_1 = 32 in  (base frame -> frame 1) -->
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.8128" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.356194490192345" upper="2.356194490192345" effort="100000" velocity="100"/>
  </joint>

  <!-- Link 2 (upper arm, along +x2 towards the elbow axis).  Iyy 180 -> 168 (10^3 lbm in^2); see header. -->
  <link name="link2">
    <inertial>
      <origin xyz="0.508 -0.0254 0" rpy="0 0 0"/>
      <mass value="680.388555"/>
      <inertia ixx="5.852793068584" iyy="49.1634617761056" izz="43.89594801438" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.5588 0 0" rpy="0 0 0"/>
      <geometry><box size="1.3208 0.2032 0.3048"/></geometry>
      <material name="t3_red"/>
    </visual>
    <visual>
      <origin xyz="1.1176 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2032" length="0.3556"/></geometry>
      <material name="t3_red"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <!-- alpha_12 = 90 deg, a_12 = 0 in, S_2 = 0 in -->
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.5235987755982988" upper="2.0420352248333655" effort="100000" velocity="100"/>
  </joint>

  <!-- Link 3 = T3-776 link 3 + point mass m4+m5+m6 = 290 lbm at the wrist centre
       (0, -55 in, 0) in frame 3; COM and inertia about it by the parallel-axis theorem. -->
  <link name="link3">
    <inertial>
      <origin xyz="0.0787596899224806 -0.451883720930233 0" rpy="0 0 0"/>
      <mass value="585.1341573"/>
      <inertia ixx="201.322470412618" iyy="8.66122633172625" izz="202.375065755186" ixy="-12.6311441108045" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2286" length="0.4064"/></geometry>
      <material name="t3_grey"/>
    </visual>
    <visual>
      <origin xyz="0.0508 -0.254 0" rpy="0 0 0"/>
      <geometry><box size="0.3048 0.508 0.3048"/></geometry>
      <material name="t3_grey"/>
    </visual>
    <visual>
      <origin xyz="0 -0.8255 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1016" length="0.889"/></geometry>
      <material name="t3_red"/>
    </visual>
    <visual>
      <origin xyz="0 -1.397 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.127"/></geometry>
      <material name="t3_dark"/>
    </visual>
  </link>

  <joint name="joint3" type="revolute">
    <!-- alpha_23 = 0 deg, a_23 = 44 in, S_3 = 0 in -->
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="1.1176 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="1.0471975511965976" effort="100000" velocity="100"/>
  </joint>

  <!-- Massless frame 'tip' at the (former) wrist centre, fixed to link 3 exactly like
       'wrist_center' in t3_776.urdf (z along the forearm). -->
  <link name="tip"/>
  <joint name="tip_weld" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="0 -1.397 0" rpy="1.5707963267948966 0 0"/>
  </joint>

  <!-- Actuators 1-3 of the T3-776 (table 6.8, plant), gear ratio 1. -->
  <transmission name="transmission1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor1">
      <mechanicalReduction>1</mechanicalReduction>
      <!-- J1 = 100e2 lbm ft^2 -->
      <drake:rotor_inertia value="421.401100938048"/>
      <drake:gear_ratio value="1"/>
    </actuator>
  </transmission>
  <transmission name="transmission2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor2">
      <mechanicalReduction>1</mechanicalReduction>
      <!-- J2 = 50e2 lbm ft^2 -->
      <drake:rotor_inertia value="210.700550469024"/>
      <drake:gear_ratio value="1"/>
    </actuator>
  </transmission>
  <transmission name="transmission3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor3">
      <mechanicalReduction>1</mechanicalReduction>
      <!-- J3 = 50e2 lbm ft^2 -->
      <drake:rotor_inertia value="210.700550469024"/>
      <drake:gear_ratio value="1"/>
    </actuator>
  </transmission>

</robot>
