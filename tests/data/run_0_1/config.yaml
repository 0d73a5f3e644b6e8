name: qrio_cmu35
robot: qrio
reference:
  files:
  - cmu:35_01
  control_hz: 50.0
  duration_s: 20.0
  time_scale: froude
  speed: 1.0
  ramp_in_s: 1.0
  sole_tilt: 0.0
  amplitude: 0.5
  symmetric: true
  limit_margin_rad: 0.02
  contact_height_m: 0.025
  trim_s: null
  skeleton_map: null
  bvh_unit: auto
controller:
  hidden:
  - 16
  activation: tanh
  max_delta_rad: 0.5
  joints:
  - l_hip_roll
  - l_hip_pitch
  - l_ankle_pitch
  - r_hip_roll
  - r_hip_pitch
  - r_ankle_pitch
  joint_errors: false
episode:
  duration_s: 20.0
  fall:
    height_frac: 0.7
    tilt_rad: 0.8
    max_lag_m: 0.3
    max_lag_frac: 0.2
  perturb:
    push_n:
    - 0.0
    - 0.0
    sensor_noise: 0.0
    init_noise_rad: 0.0
    friction:
    - 1.0
    - 1.0
    mass:
    - 1.0
    - 1.0
objectives:
- duration
- modification
algorithm:
  name: nsga2
  weight_bound: 3.0
  init_sigma: 0.3
  eta_c: 15.0
  p_crossover: 0.9
  mutation: gaussian
  sigma: 0.02
  p_mutation: 0.1
  eta_m: 20.0
  islands: 16
  migrate_every: 10
  migrants: 2
  ranking: xla
population: 2048
generations: 1000
time_limit_s: 420.0
seed: 0
backend: auto
microbatch: null
physics:
  solver: newton
  iterations: 4
  ls_iterations: 8
  timestep_s: null
checkpoint:
  every: 5
  max_to_keep: 2
output_dir: runs
