# ROBOTIS OP3 (0.51 m, 3.15 kg, 20 Dynamixel XM430 servos). gaitevo ships no model
# files of third parties: the MJCF comes from MuJoCo Menagerie (menagerie:robotis_op3,
# package mujoco-menagerie) or from a path given as --robot .../scene.xml; this file
# is matched to it by the MJCF's model name.
name: op3
mjcf: menagerie:robotis_op3
model_names: [robotis_op3, op3 scene]
description: ROBOTIS OP3 kid-size humanoid (MuJoCo Menagerie / Playground model)
root_body: body_link
torso_body: body_link
imu: {quat: orientation, gyro: gyro, accelerometer: accelerometer}
feet: {left: l_ank_roll_link, right: r_ank_roll_link}
foot_touch: auto           # touch sensors fitted to each foot's two contact boxes
leg_length_m: 0.2202       # hip pitch to ankle pitch: 0.11015 + 0.11 (the MJCF's links)
stance_knee_rad: 0.6       # the OP3 stands on bent knees (its keyframe stand_bent_knees: 1.13)
visual_proxies: true       # the model has no visual geometry once its meshes are gone
# The MJCF sets no joint ranges. These are the servos' motion ranges in the OP3
# frame as ROBOTIS Japan lists them (github.com/ROBOTIS-JAPAN-GIT/robotis-japan-support,
# robotis-op3/joints_op3.md, "Motion Range", degrees, each end named by the motion it
# makes), turned into the MJCF's joint signs: for every joint the MJCF angle is minus
# the Dynamixel one (checked by forward kinematics: +r_hip_pitch swings the right leg
# forward, which the table gives as -135).
joint_range_source: ROBOTIS Japan robotis-op3/joints_op3.md, signs of the MJCF axes
joint_range_deg:
  head_pan:    [-135, 135]
  head_tilt:   [-135, 90]
  l_sho_pitch: [-179, 179]
  l_sho_roll:  [-100, 120]
  l_el:        [-135, 135]
  r_sho_pitch: [-179, 179]
  r_sho_roll:  [-120, 100]
  r_el:        [-135, 135]
  l_hip_yaw:   [-90, 45]
  l_hip_roll:  [-90, 45]
  l_hip_pitch: [-135, 28]
  l_knee:      [-135, 148]
  l_ank_pitch: [-28, 110]
  l_ank_roll:  [-80, 90]
  r_hip_yaw:   [-45, 90]
  r_hip_roll:  [-45, 90]
  r_hip_pitch: [-28, 135]
  r_knee:      [-148, 135]
  r_ank_pitch: [-110, 28]
  r_ank_roll:  [-90, 80]
# Robot joint <- anatomical channel: angle = sign * scale * channel + offset (rad).
# Signs follow the MJCF's axes (l_hip_pitch +y, r_hip_pitch -y, hip yaw -z, ...).
# At zero the OP3's arms point sideways (a T-pose): shoulder roll is offset by 90
# degrees so that a hanging human arm hangs. Its elbows bend across the body, not
# forward like a human's, so they are held straight.
joint_map:
  head_pan:    {channel: neck_yaw}
  head_tilt:   {channel: neck_pitch, sign: -1}
  l_sho_pitch: {channel: l_shoulder_pitch}
  l_sho_roll:  {channel: l_shoulder_roll, sign: -1, offset: 1.5708}
  l_el:        {offset: 0.0}
  r_sho_pitch: {channel: r_shoulder_pitch, sign: -1}
  r_sho_roll:  {channel: r_shoulder_roll, sign: -1, offset: -1.5708}
  r_el:        {offset: 0.0}
  l_hip_yaw:   {channel: l_hip_yaw, sign: -1}
  l_hip_roll:  {channel: l_hip_roll, sign: -1}
  l_hip_pitch: {channel: l_hip_pitch}
  l_knee:      {channel: l_knee}
  l_ank_pitch: {channel: l_ankle_pitch, sign: -1}
  l_ank_roll:  {channel: l_ankle_roll}
  r_hip_yaw:   {channel: r_hip_yaw, sign: -1}
  r_hip_roll:  {channel: r_hip_roll, sign: -1}
  r_hip_pitch: {channel: r_hip_pitch, sign: -1}
  r_knee:      {channel: r_knee, sign: -1}
  r_ank_pitch: {channel: r_ankle_pitch}
  r_ank_roll:  {channel: r_ankle_roll}
