# The default robust search (gaitevo's defaults: four randomised worlds a
# generation, the velocity input, a walker checked on 16 fresh worlds) on CMU
# 35_01, with a 20-minute budget.
#   gaitevo run qrio_robust
name: qrio_robust
reference:
  files: [cmu:35_01]
time_limit_s: 1200
