<?xml version="1.0"?>
<!--
  PUMA 560 — Armstrong, Khatib & Burdick (1986) parameter set, modified DH (Craig).

  SOURCES OF THE NUMBERS
  * Kinematics (alpha_{i-1}, a_{i-1}, d_i), link masses, centres of mass and
    principal inertias about the centre of mass:
      B. Armstrong, O. Khatib, J. Burdick, "The explicit dynamic model and
      inertial parameters of the PUMA 560 arm", Proc. IEEE ICRA 1986,
      pp. 510-518.  The same table is reproduced in Wu & Lin (1996, IFAC
      World Congress), whose control examples this project reproduces.
  * Motor rotor inertias J_m and gear ratios G: as listed with the AKB
    parameter set in P. Corke's Robotics Toolbox (mdl_puma560akb).
  * Joint limits: P. Corke's Robotics Toolbox Puma560 model (which cites
    Wang & Chen, IEEE T-RA 7(4), 1991), expressed in the AKB sign
    convention used here: +-160, -225..45, -45..225, -110..170, -100..100,
    -266..266 degrees.  (Corke's standard-DH model lists -45..225 for
    joint 2 and -225..45 for joint 3; in the AKB modified-DH convention the
    joint-2/3 axes point the other way, so those two ranges are mirrored.
    Example: the 'ready' pose is (0, +90, -90, 0, 0, 0) deg in Corke's
    standard model and (0, -90, +90, 0, 0, 0) deg here.)

  CROSS-CHECK (numbers only, nothing else taken over)
  Compared against petercorke/robotics-toolbox-matlab  mdl_puma560akb.m and
  petercorke/robotics-toolbox-python  robot/puma560akb.py (the AKB,
  modified-DH model).  All of the following agree exactly with the table
  used here: alpha_{i-1} (0, -90, 0, 90, -90, 90 deg), a_{i-1}
  (0, 0, 0.4318, -0.0203, 0, 0 m), d_i (0, 0.2435, -0.0934, 0.4331, 0, 0 m),
  masses (0, 17.4, 4.8, 0.82, 0.34, 0.09 kg), centres of mass, the
  principal inertias (Ixx, Iyy, Izz per link, products zero), J_m
  (291, 409, 299, 35, 35, 35 e-6 kg m^2) and G (-62.6111, 107.815,
  -53.7063, 76.0364, 71.923, 76.686).  Corke's 'qr' ready pose for this
  model is (0, -pi/2, pi/2, 0, 0, 0), consistent with the check below.
  Differences: only link 1, which is deliberately changed (see link1) in a
  way that leaves M(q) and g(q) unchanged.  (Corke's *standard*-DH
  Puma560 model uses other rotor inertias, 200e-6 / 33e-6; those are not
  used here.)

  CONVENTIONS
  Modified DH: T_{i-1,i} = Rot_x(alpha_{i-1}) Trans_x(a_{i-1}) Rot_z(theta_i) Trans_z(d_i).
  Each joint_i is revolute about its local +z; its origin is
      xyz = (a_{i-1}, -d_i sin(alpha_{i-1}), d_i cos(alpha_{i-1})),
      rpy = (alpha_{i-1}, 0, 0),
  so the frame of link i is exactly DH frame i.  Root link 'base' has its
  origin at the shoulder (intersection of joint-1 axis and the joint-2
  axis' common normal), joint-1 axis = +z.
  Frames 4, 5, 6 share one origin: the wrist centre.
  Check: at q = (0, -90, 90, 0, 0, 0) deg the wrist_center origin is at
  (-0.0203, 0.1501, 0.8649) m in 'base' with identity rotation
  (tests/test_robot_models.py).

  LIMITS
  Position limits as above (radians).  Effort (1000 N m) and velocity
  (100 rad/s) limits are deliberately generous placeholders, NOT PUMA data:
  they must never bind in the control examples.

  REFLECTED (ROTOR) INERTIA
  The <transmission> elements carry Drake's <drake:rotor_inertia> and
  <drake:gear_ratio>; Drake adds J_m G^2 to the diagonal of M(q).  The
  project's loader zeros the rotor inertia by default, so reflected inertia
  is OFF unless the loader explicitly enables it (plain pydrake, as in the
  tests, keeps it on).

  Visual geometry is made of primitives only (cosmetic, no collision
  geometry).
-->
<robot name="puma560" xmlns:drake="http://drake.mit.edu">

  <material name="puma_grey"><color rgba="0.75 0.75 0.78 1"/></material>
  <material name="puma_dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="puma_orange"><color rgba="0.95 0.55 0.15 1"/></material>

  <!-- Root.  Origin at the shoulder; the pedestal below it is cosmetic
       (Corke: shoulder 0.672 m above the mounting surface). -->
  <link name="base">
    <visual>
      <origin xyz="0 0 -0.386" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.572"/></geometry>
      <material name="puma_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.662" rpy="0 0 0"/>
      <geometry><cylinder radius="0.16" length="0.02"/></geometry>
      <material name="puma_dark"/>
    </visual>
  </link>

  <!-- Link 1.  The published set gives m1 = 0 and only Izz1 = 0.35 kg m^2
       (inertia about the joint-1 axis), which is not a valid rigid body.
       Link 1 can only rotate about the fixed z axis, so with its centre of
       mass ON that axis its mass and its Ixx, Iyy never enter M(q) or the
       gravity vector: only Izz1 does.  We therefore use m1 = 1 kg at the
       origin and Ixx = Iyy = 0.175 kg m^2 (= Izz/2, so the triangle
       inequalities hold), keeping Izz = 0.35.  This changes neither M(q)
       nor g(q) (checked in tests/test_robot_models.py). -->
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.175" iyy="0.175" izz="0.35" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.18"/></geometry>
      <material name="puma_grey"/>
    </visual>
    <visual>
      <!-- shoulder housing along +y1 (towards the joint-2 axis origin) -->
      <origin xyz="0 0.12 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.075" length="0.24"/></geometry>
      <material name="puma_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <!-- alpha0 = 0, a0 = 0, d1 = 0 -->
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.792526803190927" upper="2.792526803190927" effort="1000" velocity="100"/>
  </joint>

  <!-- Link 2 (upper arm). -->
  <link name="link2">
    <inertial>
      <origin xyz="0.068 0.006 -0.016" rpy="0 0 0"/>
      <mass value="17.40"/>
      <inertia ixx="0.130" iyy="0.524" izz="0.539" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.2159 0 0" rpy="0 0 0"/>
      <geometry><box size="0.54 0.10 0.12"/></geometry>
      <material name="puma_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.14"/></geometry>
      <material name="puma_grey"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <!-- alpha1 = -90 deg, a1 = 0, d2 = 0.2435 -->
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.2435 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9269908169872414" upper="0.7853981633974483" effort="1000" velocity="100"/>
  </joint>

  <!-- Link 3 (forearm).  The wrist centre lies at (a3, -d4, 0) in frame 3. -->
  <link name="link3">
    <inertial>
      <origin xyz="0 -0.070 0.014" rpy="0 0 0"/>
      <mass value="4.80"/>
      <inertia ixx="0.066" iyy="0.0125" izz="0.066" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="-0.0203 -0.21655 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.4331 0.07"/></geometry>
      <material name="puma_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
      <material name="puma_orange"/>
    </visual>
  </link>

  <joint name="joint3" type="revolute">
    <!-- alpha2 = 0, a2 = 0.4318, d3 = -0.0934 -->
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4318 0 -0.0934" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="3.9269908169872414" effort="1000" velocity="100"/>
  </joint>

  <!-- Link 4 (wrist roll; its z axis points along the forearm, away from the elbow). -->
  <link name="link4">
    <inertial>
      <origin xyz="0 0 -0.019" rpy="0 0 0"/>
      <mass value="0.82"/>
      <inertia ixx="1.8e-3" iyy="1.8e-3" izz="1.3e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
      <material name="puma_grey"/>
    </visual>
  </link>

  <joint name="joint4" type="revolute">
    <!-- alpha3 = +90 deg, a3 = -0.0203, d4 = 0.4331 -->
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="-0.0203 -0.4331 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.9198621771937625" upper="2.9670597283903604" effort="1000" velocity="100"/>
  </joint>

  <!-- Link 5 (wrist pitch). -->
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.34"/>
      <inertia ixx="0.30e-3" iyy="0.30e-3" izz="0.40e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="puma_dark"/>
    </visual>
  </link>

  <joint name="joint5" type="revolute">
    <!-- alpha4 = -90 deg, a4 = 0, d5 = 0 -->
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7453292519943295" upper="1.7453292519943295" effort="1000" velocity="100"/>
  </joint>

  <!-- Link 6 (wrist roll / flange). -->
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.15e-3" iyy="0.15e-3" izz="0.04e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="puma_orange"/>
    </visual>
  </link>

  <joint name="joint6" type="revolute">
    <!-- alpha5 = +90 deg, a5 = 0, d6 = 0 -->
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.642575810304916" upper="4.642575810304916" effort="1000" velocity="100"/>
  </joint>

  <!-- Massless frame at the wrist centre.  Frames 4, 5, 6 share this
       origin, and with identity rotation relative to link6 its orientation
       is the end-effector orientation. -->
  <link name="wrist_center"/>
  <joint name="wrist_center_weld" type="fixed">
    <parent link="link6"/>
    <child link="wrist_center"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- Optional tool frame, welded to link6.  By default it coincides with
       the wrist centre (zero offset); change the z offset to model a tool. -->
  <link name="tool"/>
  <joint name="tool_weld" type="fixed">
    <parent link="link6"/>
    <child link="tool"/>
    <origin xyz="0 0 0.0" rpy="0 0 0"/>
  </joint>

  <!-- Actuators.  Rotor inertia J_m [kg m^2] and gear ratio G (motor angle
       = G * joint angle) from the AKB set; Drake's reflected inertia is
       J_m G^2.  Reflected inertia is OFF unless the project's loader
       enables it (it zeros rotor_inertia by default). -->
  <transmission name="transmission1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor1">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:rotor_inertia value="291e-6"/>
      <drake:gear_ratio value="-62.6111"/>
    </actuator>
  </transmission>
  <transmission name="transmission2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor2">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:rotor_inertia value="409e-6"/>
      <drake:gear_ratio value="107.815"/>
    </actuator>
  </transmission>
  <transmission name="transmission3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor3">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:rotor_inertia value="299e-6"/>
      <drake:gear_ratio value="-53.7063"/>
    </actuator>
  </transmission>
  <transmission name="transmission4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint4">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor4">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:rotor_inertia value="35e-6"/>
      <drake:gear_ratio value="76.0364"/>
    </actuator>
  </transmission>
  <transmission name="transmission5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint5">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor5">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:rotor_inertia value="35e-6"/>
      <drake:gear_ratio value="71.923"/>
    </actuator>
  </transmission>
  <transmission name="transmission6">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint6">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor6">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:rotor_inertia value="35e-6"/>
      <drake:gear_ratio value="76.686"/>
    </actuator>
  </transmission>

</robot>
