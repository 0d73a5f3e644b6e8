# The built-in default: normative adult gait on the QRIO-sized robot, sized to
# finish in a few minutes on 2 CPU cores (native backend there).
name: default
robot: qrio
reference:
  files: []            # empty: the built-in normative gait (no external file)
  duration_s: 20.0
  ramp_in_s: 1.0
controller:
  hidden: [16]
  max_delta_rad: 0.3
episode:
  duration_s: 4.0
objectives: [duration, modification]
algorithm:
  name: nsga2
  sigma: 0.02
  p_mutation: 0.1
population: 64
generations: 30
seed: 0
backend: auto
checkpoint:
  every: 5
  max_to_keep: 2
output_dir: runs
