name: default
robot: qrio
reference:
  files: []
  control_hz: 50.0
  duration_s: 20.0
  time_scale: froude
  speed: 1.0
  ramp_in_s: 1.0
  limit_margin_rad: 0.02
  contact_height_m: 0.025
  sole_tilt: 0.0
  symmetric: true
  amplitude: auto
  stride_legs: 1.4
  trim_s: null
  skeleton_map: null
  bvh_unit: auto
  frame_time_s: null
controller:
  hidden: []
  activation: tanh
  max_delta_rad: 0.5
  joints:
  - l_hip_roll
  - l_hip_pitch
  - l_ankle_pitch
  - l_ankle_roll
  - r_hip_roll
  - r_hip_pitch
  - r_ankle_pitch
  - r_ankle_roll
  - waist_pitch
  joint_errors: false
  heading: true
  velocity: true
  phase_velocity: false
  phase_rate: 0.0
  symmetric: true
episode:
  duration_s: 20.0
  fall:
    height_frac: 0.7
    tilt_rad: 0.8
    max_lag_m: 0.2
    max_lag_frac: 0.25
    max_drift_m: .inf
    max_heading_rad: .inf
  perturb:
    push_n:
    - 0.0
    - 0.0
    push_dv_mps:
    - 0.0
    - 0.2
    push_s: 0.1
    push_every_s: 2.0
    push_jitter_s: 1.0
    sensor_noise: 0.12
    init_noise_rad: 0.025
    friction:
    - 0.6
    - 1.4
    mass:
    - 0.85
    - 1.15
    com_m: 0.005
    motor_strength:
    - 0.9
    - 1.1
    delay_p: 0.0
    noise_drawn: false
    apart_share: 0.0
  trials: 4
  aggregate: quantile
  aggregate_q: 0.25
  nominal_trial: true
curriculum:
  start_s: 2.0
  grow: 1.5
  share: 0.0
  perturb_start: 0.3
  stride_start: 1.0
  perturb_max: 1.0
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
  islands: 1
  migrate_every: 10
  migrants: 2
  ranking: xla
  es: snes
  es_share: 0.5
  es_sigma: 0.1
  es_weights: []
  reevaluate: true
  reevaluate_top: 32
population: 128
init_from: null
generations: 400
time_limit_s: 1200.0
seed: 0
backend: auto
microbatch: null
physics:
  solver: newton
  iterations: 4
  ls_iterations: 8
  timestep_s: null
  impl: jax
  feet_contact: true
checkpoint:
  every: 5
  max_to_keep: 2
output_dir: runs
stop_at_walker: true
walker_worlds: 64
walker_share: 0.85
walker_candidates: 1
walker_pick: first
walker_apart: true
walker_rescore: true
walker_in_batch: false
export: false
