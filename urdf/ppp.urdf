<?xml version="1.0"?>
<!--
  The PPP manipulator of the Advanced Control Systems report (University of Verona).

  Frames: every link frame below is the Denavit-Hartenberg frame of the report's Table 1
  (base_link = Sigma_B, link0 = Sigma_0, link1 = Sigma_1, link2 = Sigma_2, link3 = ee = Sigma_E),
  so Pinocchio's frame placements equal the DH chain B_T_0, B_T_1, B_T_2, B_T_E at every q.
  Each prismatic joint's origin is the DH transform A_i at q = 0, Rz(theta) Tz(d0) Rx(alpha), and
  its axis is Rx(alpha)^T z = (0, sin(alpha), cos(alpha)) in the child frame.
  q = 0 is the report's d = 0: the end effector is at (0.2, 0.2, 0.2502) m.

  Masses: rho = 8000 kg/m^3 times the report's volumes V1 = V2 = 0.36e-3 m^3, V3 = 0.25e-3 m^3.
  Each link is a solid bar: links 1 and 2 are 0.4 x 0.03 x 0.03 m (0.36e-3 m^3), link 3 is
  0.4 x 0.025 x 0.025 m (0.25e-3 m^3). Centres of mass are the report's p_l1, p_l2, p_l3
  expressed in the link frames. Rotational inertias are those of the solid bars about their
  centres, I = m/12 (b^2 + c^2); they are our choice (the report gives none) and do not enter a
  PPP's joint-space dynamics, since no link ever rotates (tests/test_dynamics.py shows it).

  Limits: d1 in [-0.2, 0.2], d2 in [-0.2502, 0.1498], d3 in [-0.2, 0.2] m, effort 50 N (the
  report saturates at +-50). The velocity limit is informational only (the simulator does not
  enforce it). No joint damping or friction: the report neglects friction.
-->
<robot name="ppp">
  <material name="grey"><color rgba="0.55 0.57 0.6 1"/></material>
  <material name="blue"><color rgba="0.18 0.42 0.78 1"/></material>
  <material name="orange"><color rgba="0.93 0.52 0.13 1"/></material>
  <material name="green"><color rgba="0.25 0.7 0.3 1"/></material>
  <material name="red"><color rgba="0.85 0.15 0.15 1"/></material>

  <!-- Sigma_B: the pedestal, c0 = 0.4 m tall, with the guide of joint 1 on top. -->
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.18" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.36"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.4" rpy="0 0 0"/>
      <geometry><box size="0.08 0.05 0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.18" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.36"/></geometry>
    </collision>
  </link>

  <!-- Sigma_0: row B-0 of Table 1 (theta = -pi/2, alpha = -pi/2, a = 0, d = 0.4). -->
  <link name="link0"/>
  <joint name="base_to_link0" type="fixed">
    <parent link="base_link"/>
    <child link="link0"/>
    <origin xyz="0 0 0.4" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>

  <!-- Joint d1: row 0-1 (theta = 0, alpha = pi/2, d = d1 + 0.2); moves along base x. -->
  <joint name="d1" type="prismatic">
    <parent link="link0"/>
    <child link="link1"/>
    <origin xyz="0 0 0.2" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="0.2" effort="50" velocity="2.0"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 -0.2 0" rpy="0 0 0"/>
      <mass value="2.88"/>
      <inertia ixx="0.038616" ixy="0" ixz="0" iyy="0.000432" iyz="0" izz="0.038616"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.2 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.4 0.03"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 -0.2 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.4 0.03"/></geometry>
    </collision>
  </link>

  <!-- Joint d2: row 1-2 (theta = -pi/2, alpha = pi/2, d = d2 - 0.1498); moves along base z. -->
  <joint name="d2" type="prismatic">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 -0.1498" rpy="1.5707963267948966 0 -1.5707963267948966"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.2502" upper="0.1498" effort="50" velocity="2.0"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0.1498 0" rpy="0 0 0"/>
      <mass value="2.88"/>
      <inertia ixx="0.038616" ixy="0" ixz="0" iyy="0.000432" iyz="0" izz="0.038616"/>
    </inertial>
    <visual>
      <origin xyz="0 0.1498 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.4 0.03"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0.1498 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.4 0.03"/></geometry>
    </collision>
  </link>

  <!-- Joint d3: row 2-E (theta = 0, alpha = 0, d = d3 + 0.2); moves along base y. -->
  <joint name="d3" type="prismatic">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.2" effort="50" velocity="2.0"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0267708333" ixy="0" ixz="0" iyy="0.0267708333" iyz="0" izz="0.0002083333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <geometry><box size="0.025 0.025 0.4"/></geometry>
      <material name="green"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <geometry><box size="0.025 0.025 0.4"/></geometry>
    </collision>
  </link>

  <!-- Sigma_E: the end effector, at the tip of link 3 with the orientation of DH frame E. -->
  <link name="ee">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="red"/>
    </visual>
  </link>
  <joint name="link3_to_ee" type="fixed">
    <parent link="link3"/>
    <child link="ee"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
