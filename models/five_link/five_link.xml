<!-- The five-link 3D point-foot biped of the tutorial's sec. 5.5 (Chevallereau, Grizzle & Shih 2009;
     tutorial Fig. 6, Table 1): a torso, two thighs and two shins; per leg a two-DOF hip (roll, then
     pitch) and a knee, all actuated; point feet. Hip height 0.55 m (thigh 0.275 + shin 0.275), hip width
     0.15 m, total mass 7.25 kg. The pelvis (which carries the torso) translates and turns: yaw, then
     pitch theta_p, then roll theta_r. In single support with the stance foot pinned and not yawing: 8
     degrees of freedom, 6 actuators. Masses, inertias and what was chosen: README.md in this folder.
     Robot only: the floor lives in scene.xml. -->
<mujoco model="five_link">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.0005" gravity="0 0 -9.81" cone="elliptic" impratio="100"/>

  <default>
    <default class="five_link">
      <joint damping="0" armature="0" limited="false"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0" rgba="0.75 0.75 0.8 1"/>
      </default>
      <!-- The point foot: a 2 mm sphere whose bottom is the foot site (as models/atrias8: a larger
           sphere rolls away from the controller's pinned point). The paper's foot does not yaw:
           torsional friction 0.05 m (condim 4, elliptic cone, impratio 100) holds it (README.md). -->
      <default class="foot">
        <geom type="sphere" size="0.002" mass="0" condim="4" priority="1" friction="1 0.05 0.0001"
              solref="0.003 1" solimp="0.8 0.95 0.005" group="3" rgba="0.9 0.3 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The pelvis and torso, one rigid body: 5.5 kg with its centre of mass L3 = 0.05 m above the hip
         axis (a uniform 0.10 x 0.15 x 0.10 m box there). theta_p positive pitches it forward (toward
         +x), theta_r positive rolls it toward -y. -->
    <body name="pelvis" pos="0 0 0.55" childclass="five_link">
      <joint name="pelvis_x" type="slide" axis="1 0 0"/>
      <joint name="pelvis_y" type="slide" axis="0 1 0"/>
      <joint name="pelvis_z" type="slide" axis="0 0 1"/>
      <joint name="pelvis_yaw" type="hinge" axis="0 0 1"/>
      <joint name="theta_p" type="hinge" axis="0 1 0"/>
      <joint name="theta_r" type="hinge" axis="1 0 0"/>
      <inertial pos="0 0 0.05" mass="5.5" diaginertia="0.014896 0.0091667 0.014896"/>
      <geom name="torso_visual" class="visual" type="box" pos="0 0 0.05" size="0.05 0.075 0.05" rgba="0.2 0.4 0.8 1"/>
      <site name="hip_site" size="0.01"/>
      <site name="torso_site" pos="0 0 0.05" size="0.01"/>

      <!-- Each leg: thigh and shin 0.275 m and 0.4375 kg (half of Table 1's 0.875 kg per leg), uniform
           rods (inertia m L^2 / 12 about their middle). -->
      <body name="thigh_left" pos="0 0.075 0">
        <joint name="hip_roll_left" type="hinge" axis="1 0 0"/>
        <joint name="hip_pitch_left" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 -0.1375" mass="0.4375" diaginertia="0.0027572 0.0027572 1e-5"/>
        <geom name="thigh_left_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.275" size="0.015"/>
        <body name="shin_left" pos="0 0 -0.275">
          <joint name="knee_left" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 -0.1375" mass="0.4375" diaginertia="0.0027572 0.0027572 1e-5"/>
          <geom name="shin_left_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.273" size="0.012"/>
          <geom name="foot_left_collision" class="foot" pos="0 0 -0.273"/>
          <site name="foot_left" pos="0 0 -0.275" size="0.005"/>
        </body>
      </body>

      <body name="thigh_right" pos="0 -0.075 0">
        <joint name="hip_roll_right" type="hinge" axis="1 0 0"/>
        <joint name="hip_pitch_right" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 -0.1375" mass="0.4375" diaginertia="0.0027572 0.0027572 1e-5"/>
        <geom name="thigh_right_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.275" size="0.015" rgba="0.55 0.55 0.6 1"/>
        <body name="shin_right" pos="0 0 -0.275">
          <joint name="knee_right" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 -0.1375" mass="0.4375" diaginertia="0.0027572 0.0027572 1e-5"/>
          <geom name="shin_right_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.273" size="0.012" rgba="0.55 0.55 0.6 1"/>
          <geom name="foot_right_collision" class="foot" pos="0 0 -0.273"/>
          <site name="foot_right" pos="0 0 -0.275" size="0.005"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="shin_left" body2="shin_right"/>
  </contact>

  <!-- Table 1 gives no actuator limits: 20 N m on every joint is chosen (README.md). -->
  <actuator>
    <motor name="hip_roll_left" joint="hip_roll_left" ctrlrange="-20 20"/>
    <motor name="hip_pitch_left" joint="hip_pitch_left" ctrlrange="-20 20"/>
    <motor name="knee_left" joint="knee_left" ctrlrange="-20 20"/>
    <motor name="hip_roll_right" joint="hip_roll_right" ctrlrange="-20 20"/>
    <motor name="hip_pitch_right" joint="hip_pitch_right" ctrlrange="-20 20"/>
    <motor name="knee_right" joint="knee_right" ctrlrange="-20 20"/>
  </actuator>

  <sensor>
    <!-- [number of contacts, net force the foot exerts on the floor (world axes)] of each foot. -->
    <contact name="foot_left_contact" geom1="foot_left_collision" num="1" reduce="netforce" data="found force"/>
    <contact name="foot_right_contact" geom1="foot_right_collision" num="1" reduce="netforce" data="found force"/>
  </sensor>
</mujoco>
