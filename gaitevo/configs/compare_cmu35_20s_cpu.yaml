# The thesis's comparison at equal evaluations on the full 20 s episode, sized
# for 2 CPU cores (about 30 min): NSGA-II vs CMA-ES on the weighted sum
# duration - modification vs random search, two seeds each.
#   gaitevo sweep configs/compare_cmu35_20s_cpu.yaml --out runs
base: qrio_cmu35.yaml
set:
  population: 128
  generations: 120
  backend: native
  algorithm.islands: 1   # one population for every algorithm (islands are NSGA-II only)
  time_limit_s: null
grid:
  algorithm.name: [nsga2, cmaes, random]
zip:
  seed: [0, 1]
