"""Stage 4: per-episode statistics -> objectives (minimisation form)."""

from gaitevo.objectives.registry import (REGISTRY, EpisodeContext, EpisodeStats, check_names,
                                         natural_values, objective_matrix, objective_values)

__all__ = ["REGISTRY", "EpisodeContext", "EpisodeStats", "check_names", "natural_values",
           "objective_matrix", "objective_values"]
