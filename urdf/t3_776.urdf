<?xml version="1.0"?>
<!--
  Cincinnati Milacron T3-776, 6R industrial arm, as modelled in
  S. Tosunoglu, "Adaptive control of robotic manipulators", PhD dissertation,
  University of Florida, 1986, section 6.3 (tables 6.6-6.8, plant parameters).
  Every number below is cited to its table in that dissertation.

  SOURCES OF THE NUMBERS
  * Table 6.6 (kinematics, Duffy's notation; row j gives S_j, a_j(j+1), alpha_j(j+1),
    theta_j min/max):
        j   S_j(in)  a_j(j+1)(in)  alpha_j(j+1)(deg)  range(deg)
        1   32       0             90                 -135..135
        2   0        44            0                    30..117
        3   0        0             90                  -45..60
        4   55       0             61                 -180..180
        5   0        0             61                 -180..180
        6   6        -             -                  -180..180
  * Table 6.7 (inertia, "centroid location expressed in the hand-fixed reference
    frame"): centroid (in), mass (lbm), principal moments about the centroid
    (10^3 lbm in^2):
        1 (0,0,-17) 700   0, 0, 100        4 (0,0,-20) 150  2, 2, 1.2
        2 (20,-1,0) 1500  20, 180, 150     5 (0,0,0)   80   0.8, 0.8, 0.3
        3 (4,-7,0)  1000  170, 26, 170     6 (0,0,-4)  60   0.4, 0.4, 0.2
    Two entries are changed, see INERTIA FIXES.
  * Table 6.8 (plant actuators): J = (100, 50, 50, 30, 30, 20) x 10^k lbm ft^2,
    exponent k lost in the scan; k = 2 chosen here, see ROTOR INERTIA.
    (D, K_T, R, K_b, L of table 6.8 are motor-model data, not URDF data; they live
    with the actuator model in code.  Table 6.9, the reference-model actuators,
    is not used in this file.)
  * Effort (100000 N m) and velocity (100 rad/s) limits are generous
    placeholders, NOT T3-776 data: they must never bind.

  UNIT CONVERSION (exact factors)
    length   1 in            = 0.0254 m
    mass     1 lbm           = 0.45359237 kg
    inertia  10^3 lbm in^2   = 1000 x 0.45359237 x 0.0254^2 = 0.29263965343 kg m^2
    rotor    1 lbm ft^2      = 0.45359237 x 0.3048^2       = 0.04214011009 kg m^2

  FRAME CONVENTION (Duffy's notation as used in chapter 2 of the thesis)
  Body frame F_j of link j: origin on joint axis s_j at the foot of the common
  normal a_j(j+1) (the link-j "r_j" vector), x_j = r_j (along a_j(j+1), from s_j
  towards s_(j+1)), z_j = s_j, y_j = z_j x x_j.  The thesis' recursion
  s_j = T_(j-1) (0, -sin a_(j-1)j, cos a_(j-1)j),
  r_j = T_(j-1) (cos th_j, sin th_j cos a_(j-1)j, sin th_j sin a_(j-1)j)
  (eqs. 2.4-2.6) is exactly
      ^(j-1)T_j = Rot_x(alpha_(j-1)j) Trans_x(a_(j-1)j) Rot_z(theta_j) Trans_z(S_j),
  i.e. Craig's modified DH with (alpha_(i-1), a_(i-1), d_i) = (alpha_(j-1)j,
  a_(j-1)j, S_j).  Each joint_j is revolute about its local +z, origin
      xyz = (a_(j-1)j, -S_j sin alpha_(j-1)j, S_j cos alpha_(j-1)j),
      rpy = (alpha_(j-1)j, 0, 0),
  so link j's URDF frame IS F_j, theta_j = 0 and its positive sense are Duffy's
  (theta_j = angle from a_(j-1)j to a_j(j+1), right-handed about s_j), and the
  thesis' joint values are used as they are (e.g. initial plant joints
  (0, 50, 10, 50, 0, -40) deg).
  * 'base' (= F_0): origin on the joint-1 axis S_1 = 32 in below F_1 (taken as the
    mounting surface), z_0 = s_1 up, x_0 = the theta_1 = 0 direction of r_1.
  * F_1 origin = F_2 origin = the shoulder (a_12 = S_2 = 0).  Since alpha_12 = 90,
    z_2 = -y_1 and at theta_2 = 90 deg the upper arm (x_2) points straight up;
    theta_2 = 30 deg is 30 deg above horizontal.
  * F_3: elbow, 44 in along x_2.  alpha_34 = 90: the forearm (s_4) points along -y_3;
    at theta_2 = 90, theta_3 = 0 the forearm is horizontal along +x_0.
  * F_4 = F_5 origin: the wrist centre, S_4 = 55 in along s_4 from the elbow; axes
    4, 5, 6 meet there (a_45 = a_56 = S_5 = 0, twists 61 deg).
  * F_6 (link6 and frame 'hand'): the tool point, S_6 = 6 in beyond the wrist
    centre along s_6 (Duffy's hand frame).  Its x_6 = r_6 is arbitrary (there is
    no a_67); the formula above fixes it: theta_6 = 0 when x_6 is parallel to x_5.
  * 'wrist_center': fixed to link3 at (0, -55 in, 0) with rpy (90 deg, 0, 0), i.e.
    F_4 at theta_4 = 0 (z along the forearm); depends on joints 1-3 only.
  Table 6.7 interpretation: "expressed in the hand-fixed reference frame" is read
  as "in each link's own body-fixed frame F_j" (the table's convention for the hand
  applied to every link), with the principal axes along x_j, y_j, z_j.  This makes
  every centroid physically sensible: link 1 on the column axis 17 in below the
  shoulder; link 2 20 in along the upper arm; link 3 7 in along the forearm from
  the elbow; link 4 20 in back from the wrist along the forearm; link 5 at the
  wrist centre; link 6 (hand) 4 in back from the tool point = 2 in beyond the wrist.

  INERTIA FIXES (the table values are not all valid rigid bodies)
  * Link 1: Ixx = Iyy = 0, Izz = 100 violates the triangle inequality.  Link 1 only
    rotates about z_1 = z_0 and its centroid is on that axis, so its Ixx, Iyy never
    enter M(q) or g(q); only Izz does.  Ixx = Iyy = 100 x 10^3 lbm in^2 is used
    (a solid cylinder of radius 16.9 in (from Izz = m r^2/2) and height ~30 in
    gives ~102); Izz = 100 kept.  M(q), g(q) unchanged.
  * Link 2: (20, 180, 150) violates Ixx + Izz >= Iyy for every assignment of the
    three numbers (20 + 150 < 180); presumably a scan/typing error.  The smallest
    round change keeping Ixx, Izz: Iyy 180 -> 168 (-6.7 %), leaving
    Ixx + Izz - Iyy = 2 int y^2 dm = 2 x 10^3 lbm in^2.  This does change M(q)
    slightly (link 2's Iyy enters M_11 as Iyy cos^2(theta_2) and M_22 not at all).

  ROTOR INERTIA (table 6.8, plant; exponent k chosen)
  The thesis states the actuator data "are representative of DC motors, but
  otherwise arbitrary", and its K_T = 100 lbf ft/A (135.6 N m/A) is a joint-referred
  value (a motor constant times a gear ratio of a few hundred).  J is therefore
  taken as the rotor inertia referred to the joint (J_m G^2), with gear ratio 1 in
  Drake.  With k = 2:
      J = (100, 50, 50, 30, 30, 20) x 10^2 lbm ft^2
        = (421.401, 210.701, 210.701, 126.420, 126.420, 84.280) kg m^2.
  Link inertia seen at each joint (diagonal of M(q) without J) at the initial
  plant pose (0, 50, 10, 50, 0, -40) deg: (947, 1388, 245, 0.702, 0.245, 0.0585)
  kg m^2, so J / M_jj = (0.44, 0.15, 0.86, 180, 516, 1440): tens of percent for
  the big joints, and the wrist dominated by the reflected inertia, as in every
  geared industrial arm (this project's PUMA 560: J_m G^2 / M_jj at 'ready' =
  (0.73, 1.7, 2.7, 123, 282, 5146)).  k = 1 would make the big-joint ratios
  1.5-9 %, k = -2 (bare rotor values, 0.04 kg m^2) negligible.
  Unlike the PUMA, this model keeps the reflected inertia ON by default (the
  rotor inertias are part of Tosunoglu's plant model).

  Visual geometry: primitives only (cosmetic, sizes invented), no collision
  geometry.
-->
<robot name="t3_776" xmlns:drake="http://drake.mit.edu">

  <material name="t3_grey"><color rgba="0.78 0.78 0.80 1"/></material>
  <material name="t3_dark"><color rgba="0.22 0.22 0.25 1"/></material>
  <material name="t3_red"><color rgba="0.80 0.18 0.12 1"/></material>

  <!-- Root: origin on the joint-1 axis at the mounting surface, 32 in (S1) below the shoulder. -->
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

  <!-- Link 3 (elbow housing; the forearm / joint-4 axis points along -y3). -->
  <link name="link3">
    <inertial>
      <origin xyz="0.1016 -0.1778 0" rpy="0 0 0"/>
      <mass value="453.59237"/>
      <inertia ixx="49.748741082964" iyy="7.6086309891592" izz="49.748741082964" ixy="0" ixz="0" iyz="0"/>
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
  </link>

  <joint name="joint3" type="revolute">
    <!-- alpha_23 = 0 deg, a_23 = 44 in, S_3 = 0 in -->
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="1.1176 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="1.0471975511965976" effort="100000" velocity="100"/>
  </joint>

  <!-- Link 4 (first wrist roll; z4 along the forearm, origin at the wrist centre). -->
  <link name="link4">
    <inertial>
      <origin xyz="0 0 -0.508" rpy="0 0 0"/>
      <mass value="68.0388555"/>
      <inertia ixx="0.5852793068584" iyy="0.5852793068584" izz="0.35116758411504" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.4953" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1016" length="0.7874"/></geometry>
      <material name="t3_red"/>
    </visual>
  </link>

  <joint name="joint4" type="revolute">
    <!-- alpha_34 = 90 deg, a_34 = 0 in, S_4 = 55 in -->
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 -1.397 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100000" velocity="100"/>
  </joint>

  <!-- Link 5 (second wrist roll; origin at the wrist centre). -->
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="36.2873896"/>
      <inertia ixx="0.23411172274336" iyy="0.23411172274336" izz="0.08779189602876" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1143"/></geometry>
      <material name="t3_dark"/>
    </visual>
  </link>

  <joint name="joint5" type="revolute">
    <!-- alpha_45 = 61 deg, a_45 = 0 in, S_5 = 0 in -->
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0" rpy="1.064650843716541 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100000" velocity="100"/>
  </joint>

  <!-- Link 6 (hand; origin at the tool point, S6 = 6 in beyond the wrist centre along z6). -->
  <link name="link6">
    <inertial>
      <origin xyz="0 0 -0.1016" rpy="0 0 0"/>
      <mass value="27.2155422"/>
      <inertia ixx="0.11705586137168" iyy="0.11705586137168" izz="0.05852793068584" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0889" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0762" length="0.127"/></geometry>
      <material name="t3_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.0127" rpy="0 0 0"/>
      <geometry><box size="0.127 0.0381 0.0254"/></geometry>
      <material name="t3_dark"/>
    </visual>
  </link>

  <joint name="joint6" type="revolute">
    <!-- alpha_56 = 61 deg, a_56 = 0 in, S_6 = 6 in -->
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 -0.133292043368044 0.0738849861255418" rpy="1.064650843716541 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100000" velocity="100"/>
  </joint>

  <!-- Massless frame at the wrist centre (axes 4, 5, 6 meet there), fixed to
       link 3 with the orientation of frame 4 at theta4 = 0 (z along the
       forearm / joint-4 axis): it depends on joints 1-3 only. -->
  <link name="wrist_center"/>
  <joint name="wrist_center_weld" type="fixed">
    <parent link="link3"/>
    <child link="wrist_center"/>
    <origin xyz="0 -1.397 0" rpy="1.5707963267948966 0 0"/>
  </joint>

  <!-- Massless end-effector frame at the tool point = frame 6 (Duffy's hand frame). -->
  <link name="hand"/>
  <joint name="hand_weld" type="fixed">
    <parent link="link6"/>
    <child link="hand"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- Actuators (table 6.8, plant): rotor inertia J referred to the joint, gear ratio 1. -->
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
  <transmission name="transmission4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint4">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor4">
      <mechanicalReduction>1</mechanicalReduction>
      <!-- J4 = 30e2 lbm ft^2 -->
      <drake:rotor_inertia value="126.420330281414"/>
      <drake:gear_ratio value="1"/>
    </actuator>
  </transmission>
  <transmission name="transmission5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint5">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor5">
      <mechanicalReduction>1</mechanicalReduction>
      <!-- J5 = 30e2 lbm ft^2 -->
      <drake:rotor_inertia value="126.420330281414"/>
      <drake:gear_ratio value="1"/>
    </actuator>
  </transmission>
  <transmission name="transmission6">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint6">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor6">
      <mechanicalReduction>1</mechanicalReduction>
      <!-- J6 = 20e2 lbm ft^2 -->
      <drake:rotor_inertia value="84.2802201876096"/>
      <drake:gear_ratio value="1"/>
    </actuator>
  </transmission>

</robot>
