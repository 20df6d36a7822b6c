<!-- The kneed biped with feet of the tutorial's sec. 6 (Sinnet & Ames), restricted to the sagittal
     plane (sec. 6.2, "sagittal restriction"): point masses on a hip, thighs, calves and feet (Table 2;
     the interpretation of its units is in README.md), knees that lock straight, and feet with a heel
     and a toe contact point 5 cm below the ankle. Robot only: the floor lives in scene.xml. -->
<mujoco model="kneed">
  <compiler angle="radian" autolimits="true"/>

  <!-- 0.2 ms step: the ankle spring (2 N m/rad) on a 2.5 g foot has a 400 rad/s mode. -->
  <option timestep="0.0002" gravity="0 0 -9.81"/>

  <default>
    <default class="kneed">
      <!-- Point masses (Table 2): MuJoCo needs a positive inertia, 1e-9 kg m^2 is negligible. -->
      <joint damping="0" armature="0" limited="false"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0" rgba="0.75 0.75 0.8 1"/>
      </default>
      <default class="ankle">
        <joint type="hinge"/>
      </default>
      <!-- Heel and toe: 5 mm spheres whose lowest points are the sole's ends. Contact settings as
           models/compass's point foot (priority 1, time constant 4 ms damped 1.2, impedance 0.8 to
           0.95 over 5 mm). -->
      <default class="contact">
        <geom type="sphere" size="0.005" mass="0" contype="1" conaffinity="1" condim="3" priority="1"
              friction="1 0.005 0.0001" solref="0.004 1.2" solimp="0.8 0.95 0.005" group="3" rgba="0.9 0.3 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The hip point mass translates in the sagittal plane; both thighs hinge on it, so their angles
         are absolute (from the downward vertical, positive = knee ahead in +x). Knee angles are
         positive in flexion (0: straight), ankle angles positive toes up (0: foot square to the calf). -->
    <body name="hip" pos="0 0 1" childclass="kneed">
      <joint name="hip_x" type="slide" axis="1 0 0"/>
      <joint name="hip_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="hip_mass" class="visual" type="sphere" size="0.04" rgba="0.2 0.4 0.8 1"/>
      <site name="hip_site" size="0.01"/>

      <body name="thigh_left">
        <joint name="theta_left" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.325" mass="0.5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="thigh_left_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.5" size="0.012"/>
        <body name="calf_left" pos="0 0 -0.5">
          <joint name="knee_left" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 -0.125" mass="0.05" diaginertia="1e-9 1e-9 1e-9"/>
          <geom name="calf_left_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.45" size="0.01"/>
          <body name="foot_left" pos="0 0 -0.45">
            <joint name="ankle_left" class="ankle" axis="0 -1 0"/>
            <inertial pos="0.05 0 -0.05" mass="0.0025" diaginertia="1e-9 1e-9 1e-9"/>
            <geom name="foot_left_visual" class="visual" type="box" pos="0.05 0 -0.045" size="0.1 0.02 0.005"/>
            <geom name="heel_left_collision" class="contact" pos="-0.05 0 -0.045"/>
            <geom name="toe_left_collision" class="contact" pos="0.15 0 -0.045"/>
            <site name="heel_left" pos="-0.05 0 -0.05" size="0.004"/>
            <site name="toe_left" pos="0.15 0 -0.05" size="0.004"/>
          </body>
        </body>
      </body>

      <body name="thigh_right">
        <joint name="theta_right" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.325" mass="0.5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="thigh_right_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.5" size="0.012" rgba="0.55 0.55 0.6 1"/>
        <body name="calf_right" pos="0 0 -0.5">
          <joint name="knee_right" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 -0.125" mass="0.05" diaginertia="1e-9 1e-9 1e-9"/>
          <geom name="calf_right_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.45" size="0.01" rgba="0.55 0.55 0.6 1"/>
          <body name="foot_right" pos="0 0 -0.45">
            <joint name="ankle_right" class="ankle" axis="0 -1 0"/>
            <inertial pos="0.05 0 -0.05" mass="0.0025" diaginertia="1e-9 1e-9 1e-9"/>
            <geom name="foot_right_visual" class="visual" type="box" pos="0.05 0 -0.045" size="0.1 0.02 0.005" rgba="0.55 0.55 0.6 1"/>
            <geom name="heel_right_collision" class="contact" pos="-0.05 0 -0.045"/>
            <geom name="toe_right_collision" class="contact" pos="0.15 0 -0.045"/>
            <site name="heel_right" pos="-0.05 0 -0.05" size="0.004"/>
            <site name="toe_right" pos="0.15 0 -0.05" size="0.004"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="foot_left" body2="foot_right"/>
  </contact>

  <tendon>
    <!-- Inter-leg angle theta_right - theta_left: one hip motor between the thighs (q4 of Fig. 13). -->
    <fixed name="interleg">
      <joint joint="theta_right" coef="1"/>
      <joint joint="theta_left" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <motor name="hip" tendon="interleg"/>
    <motor name="knee_left" joint="knee_left"/>
    <motor name="knee_right" joint="knee_right"/>
    <motor name="ankle_left" joint="ankle_left"/>
    <motor name="ankle_right" joint="ankle_right"/>
  </actuator>

  <sensor>
    <!-- [number of contacts, net force on the floor (world axes)] of each heel and toe. -->
    <contact name="heel_left_contact" geom1="heel_left_collision" num="1" reduce="netforce" data="found force"/>
    <contact name="toe_left_contact" geom1="toe_left_collision" num="1" reduce="netforce" data="found force"/>
    <contact name="heel_right_contact" geom1="heel_right_collision" num="1" reduce="netforce" data="found force"/>
    <contact name="toe_right_contact" geom1="toe_right_collision" num="1" reduce="netforce" data="found force"/>
  </sensor>
</mujoco>
