# A tiny run to check an installation: a few seconds on any machine.
#   gaitevo run smoke
name: smoke
robot: qrio
reference:
  files: []
  duration_s: 2.0
episode:
  duration_s: 1.0
  # one world, the robot's own (the default evolves in four, three of them randomised)
  trials: 1
  perturb: {push_n: [0, 0], sensor_noise: 0, init_noise_rad: 0, friction: [1, 1],
            mass: [1, 1], com_m: 0, motor_strength: [1, 1], delay_p: 0}
controller:
  velocity: false
population: 8
generations: 2
backend: native
checkpoint:
  every: 2
# A check, not a search: all its generations, no export.
stop_at_walker: false
export: false
time_limit_s: null
algorithm:
  reevaluate: false   # one world: no lucky score to score again
