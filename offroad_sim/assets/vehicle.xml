<!--
  1/10-scale four-wheel-drive off-road car (0.48 m long, 3.3 kg).
  Body frame: x forward, y left, z up; the free joint's origin is the chassis centre.
  - Front wheels steer about z (position servos); the env applies an Ackermann split between them.
  - Every wheel sits on a spring-damper suspension (vertical slide joint) and is driven by a velocity
    servo (torque = kv * (target - actual), limited by forcerange): a speed controller with a torque limit.
  - Collision: car geoms (contype 2, conaffinity 1) never touch each other, only the terrain
    (contype 1, conaffinity 2). The terrain geom owns the tire friction (priority 1, set in scene.py).
  The scene builder adds the heightfield, the light and the floor-level visuals.
-->
<mujoco model="offroad_car">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" integrator="implicitfast"/>

  <default>
    <default class="car">
      <geom contype="2" conaffinity="1" condim="3" rgba="0.85 0.35 0.1 1"/>
      <default class="wheel">
        <geom type="sphere" size="0.055" mass="0.15" rgba="0.1 0.1 0.1 1"/>
      </default>
      <default class="suspension">
        <joint type="slide" axis="0 0 1" range="-0.03 0.03" stiffness="600" damping="15" armature="0.01"/>
      </default>
      <default class="steer">
        <joint type="hinge" axis="0 0 1" range="-0.7 0.7" damping="0.05" armature="0.002"/>
      </default>
      <default class="drive">
        <joint type="hinge" axis="0 1 0" damping="0.002" armature="0.0005"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="chassis" pos="0 0 0.3" childclass="car">
      <freejoint name="root"/>
      <geom name="chassis" type="box" size="0.21 0.09 0.03" mass="2.5"/>
      <geom name="roof" type="box" size="0.1 0.07 0.02" pos="-0.03 0 0.05" mass="0.01" rgba="0.2 0.2 0.25 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>

      <body name="fl_knuckle" pos="0.16 0.13 -0.04">
        <joint name="fl_suspension" class="suspension"/>
        <joint name="fl_steer" class="steer"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
        <body name="fl_wheel">
          <joint name="fl_drive" class="drive"/>
          <geom name="fl_wheel" class="wheel"/>
        </body>
      </body>
      <body name="fr_knuckle" pos="0.16 -0.13 -0.04">
        <joint name="fr_suspension" class="suspension"/>
        <joint name="fr_steer" class="steer"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
        <body name="fr_wheel">
          <joint name="fr_drive" class="drive"/>
          <geom name="fr_wheel" class="wheel"/>
        </body>
      </body>
      <body name="rl_knuckle" pos="-0.16 0.13 -0.04">
        <joint name="rl_suspension" class="suspension"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
        <body name="rl_wheel">
          <joint name="rl_drive" class="drive"/>
          <geom name="rl_wheel" class="wheel"/>
        </body>
      </body>
      <body name="rr_knuckle" pos="-0.16 -0.13 -0.04">
        <joint name="rr_suspension" class="suspension"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
        <body name="rr_wheel">
          <joint name="rr_drive" class="drive"/>
          <geom name="rr_wheel" class="wheel"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="fl_steer" joint="fl_steer" kp="8" dampratio="1" ctrlrange="-0.7 0.7" forcerange="-2 2"/>
    <position name="fr_steer" joint="fr_steer" kp="8" dampratio="1" ctrlrange="-0.7 0.7" forcerange="-2 2"/>
    <velocity name="fl_drive" joint="fl_drive" kv="0.06" ctrlrange="-50 50" forcerange="-0.4 0.4"/>
    <velocity name="fr_drive" joint="fr_drive" kv="0.06" ctrlrange="-50 50" forcerange="-0.4 0.4"/>
    <velocity name="rl_drive" joint="rl_drive" kv="0.06" ctrlrange="-50 50" forcerange="-0.4 0.4"/>
    <velocity name="rr_drive" joint="rr_drive" kv="0.06" ctrlrange="-50 50" forcerange="-0.4 0.4"/>
  </actuator>

  <sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>
    <velocimeter name="velocimeter" site="imu"/>
    <framequat name="orientation" objtype="site" objname="imu"/>
    <framepos name="position" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
