"""Stage 3b: episodes of the ANN-corrected reference, on MJX or native MuJoCo."""

from gaitevo.rollout.engine import Evaluator, make_evaluator, pick_backend
from gaitevo.rollout.logic import EpisodeConfig, FallConfig
from gaitevo.rollout.problem import Problem, make_problem

__all__ = ["Evaluator", "make_evaluator", "pick_backend", "EpisodeConfig", "FallConfig", "Problem",
           "make_problem"]
