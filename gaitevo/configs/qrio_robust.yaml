# The default robust search (gaitevo's defaults: four worlds a generation, the
# robot's own and three randomised ones, the velocity input, a walker checked
# on 16 fresh worlds, a 20-minute budget) on CMU 35_01.
#   gaitevo run qrio_robust
name: qrio_robust
reference:
  files: [cmu:35_01]
