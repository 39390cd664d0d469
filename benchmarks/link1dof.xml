<!--
  The 1-DoF link of urdf/link1dof.urdf (report section 8) as a MuJoCo model, for the
  benchmark of issue 7: a hinge about the base y axis at the origin, q = 0 hanging down;
  the bar's 2 kg at 0.3 m below the pivot with the URDF's diagonal inertia; viscous damping
  0.5 N m s/rad. MuJoCo's Euler integrates joint damping implicitly by default; ppp_pin.sim
  applies it explicitly (tau - F dq, then ABA), so eulerdamp is disabled to integrate the
  same plant the same way. Gravity -9.81 z, 1 ms, no limits reached (|q| stays below pi).
-->
<mujoco model="link1dof">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81">
    <flag eulerdamp="disable"/>
  </option>
  <worldbody>
    <body name="base_link">
      <body name="link" pos="0 0 0">
        <joint name="q" type="hinge" axis="0 1 0" damping="0.5"
               range="-3.141592653589793 3.141592653589793"/>
        <inertial pos="0 0 -0.3" mass="2.0"
                  diaginertia="0.0602666667 0.0602666667 0.0005333333"/>
        <site name="ee" pos="0 0 -0.6"/>
      </body>
    </body>
  </worldbody>
</mujoco>
