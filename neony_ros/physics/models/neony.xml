<!--
  neony.xml: a 3.5 kg newborn-sized humanoid ("M3-neony"-like) for the neony_ros reproduction.

  Proportions and control settings follow the project's feasibility study;
  docs/physics.md is the fact sheet for every number here.

  Frames: x forward, y left, z up.  Sign convention of every joint:
    hip/knee/shoulder/elbow: + is flexion (thigh/arm forward, shank back, forearm up);
    ankle pitch: + is toe up; ankle roll: + leans the body left over the foot;
    shoulder roll: + is adduction (hand towards the midline).
  Collision filtering: robot geoms touch only the floor (contype 1 / floor conaffinity 1);
  the hands (contype 3) additionally touch the ball (conaffinity 2); the dowel is visual only.
-->
<mujoco model="neony">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.005" integrator="implicitfast" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="1280" offheight="480"/>
    <quality shadowsize="4096"/>
    <map shadowclip="0.6"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.77"
             width="256" height="256"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.85 0.95" rgb2="1 1 1"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
    <material name="skin" rgba="0.95 0.78 0.66 1"/>
    <material name="suit" rgba="0.35 0.55 0.85 1"/>
    <material name="shoe" rgba="0.25 0.25 0.3 1"/>
    <material name="ball" rgba="0.9 0.15 0.1 1"/>
    <material name="wood" rgba="0.6 0.45 0.3 1"/>
  </asset>

  <default>
    <joint armature="0.02" damping="0.05" limited="true"/>
    <geom contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001"
          solref="0.01 1" material="suit"/>
    <position kp="30" kv="4" forcerange="-5 5" inheritrange="1"/>
    <default class="arm">
      <joint armature="0.01" damping="0.05"/>
      <position kp="8" kv="0.5" forcerange="-5 5" inheritrange="1"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0.5 -0.5 2.0" dir="-0.25 0.25 -1" directional="true"
           diffuse="0.5 0.5 0.5"/>
    <geom name="floor" type="plane" size="5 5 0.1" contype="0" conaffinity="1"
          friction="1.0 0.005 0.0001" material="floor"/>
    <camera name="side" pos="0.55 -1.05 0.55" xyaxes="0.89 0.46 0 -0.12 0.23 0.97"
            mode="fixed"/>

    <!-- The object: a 3.5 cm ball on a dowel, moved at run time through mocap_pos. -->
    <body name="object" mocap="true" pos="0.40 0 0.375">
      <geom name="object_ball" type="sphere" size="0.035" material="ball" mass="0.01"
            contype="0" conaffinity="2"/>
      <geom name="object_dowel" type="cylinder" fromto="0 0 -0.03 0 0 -0.6" size="0.005"
            contype="0" conaffinity="0" material="wood" mass="0"/>
      <!-- Zone of the touch sensor: every contact point with the ball lies on its surface. -->
      <site name="object_zone" type="sphere" size="0.045" rgba="0 0 0 0"/>
    </body>

    <body name="torso" pos="0 0 0.352">
      <freejoint name="root"/>
      <geom name="torso" type="box" size="0.04 0.06 0.07" mass="1.35"/>
      <geom name="head" type="sphere" size="0.055" pos="0 0 0.13" mass="0.35" material="skin"/>
      <site name="torso" pos="0 0 0" size="0.01"/>

      <body name="pelvis" pos="0 0 -0.10">
        <geom name="pelvis" type="box" size="0.04 0.055 0.03" mass="0.35"/>

        <body name="left_thigh" pos="0 0.035 -0.025">
          <joint name="left_hip_pitch" axis="0 -1 0" range="-30 120"/>
          <geom name="left_thigh" type="capsule" fromto="0 0 0 0 0 -0.11" size="0.022"
                mass="0.25" material="skin"/>
          <body name="left_shank" pos="0 0 -0.11">
            <joint name="left_knee" axis="0 1 0" range="0 140"/>
            <geom name="left_shank" type="capsule" fromto="0 0 0 0 0 -0.11" size="0.018"
                  mass="0.18" material="skin"/>
            <body name="left_foot" pos="0 0 -0.11">
              <joint name="left_ankle_pitch" axis="0 -1 0" range="-45 55"/>
              <joint name="left_ankle_roll" axis="1 0 0" range="-25 25"/>
              <geom name="left_foot" type="box" size="0.065 0.03 0.01" pos="0.015 0 -0.025"
                    mass="0.12" material="shoe"/>
            </body>
          </body>
        </body>

        <body name="right_thigh" pos="0 -0.035 -0.025">
          <joint name="right_hip_pitch" axis="0 -1 0" range="-30 120"/>
          <geom name="right_thigh" type="capsule" fromto="0 0 0 0 0 -0.11" size="0.022"
                mass="0.25" material="skin"/>
          <body name="right_shank" pos="0 0 -0.11">
            <joint name="right_knee" axis="0 1 0" range="0 140"/>
            <geom name="right_shank" type="capsule" fromto="0 0 0 0 0 -0.11" size="0.018"
                  mass="0.18" material="skin"/>
            <body name="right_foot" pos="0 0 -0.11">
              <joint name="right_ankle_pitch" axis="0 -1 0" range="-45 55"/>
              <joint name="right_ankle_roll" axis="1 0 0" range="-25 25"/>
              <geom name="right_foot" type="box" size="0.065 0.03 0.01" pos="0.015 0 -0.025"
                    mass="0.12" material="shoe"/>
            </body>
          </body>
        </body>
      </body>

      <body name="left_upper_arm" pos="0 0.075 0.055">
        <joint name="left_shoulder_pitch" class="arm" axis="0 -1 0" range="-60 170"/>
        <joint name="left_shoulder_roll" class="arm" axis="-1 0 0" range="-90 45"/>
        <geom name="left_upper_arm" type="capsule" fromto="0 0 0 0 0 -0.08" size="0.016"
              mass="0.09" material="skin"/>
        <body name="left_forearm" pos="0 0 -0.08">
          <joint name="left_elbow" class="arm" axis="0 -1 0" range="0 145"/>
          <geom name="left_forearm" type="capsule" fromto="0 0 0 0 0 -0.07" size="0.013"
                mass="0.06" material="skin"/>
          <geom name="left_hand" type="sphere" size="0.015" pos="0 0 -0.07" mass="0.025"
                contype="3" material="skin"/>
        </body>
      </body>

      <body name="right_upper_arm" pos="0 -0.075 0.055">
        <joint name="right_shoulder_pitch" class="arm" axis="0 -1 0" range="-60 170"/>
        <joint name="right_shoulder_roll" class="arm" axis="1 0 0" range="-90 45"/>
        <geom name="right_upper_arm" type="capsule" fromto="0 0 0 0 0 -0.08" size="0.016"
              mass="0.09" material="skin"/>
        <body name="right_forearm" pos="0 0 -0.08">
          <joint name="right_elbow" class="arm" axis="0 -1 0" range="0 145"/>
          <geom name="right_forearm" type="capsule" fromto="0 0 0 0 0 -0.07" size="0.013"
                mass="0.06" material="skin"/>
          <geom name="right_hand" type="sphere" size="0.015" pos="0 0 -0.07" mass="0.025"
                contype="3" material="skin"/>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- Maturity tie: active while the robot is "young" (see docs/physics.md). -->
    <weld name="maturity_tie" body1="world" body2="torso" solref="0.05 1" solimp="0.9 0.95 0.001"
          active="false"/>
  </equality>

  <actuator>
    <position name="left_hip_pitch" joint="left_hip_pitch"/>
    <position name="left_knee" joint="left_knee"/>
    <position name="left_ankle_pitch" joint="left_ankle_pitch"/>
    <position name="left_ankle_roll" joint="left_ankle_roll"/>
    <position name="right_hip_pitch" joint="right_hip_pitch"/>
    <position name="right_knee" joint="right_knee"/>
    <position name="right_ankle_pitch" joint="right_ankle_pitch"/>
    <position name="right_ankle_roll" joint="right_ankle_roll"/>
    <position name="left_shoulder_pitch" class="arm" joint="left_shoulder_pitch"/>
    <position name="left_shoulder_roll" class="arm" joint="left_shoulder_roll"/>
    <position name="left_elbow" class="arm" joint="left_elbow"/>
    <position name="right_shoulder_pitch" class="arm" joint="right_shoulder_pitch"/>
    <position name="right_shoulder_roll" class="arm" joint="right_shoulder_roll"/>
    <position name="right_elbow" class="arm" joint="right_elbow"/>
  </actuator>
  <sensor>
    <!-- Normal force on the ball (only the hands collide with it): a cheap per-step hint that
         Robot confirms with the exact contact test. -->
    <touch name="object_touch" site="object_zone"/>
  </sensor>
  <keyframe>
    <!-- "stand": posture P6 of the gait (neony_ros/physics/gait.py) settled for 3 s on the floor
         and moved to x = y = 0; the gait cycle P1..P6 starts from here. -->
    <key name="stand" qpos="0.000000 0.000000 0.346295 0.996412 0.083524 -0.013619 -0.000744 0.593247 0.858024 0.238053 -0.156262 0.530243 1.144228 0.586682 -0.165034 -0.001249 -0.134456 0.173634 -0.001248 -0.140100 0.173598"
         ctrl="0.598648 0.844739 0.246091 -0.148353 0.527089 1.104793 0.577704 -0.148353 0.000000 -0.139626 0.174533 0.000000 -0.139626 0.174533"/>
  </keyframe>
</mujoco>
