<!--
  The surgical workcell: two RCM instruments (left/, right/), a suture thread stitched into a
  tissue pad. World frame: z up, origin at the centre of the pad's top surface. Metres throughout.
-->
<mujoco model="skill_workcell">
  <compiler angle="radian" autolimits="true"/>
  <!-- discrete integrator: needed for the thread's implicit bending (see workcell/thread_mjcf.py);
       tolerance 1e-6 (was 1e-9): fewer Newton iterations in contact-rich steps, same grasp slip -->
  <option timestep="0.001" integrator="discrete" solver="Newton" cone="elliptic" impratio="100"
          jacobian="sparse" iterations="50" tolerance="1e-6"/>
  <size memory="64M"/>
  <statistic center="0 0 0.03" extent="0.15"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
    <map znear="0.01"/>
  </visual>

  <asset>
    <model name="instrument" file="instrument.xml"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.22 0.24 0.27" rgb2="0.18 0.2 0.22"
             width="300" height="300"/>
    <material name="floor" texture="grid" texrepeat="20 20"/>
    <material name="tissue" rgba="0.86 0.45 0.48 1" specular="0.2"/>
  </asset>

  <default>
    <default class="tissue">
      <geom contype="1" conaffinity="1" condim="3" friction="0.6 0.005 0.0001" solref="0.002 1"
            solimp="0.99 0.9999 0.0002"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0 -0.3 0.6" dir="0 0.45 -1" diffuse="0.8 0.8 0.8"/>
    <light name="fill" pos="0 0.3 0.5" dir="0 -0.5 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="0.5 0.5 0.01" pos="0 0 -0.01" material="floor"
          contype="1" conaffinity="1"/>
    <camera name="overview" pos="0 -0.28 0.22" xyaxes="1 0 0 0 0.6 0.8"/>

    <!-- silicone practice pad, 20 x 14 x 1 cm; its top surface is z = 0 -->
    <body name="tissue_link" pos="0 0 -0.005">
      <geom name="tissue_pad" class="tissue" type="box" size="0.10 0.07 0.005" material="tissue"/>
    </body>

    <!-- trocars (remote centres of motion); zaxis points each shaft at its home wrist point,
         12 cm inside: left wrist (-0.025, -0.005, 0.025), right wrist (0.025, -0.005, 0.025) -->
    <body name="left/trocar" pos="-0.1029 -0.041 0.1089" zaxis="0.6492 0.2996 -0.6991">
      <attach model="instrument" body="base_link" prefix="left/"/>
    </body>
    <body name="right/trocar" pos="0.1029 -0.041 0.1089" zaxis="-0.6492 0.2996 -0.6991">
      <attach model="instrument" body="base_link" prefix="right/"/>
    </body>
  </worldbody>

  <include file="thread.xml"/>

  <sensor>
    <!-- tip-to-tissue distance: stands in for the stereo camera's depth, metres -->
    <distance name="left/tissue_distance" geom1="left/jaw_lower" geom2="tissue_pad" cutoff="0.2"/>
    <distance name="right/tissue_distance" geom1="right/jaw_lower" geom2="tissue_pad" cutoff="0.2"/>
  </sensor>

  <keyframe>
    <!-- instruments at their home poses, jaws open; the thread lies straight on the pad.
         ctrl per arm: rcm_yaw rcm_pitch insertion roll wrist_pitch wrist_yaw grip -->
    <key name="home" ctrl="0 0 0.12 0 0 0 0.3  0 0 0.12 0 0 0 0.3"/>
  </keyframe>
</mujoco>
