<!-- The compass-gait walker with actuated ankles: Goswami's point masses and leg length, each leg
     ending in a small spherical foot on an ankle hinge. Rolling friction lets the stance foot carry
     an ankle torque up to (rolling friction coefficient) x (normal force): a foot of that half-length.
     Parameters and sources: README.md in this folder. Robot only: the floor lives in scene.xml. -->
<mujoco model="compass_ankle">
  <compiler angle="radian" autolimits="true"/>

  <!-- An elliptic friction cone with frictional impedance 100 times the normal one: otherwise MuJoCo's
       soft rolling friction lets the stance foot creep-roll (0.3 rad per step) under the ankle torque. -->
  <option timestep="0.0005" gravity="0 0 -9.81" cone="elliptic" impratio="100"/>

  <default>
    <default class="compass">
      <joint damping="0" armature="0" limited="false"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0" rgba="0.75 0.75 0.8 1"/>
      </default>
      <default class="ankle">
        <!-- Armature gives the light foot a rotational inertia comparable to its lever arms. -->
        <joint type="hinge" axis="0 -1 0" armature="1e-4"/>
      </default>
      <!-- The foot: a 1 cm sphere centred on the ankle, so the ankle is 1 m - 1 cm from the hip and
           the leg reaches the ground at 1 m. condim 6 adds torsional and rolling friction; rolling
           friction 0.1 m bounds the ankle torque by 0.1 x normal force (the ZMP condition of a
           foot reaching 10 cm in front of and behind the ankle). Contact settings as in
           models/compass (README.md). -->
      <default class="foot">
        <geom type="sphere" size="0.01" mass="0" condim="6" priority="1" friction="1 0.005 0.1"
              solref="0.004 1.2" solimp="0.8 0.95 0.005" group="3" rgba="0.9 0.3 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="hip" pos="0 0 1" childclass="compass">
      <joint name="hip_x" type="slide" axis="1 0 0"/>
      <joint name="hip_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="10" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="hip_mass" class="visual" type="sphere" size="0.06" rgba="0.2 0.4 0.8 1"/>
      <site name="hip_site" size="0.01"/>

      <body name="leg_left">
        <joint name="theta_left" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.5" mass="5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="leg_left_visual" class="visual" type="capsule" fromto="0 0.03 0  0 0.03 -0.99" size="0.015"/>
        <geom name="leg_left_mass" class="visual" type="sphere" pos="0 0.03 -0.5" size="0.04"/>
        <body name="foot_left" pos="0 0 -0.99">
          <joint name="ankle_left" class="ankle"/>
          <inertial pos="0 0 0" mass="0.01" diaginertia="1e-7 1e-7 1e-7"/>
          <geom name="foot_left_collision" class="foot"/>
          <site name="foot_left_center" size="0.005"/>
        </body>
      </body>

      <body name="leg_right">
        <joint name="theta_right" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.5" mass="5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="leg_right_visual" class="visual" type="capsule" fromto="0 -0.03 0  0 -0.03 -0.99" size="0.015" rgba="0.55 0.55 0.6 1"/>
        <geom name="leg_right_mass" class="visual" type="sphere" pos="0 -0.03 -0.5" size="0.04"/>
        <body name="foot_right" pos="0 0 -0.99">
          <joint name="ankle_right" class="ankle"/>
          <inertial pos="0 0 0" mass="0.01" diaginertia="1e-7 1e-7 1e-7"/>
          <geom name="foot_right_collision" class="foot"/>
          <site name="foot_right_center" size="0.005"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="foot_left" body2="foot_right"/>
  </contact>

  <tendon>
    <!-- Inter-leg angle theta_right - theta_left: the hip motor acts on it with equal and opposite torques. -->
    <fixed name="interleg">
      <joint joint="theta_right" coef="1"/>
      <joint joint="theta_left" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <motor name="hip" tendon="interleg" ctrlrange="-50 50"/>
    <motor name="ankle_left" joint="ankle_left" ctrlrange="-30 30"/>
    <motor name="ankle_right" joint="ankle_right" ctrlrange="-30 30"/>
  </actuator>

  <sensor>
    <!-- [number of contacts, net force the foot exerts on the floor (world axes)] of each foot. -->
    <contact name="foot_left_contact" geom1="foot_left_collision" num="1" reduce="netforce" data="found force"/>
    <contact name="foot_right_contact" geom1="foot_right_collision" num="1" reduce="netforce" data="found force"/>
  </sensor>
</mujoco>
