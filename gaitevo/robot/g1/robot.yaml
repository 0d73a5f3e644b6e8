# Unitree G1 (1.3 m, 33.3 kg, 29 actuated joints; 6 a leg: hip pitch, roll, yaw, knee,
# ankle pitch, roll). gaitevo ships no model files of third parties: the MJCF is MuJoCo
# Playground's feet-only G1 given as --robot .../scene.xml (matched by its model names),
# or menagerie:unitree_g1 (package mujoco-menagerie). The tests run the Playground model.
name: g1
mjcf: menagerie:unitree_g1
model_names: [g1 scene, g1_29dof_rev_1_0]
description: Unitree G1 humanoid (MuJoCo Playground feet-only / Menagerie model)
root_body: pelvis
torso_body: torso_link
imu: {site: imu_in_pelvis}  # gaitevo adds the quaternion, gyro and accelerometer there
feet: {left: left_ankle_roll_link, right: right_ankle_roll_link}
foot_touch: auto           # touch sensors fitted to each foot's contact geoms
leg_length_m: 0.639        # hip pitch to ankle pitch, straight leg (the MJCF's links)
stance_knee_rad: 0.6       # the stance knee bent at least this much: with 0.3 (its keyframe home) the
                           # quick search walked 3.96 s after 232 generations, with 0.6 10.1 s
visual_proxies: true       # the feet-only model has no visual geometry
timestep_s: 0.004          # 5 physics steps a 20 ms control step (the MJCF: 2 ms)
# Position gains for tracking a reference at 50 Hz. The published ones (kp 75, ankle
# pitch 20, ankle roll and wrists 2) are meant for a learned policy that sets new
# targets every 20 ms; held, they let the robot fall within 1 s.
# Chosen with scripts/robot_gains.py (native MuJoCo, 4 ms steps): kp 150 on the legs and
# waist is the least that stands from the keyframe knees_bent (kp 100: falls within 3 s;
# the ankles need it too); there, the built-in gait played with the root held in the air
# tracks the leg joints to 1.5 deg RMS (4.1 peak) at 20 % of the torque limits with kv 2;
# kv 4 doubles the error and kv 8 oscillates (actuator damping is explicit in Euler).
gains_source: scripts/robot_gains.py --robot g1 --scales 0.5 0.67 1 1.33 2 --key knees_bent
gains:
  "*_hip_*":     {kp: 150, kv: 2}
  "*_knee_*":    {kp: 150, kv: 2}
  "*_ankle_*":   {kp: 150, kv: 2}
  "waist_*":     {kp: 150, kv: 2}
  "*_shoulder_*": {kp: 40, kv: 0.5}
  "*_elbow_*":   {kp: 40, kv: 0.5}
  "*_wrist_*":   {kp: 10, kv: 0.1}
# Robot joint <- anatomical channel: angle = sign * scale * channel + offset (rad). The
# G1's axes follow the channels' convention (pitch +y, roll +x, yaw +z on both sides).
# At zero its forearms point forward: the elbows are offset by 90 degrees so that a
# hanging human forearm hangs. Shoulder yaws and wrists hold 0.
joint_map:
  left_hip_pitch_joint:    {channel: l_hip_pitch}
  left_hip_roll_joint:     {channel: l_hip_roll}
  left_hip_yaw_joint:      {channel: l_hip_yaw}
  left_knee_joint:         {channel: l_knee}
  left_ankle_pitch_joint:  {channel: l_ankle_pitch}
  left_ankle_roll_joint:   {channel: l_ankle_roll}
  right_hip_pitch_joint:   {channel: r_hip_pitch}
  right_hip_roll_joint:    {channel: r_hip_roll}
  right_hip_yaw_joint:     {channel: r_hip_yaw}
  right_knee_joint:        {channel: r_knee}
  right_ankle_pitch_joint: {channel: r_ankle_pitch}
  right_ankle_roll_joint:  {channel: r_ankle_roll}
  waist_yaw_joint:         {channel: waist_yaw}
  waist_roll_joint:        {channel: waist_roll}
  waist_pitch_joint:       {channel: waist_pitch}
  left_shoulder_pitch_joint:  {channel: l_shoulder_pitch}
  left_shoulder_roll_joint:   {channel: l_shoulder_roll}
  left_elbow_joint:           {channel: l_elbow, offset: 1.5708}
  right_shoulder_pitch_joint: {channel: r_shoulder_pitch}
  right_shoulder_roll_joint:  {channel: r_shoulder_roll}
  right_elbow_joint:          {channel: r_elbow, offset: 1.5708}
