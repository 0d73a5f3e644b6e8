"""Stage 3b: episodes of the ANN-corrected reference, on MJX or native MuJoCo."""

from gaitevo.rollout.engine import Evaluator, episode_keys, make_evaluator, pick_backend
from gaitevo.rollout.logic import EpisodeConfig, FallConfig
from gaitevo.rollout.perturb import PerturbConfig
from gaitevo.rollout.problem import Problem, make_problem

__all__ = ["Evaluator", "episode_keys", "make_evaluator", "pick_backend", "EpisodeConfig",
           "FallConfig", "PerturbConfig", "Problem", "make_problem"]
