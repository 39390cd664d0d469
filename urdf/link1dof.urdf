<?xml version="1.0"?>
<!--
  The 1-DoF link under gravity of report section 8 (adaptive control):

      I q'' + F q' + G sin(q) = tau

  A revolute joint "q" about the base y axis; q = 0 hangs straight down (the centre of mass
  below the pivot), so the gravity torque is G sin(q) with G = m g l_c.

  The report gives no numbers; ours: a solid steel-like bar 0.6 x 0.04 x 0.04 m of m = 2 kg,
  centre of mass l_c = 0.3 m below the pivot, so
    I = I_c + m l_c^2 = m/12 (0.6^2 + 0.04^2) + m 0.3^2 = 0.0602667 + 0.18 = 0.2402667 kg m^2,
    G = m g l_c = 2 * 9.81 * 0.3 = 5.886 N m,
    F = 0.5 N m s/rad (the joint's viscous damping, <dynamics damping>; Pinocchio's
        model.damping, applied by the simulator).
  Limits: q in [-pi, pi] rad (never reached by the unit sinusoid), effort 50 N m.
-->
<robot name="link1dof">
  <material name="grey"><color rgba="0.55 0.57 0.6 1"/></material>
  <material name="blue"><color rgba="0.18 0.42 0.78 1"/></material>
  <material name="red"><color rgba="0.85 0.15 0.15 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.03" length="0.08"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="q" type="revolute">
    <parent link="base_link"/>
    <child link="link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="50" velocity="20"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="link">
    <inertial>
      <origin xyz="0 0 -0.3" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0602666667" ixy="0" ixz="0" iyy="0.0602666667" iyz="0" izz="0.0005333333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.3" rpy="0 0 0"/>
      <geometry><box size="0.04 0.04 0.6"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.3" rpy="0 0 0"/>
      <geometry><box size="0.04 0.04 0.6"/></geometry>
    </collision>
  </link>

  <link name="ee">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="red"/>
    </visual>
  </link>
  <joint name="link_to_ee" type="fixed">
    <parent link="link"/>
    <child link="ee"/>
    <origin xyz="0 0 -0.6" rpy="0 0 0"/>
  </joint>
</robot>
