"""Stage 5: selection. Pure-JAX NSGA-II, exact hypervolume and front metrics.

Public functions on plain arrays (objectives minimised):
:func:`non_dominated_rank`, :func:`crowding_distance`, :func:`hypervolume`.
"""

from gaitevo.evo.crowding import crowding_distance
from gaitevo.evo.hypervolume import hypervolume
from gaitevo.evo.islands import Islands, IslandState
from gaitevo.evo.metrics import igd, igd_plus, n_fronts, spread_2d
from gaitevo.evo.nsga2 import NSGA2, NSGA2Config, NSGA2State, pareto_front, survive
from gaitevo.evo.ranking import non_dominated_rank, rank_2d, rank_general

__all__ = ["crowding_distance", "hypervolume", "igd", "igd_plus", "n_fronts", "spread_2d",
           "Islands", "IslandState", "NSGA2", "NSGA2Config", "NSGA2State", "pareto_front", "survive",
           "non_dominated_rank", "rank_2d", "rank_general"]
