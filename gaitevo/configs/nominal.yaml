# The quick search: gaitevo's defaults in one world, the robot's own (no pushes,
# no sensor noise, nominal friction, masses and motors), without the velocity
# input. It finds a controller that walks the whole 20 s in about 35 generations
# (about a minute on 2 CPU cores, two with its export), and the export's robustness table
# shows what that buys: such a walker falls to most pushes of 0.14 m/s
# (docs/RESULTS.md). The default
# (`gaitevo run default`) is the robust search.
#   gaitevo run nominal
name: nominal
controller:
  velocity: false
  # the default's joints, the ankles' roll included: with feet that collide it found
  # walkers of seeds 0-2 at generations 33, 33, 42 (1.0-1.5 M physics steps) where
  # without the ankles' roll it took 103, 88, 34 (1.3-3.7 M; docs/ABLATIONS.md)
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
