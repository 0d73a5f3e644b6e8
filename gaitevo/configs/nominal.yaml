# The quick search: gaitevo's defaults in one world, the robot's own (no pushes,
# no sensor noise, nominal friction, masses and motors), without the velocity
# input. It finds a controller that walks the whole 20 s in about 100 generations
# (97 s on 2 CPU cores, 2.5 minutes with its export), and the export's robustness table
# shows what that buys: such a walker falls to most pushes of 0.14 m/s
# (docs/RESULTS.md). The default
# (`gaitevo run default`) is the robust search.
#   gaitevo run nominal
name: nominal
controller:
  velocity: false
  # hips in roll and pitch, ankles in pitch (the default adds the ankles' roll,
  # which slowed this one-world search: generations 55 and 82 against 41 and 48)
  joints: [l_hip_roll, l_hip_pitch, l_ankle_pitch, r_hip_roll, r_hip_pitch, r_ankle_pitch]
episode:
  trials: 1
  aggregate: mean
  perturb: {push_n: [0, 0], sensor_noise: 0, init_noise_rad: 0, friction: [1, 1],
            mass: [1, 1], com_m: 0, motor_strength: [1, 1], delay_p: 0}
curriculum:
  perturb_start: 1.0
time_limit_s: 600
# one world: no parent's score is lucky, so none is scored again (the robust
# default scores its 32 best parents again each generation)
algorithm:
  reevaluate: false
