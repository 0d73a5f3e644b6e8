r"""Single-objective baselines behind NSGA-II's ask/tell interface.

The thesis compared Pareto MOO with single-objective optimisation of a
weighted sum. Here CMA-ES, OpenES (with an optax optimiser) and SNES come from
evosax and minimise :math:`w \cdot F` (``F`` in minimisation form); random
search samples a Gaussian around the initial point. Each keeps, besides the
strategy's own state, an archive of the ``N`` best evaluated points by
NSGA-II survival, so its result is a front comparable by hypervolume.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from gaitevo.evo.nsga2 import survive


class BaselineState(NamedTuple):
    es: Any  # the evosax state (a pytree), or the random-search centre
    X: jax.Array  # archive float[N, D]
    F: jax.Array  # archive float[N, M]
    rank: jax.Array
    crowd: jax.Array
    generation: jax.Array


@dataclasses.dataclass(frozen=True)
class BaselineConfig:
    """Attributes:
      name: ``"cmaes"``, ``"openes"``, ``"snes"`` or ``"random"``.
      pop_size: samples per generation (= archive size). n_dims: D.
      weights: ``float[M]`` of the scalarisation ``w . F``.
      sigma: initial step size (random search: its fixed std).
      learning_rate: OpenES's Adam learning rate.
      lo, hi: bounds the samples are clipped to.
    """

    name: str
    pop_size: int
    n_dims: int
    weights: tuple[float, ...] = (1.0, 1.0)
    sigma: float = 0.1
    learning_rate: float = 0.05
    lo: float = -3.0
    hi: float = 3.0


class Baseline:
    def __init__(self, cfg: BaselineConfig):
        self.cfg = cfg
        self.w = jnp.asarray(cfg.weights)
        template = jnp.zeros(cfg.n_dims)
        if cfg.name == "random":
            self.es = None
            return
        from evosax import algorithms as A
        if cfg.name == "cmaes":
            self.es = A.CMA_ES(population_size=cfg.pop_size, solution=template)
            self.params = self.es.default_params.replace(std_init=cfg.sigma)
        elif cfg.name == "openes":
            self.es = A.Open_ES(population_size=cfg.pop_size, solution=template,
                                optimizer=optax.adam(cfg.learning_rate),
                                std_schedule=optax.constant_schedule(cfg.sigma))
            self.params = self.es.default_params
        elif cfg.name == "snes":
            self.es = A.SNES(population_size=cfg.pop_size, solution=template)
            self.params = self.es.default_params.replace(std_init=cfg.sigma)
        else:
            raise ValueError(f"unknown baseline {cfg.name!r}")

    def init(self, X, F, key=None) -> BaselineState:
        X, F = jnp.asarray(X), jnp.where(jnp.isnan(F), jnp.inf, jnp.asarray(F))
        mean = X[jnp.argmin(F @ self.w)]
        es = mean if self.es is None else self.es.init(
            jax.random.key(0) if key is None else key, mean, self.params)
        Xs, Fs, r, cd = survive(X, F, self.cfg.pop_size)
        return BaselineState(es, Xs, Fs, r, cd, jnp.int32(0))

    def ask(self, key, state: BaselineState):
        """``(X[N, D], state)``; the strategy's state moves on (as in evosax)."""
        if self.es is None:
            z = jax.random.normal(key, (self.cfg.pop_size, self.cfg.n_dims))
            return jnp.clip(state.es + self.cfg.sigma * z, self.cfg.lo, self.cfg.hi), state
        X, es = self.es.ask(key, state.es, self.params)
        return jnp.clip(X, self.cfg.lo, self.cfg.hi), state._replace(es=es)

    def tell(self, state: BaselineState, X, F, key=None) -> BaselineState:
        """Update the strategy with ``w . F`` and the archive by NSGA-II survival.

        (CMA-ES and the ESs rank their own samples: ``X`` must be what ``ask`` gave.)
        """
        F = jnp.where(jnp.isnan(F), jnp.inf, F)
        fit = F @ self.w
        fit = jnp.where(jnp.isfinite(fit), fit, jnp.finfo(fit.dtype).max)
        if self.es is None:
            es = state.es
        else:
            es, _ = self.es.tell(jax.random.key(0) if key is None else key, X, fit,
                                 state.es, self.params)
        Xs, Fs, r, cd = survive(jnp.concatenate([state.X, X]), jnp.concatenate([state.F, F]),
                                self.cfg.pop_size)
        return BaselineState(es, Xs, Fs, r, cd, state.generation + 1)

    def run(self, key, state, evaluate, generations: int):
        return _run(self, key, state, evaluate, generations)


def _run(algo, key, state, evaluate, generations: int):
    """``generations`` ask/evaluate/tell steps as one ``lax.scan`` (any algorithm)."""
    def gen(s, k):
        ka, ke, kt = jax.random.split(k, 3)
        X, s = algo.ask(ka, s)
        return algo.tell(s, X, evaluate(X, ke), kt), None

    state, _ = jax.lax.scan(gen, state, jax.random.split(key, generations))
    return state
