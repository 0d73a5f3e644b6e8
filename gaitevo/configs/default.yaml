# gaitevo's defaults, by name: `gaitevo run default` is `gaitevo.run({})`.
#
# Every value lives in the engine's own dataclasses (`gaitevo config keys` lists
# them with their units), so a config that names only a capture gets this same
# recipe. What it does: the built-in normative gait (no capture file needed) on
# the QRIO-sized robot; NSGA-II with half of each generation's candidates from
# SNES on the walking time; a curriculum from 2 s episodes up to the full 20 s;
# it stops at the first controller that walks the whole episode (about two
# minutes on 2 CPU cores), or after 600 s, and exports the front, its plots and
# a real-time video of that walker.
name: default
