# A walker of CMU 35_01 on the QRIO-sized robot that keeps walking when pushed, with
# noisy sensors, off its start pose, on other floors and with other link masses.
# Each controller is scored on 4 worlds a generation (the same 4 for all: common
# random numbers), its walking time the lower quartile of the 4 (one lucky world
# cannot carry it); the worlds are drawn anew each generation. Perturbations grow
# with the curriculum's horizon from 30 % to full strength, past what it is tested
# with (docs/RESULTS.md: 10 N pushes, noise 0.10, 0.02 rad, friction x0.7-1.3,
# masses x0.9-1.1, each alone, 50 worlds drawn apart from these). The controller
# also observes the IMU's forward and sideways velocity, what a push changes first:
# on the built-in gait that found walkers of 86-94 % of the 10 N push worlds where
# the same search without it found none in 14 minutes (docs/RESULTS.md).
name: qrio_robust
robot: qrio
reference:
  files: [cmu:35_01]
controller:
  velocity: true
episode:
  duration_s: 20.0
  trials: 4
  aggregate: quantile
  aggregate_q: 0.25
  perturb:
    push_n: [0.0, 15.0]
    push_s: 0.1
    push_every_s: 2.0
    push_jitter_s: 1.0
    sensor_noise: 0.12
    init_noise_rad: 0.025
    friction: [0.6, 1.4]
    mass: [0.85, 1.15]
    com_m: 0.005
    motor_strength: [0.9, 1.1]
curriculum:
  perturb_start: 0.3
generations: 600
time_limit_s: 900
