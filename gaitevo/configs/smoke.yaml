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
# A check, not a search: all its generations, no export.
stop_at_walker: false
export: false
time_limit_s: null
