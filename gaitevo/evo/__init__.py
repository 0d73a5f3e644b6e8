"""Stage 5: selection. Pure-JAX NSGA-II, exact hypervolume and front metrics.

Algorithms share one ``init / ask / tell`` protocol and a registry
(:mod:`gaitevo.evo.base`): ``nsga2`` (with islands), and the single-objective
baselines ``cmaes``, ``openes``, ``snes`` (from evosax) and ``random``.
Public functions on plain arrays (objectives minimised):
:func:`non_dominated_rank`, :func:`crowding_distance`, :func:`hypervolume`.
"""

from gaitevo.evo.base import (ALGORITHMS, Algorithm, AlgorithmConfig, config_class,
                              make_algorithm, register_algorithm, run)
from gaitevo.evo.crowding import crowding_distance
from gaitevo.evo.hypervolume import hypervolume
from gaitevo.evo.islands import Islands, IslandState
from gaitevo.evo.metrics import igd, igd_plus, n_fronts, spread_2d
from gaitevo.evo.nsga2 import NSGA2, NSGA2Config, NSGA2State, pareto_front, survive
from gaitevo.evo.islands import make_nsga2  # noqa: F401  (registers nsga2)
from gaitevo.evo.ranking import non_dominated_rank, rank_2d, rank_general
from gaitevo.evo import baselines as _baselines  # noqa: F401  (registers cmaes, openes, snes, random)

__all__ = ["ALGORITHMS", "Algorithm", "AlgorithmConfig", "config_class", "make_algorithm",
           "register_algorithm", "run", "crowding_distance", "hypervolume", "igd", "igd_plus",
           "n_fronts", "spread_2d", "Islands", "IslandState", "NSGA2", "NSGA2Config",
           "NSGA2State", "pareto_front", "survive", "non_dominated_rank", "rank_2d",
           "rank_general"]
