<!-- Goswami's compass-gait walker, planar (sagittal plane).
     Parameters and sources: README.md in this folder. Robot only: floor and slope live in scene.xml. -->
<mujoco model="compass">
  <compiler angle="radian" autolimits="true"/>

  <!-- 0.5 ms step: the soft foot contact (timeconst 4 ms) needs several steps per time constant. -->
  <option timestep="0.0005" gravity="0 0 -9.81"/>

  <default>
    <default class="compass">
      <joint damping="0" armature="0" limited="false"/>
      <!-- A point mass: Goswami's masses have no rotational inertia; MuJoCo needs a positive one,
           1e-9 kg m^2 is 1e-9 of a leg's inertia about the hip (m b^2 = 1.25 kg m^2). -->
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0" rgba="0.75 0.75 0.8 1"/>
      </default>
      <!-- The point foot: a 2 mm sphere whose lowest point is the leg tip (1 m from the hip) when
           the leg is vertical. Contact settings (README.md, "MuJoCo contact"): priority 1 makes the
           foot's parameters, not an average with the floor's, set the contact; a stiff contact
           (time constant 4 ms) damped a little beyond critical (1.2) approximates a rigid, plastic
           impact without a rebound; an impedance rising from 0.8 to 0.95 over 5 mm keeps the
           rolling stance foot from creeping out of contact. -->
      <default class="foot">
        <geom type="sphere" size="0.002" mass="0" condim="3" priority="1" friction="1 0.005 0.0001"
              solref="0.004 1.2" solimp="0.8 0.95 0.005" group="3" rgba="0.9 0.3 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The hip point mass translates in the sagittal plane; both legs hinge on it, so the leg
         angles are absolute (measured from the downward vertical, positive = foot ahead in +x). -->
    <body name="hip" pos="0 0 1" childclass="compass">
      <joint name="hip_x" type="slide" axis="1 0 0"/>
      <joint name="hip_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="10" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="hip_mass" class="visual" type="sphere" size="0.06" rgba="0.2 0.4 0.8 1"/>
      <site name="hip_site" size="0.01"/>

      <body name="leg_left">
        <joint name="theta_left" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.5" mass="5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="leg_left_visual" class="visual" type="capsule" fromto="0 0.03 0  0 0.03 -1" size="0.015"/>
        <geom name="leg_left_mass" class="visual" type="sphere" pos="0 0.03 -0.5" size="0.04"/>
        <geom name="foot_left_collision" class="foot" pos="0 0 -0.998"/>
        <site name="foot_left" pos="0 0 -1" size="0.005"/>
      </body>

      <body name="leg_right">
        <joint name="theta_right" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.5" mass="5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="leg_right_visual" class="visual" type="capsule" fromto="0 -0.03 0  0 -0.03 -1" size="0.015" rgba="0.55 0.55 0.6 1"/>
        <geom name="leg_right_mass" class="visual" type="sphere" pos="0 -0.03 -0.5" size="0.04"/>
        <geom name="foot_right_collision" class="foot" pos="0 0 -0.998"/>
        <site name="foot_right" pos="0 0 -1" size="0.005"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- The feet pass within millimetres of each other at mid-stance: they must not collide. -->
    <exclude body1="leg_left" body2="leg_right"/>
  </contact>

  <tendon>
    <!-- Inter-leg angle theta_right - theta_left: a hip motor acts on it with equal and opposite torques. -->
    <fixed name="interleg">
      <joint joint="theta_right" coef="1"/>
      <joint joint="theta_left" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <motor name="hip" tendon="interleg" ctrlrange="-50 50"/>
  </actuator>

  <sensor>
    <!-- [number of contacts, net force the foot exerts on the floor (world axes)] of each foot. -->
    <contact name="foot_left_contact" geom1="foot_left_collision" num="1" reduce="netforce" data="found force"/>
    <contact name="foot_right_contact" geom1="foot_right_collision" num="1" reduce="netforce" data="found force"/>
  </sensor>
</mujoco>
