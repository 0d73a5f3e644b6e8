"""Extending gaitevo from outside the package (docs/EXTENDING.md): an objective and an
algorithm are one registration each, and then a config names them like the built-ins."""

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gaitevo
from gaitevo.evo import AlgorithmConfig, register_algorithm
from gaitevo.evo.ranking import non_dominated_rank
from gaitevo.objectives import REGISTRY, Objective, register_objective
from gaitevo.schema import param, require

pytestmark = pytest.mark.timeout(600)

TINY = {"population": 8, "generations": 4, "episode": {"duration_s": 1.0}, "backend": "native",
        "checkpoint": {"every": 2}, "stop_at_walker": False, "export": False}


@pytest.fixture
def lateral_objective():
    register_objective(Objective(
        "lateral_drift", -1, "m", lambda xp, s, c: xp.abs(s.lateral_m), 1e3,
        "sideways drift of the root", hv_ref=lambda c: 1.0))
    yield
    REGISTRY.pop("lateral_drift")


def test_a_toy_objective_is_one_registration(tmp_path, lateral_objective):
    res = gaitevo.run({**TINY, "objectives": ["duration", "lateral_drift"]},
                      out=tmp_path / "run", progress=False)
    assert res.F.shape[1] == 2 and np.all(np.isfinite(res.F))
    assert np.all(res.values["lateral_drift"] >= 0)  # |y| in its natural sense
    assert res.last["hypervolume"] > 0  # its own hypervolume reference (1 m)


@dataclasses.dataclass(frozen=True)
class ToyConfig(AlgorithmConfig):
    """A (1 + lambda) hill climber on a weighted sum: just enough to be real."""

    name: str = param("toy", "", "toy")
    step: float = param(0.05, "", "mutation std")

    def check(self):
        super().check()
        require(0 < self.step < 1, "step", "must be in (0, 1)")


class ToyState(NamedTuple):
    X: jax.Array
    F: jax.Array
    rank: jax.Array
    generation: jax.Array


class Toy:
    def __init__(self, cfg, pop_size, n_dims, lo, hi):
        self.cfg, self.n, self.lo, self.hi = cfg, pop_size, lo, hi

    def init(self, X, F, key=None):
        return ToyState(X, F, non_dominated_rank(F), jnp.int32(0))

    def ask(self, key, state):
        best = state.X[jnp.argmin(state.F.sum(1))]
        z = jax.random.normal(key, state.X.shape)
        return jnp.clip(best + self.cfg.step * z, self.lo, self.hi), state

    def tell(self, state, X, F, key=None):
        XA, FA = jnp.concatenate([state.X, X]), jnp.concatenate([state.F, F])
        keep = jnp.argsort(FA.sum(1))[: self.n]
        return ToyState(XA[keep], FA[keep], non_dominated_rank(FA[keep]), state.generation + 1)


def test_a_toy_algorithm_is_one_registration(tmp_path):
    register_algorithm("toy", ToyConfig, Toy)
    res = gaitevo.run({**TINY, "algorithm": {"name": "toy", "step": 0.1}}, out=tmp_path / "a",
                      progress=False)
    assert res.config.algorithm == ToyConfig(step=0.1)
    assert res.generation == 4 and np.all(np.isfinite(res.F))
    best = [r["best_duration_s"] for r in res.history]
    assert best[-1] >= best[0]
    # The registry's config class checks its own keys, like a built-in's.
    from gaitevo.errors import ConfigError
    with pytest.raises(ConfigError, match="algorithm.step: must be in"):
        gaitevo.run({**TINY, "algorithm": {"name": "toy", "step": 2.0}}, out=tmp_path / "b")
    with pytest.raises(ConfigError, match="unknown key 'algorithm.sigma'"):
        gaitevo.run({**TINY, "algorithm": {"name": "toy", "sigma": 0.1}}, out=tmp_path / "c")
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()
