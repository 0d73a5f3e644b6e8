# CMU 35_01 (looped) on the QRIO-sized robot, sized for one GPU (backend mjx).
# Why these settings: the stride is made left-right symmetric (the capture's
# right leg is more adducted, so the robot curved); the soles are kept level
# (the robot's foot is long for its ankle height, and the human's toe-off pitch
# stubbed its toes into the floor, so it walked backwards); joint excursions are
# halved (shorter, quicker steps at the Froude-scaled cadence); and lagging
# behind the reference counts as a fall (0.3 m plus 20 % of the reference's
# travel: a walker keeps at least about 75 % of its pace), so standing still
# does not score as walking. 16 NSGA-II islands of 128: each island has its own
# duration end of the front (docs/RESULTS.md).
# On 2 CPU cores: --set backend=native --set population=256 --set algorithm.islands=4.
name: qrio_cmu35
robot: qrio
reference:
  files: [cmu:35_01]
  duration_s: 20.0
  speed: 1.0
  amplitude: 0.5
  symmetric: true
  sole_tilt: 0.0
  ramp_in_s: 1.0
controller:
  hidden: [16]
  velocity: false
  # the thesis's six: hips in roll and pitch, ankles in pitch
  joints: [l_hip_roll, l_hip_pitch, l_ankle_pitch, r_hip_roll, r_hip_pitch, r_ankle_pitch]
  max_delta_rad: 0.5
episode:
  duration_s: 20.0
  fall:
    max_lag_m: 0.3
    max_lag_frac: 0.2
  # one world, the robot's own (the default evolves in four randomised ones)
  trials: 1
  aggregate: mean
  perturb: {push_n: [0, 0], sensor_noise: 0, init_noise_rad: 0, friction: [1, 1],
            mass: [1, 1], com_m: 0, motor_strength: [1, 1], delay_p: 0}
objectives: [duration, modification]
algorithm:
  name: nsga2
  sigma: 0.02
  p_mutation: 0.1
  islands: 16
  migrate_every: 10
  migrants: 2
  es: none           # NSGA-II alone, as the committed run results/qrio_cmu35 was made
population: 2048
generations: 1000
time_limit_s: 600
curriculum:
  start_s: null      # full episodes from the first generation (as results/qrio_cmu35)
stop_at_walker: false
export: false
seed: 0
backend: auto
physics:
  # Newton at 4 iterations / 8 line-search steps: there MJX (float32) and C
  # MuJoCo agree (every duration of a 20 s front within 0.1 s); at the MJCF's
  # 2 / 6 a walker in MuJoCo falls at 3.4 s in MJX.
  solver: newton
  iterations: 4
  ls_iterations: 8
checkpoint:
  every: 5
  max_to_keep: 2
output_dir: runs
