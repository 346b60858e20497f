<!--
  One laparoscopic instrument on a remote-centre-of-motion arm, attached twice by scene.xml
  (prefixes left/ and right/). Units: metres, kilograms, radians, newtons.

  Frames: base_link sits at the trocar (the fixed entry point); its +z axis points along the
  shaft toward the tip. The instrument frame is shaft_link: origin at the wrist (the distal end
  of the shaft), +z along the shaft toward the jaws. The tip site marks the centre of the jaws'
  grasping area, 12 mm beyond the wrist (2 mm from the jaw ends).

  Joints, outside in: rcm_yaw_joint, rcm_pitch_joint (rotations about the trocar),
  insertion_joint (along the shaft, distance trocar to wrist), roll_joint (about the shaft),
  wrist_pitch_joint, wrist_yaw_joint, and two jaw joints coupled by an equality.
-->
<mujoco model="instrument">
  <compiler angle="radian" autolimits="true"/>

  <asset>
    <!-- the smooth back of each jaw: a half cylinder, radius 1.4 mm, 10 mm long (jaw frame:
         z from the pivot toward the jaw end, flat face 0.25 mm from the jaw's mid-plane) -->
    <mesh name="jaw_back_upper" vertex="0.0014 0.00025 0 0.0013731 0.0005231 0 0.0012934 0.0007858 0 0.0011641 0.0010278 0 0.0009899 0.0012399 0 0.0007778 0.0014141 0 0.0005358 0.0015434 0 0.0002731 0.0016231 0 0 0.00165 0 -0.0002731 0.0016231 0 -0.0005358 0.0015434 0 -0.0007778 0.0014141 0 -0.0009899 0.0012399 0 -0.0011641 0.0010278 0 -0.0012934 0.0007858 0 -0.0013731 0.0005231 0 -0.0014 0.00025 0 0.0014 0.00025 0.01 0.0013731 0.0005231 0.01 0.0012934 0.0007858 0.01 0.0011641 0.0010278 0.01 0.0009899 0.0012399 0.01 0.0007778 0.0014141 0.01 0.0005358 0.0015434 0.01 0.0002731 0.0016231 0.01 0 0.00165 0.01 -0.0002731 0.0016231 0.01 -0.0005358 0.0015434 0.01 -0.0007778 0.0014141 0.01 -0.0009899 0.0012399 0.01 -0.0011641 0.0010278 0.01 -0.0012934 0.0007858 0.01 -0.0013731 0.0005231 0.01 -0.0014 0.00025 0.01"/>
    <mesh name="jaw_back_lower" vertex="0.0014 -0.00025 0 0.0013731 -0.0005231 0 0.0012934 -0.0007858 0 0.0011641 -0.0010278 0 0.0009899 -0.0012399 0 0.0007778 -0.0014141 0 0.0005358 -0.0015434 0 0.0002731 -0.0016231 0 0 -0.00165 0 -0.0002731 -0.0016231 0 -0.0005358 -0.0015434 0 -0.0007778 -0.0014141 0 -0.0009899 -0.0012399 0 -0.0011641 -0.0010278 0 -0.0012934 -0.0007858 0 -0.0013731 -0.0005231 0 -0.0014 -0.00025 0 0.0014 -0.00025 0.01 0.0013731 -0.0005231 0.01 0.0012934 -0.0007858 0.01 0.0011641 -0.0010278 0.01 0.0009899 -0.0012399 0.01 0.0007778 -0.0014141 0.01 0.0005358 -0.0015434 0.01 0.0002731 -0.0016231 0.01 0 -0.00165 0.01 -0.0002731 -0.0016231 0.01 -0.0005358 -0.0015434 0.01 -0.0007778 -0.0014141 0.01 -0.0009899 -0.0012399 0.01 -0.0011641 -0.0010278 0.01 -0.0012934 -0.0007858 0.01 -0.0013731 -0.0005231 0.01 -0.0014 -0.00025 0.01"/>
  </asset>

  <default>
    <default class="instrument">
      <joint armature="0.002" damping="0.02"/>
      <geom contype="2" conaffinity="1" condim="4" friction="1.5 0.01 0.001"
            solref="0.002 1" solimp="0.99 0.9999 0.0002"/>
      <position kp="60" kv="1.5" forcerange="-1 1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0"/>
      </default>
      <default class="shaft">
        <geom type="capsule" size="0.0025" rgba="0.55 0.57 0.60 1" group="3"/>
      </default>
      <default class="jaw">
        <!-- serrated grasping face: high friction, wins over the thread's (priority) -->
        <joint damping="0.0005" armature="0.0001" range="0 0.55"/>
        <geom type="box" size="0.0012 0.00005 0.005" rgba="0.85 0.65 0.15 1" group="3"
              friction="2.0 0.02 0.002" condim="4" priority="1"/>
        <default class="jaw_back">
          <!-- polished back: a thread wound around closed jaws slides on it (capstan friction
               e^(mu theta) stays small), and its 1.4 mm radius is larger than the gap between
               thread beads, so no edge can catch a segment between two beads -->
          <geom type="mesh" friction="0.2 0.005 0.0001" condim="3" rgba="0.8 0.8 0.82 1"/>
        </default>
      </default>
      <default class="wrist">
        <joint range="-1.3 1.3" armature="0.0005" damping="0.002"/>
        <position kp="2.0" kv="0.04" forcerange="-0.3 0.3"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_link" childclass="instrument" gravcomp="1">
      <geom class="visual" type="cylinder" size="0.006 0.004" rgba="0.2 0.2 0.22 1"/>
      <body name="rcm_yaw_link" gravcomp="1">
        <joint name="rcm_yaw_joint" type="hinge" axis="0 1 0" range="-1.0 1.0"/>
        <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
        <body name="rcm_pitch_link" gravcomp="1">
          <joint name="rcm_pitch_joint" type="hinge" axis="1 0 0" range="-1.0 1.0"/>
          <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
          <!-- insertion: distance from the trocar to the wrist, metres -->
          <body name="insertion_link" pos="0 0 0.12" gravcomp="1">
            <joint name="insertion_joint" type="slide" axis="0 0 1" range="0.04 0.20" ref="0.12"/>
            <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
            <body name="shaft_link" gravcomp="1">
              <joint name="roll_joint" type="hinge" axis="0 0 1" range="-4.7 4.7"/>
              <geom name="shaft" class="shaft" fromto="0 0 -0.30 0 0 -0.002" mass="0.04"/>
              <geom class="visual" type="cylinder" size="0.004 0.02" pos="0 0 -0.32"
                    rgba="0.15 0.35 0.75 1"/>
              <body name="wrist_pitch_link" gravcomp="1">
                <joint name="wrist_pitch_joint" class="wrist" type="hinge" axis="1 0 0"/>
                <inertial pos="0 0 0" mass="0.001" diaginertia="1e-8 1e-8 1e-8"/>
                <body name="wrist_yaw_link" gravcomp="1">
                  <joint name="wrist_yaw_joint" class="wrist" type="hinge" axis="0 1 0"/>
                  <!-- strain gauge: the force sensor below reads what the shaft transmits -->
                  <site name="gauge_site" pos="0 0 0" size="0.001" group="4"/>
                  <geom name="clevis" type="cylinder" size="0.0022 0.002" pos="0 0 0.002"
                        rgba="0.55 0.57 0.60 1" mass="0.002"/>
                  <site name="tip_site" pos="0 0 0.012" size="0.0008" group="4"/>
                  <body name="jaw_upper_link" pos="0 0 0.004" gravcomp="1">
                    <joint name="jaw_upper_joint" class="jaw" type="hinge" axis="-1 0 0"/>
                    <geom name="jaw_upper" class="jaw" pos="0 0.0002 0.005" mass="0.0001"/>
                    <geom name="jaw_upper_back" class="jaw_back" mesh="jaw_back_upper" mass="0.0004"/>
                  </body>
                  <body name="jaw_lower_link" pos="0 0 0.004" gravcomp="1">
                    <joint name="jaw_lower_joint" class="jaw" type="hinge" axis="1 0 0"/>
                    <geom name="jaw_lower" class="jaw" pos="0 -0.0002 0.005" mass="0.0001"/>
                    <geom name="jaw_lower_back" class="jaw_back" mesh="jaw_back_lower" mass="0.0004"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- the instrument's own parts never touch each other (the wrist sits in the shaft end) -->
    <exclude body1="jaw_upper_link" body2="jaw_lower_link"/>
    <exclude body1="shaft_link" body2="wrist_yaw_link"/>
    <exclude body1="shaft_link" body2="jaw_upper_link"/>
    <exclude body1="shaft_link" body2="jaw_lower_link"/>
  </contact>

  <equality>
    <!-- the two jaws open symmetrically -->
    <joint joint1="jaw_lower_joint" joint2="jaw_upper_joint" polycoef="0 1 0 0 0"
           solref="0.002 1"/>
  </equality>

  <actuator>
    <position name="rcm_yaw" class="instrument" joint="rcm_yaw_joint" ctrlrange="-1.0 1.0"/>
    <position name="rcm_pitch" class="instrument" joint="rcm_pitch_joint" ctrlrange="-1.0 1.0"/>
    <position name="insertion" class="instrument" joint="insertion_joint" ctrlrange="0.04 0.20"
              kp="600" kv="15" forcerange="-8 8"/>
    <position name="roll" class="wrist" joint="roll_joint" ctrlrange="-4.7 4.7"/>
    <position name="wrist_pitch" class="wrist" joint="wrist_pitch_joint" ctrlrange="-1.3 1.3"/>
    <position name="wrist_yaw" class="wrist" joint="wrist_yaw_joint" ctrlrange="-1.3 1.3"/>
    <!-- jaw opening angle per jaw, radians; a target below 0 squeezes what is between them -->
    <position name="grip" joint="jaw_upper_joint" ctrlrange="-0.3 0.55" kp="0.1" kv="0.001"
              forcerange="-0.03 0.03"/>
  </actuator>

  <sensor>
    <force name="gauge_force" site="gauge_site"/>
    <torque name="gauge_torque" site="gauge_site"/>
  </sensor>
</mujoco>
