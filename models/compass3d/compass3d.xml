<!-- The 3D compass with hip width: Goswami's point masses and 1 m legs on a 5 cm hip, each leg ending
     in a light box foot on a two-axis ankle (pitch, then roll), 1 cm above the sole. The stance foot
     carries the ankle's pitch and roll torques while the centre of pressure stays inside the sole.
     Parameters and sources: README.md in this folder. Robot only: the floor lives in scene.xml. -->
<mujoco model="compass3d">
  <compiler angle="radian" autolimits="true"/>

  <!-- Contact options as in models/compass_ankle: elliptic cone, frictional impedance 100 x normal. -->
  <option timestep="0.0005" gravity="0 0 -9.81" cone="elliptic" impratio="100"/>

  <default>
    <default class="compass3d">
      <joint damping="0" armature="0" limited="false"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0" rgba="0.75 0.75 0.8 1"/>
      </default>
      <default class="ankle">
        <joint type="hinge" armature="1e-4"/>
      </default>
      <!-- A box sole, 20 x 12 x 2 cm, its centre at the ankle: up to four corner contacts carry the
           ankle's pitch and roll torques (centre of pressure inside the sole) and stop it yawing.
           Contact softness as models/compass_ankle's foot. -->
      <default class="foot">
        <geom type="box" size="0.1 0.06 0.01" mass="0" condim="3" priority="1" friction="1"
              solref="0.004 1.2" solimp="0.8 0.95 0.005" group="3" rgba="0.9 0.3 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The hip point mass translates, yaws and rolls but does not pitch: both legs hinge on the hip
         axis, so their pitch angles are measured from the hip frame's downward vertical (positive =
         foot ahead in +x), and hip_roll is the lean of the plane of the legs. -->
    <body name="hip" pos="0 0 1" childclass="compass3d">
      <joint name="hip_x" type="slide" axis="1 0 0"/>
      <joint name="hip_y" type="slide" axis="0 1 0"/>
      <joint name="hip_z" type="slide" axis="0 0 1"/>
      <joint name="hip_yaw" type="hinge" axis="0 0 1"/>
      <joint name="hip_roll" type="hinge" axis="1 0 0"/>
      <!-- The hip mass has a roll and yaw inertia (radius of gyration 0.1 m): without it the yaw of the
           point masses is nearly free at qpos0, MuJoCo's contact regularization (from the inertia at
           qpos0) takes the feet for 50 times lighter than they are and the feet sink 2 cm into the
           floor. The hip does not pitch, so the sagittal dynamics are the point-mass compass's. -->
      <inertial pos="0 0 0" mass="10" diaginertia="0.1 1e-9 0.1"/>
      <geom name="hip_mass" class="visual" type="sphere" size="0.06" rgba="0.2 0.4 0.8 1"/>
      <geom name="hip_bar" class="visual" type="capsule" fromto="0 0.025 0  0 -0.025 0" size="0.02" rgba="0.2 0.4 0.8 1"/>
      <site name="hip_site" size="0.01"/>

      <body name="leg_left" pos="0 0.025 0">
        <joint name="theta_left" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.5" mass="5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="leg_left_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.99" size="0.015"/>
        <geom name="leg_left_mass" class="visual" type="sphere" pos="0 0 -0.5" size="0.04"/>
        <body name="foot_left" pos="0 0 -0.99">
          <joint name="ankle_pitch_left" class="ankle" axis="0 -1 0"/>
          <joint name="ankle_roll_left" class="ankle" axis="1 0 0"/>
          <inertial pos="0 0 0" mass="0.01" diaginertia="1e-7 1e-7 1e-7"/>
          <geom name="foot_left_collision" class="foot"/>
          <site name="foot_left_center" size="0.005"/>
        </body>
      </body>

      <body name="leg_right" pos="0 -0.025 0">
        <joint name="theta_right" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.5" mass="5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="leg_right_visual" class="visual" type="capsule" fromto="0 0 0  0 0 -0.99" size="0.015" rgba="0.55 0.55 0.6 1"/>
        <geom name="leg_right_mass" class="visual" type="sphere" pos="0 0 -0.5" size="0.04"/>
        <body name="foot_right" pos="0 0 -0.99">
          <joint name="ankle_pitch_right" class="ankle" axis="0 -1 0"/>
          <joint name="ankle_roll_right" class="ankle" axis="1 0 0"/>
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
    <motor name="ankle_pitch_left" joint="ankle_pitch_left" ctrlrange="-30 30"/>
    <motor name="ankle_pitch_right" joint="ankle_pitch_right" ctrlrange="-30 30"/>
    <motor name="ankle_roll_left" joint="ankle_roll_left" ctrlrange="-30 30"/>
    <motor name="ankle_roll_right" joint="ankle_roll_right" ctrlrange="-30 30"/>
  </actuator>

  <sensor>
    <!-- [number of contacts, net force the foot exerts on the floor (world axes)] of each foot. -->
    <contact name="foot_left_contact" geom1="foot_left_collision" num="1" reduce="netforce" data="found force"/>
    <contact name="foot_right_contact" geom1="foot_right_collision" num="1" reduce="netforce" data="found force"/>
  </sensor>
</mujoco>
