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

from gaitevo.evo.base import AlgorithmConfig, register_algorithm
from gaitevo.evo.nsga2 import survive
from gaitevo.evo.ranking import nan_as_worst
from gaitevo.schema import finite, param, require


class BaselineState(NamedTuple):
    es: Any  # the evosax state (a pytree), or the random-search centre
    X: jax.Array  # archive float[N, D]
    F: jax.Array  # archive float[N, M]
    rank: jax.Array
    crowd: jax.Array
    generation: jax.Array


BASELINES = ("cmaes", "openes", "snes", "random")


@dataclasses.dataclass(frozen=True)
class BaselineConfig(AlgorithmConfig):
    """A single-objective baseline (config ``algorithm`` with ``name`` one of
    cmaes, openes, snes, random): it minimises ``weights . F`` (the objectives
    in minimisation form)."""

    name: str = param("cmaes", "", "cmaes, openes, snes or random")
    weights: tuple[float, ...] = param((1.0, 1.0), "", "scalarisation weights, one per objective")
    sigma: float = param(0.1, "", "initial step size (random search: its fixed std)")
    learning_rate: float = param(0.05, "", "OpenES's Adam learning rate")

    def check(self):
        super().check()
        require(all(finite(w) for w in self.weights), "weights", "must be finite numbers")
        require(finite(self.sigma) and 0 < self.sigma <= 1e3, "sigma", "must be in (0, 1000]")
        require(finite(self.learning_rate) and 0 < self.learning_rate <= 10, "learning_rate",
                "must be in (0, 10]")

    def check_run(self, population: int, objectives) -> None:
        require(len(self.weights) == len(objectives), "weights",
                f"one weight per objective ({len(objectives)})")


class Baseline:
    def __init__(self, cfg: BaselineConfig, pop_size: int, n_dims: int, lo: float = -3.0,
                 hi: float = 3.0):
        self.cfg, self.pop_size, self.n_dims, self.lo, self.hi = cfg, pop_size, n_dims, lo, hi
        self.w = jnp.asarray(cfg.weights)
        template = jnp.zeros(n_dims)
        if cfg.name == "random":
            self.es = None
            return
        from evosax import algorithms as A
        if cfg.name == "cmaes":
            self.es = A.CMA_ES(population_size=pop_size, solution=template)
            self.params = self.es.default_params.replace(std_init=cfg.sigma)
        elif cfg.name == "openes":
            self.es = A.Open_ES(population_size=pop_size, solution=template,
                                optimizer=optax.adam(cfg.learning_rate),
                                std_schedule=optax.constant_schedule(cfg.sigma))
            self.params = self.es.default_params
        elif cfg.name == "snes":
            self.es = A.SNES(population_size=pop_size, solution=template)
            self.params = self.es.default_params.replace(std_init=cfg.sigma)
        else:
            raise ValueError(f"unknown baseline {cfg.name!r}")

    def init(self, X, F, key=None) -> BaselineState:
        X, F = jnp.asarray(X), nan_as_worst(jnp.asarray(F))
        mean = X[jnp.argmin(F @ self.w)]
        es = mean if self.es is None else self.es.init(
            jax.random.key(0) if key is None else key, mean, self.params)
        Xs, Fs, r, cd = survive(X, F, self.pop_size)
        return BaselineState(es, Xs, Fs, r, cd, jnp.int32(0))

    def ask(self, key, state: BaselineState):
        """``(X[N, D], state)``; the strategy's state moves on (as in evosax)."""
        if self.es is None:
            z = jax.random.normal(key, (self.pop_size, self.n_dims))
            return jnp.clip(state.es + self.cfg.sigma * z, self.lo, self.hi), state
        X, es = self.es.ask(key, state.es, self.params)
        return jnp.clip(X, self.lo, self.hi), state._replace(es=es)

    def tell(self, state: BaselineState, X, F, key=None) -> BaselineState:
        """Update the strategy with ``w . F`` and the archive by NSGA-II survival.

        (CMA-ES and the ESs rank their own samples: ``X`` must be what ``ask`` gave.)
        """
        F = nan_as_worst(F)
        fit = F @ self.w
        fit = jnp.where(jnp.isfinite(fit), fit, jnp.finfo(fit.dtype).max)
        if self.es is None:
            es = state.es
        else:
            es, _ = self.es.tell(jax.random.key(0) if key is None else key, X, fit,
                                 state.es, self.params)
        Xs, Fs, r, cd = survive(jnp.concatenate([state.X, X]), jnp.concatenate([state.F, F]),
                                self.pop_size)
        return BaselineState(es, Xs, Fs, r, cd, state.generation + 1)


for _name in BASELINES:
    register_algorithm(_name, BaselineConfig, Baseline)
