"""Stage 4: per-episode statistics -> objectives (minimisation form)."""

from gaitevo.objectives.registry import (REGISTRY, STEP_STATS, EpisodeContext, EpisodeStats,
                                         Objective, StepInputs, aggregate_trials, check_names,
                                         hv_reference, longest_first, natural_values,
                                         objective_matrix, objective_values,
                                         register_objective)

__all__ = ["REGISTRY", "STEP_STATS", "EpisodeContext", "EpisodeStats", "Objective", "StepInputs",
           "aggregate_trials", "check_names", "hv_reference", "longest_first", "natural_values",
           "objective_matrix", "objective_values", "register_objective"]
