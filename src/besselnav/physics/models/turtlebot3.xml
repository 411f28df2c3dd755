<!--
  A TurtleBot3-Burger-like differential drive robot with a ball caster (ROBOTIS TurtleBot3).

  Dimensions, masses and inertias from ROBOTIS' turtlebot3_description,
  urdf/turtlebot3_burger.urdf (github.com/ROBOTIS-GIT/turtlebot3): the base frame 0.010 m above
  the ground; base mass 0.82573504 kg with the inertia (ixx, iyy, izz, ixy, ixz, iyz) =
  (2.2124416e-03, 2.1193702e-03, 2.0064271e-03, -1.2294101e-05, 3.4938785e-05, -5.0120904e-06)
  kg m^2; the base collision box 0.140 x 0.140 x 0.143 m centred at (-0.032, 0, 0.070) m; the
  wheels at (0, +-0.080, 0.023) m, radius 0.033 m, width 0.018 m, 0.028498940 kg each with the
  spin-axis inertia 2.0712558e-05 and 1.1175580e-05, 1.1192413e-05 kg m^2 across; the caster at
  (-0.081, 0, -0.004) m, 0.005 kg; the laser's housing (base_scan) 0.114 kg, a cylinder of
  radius 0.055 m and length 0.0315 m at (-0.017, 0, 0.1655) m.  Total mass
  0.82573504 + 2 x 0.02849894 + 0.005 + 0.114 = 1.00173292 kg.  Wheel separation 0.160 m and
  radius 0.033 m are also turtlebot3_node's param/burger.yaml.

  Approximations: the caster (a small fixed skid in the description) is a frictionless sphere
  of radius 0.0055 m touching the ground (condim 1); the laser's housing carries its mass and a
  solid cylinder's inertia, and no contact (it lies inside the base box's footprint).  Not in
  the description, assumed (stated in besselnav.physics.robots): each wheel's velocity servo
  (gain kv), the motor's inertia seen at the wheel (armature) and its torque limit, the Dynamixel XL430-W250's stall torque (1.4 N m at 11.1 V,
  ROBOTIS e-manual).  The pose a run reports is the base frame's: the middle of the wheel axle.

  Collision classes as in jackal.xml.
-->
<mujoco model="turtlebot3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic"/>
  <default>
    <geom contype="1" conaffinity="1" condim="3" friction="1.0 0.005 0.0001"/>
    <joint armature="0.0005"/>
    <default class="wheel">
      <geom type="cylinder" size="0.033 0.009" euler="1.5707963267948966 0 0"/>
    </default>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 1" friction="0.01 0.0001 0.00001"/>
    <body name="chassis" pos="0 0 0.010">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="0.82573504"
                fullinertia="2.2124416e-03 2.1193702e-03 2.0064271e-03 -1.2294101e-05 3.4938785e-05 -5.0120904e-06"/>
      <geom name="chassis" type="box" size="0.070 0.070 0.0715" pos="-0.032 0 0.070" mass="0"/>
      <body name="scan" pos="-0.017 0 0.1655">
        <geom name="scan" type="cylinder" size="0.055 0.01575" mass="0.114" contype="0"
              conaffinity="0"/>
      </body>
      <body name="caster" pos="-0.081 0 -0.0045">
        <geom name="caster" type="sphere" size="0.0055" mass="0.005" condim="1"/>
      </body>
      <site name="imu" pos="-0.032 0 0.068"/>
      <body name="wheel_left" pos="0 0.080 0.023">
        <joint name="wheel_left" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.02849894" diaginertia="1.1175580e-05 2.0712558e-05 1.1192413e-05"/>
        <geom name="wheel_left" class="wheel" mass="0"/>
      </body>
      <body name="wheel_right" pos="0 -0.080 0.023">
        <joint name="wheel_right" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.02849894" diaginertia="1.1175580e-05 2.0712558e-05 1.1192413e-05"/>
        <geom name="wheel_right" class="wheel" mass="0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="left" joint="wheel_left" kv="2.0" forcerange="-1.4 1.4"/>
    <velocity name="right" joint="wheel_right" kv="2.0" forcerange="-1.4 1.4"/>
  </actuator>
  <sensor>
    <gyro name="gyro" site="imu"/>
  </sensor>
</mujoco>
