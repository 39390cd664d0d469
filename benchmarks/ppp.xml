<!--
  The PPP manipulator of urdf/ppp.urdf as a MuJoCo model, for the benchmark of issue 7.

  Written from the URDF's numbers, body by body: the same joint origins (URDF xyz -> pos,
  URDF rpy -> euler with eulerseq="XYZ", i.e. fixed axes, R = Rz(y) Ry(p) Rx(r) as in URDF),
  the same slide axes in the child frames, the same limits, masses, centres of mass and
  diagonal inertias. No damping, armature, friction loss or geoms (so no contacts).
  Gravity -9.81 z, a 1 ms step and MuJoCo's semi-implicit Euler, as ppp_pin.sim's "euler".
  Torques are applied through qfrc_applied by the Python controller (no actuators), and the
  site "ee" is the URDF's end-effector frame.

  Joint limits are MuJoCo's soft constraints, where ppp_pin's default "stop" policy is a rigid
  end stop: the two agree only while no joint reaches a limit (the benchmark checks the final
  states of runs that stay inside). References of experiments run with joint_limits="record"
  disable the limits (mjDSBL_LIMIT).
-->
<mujoco model="ppp">
  <compiler angle="radian" eulerseq="XYZ" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="base_link">
      <body name="link0" pos="0 0 0.4" euler="-1.5707963267948966 0 -1.5707963267948966">
        <body name="link1" pos="0 0 0.2" euler="1.5707963267948966 0 0">
          <joint name="d1" type="slide" axis="0 1 0" range="-0.2 0.2"/>
          <inertial pos="0 -0.2 0" mass="2.88" diaginertia="0.038616 0.000432 0.038616"/>
          <body name="link2" pos="0 0 -0.1498" euler="1.5707963267948966 0 -1.5707963267948966">
            <joint name="d2" type="slide" axis="0 1 0" range="-0.2502 0.1498"/>
            <inertial pos="0 0.1498 0" mass="2.88" diaginertia="0.038616 0.000432 0.038616"/>
            <body name="link3" pos="0 0 0.2">
              <joint name="d3" type="slide" axis="0 0 1" range="-0.2 0.2"/>
              <inertial pos="0 0 -0.2" mass="2.0"
                        diaginertia="0.0267708333 0.0267708333 0.0002083333"/>
              <site name="ee" pos="0 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
