# gaitevo sweep configs/sweep_example.yaml
# The base config, then a grid (every combination) and a zip (lists side by side).
base: default.yaml
set:
  generations: 6
  episode.duration_s: 2.0
  backend: native
grid:
  algorithm.sigma: [0.02, 0.05]
zip:
  seed: [0, 1]
