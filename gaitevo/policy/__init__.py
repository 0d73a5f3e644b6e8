"""Stage 3a: the ANN controller (flat-weight MLP) and its observations."""

from gaitevo.policy.mlp import (BALANCE_JOINTS, DEFAULT_JOINTS, PolicyConfig, apply,
                                init_params, n_params)
from gaitevo.policy.observation import n_obs, observe

__all__ = ["BALANCE_JOINTS", "DEFAULT_JOINTS", "PolicyConfig", "apply", "init_params",
           "n_params", "n_obs", "observe"]
