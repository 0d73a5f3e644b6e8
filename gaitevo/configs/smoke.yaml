# A tiny run to check an installation: a few seconds on any machine.
#   gaitevo run smoke
name: smoke
robot: qrio
reference:
  files: []
  duration_s: 2.0
episode:
  duration_s: 1.0
population: 8
generations: 2
backend: native
checkpoint:
  every: 2
