<!--
  gaitevo QRIO-sized humanoid: 0.58 m tall, 7.3 kg, 22 position-servo joints.
  Z up, X forward, Y left. Primitive geoms only. Only the foot spheres touch
  the floor, through explicit <pair>s, so MJX checks 8 sphere-plane pairs.
  Dimensions, masses and the joint table: docs/ROBOT.md.
-->
<mujoco model="qrio">
  <compiler angle="radian" autolimits="true"/>
  <!-- Newton with few iterations suits MJX on GPU; gaitevo switches to CG
       (no LAPACK) on CPU, see gaitevo.robot.load_model(solver=...). -->
  <option timestep="0.005" iterations="2" ls_iterations="6" solver="Newton"
          integrator="Euler" cone="pyramidal"/>
  <size njmax="100" nconmax="16"/>

  <default>
    <geom contype="0" conaffinity="0" rgba="0.75 0.77 0.8 1" density="0"/>
    <joint damping="0.15" armature="0.006" frictionloss="0.0" limited="true"/>
    <position kp="30" forcerange="-6 6" ctrllimited="true"/>
    <default class="leg">
      <joint damping="0.2" armature="0.008"/>
      <position kp="40" forcerange="-6 6"/>
    </default>
    <default class="ankle">
      <joint damping="0.2" armature="0.006"/>
      <position kp="35" forcerange="-5 5"/>
    </default>
    <default class="trunk">
      <joint damping="0.3" armature="0.008"/>
      <position kp="40" forcerange="-6 6"/>
    </default>
    <default class="arm">
      <joint damping="0.05" armature="0.002"/>
      <position kp="6" forcerange="-1.5 1.5"/>
    </default>
    <default class="neck">
      <joint damping="0.05" armature="0.002"/>
      <position kp="5" forcerange="-1 1"/>
    </default>
    <default class="foot_contact">
      <geom type="sphere" size="0.008" rgba="0.2 0.2 0.2 1" group="3"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.6 0.63 0.66"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0"/>
    <material name="shell" rgba="0.85 0.86 0.9 1"/>
    <material name="dark" rgba="0.25 0.27 0.32 1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" friction="0.9 0.005 0.0001"/>
    <body name="pelvis" pos="0 0 0.2775">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0.25 -0.85 0.12" xyaxes="0.96 0.28 0 -0.04 0.14 0.99"/>
      <geom name="pelvis" type="box" size="0.035 0.055 0.025" mass="0.9" material="dark"/>
      <site name="pelvis_site" pos="0 0 0"/>

      <!-- Trunk: waist yaw, waist pitch, torso, neck, head, arms. -->
      <body name="waist_link" pos="0 0 0.03">
        <joint name="waist_yaw" class="trunk" axis="0 0 1" range="-0.8 0.8"/>
        <geom type="sphere" size="0.015" mass="0.1"/>
        <body name="torso" pos="0 0 0">
          <joint name="waist_pitch" class="trunk" axis="0 1 0" range="-0.4 0.8"/>
          <geom name="torso" type="box" pos="0 0 0.08" size="0.04 0.065 0.07" mass="2.4" material="shell"/>
          <site name="imu" pos="0 0 0.05"/>
          <body name="neck_link" pos="0 0 0.16">
            <joint name="neck_yaw" class="neck" axis="0 0 1" range="-1.2 1.2"/>
            <geom type="capsule" fromto="0 0 -0.01 0 0 0.02" size="0.012" mass="0.05"/>
            <body name="head" pos="0 0 0.02">
              <joint name="neck_pitch" class="neck" axis="0 1 0" range="-0.6 0.8"/>
              <geom name="head" type="sphere" pos="0 0 0.04" size="0.05" mass="0.45" material="shell"/>
              <geom name="visor" type="box" pos="0.035 0 0.045" size="0.02 0.035 0.015" material="dark"/>
            </body>
          </body>
          <body name="l_shoulder_link" pos="0 0.075 0.13">
            <joint name="l_shoulder_pitch" class="arm" axis="0 1 0" range="-3.0 1.2"/>
            <geom type="sphere" size="0.018" mass="0.05"/>
            <body name="l_upper_arm" pos="0 0 0">
              <joint name="l_shoulder_roll" class="arm" axis="1 0 0" range="-0.3 1.6"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.08" size="0.016" mass="0.2" material="shell"/>
              <body name="l_forearm" pos="0 0 -0.08">
                <joint name="l_elbow" class="arm" axis="0 1 0" range="-2.2 0.0"/>
                <geom type="capsule" fromto="0 0 0 0 0 -0.08" size="0.014" mass="0.15" material="shell"/>
              </body>
            </body>
          </body>
          <body name="r_shoulder_link" pos="0 -0.075 0.13">
            <joint name="r_shoulder_pitch" class="arm" axis="0 1 0" range="-3.0 1.2"/>
            <geom type="sphere" size="0.018" mass="0.05"/>
            <body name="r_upper_arm" pos="0 0 0">
              <joint name="r_shoulder_roll" class="arm" axis="1 0 0" range="-1.6 0.3"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.08" size="0.016" mass="0.2" material="shell"/>
              <body name="r_forearm" pos="0 0 -0.08">
                <joint name="r_elbow" class="arm" axis="0 1 0" range="-2.2 0.0"/>
                <geom type="capsule" fromto="0 0 0 0 0 -0.08" size="0.014" mass="0.15" material="shell"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- Legs: hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll. -->
      <body name="l_hip_link" pos="0 0.04 -0.03">
        <joint name="l_hip_yaw" class="leg" axis="0 0 1" range="-0.6 0.6"/>
        <geom type="sphere" size="0.015" mass="0.1"/>
        <body name="l_hip_roll_link" pos="0 0 0">
          <joint name="l_hip_roll" class="leg" axis="1 0 0" range="-0.4 0.6"/>
          <geom type="sphere" size="0.015" mass="0.1"/>
          <body name="l_thigh" pos="0 0 0">
            <joint name="l_hip_pitch" class="leg" axis="0 1 0" range="-1.6 0.6"/>
            <geom name="l_thigh" type="capsule" fromto="0 0 -0.01 0 0 -0.095" size="0.022" mass="0.45" material="shell"/>
            <body name="l_shank" pos="0 0 -0.105">
              <joint name="l_knee" class="leg" axis="0 1 0" range="0.0 2.2"/>
              <geom name="l_shank" type="capsule" fromto="0 0 -0.01 0 0 -0.095" size="0.02" mass="0.35" material="shell"/>
              <body name="l_ankle_link" pos="0 0 -0.105">
                <joint name="l_ankle_pitch" class="ankle" axis="0 1 0" range="-1.0 1.0"/>
                <geom type="sphere" size="0.012" mass="0.05"/>
                <body name="l_foot" pos="0 0 0">
                  <joint name="l_ankle_roll" class="ankle" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="l_foot" type="box" pos="0.02 0.005 -0.03" size="0.075 0.042 0.0075" mass="0.25" material="dark"/>
                  <geom name="l_foot_c0" class="foot_contact" pos="0.088 0.040 -0.0295"/>
                  <geom name="l_foot_c1" class="foot_contact" pos="0.088 -0.030 -0.0295"/>
                  <geom name="l_foot_c2" class="foot_contact" pos="-0.048 0.040 -0.0295"/>
                  <geom name="l_foot_c3" class="foot_contact" pos="-0.048 -0.030 -0.0295"/>
                  <site name="l_foot_sole" pos="0.02 0.005 -0.0375" size="0.076 0.043 0.006" type="box"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_hip_link" pos="0 -0.04 -0.03">
        <joint name="r_hip_yaw" class="leg" axis="0 0 1" range="-0.6 0.6"/>
        <geom type="sphere" size="0.015" mass="0.1"/>
        <body name="r_hip_roll_link" pos="0 0 0">
          <joint name="r_hip_roll" class="leg" axis="1 0 0" range="-0.6 0.4"/>
          <geom type="sphere" size="0.015" mass="0.1"/>
          <body name="r_thigh" pos="0 0 0">
            <joint name="r_hip_pitch" class="leg" axis="0 1 0" range="-1.6 0.6"/>
            <geom name="r_thigh" type="capsule" fromto="0 0 -0.01 0 0 -0.095" size="0.022" mass="0.45" material="shell"/>
            <body name="r_shank" pos="0 0 -0.105">
              <joint name="r_knee" class="leg" axis="0 1 0" range="0.0 2.2"/>
              <geom name="r_shank" type="capsule" fromto="0 0 -0.01 0 0 -0.095" size="0.02" mass="0.35" material="shell"/>
              <body name="r_ankle_link" pos="0 0 -0.105">
                <joint name="r_ankle_pitch" class="ankle" axis="0 1 0" range="-1.0 1.0"/>
                <geom type="sphere" size="0.012" mass="0.05"/>
                <body name="r_foot" pos="0 0 0">
                  <joint name="r_ankle_roll" class="ankle" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="r_foot" type="box" pos="0.02 -0.005 -0.03" size="0.075 0.042 0.0075" mass="0.25" material="dark"/>
                  <geom name="r_foot_c0" class="foot_contact" pos="0.088 0.030 -0.0295"/>
                  <geom name="r_foot_c1" class="foot_contact" pos="0.088 -0.040 -0.0295"/>
                  <geom name="r_foot_c2" class="foot_contact" pos="-0.048 0.030 -0.0295"/>
                  <geom name="r_foot_c3" class="foot_contact" pos="-0.048 -0.040 -0.0295"/>
                  <site name="r_foot_sole" pos="0.02 -0.005 -0.0375" size="0.076 0.043 0.006" type="box"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <pair geom1="floor" geom2="l_foot_c0" condim="3" friction="0.9 0.9"/>
    <pair geom1="floor" geom2="l_foot_c1" condim="3" friction="0.9 0.9"/>
    <pair geom1="floor" geom2="l_foot_c2" condim="3" friction="0.9 0.9"/>
    <pair geom1="floor" geom2="l_foot_c3" condim="3" friction="0.9 0.9"/>
    <pair geom1="floor" geom2="r_foot_c0" condim="3" friction="0.9 0.9"/>
    <pair geom1="floor" geom2="r_foot_c1" condim="3" friction="0.9 0.9"/>
    <pair geom1="floor" geom2="r_foot_c2" condim="3" friction="0.9 0.9"/>
    <pair geom1="floor" geom2="r_foot_c3" condim="3" friction="0.9 0.9"/>
  </contact>

  <actuator>
    <position name="l_hip_yaw" joint="l_hip_yaw" class="leg" ctrlrange="-0.6 0.6"/>
    <position name="l_hip_roll" joint="l_hip_roll" class="leg" ctrlrange="-0.4 0.6"/>
    <position name="l_hip_pitch" joint="l_hip_pitch" class="leg" ctrlrange="-1.6 0.6"/>
    <position name="l_knee" joint="l_knee" class="leg" ctrlrange="0.0 2.2"/>
    <position name="l_ankle_pitch" joint="l_ankle_pitch" class="ankle" ctrlrange="-1.0 1.0"/>
    <position name="l_ankle_roll" joint="l_ankle_roll" class="ankle" ctrlrange="-0.5 0.5"/>
    <position name="r_hip_yaw" joint="r_hip_yaw" class="leg" ctrlrange="-0.6 0.6"/>
    <position name="r_hip_roll" joint="r_hip_roll" class="leg" ctrlrange="-0.6 0.4"/>
    <position name="r_hip_pitch" joint="r_hip_pitch" class="leg" ctrlrange="-1.6 0.6"/>
    <position name="r_knee" joint="r_knee" class="leg" ctrlrange="0.0 2.2"/>
    <position name="r_ankle_pitch" joint="r_ankle_pitch" class="ankle" ctrlrange="-1.0 1.0"/>
    <position name="r_ankle_roll" joint="r_ankle_roll" class="ankle" ctrlrange="-0.5 0.5"/>
    <position name="waist_yaw" joint="waist_yaw" class="trunk" ctrlrange="-0.8 0.8"/>
    <position name="waist_pitch" joint="waist_pitch" class="trunk" ctrlrange="-0.4 0.8"/>
    <position name="neck_yaw" joint="neck_yaw" class="neck" ctrlrange="-1.2 1.2"/>
    <position name="neck_pitch" joint="neck_pitch" class="neck" ctrlrange="-0.6 0.8"/>
    <position name="l_shoulder_pitch" joint="l_shoulder_pitch" class="arm" ctrlrange="-3.0 1.2"/>
    <position name="l_shoulder_roll" joint="l_shoulder_roll" class="arm" ctrlrange="-0.3 1.6"/>
    <position name="l_elbow" joint="l_elbow" class="arm" ctrlrange="-2.2 0.0"/>
    <position name="r_shoulder_pitch" joint="r_shoulder_pitch" class="arm" ctrlrange="-3.0 1.2"/>
    <position name="r_shoulder_roll" joint="r_shoulder_roll" class="arm" ctrlrange="-1.6 0.3"/>
    <position name="r_elbow" joint="r_elbow" class="arm" ctrlrange="-2.2 0.0"/>
  </actuator>

  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
    <touch name="l_foot_touch" site="l_foot_sole"/>
    <touch name="r_foot_touch" site="r_foot_sole"/>
  </sensor>
</mujoco>
