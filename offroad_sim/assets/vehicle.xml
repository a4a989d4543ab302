<!--
  1/10-scale four-wheel-drive off-road car (0.48 m long, 3.3 kg), tall and narrow: an MJCF model of its own, attached to the
  terrain arena by offroad_sim.scene.compose (dm_control.mjcf). Attachment prefixes every name with the model
  name ("car/chassis"); offroad_sim.constants holds the prefixed names and reads the wheel radius, wheelbase
  and track from this file (the "wheel" class's size and the knuckle positions).
  Body frame: x forward, y left, z up. The worldbody's contents are the chassis: attached, they become the
  attachment frame body "car/", which carries the free joint, so the chassis centre is the frame's origin.
  - Front wheels steer about z (position servos); the env applies an Ackermann split between them.
  - Every wheel sits on a spring-damper suspension (vertical slide joint) and is driven by a velocity
    servo (torque = kv * (target - actual), limited by forcerange): a speed controller with a torque limit.
    The limit, 0.6 N m per wheel (43.6 N at the rims for a 3.31 kg car, 1.34 g), keeps acceleration and
    climbing friction-limited up to mu = 1.3, so friction (not the motors) decides what the car can do.
  - Tall and narrow, so that grip decides rollover: track 0.20 m, and 1.0 kg of the chassis' 2.5 kg on a
    mount 0.20 m above the chassis centre, which puts the centre of mass 0.138 m above the ground. The static
    stability factor track / (2 h) is 0.72 (tip slope sideways 36 degrees, forward 49 degrees). A full-lock
    turn at 2 m/s asks for 0.6-0.7 g: at friction 0.9 the tires hold it and the car tips over (40 of 40
    turns), at 0.4 they slide and it does not (0 of 40; docs/results/offroad.md).
  - Collision: car geoms (contype 2, conaffinity 1) never touch each other, only the terrain
    (contype 1, conaffinity 2). The wheels own the tire friction (priority 2, set with their friction by
    scene.compose), the terrain geom that of the chassis (priority 1).
  - Cameras: "chase" (fixed to the chassis, behind and above it) and "top" (3.5 m above the chassis,
    following it without turning, looking straight down).
  The arena (scene.py) holds the physics options, the heightfield, the light and the goal marker.
-->
<mujoco model="car">
  <compiler angle="radian" autolimits="true"/>

  <default>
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

  <worldbody>
    <geom name="chassis" type="box" size="0.21 0.09 0.03" mass="1.5"/>
    <!-- the mount that raises the centre of mass (see the header) -->
    <geom name="ballast" type="box" size="0.08 0.06 0.02" pos="0 0 0.2" mass="1.0" rgba="0.2 0.5 0.9 1"/>
    <geom name="roof" type="box" size="0.1 0.07 0.02" pos="-0.03 0 0.05" mass="0.01" rgba="0.2 0.2 0.25 1"/>
    <site name="imu" pos="0 0 0" size="0.01"/>
    <camera name="chase" pos="-1.3 0 0.55" xyaxes="0 -1 0 0.34 0 0.94" fovy="55"/>
    <camera name="top" mode="track" pos="0 0 3.5" xyaxes="1 0 0 0 1 0" fovy="60"/>

    <body name="fl_knuckle" pos="0.16 0.10 -0.04">
      <joint name="fl_suspension" class="suspension"/>
      <joint name="fl_steer" class="steer"/>
      <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
      <body name="fl_wheel">
        <joint name="fl_drive" class="drive"/>
        <geom name="fl_wheel" class="wheel"/>
      </body>
    </body>
    <body name="fr_knuckle" pos="0.16 -0.10 -0.04">
      <joint name="fr_suspension" class="suspension"/>
      <joint name="fr_steer" class="steer"/>
      <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
      <body name="fr_wheel">
        <joint name="fr_drive" class="drive"/>
        <geom name="fr_wheel" class="wheel"/>
      </body>
    </body>
    <body name="rl_knuckle" pos="-0.16 0.10 -0.04">
      <joint name="rl_suspension" class="suspension"/>
      <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
      <body name="rl_wheel">
        <joint name="rl_drive" class="drive"/>
        <geom name="rl_wheel" class="wheel"/>
      </body>
    </body>
    <body name="rr_knuckle" pos="-0.16 -0.10 -0.04">
      <joint name="rr_suspension" class="suspension"/>
      <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
      <body name="rr_wheel">
        <joint name="rr_drive" class="drive"/>
        <geom name="rr_wheel" class="wheel"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="fl_steer" joint="fl_steer" kp="8" dampratio="1" ctrlrange="-0.7 0.7" forcerange="-2 2"/>
    <position name="fr_steer" joint="fr_steer" kp="8" dampratio="1" ctrlrange="-0.7 0.7" forcerange="-2 2"/>
    <velocity name="fl_drive" joint="fl_drive" kv="0.06" ctrlrange="-50 50" forcerange="-0.6 0.6"/>
    <velocity name="fr_drive" joint="fr_drive" kv="0.06" ctrlrange="-50 50" forcerange="-0.6 0.6"/>
    <velocity name="rl_drive" joint="rl_drive" kv="0.06" ctrlrange="-50 50" forcerange="-0.6 0.6"/>
    <velocity name="rr_drive" joint="rr_drive" kv="0.06" ctrlrange="-50 50" forcerange="-0.6 0.6"/>
  </actuator>

  <sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>
    <velocimeter name="velocimeter" site="imu"/>
    <framequat name="orientation" objtype="site" objname="imu"/>
    <framepos name="position" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
