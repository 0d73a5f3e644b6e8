# The robust phase on one NVIDIA GPU, from another run's walkers: that run's newest
# population (init_from, same controller and robot) evolved on in sixteen worlds a
# generation scored by their mean (the share of worlds walked, which the lower quartile
# of four cannot resolve past 75 %), at population 256 on MuJoCo Warp, full episodes at
# full strength from the start, in the robustness table's own worlds (pushes of 0.14 m/s,
# noise 0.10, start pose 0.02 rad, friction x0.7-1.3, masses x0.9-1.1, motors x0.9-1.1),
# until a walker of its sixteen worlds also walks 90 % of each half of 128 fresh ones.
# On one H100 it took the OP3's walkers of CMU 35_01 from a run of these worlds on one
# CPU core (generation 60, 1,742 s) to a robust walker in 1,214 s plus 91 s resumed:
# 100 % of the push worlds, 90 % all at once (gaitevo 0.3, pushes of 10 N: 0.32 m/s on
# the 3.15 kg OP3; with robot-fair pushes the default alone makes the OP3 robust).
# About 80 s a generation on 2 CPU cores.
# Needs pip install 'gaitevo[gpu]' and a run to start from:
#   gaitevo run gpu_refine --set init_from=RUN --set robot=... --set 'reference.files=[...]'
name: gpu_refine
backend: mjx
population: 256
init_from: null          # the run whose walkers start this one (null: from scratch)
episode:
  trials: 16
  aggregate: mean
  perturb: {push_dv_mps: [0.14, 0.14], sensor_noise: 0.1, init_noise_rad: 0.02,
            friction: [0.7, 1.3], mass: [0.9, 1.1], com_m: 0}
curriculum:
  start_s: null          # the seeds already walk: full episodes from the first generation
algorithm:
  init_sigma: 0.02       # copies of the seeds, a little apart
walker_worlds: 128
walker_share: 0.9
walker_candidates: 2
walker_in_batch: true
physics:
  impl: warp
