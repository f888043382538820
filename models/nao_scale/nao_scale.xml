<!-- NAO-scale humanoid: dimensions and masses of the NAO H25 (see README.md for every source). -->
<mujoco model="nao_scale">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <joint damping="0.3" armature="0.005" limited="true"/>
    <position kp="40" kv="0.0" inheritrange="1"/>
    <!-- Joint damping: the back-EMF of NAO's motors seen at the joint, N^2 * stall torque /
         no-load speed (README.md, Joints and actuators). -->
    <default class="leg">
      <joint damping="1.2" armature="0.005"/>
      <position kp="150" forcerange="-7.8 7.8"/>
      <default class="leg_201">  <!-- the joints with reduction 201.3: hip yaw, hip roll, ankle roll -->
        <joint damping="2.9"/>
        <position forcerange="-12 12"/>
      </default>
    </default>
    <default class="arm">
      <joint damping="0.3" armature="0.002"/>
      <position kp="10" forcerange="-2.3 2.3"/>
    </default>
    <!-- Collision bitmasks: soles (1) and body geoms (2) touch the floor (conaffinity 3); the
         geoms of the left leg (bit 4) touch those of the right leg (bit 8) and not their own
         leg, so a swing foot or shin hitting the other leg is a contact (README.md, Contacts). -->
    <default class="sole">
      <geom type="box" contype="1" conaffinity="0" friction="1.0 0.02 0.001" condim="3" rgba="0.2 0.2 0.2 1"/>
      <default class="sole_left"><geom contype="5" conaffinity="8"/></default>
      <default class="sole_right"><geom contype="9" conaffinity="4"/></default>
    </default>
    <default class="body">
      <geom contype="2" conaffinity="0" rgba="0.85 0.85 0.9 1"/>
      <default class="limb_left"><geom contype="6" conaffinity="8"/></default>
      <default class="limb_right"><geom contype="10" conaffinity="4"/></default>
    </default>
  </default>

  <worldbody>
    <body name="torso" pos="0 0 0.30">
      <freejoint name="root"/>
      <inertial pos="-0.0041 0 0.0430" mass="1.05" diaginertia="5.0e-3 4.8e-3 1.7e-3"/>
      <geom class="body" type="box" pos="0 0 0.045" size="0.04 0.06 0.065"/>
      <site name="imu" pos="-0.008 0.006 0.028" size="0.005"/>
      <body name="head" pos="0 0 0.1265">
        <inertial pos="0 0 0.055" mass="0.68" diaginertia="2.6e-3 2.6e-3 1.1e-3"/>
        <geom class="body" type="sphere" pos="0 0 0.06" size="0.06"/>
      </body>
      <body name="l_shoulder" pos="0 0.098 0.100">
        <inertial pos="0 0 0" mass="0.07" diaginertia="2e-5 2e-5 2e-5"/>
        <joint name="l_shoulder_pitch" class="arm" axis="0 1 0" range="-2.085700 2.085700"/>
        <body name="l_upper_arm">
          <inertial pos="0.0200 -0.0030 0" mass="0.16" diaginertia="2e-5 1.2e-4 1.2e-4"/>
          <joint name="l_shoulder_roll" class="arm" axis="0 0 1" range="-0.314200 1.326500"/>
          <geom class="body" type="capsule" fromto="0.01 0 0 0.09 0 0" size="0.022"/>
          <body name="l_lower_arm" pos="0.105 0.015 0">
            <inertial pos="0.0600 0 0" mass="0.35" diaginertia="3e-5 2.5e-4 2.5e-4"/>
            <joint name="l_elbow" class="arm" axis="0 0 1" range="-1.544600 -0.034900"/>
            <geom class="body" type="capsule" fromto="0.01 0 0 0.105 0 0" size="0.02"/>
          </body>
        </body>
      </body>
      <body name="r_shoulder" pos="0 -0.098 0.100">
        <inertial pos="0 0 0" mass="0.07" diaginertia="2e-5 2e-5 2e-5"/>
        <joint name="r_shoulder_pitch" class="arm" axis="0 1 0" range="-2.085700 2.085700"/>
        <body name="r_upper_arm">
          <inertial pos="0.0200 0.0030 0" mass="0.16" diaginertia="2e-5 1.2e-4 1.2e-4"/>
          <joint name="r_shoulder_roll" class="arm" axis="0 0 1" range="-1.326500 0.314200"/>
          <geom class="body" type="capsule" fromto="0.01 0 0 0.09 0 0" size="0.022"/>
          <body name="r_lower_arm" pos="0.105 -0.015 0">
            <inertial pos="0.0600 0 0" mass="0.35" diaginertia="3e-5 2.5e-4 2.5e-4"/>
            <joint name="r_elbow" class="arm" axis="0 0 1" range="0.034900 1.544600"/>
            <geom class="body" type="capsule" fromto="0.01 0 0 0.105 0 0" size="0.02"/>
          </body>
        </body>
      </body>
      <body name="l_pelvis" pos="0 0.05 -0.085">
        <inertial pos="0 0 0" mass="0.07" diaginertia="3e-5 3e-5 2e-5"/>
        <joint name="l_hip_yaw" class="leg_201" axis="0 0 1" range="-1.145303 0.740810"/>
        <body name="l_hip">
          <inertial pos="0 0 0" mass="0.13" diaginertia="3e-5 5e-5 5e-5"/>
          <joint name="l_hip_roll" class="leg_201" axis="1 0 0" range="-0.379472 0.790477"/>
          <body name="l_thigh">
            <inertial pos="0.0014 0 -0.0450" mass="0.39" diaginertia="4.0e-4 4.0e-4 1.5e-4"/>
            <joint name="l_hip_pitch" class="leg" axis="0 1 0" range="-1.535889 0.484090"/>
            <geom name="l_thigh" class="limb_left" type="capsule" fromto="0 0 -0.015 0 0 -0.085" size="0.028"/>
            <body name="l_tibia" pos="0 0 -0.100">
              <inertial pos="0.0040 0 -0.0480" mass="0.29" diaginertia="3.0e-4 3.0e-4 1.0e-4"/>
              <joint name="l_knee" class="leg" axis="0 1 0" range="-0.092346 2.112528"/>
              <geom name="l_shin" class="limb_left" type="capsule" fromto="0 0 -0.015 0 0 -0.088" size="0.025"/>
              <body name="l_ankle" pos="0 0 -0.1029">
                <inertial pos="0 0 0" mass="0.13" diaginertia="3e-5 3e-5 3e-5"/>
                <joint name="l_ankle_pitch" class="leg" axis="0 1 0" range="-1.189516 0.922747"/>
                <body name="l_foot">
                  <inertial pos="0.0250 0.0040 -0.0320" mass="0.16" diaginertia="1.0e-4 3.0e-4 3.0e-4"/>
                  <joint name="l_ankle_roll" class="leg_201" axis="1 0 0" range="-0.397880 0.769001"/>
                  <geom name="l_sole" class="sole_left" pos="0.0315 0.006 -0.04019" size="0.0785 0.044 0.005"/>
                  <site name="l_sole" pos="0 0 -0.04519" size="0.005"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_pelvis" pos="0 -0.05 -0.085">
        <inertial pos="0 0 0" mass="0.07" diaginertia="3e-5 3e-5 2e-5"/>
        <joint name="r_hip_yaw" class="leg_201" axis="0 0 1" range="-0.740810 1.145303"/>
        <body name="r_hip">
          <inertial pos="0 0 0" mass="0.13" diaginertia="3e-5 5e-5 5e-5"/>
          <joint name="r_hip_roll" class="leg_201" axis="1 0 0" range="-0.790477 0.379472"/>
          <body name="r_thigh">
            <inertial pos="0.0014 0 -0.0450" mass="0.39" diaginertia="4.0e-4 4.0e-4 1.5e-4"/>
            <joint name="r_hip_pitch" class="leg" axis="0 1 0" range="-1.535889 0.484090"/>
            <geom name="r_thigh" class="limb_right" type="capsule" fromto="0 0 -0.015 0 0 -0.085" size="0.028"/>
            <body name="r_tibia" pos="0 0 -0.100">
              <inertial pos="0.0040 0 -0.0480" mass="0.29" diaginertia="3.0e-4 3.0e-4 1.0e-4"/>
              <joint name="r_knee" class="leg" axis="0 1 0" range="-0.092346 2.112528"/>
              <geom name="r_shin" class="limb_right" type="capsule" fromto="0 0 -0.015 0 0 -0.088" size="0.025"/>
              <body name="r_ankle" pos="0 0 -0.1029">
                <inertial pos="0 0 0" mass="0.13" diaginertia="3e-5 3e-5 3e-5"/>
                <joint name="r_ankle_pitch" class="leg" axis="0 1 0" range="-1.189516 0.922747"/>
                <body name="r_foot">
                  <inertial pos="0.0250 -0.0040 -0.0320" mass="0.16" diaginertia="1.0e-4 3.0e-4 3.0e-4"/>
                  <joint name="r_ankle_roll" class="leg_201" axis="1 0 0" range="-0.769001 0.397880"/>
                  <geom name="r_sole" class="sole_right" pos="0.0315 -0.006 -0.04019" size="0.0785 0.044 0.005"/>
                  <site name="r_sole" pos="0 0 -0.04519" size="0.005"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="l_hip_yaw" class="leg_201" joint="l_hip_yaw"/>
    <position name="l_hip_roll" class="leg_201" joint="l_hip_roll"/>
    <position name="l_hip_pitch" class="leg" joint="l_hip_pitch"/>
    <position name="l_knee" class="leg" joint="l_knee"/>
    <position name="l_ankle_pitch" class="leg" joint="l_ankle_pitch"/>
    <position name="l_ankle_roll" class="leg_201" joint="l_ankle_roll"/>
    <position name="r_hip_yaw" class="leg_201" joint="r_hip_yaw"/>
    <position name="r_hip_roll" class="leg_201" joint="r_hip_roll"/>
    <position name="r_hip_pitch" class="leg" joint="r_hip_pitch"/>
    <position name="r_knee" class="leg" joint="r_knee"/>
    <position name="r_ankle_pitch" class="leg" joint="r_ankle_pitch"/>
    <position name="r_ankle_roll" class="leg_201" joint="r_ankle_roll"/>
    <position name="l_shoulder_pitch" class="arm" joint="l_shoulder_pitch"/>
    <position name="l_shoulder_roll" class="arm" joint="l_shoulder_roll"/>
    <position name="l_elbow" class="arm" joint="l_elbow"/>
    <position name="r_shoulder_pitch" class="arm" joint="r_shoulder_pitch"/>
    <position name="r_shoulder_roll" class="arm" joint="r_shoulder_roll"/>
    <position name="r_elbow" class="arm" joint="r_elbow"/>
  </actuator>

  <keyframe>
    <!-- Walking crouch: knees bent 1.006 rad, feet flat, CoM at 0.260 m, 12 mm ahead of the ankles. -->
    <key name="home" qpos="0 0 0.3079476 1 0 0 0 1.4 0.15 -0.4 1.4 -0.15 0.4 0 0 -0.5031156 1.0062312 -0.5031156 0 0 0 -0.5031156 1.0062312 -0.5031156 0" ctrl="0 0 -0.5031156 1.0062312 -0.5031156 0 0 0 -0.5031156 1.0062312 -0.5031156 0 1.4 0.15 -0.4 1.4 -0.15 0.4"/>
  </keyframe>

  <sensor>
    <framequat name="imu_orientation" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accelerometer" site="imu"/>
  </sensor>
</mujoco>
