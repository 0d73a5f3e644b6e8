# gaitevo robot description: an MJCF plus what gaitevo needs to know about it.
# Another robot: a folder beside this one with its own robot.yaml, or a copy of this file
# named <mjcf stem>.gaitevo.yaml next to an MJCF given as --robot path/to/scene.xml.
name: qrio
mjcf: qrio.xml
root_body: pelvis          # body with the free joint
torso_body: torso          # tilt and height of this body decide a fall
imu: {quat: imu_quat, gyro: imu_gyro, accelerometer: imu_acc}
feet: {left: l_foot, right: r_foot}
foot_touch: {left: l_foot_touch, right: r_foot_touch}
leg_length_m: 0.21         # hip to ankle, straight leg (for Froude scaling)
stance_knee_rad: 0.45      # references bend the stance knee at least this much (26 deg,
                           # what CMU's walkers do; a straighter gait is crouched to it)
# Robot joint <- anatomical channel (gaitevo.reference.retarget.CHANNELS):
# angle = sign * scale * channel + offset (radians). Joints not listed hold 0.
joint_map:
  l_hip_yaw:        {channel: l_hip_yaw}
  l_hip_roll:       {channel: l_hip_roll}
  l_hip_pitch:      {channel: l_hip_pitch}
  l_knee:           {channel: l_knee}
  l_ankle_pitch:    {channel: l_ankle_pitch}
  l_ankle_roll:     {channel: l_ankle_roll}
  r_hip_yaw:        {channel: r_hip_yaw}
  r_hip_roll:       {channel: r_hip_roll}
  r_hip_pitch:      {channel: r_hip_pitch}
  r_knee:           {channel: r_knee}
  r_ankle_pitch:    {channel: r_ankle_pitch}
  r_ankle_roll:     {channel: r_ankle_roll}
  waist_yaw:        {channel: waist_yaw}
  waist_pitch:      {channel: waist_pitch}
  neck_yaw:         {channel: neck_yaw}
  neck_pitch:       {channel: neck_pitch}
  l_shoulder_pitch: {channel: l_shoulder_pitch}
  l_shoulder_roll:  {channel: l_shoulder_roll}
  l_elbow:          {channel: l_elbow}
  r_shoulder_pitch: {channel: r_shoulder_pitch}
  r_shoulder_roll:  {channel: r_shoulder_roll}
  r_elbow:          {channel: r_elbow}
