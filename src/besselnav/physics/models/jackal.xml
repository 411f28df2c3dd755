<!--
  A Jackal-like four-wheel skid-steer robot (Clearpath Robotics' Jackal UGV).

  Dimensions, masses and inertias from Clearpath's jackal_description, urdf/jackal.urdf.xacro
  (github.com/jackal/jackal): wheelbase 0.262 m, track 0.37559 m, wheel radius 0.098 m, wheel
  width 0.040 m, wheel joints 0.0345 m above the chassis frame; the chassis collision box
  0.420 x 0.310 x 0.184 m resting on the chassis frame; chassis mass 16.523 kg at
  (0.012, 0.002, 0.067) m with the inertia (ixx, iyy, izz, ixy, ixz, iyz) =
  (0.3136, 0.3922, 0.4485, -0.0008, 0.0164, -0.0009) kg m^2; each wheel 0.477 kg with
  (ixx, iyy, izz) = (0.0013, 0.0024, 0.0013) kg m^2 about its centre (y: the spin axis).
  Total mass 16.523 + 4 x 0.477 = 18.431 kg.  Wheel friction 0.5 (the description's Gazebo
  mu1 = mu2 = 0.5).

  Not in the description, assumed (and stated in besselnav.physics.robots): each wheel's
  velocity servo (gain kv, N m s/rad), its torque limit (N m) and the motor's inertia seen at
  the wheel through its gearbox (armature, kg m^2).  The chassis frame (the body
  "chassis") sits 0.098 - 0.0345 = 0.0635 m above the ground when the wheels touch it; the pose
  a run reports is that frame's: the centre of the four wheels.

  Collision classes: the ground and the robot's geoms collide (contype 1, conaffinity 1);
  obstacles are added by besselnav.physics.world with contype 2, conaffinity 1, so that they
  collide with the robot (1 & 1) and never with one another or the ground (same body).
-->
<mujoco model="jackal">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic"/>
  <default>
    <geom contype="1" conaffinity="1" condim="3" friction="0.5 0.005 0.0001"/>
    <joint armature="0.05"/>
    <default class="wheel">
      <geom type="cylinder" size="0.098 0.020" euler="1.5707963267948966 0 0"/>
    </default>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 1" friction="0.01 0.0001 0.00001"/>
    <body name="chassis" pos="0 0 0.0635">
      <freejoint name="root"/>
      <inertial pos="0.012 0.002 0.067" mass="16.523"
                fullinertia="0.3136 0.3922 0.4485 -0.0008 0.0164 -0.0009"/>
      <geom name="chassis" type="box" size="0.210 0.155 0.092" pos="0 0 0.092" mass="0"/>
      <site name="imu" pos="0 0 0"/>
      <body name="front_left_wheel" pos="0.131 0.187795 0.0345">
        <joint name="front_left_wheel" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.477" diaginertia="0.0013 0.0024 0.0013"/>
        <geom name="front_left_wheel" class="wheel" mass="0"/>
      </body>
      <body name="front_right_wheel" pos="0.131 -0.187795 0.0345">
        <joint name="front_right_wheel" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.477" diaginertia="0.0013 0.0024 0.0013"/>
        <geom name="front_right_wheel" class="wheel" mass="0"/>
      </body>
      <body name="rear_left_wheel" pos="-0.131 0.187795 0.0345">
        <joint name="rear_left_wheel" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.477" diaginertia="0.0013 0.0024 0.0013"/>
        <geom name="rear_left_wheel" class="wheel" mass="0"/>
      </body>
      <body name="rear_right_wheel" pos="-0.131 -0.187795 0.0345">
        <joint name="rear_right_wheel" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.477" diaginertia="0.0013 0.0024 0.0013"/>
        <geom name="rear_right_wheel" class="wheel" mass="0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="front_left" joint="front_left_wheel" kv="100.0" forcerange="-5 5"/>
    <velocity name="rear_left" joint="rear_left_wheel" kv="100.0" forcerange="-5 5"/>
    <velocity name="front_right" joint="front_right_wheel" kv="100.0" forcerange="-5 5"/>
    <velocity name="rear_right" joint="rear_right_wheel" kv="100.0" forcerange="-5 5"/>
  </actuator>
  <sensor>
    <gyro name="gyro" site="imu"/>
  </sensor>
</mujoco>
