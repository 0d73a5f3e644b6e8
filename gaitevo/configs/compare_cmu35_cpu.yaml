# The thesis's comparison at equal evaluations, sized for 2 CPU cores:
# NSGA-II (Pareto) vs CMA-ES on the weighted sum duration - modification vs
# random search, two seeds each, on the CMU walk of qrio_cmu35.yaml.
#   gaitevo sweep configs/compare_cmu35_cpu.yaml --out runs
base: qrio_cmu35.yaml
set:
  population: 64
  generations: 100
  episode.duration_s: 6.0
  backend: native
  algorithm.islands: 1   # one population for every algorithm (islands are NSGA-II only)
  time_limit_s: null
grid:
  algorithm.name: [nsga2, cmaes, random]
zip:
  seed: [0, 1]
