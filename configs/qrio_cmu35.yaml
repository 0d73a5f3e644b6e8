# CMU 35_01 (looped) on the QRIO-sized robot, sized for one GPU (backend mjx).
name: qrio_cmu35
robot: qrio
reference:
  files: [../../shared/mocap/cmu/35.asf, ../../shared/mocap/cmu/35_01.amc]
  duration_s: 20.0
  speed: 1.0
  ramp_in_s: 1.0
controller:
  hidden: [16]
  max_delta_rad: 0.3
episode:
  duration_s: 20.0
objectives: [duration, modification]
algorithm:
  name: nsga2
  sigma: 0.02
  p_mutation: 0.1
population: 4096
generations: 60
seed: 0
backend: auto
checkpoint:
  every: 10
  max_to_keep: 2
output_dir: runs
