# The built-in default: a normative adult gait (no capture file needed) on the
# QRIO-sized robot, sized for 2 CPU cores: it stops at the first controller that
# walks the whole 20 s episode (about two minutes) and exports the front, its plots
# and a video of that walker. Every setting not named here is gaitevo's default,
# the same defaults any capture gets (gaitevo config keys lists them).
name: default
robot: qrio
reference:
  files: []            # empty: the built-in normative gait
episode:
  duration_s: 20.0
curriculum:
  start_s: 2.0         # early generations simulate 2 s, not 20: every controller falls soon anyway
algorithm:
  name: nsga2
  es: snes             # half of each generation's candidates from SNES on the walking time:
                       # NSGA-II alone spends most of them on the short-walk end of the front
population: 128
generations: 400
time_limit_s: 600
stop_at_walker: true
export: true
checkpoint:
  every: 5
