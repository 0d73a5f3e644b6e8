# gaitevo's defaults, by name: `gaitevo run default` is `gaitevo.run({})`.
#
# Every value lives in the engine's own dataclasses (`gaitevo config keys` lists
# them with their units), so a config that names only a capture gets this same
# recipe. What it does: the built-in normative gait (no capture file needed) on
# the QRIO-sized robot; the robust search: each controller walks four worlds a
# generation, the robot's own and three randomised ones (pushes, sensor noise,
# start pose, friction, masses, centres of mass, motor strength), scored by the
# lower quartile of the four, observing the IMU's velocity and correcting the
# hips in roll and pitch and the ankles in pitch and roll with one network for
# both legs (controller.symmetric), on a reference of 1.2 leg lengths of stride
# (reference.stride_legs), the feet colliding with each other (physics.feet_contact;
# the QRIO's model has no such contact of its own); NSGA-II with half
# of each generation's candidates from SNES on the walking time, its 32 best
# parents scored again each generation in the offspring's worlds; a curriculum
# from 2 s episodes (and 30 % perturbation strength) up to the full 20 s; it
# stops at a controller that walks all four worlds at full strength and 85 % of
# each half of 64 fresh ones at the robustness table's strengths (half with every
# kind of perturbation, half with one kind alone, as the table's; walker_strength),
# and a failed check's candidate keeps the scores of those worlds
# (docs/BENCHMARKS.md: walkers of seeds 0-4 in 7-13 minutes of one CPU core, 4 of
# them robust by the table, human-likeness 42-56), or after 1200 s, and exports
# the front, a report, a video, the standalone controller, and its robustness and
# similarity.
# `gaitevo run nominal` is the one-world search.
name: default
