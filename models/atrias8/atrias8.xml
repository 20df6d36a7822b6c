<!-- An 8-DOF ATRIAS-like point-foot biped (Razavi et al. 2017, Example 19, Figs. 11-12): a pelvis that
     translates and turns (yaw, then pitch theta_p, then roll theta_r), the torso a point mass above it,
     and per leg a hip roll, a hip pitch and a knee on two straight links ending in a small spherical
     foot. In single support with the stance foot pinned and not yawing: 8 degrees of freedom, 6
     actuators. Masses and lengths (ATRIAS, Ramezani et al. 2014): README.md in this folder. Robot only:
     the floor lives in scene.xml. -->
<mujoco model="atrias8">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.0005" gravity="0 0 -9.81" cone="elliptic" impratio="100"/>

  <default>
    <default class="atrias8">
      <joint damping="0" armature="0" limited="false"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0" rgba="0.75 0.75 0.8 1"/>
      </default>
      <!-- The point foot: a 2 mm sphere whose bottom is the foot site (a sphere rolls: a 2 cm one moved
           the contact 2 cm per radian of leg swing away from the pinned point of the controller's
           model, and the straight stance knee hyperextended 0.012 rad). The paper's model has no yaw
           freedom: torsional friction 0.1 m (condim 4, elliptic cone, impratio 100) holds the stance
           foot's yaw (README.md). The contact is stiffer than models/compass' (solref 3 ms, critically
           damped): its impact comes closer to the rigid one of the hybrid model (README.md). -->
      <default class="foot">
        <geom type="sphere" size="0.002" mass="0" condim="4" priority="1" friction="1 0.1 0.0001"
              solref="0.003 1" solimp="0.8 0.95 0.005" group="3" rgba="0.9 0.3 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The pelvis: the two hip motors (15.84 kg each, 0.157 m apart) as one body; the torso a point
         mass 0.302 m above the hip axis. theta_p positive pitches the torso forward (toward +x), theta_r
         positive rolls it toward -y. -->
    <body name="pelvis" pos="0 0 0.92" childclass="atrias8">
      <joint name="pelvis_x" type="slide" axis="1 0 0"/>
      <joint name="pelvis_y" type="slide" axis="0 1 0"/>
      <joint name="pelvis_z" type="slide" axis="0 0 1"/>
      <joint name="pelvis_yaw" type="hinge" axis="0 0 1"/>
      <joint name="theta_p" type="hinge" axis="0 1 0"/>
      <joint name="theta_r" type="hinge" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="31.68" diaginertia="0.195 0.001 0.195"/>
      <geom name="pelvis_visual" class="visual" type="capsule" fromto="0 0.0785 0  0 -0.0785 0" size="0.05" rgba="0.2 0.4 0.8 1"/>
      <site name="hip_site" size="0.01"/>
      <body name="torso" pos="0 0 0.302">
        <inertial pos="0 0 0" mass="24.31" diaginertia="1e-4 1e-4 1e-4"/>
        <geom name="torso_visual" class="visual" type="sphere" size="0.08" rgba="0.2 0.4 0.8 1"/>
        <geom name="torso_link" class="visual" type="capsule" fromto="0 0 0  0 0 -0.302" size="0.02" rgba="0.2 0.4 0.8 1"/>
        <site name="torso_site" size="0.01"/>
      </body>

      <body name="thigh_left" pos="0 0.0785 0">
        <joint name="hip_roll_left" type="hinge" axis="1 0 0"/>
        <joint name="hip_pitch_left" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 -0.225" mass="1.52" diaginertia="0.026 0.026 1e-4"/>
        <geom name="thigh_left_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.45" size="0.02"/>
        <body name="shin_left" pos="0 0 -0.45">
          <joint name="knee_left" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 -0.225" mass="1.29" diaginertia="0.022 0.022 1e-4"/>
          <geom name="shin_left_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.468" size="0.015"/>
          <geom name="foot_left_collision" class="foot" pos="0 0 -0.468"/>
          <site name="foot_left" pos="0 0 -0.47" size="0.005"/>
        </body>
      </body>

      <body name="thigh_right" pos="0 -0.0785 0">
        <joint name="hip_roll_right" type="hinge" axis="1 0 0"/>
        <joint name="hip_pitch_right" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 -0.225" mass="1.52" diaginertia="0.026 0.026 1e-4"/>
        <geom name="thigh_right_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.45" size="0.02" rgba="0.55 0.55 0.6 1"/>
        <body name="shin_right" pos="0 0 -0.45">
          <joint name="knee_right" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 -0.225" mass="1.29" diaginertia="0.022 0.022 1e-4"/>
          <geom name="shin_right_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.468" size="0.015" rgba="0.55 0.55 0.6 1"/>
          <geom name="foot_right_collision" class="foot" pos="0 0 -0.468"/>
          <site name="foot_right" pos="0 0 -0.47" size="0.005"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="shin_left" body2="shin_right"/>
  </contact>

  <actuator>
    <motor name="hip_roll_left" joint="hip_roll_left" ctrlrange="-200 200"/>
    <motor name="hip_pitch_left" joint="hip_pitch_left" ctrlrange="-200 200"/>
    <motor name="knee_left" joint="knee_left" ctrlrange="-200 200"/>
    <motor name="hip_roll_right" joint="hip_roll_right" ctrlrange="-200 200"/>
    <motor name="hip_pitch_right" joint="hip_pitch_right" ctrlrange="-200 200"/>
    <motor name="knee_right" joint="knee_right" ctrlrange="-200 200"/>
  </actuator>

  <sensor>
    <!-- [number of contacts, net force the foot exerts on the floor (world axes)] of each foot. -->
    <contact name="foot_left_contact" geom1="foot_left_collision" num="1" reduce="netforce" data="found force"/>
    <contact name="foot_right_contact" geom1="foot_right_collision" num="1" reduce="netforce" data="found force"/>
  </sensor>
</mujoco>
