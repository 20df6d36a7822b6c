<!-- Gregg's 3D compass with phi_ns = phi_s (the rotating divider): Goswami's point-mass compass whose
     legs stay in one vertical plane, and that plane turns about the vertical. Parameters of the
     paper's search (mu = M/m = 2, beta = b/a = 1, a = 0.5, m = 89, g = 9.8) and sources: README.md in
     this folder. Robot only: floor and slope live in scene.xml. -->
<mujoco model="compass3d_divider">
  <compiler angle="radian" autolimits="true"/>

  <!-- 0.5 ms step, as models/compass. -->
  <option timestep="0.0005" gravity="0 0 -9.8"/>

  <default>
    <default class="divider">
      <joint damping="0" armature="0" limited="false"/>
      <!-- Point masses, as in models/compass: 1e-9 kg m^2 stands for no rotational inertia. -->
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0" rgba="0.75 0.75 0.8 1"/>
      </default>
      <!-- As models/compass's point foot; condim 3 (no torsional friction): the stance foot turns
           freely about the vertical, the pivot of the divider. -->
      <default class="foot">
        <geom type="sphere" size="0.002" mass="0" condim="3" priority="1" friction="1 0.005 0.0001"
              solref="0.004 1.2" solimp="0.8 0.95 0.005" group="3" rgba="0.9 0.3 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The hip point mass translates and turns about the vertical (hip_yaw: the azimuth phi of the
         legs' plane, 0 = walking toward +x); both legs hinge on it, so they share the plane
         (phi_ns = phi_s, built into the structure) and their angles are measured from the downward
         vertical, positive = foot ahead. -->
    <body name="hip" pos="0 0 1" childclass="divider">
      <joint name="hip_x" type="slide" axis="1 0 0"/>
      <joint name="hip_y" type="slide" axis="0 1 0"/>
      <joint name="hip_z" type="slide" axis="0 0 1"/>
      <joint name="hip_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="178" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="hip_mass" class="visual" type="sphere" size="0.06" rgba="0.2 0.4 0.8 1"/>
      <site name="hip_site" size="0.01"/>

      <body name="leg_left">
        <joint name="theta_left" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.5" mass="89" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="leg_left_visual" class="visual" type="capsule" fromto="0 0.03 0  0 0.03 -1" size="0.015"/>
        <geom name="leg_left_mass" class="visual" type="sphere" pos="0 0.03 -0.5" size="0.04"/>
        <geom name="foot_left_collision" class="foot" pos="0 0 -0.998"/>
        <site name="foot_left" pos="0 0 -1" size="0.005"/>
      </body>

      <body name="leg_right">
        <joint name="theta_right" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.5" mass="89" diaginertia="1e-9 1e-9 1e-9"/>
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
