r"""Offspring from an evolution strategy, for NSGA-II's selection (``algorithm.es``).

NSGA-II's variation (tournament, SBX, mutation) explores around the whole
front; the front's walking-time end, which a run is waiting for, is one
individual among N. A weighted-sum evolution strategy pushes that end directly
(it follows the gradient of one scalar) but yields one point, not a front. Here the two share each generation: a share ``es_share`` of the
candidates is sampled by an evosax strategy (SNES or CMA-ES) that minimises
:math:`w \cdot F` (duration first: ``es_weights``, default 1 for the first
objective and 0.1 for the rest), the rest comes from NSGA-II's variation, and
NSGA-II's survival selects among parents and all candidates, so the result is
still a Pareto front. The strategy is told only its own samples' fitness, as
evosax expects.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gaitevo.evo.ranking import nan_as_worst

STRATEGIES = ("none", "snes", "cmaes")


class ESOffspring:
    """``n`` candidates a generation from ``cfg.es``, an evosax strategy."""

    def __init__(self, cfg, n: int, n_dims: int, lo: float, hi: float):
        from evosax import algorithms as A
        self.n, self.lo, self.hi, self.weights = n, lo, hi, tuple(cfg.es_weights)
        template = jnp.zeros(n_dims)
        cls = {"snes": A.SNES, "cmaes": A.CMA_ES}[cfg.es]
        self.es = cls(population_size=n, solution=template)
        self.params = self.es.default_params.replace(std_init=cfg.es_sigma)

    def fitness(self, F):
        M = F.shape[-1]
        w = self.weights or (1.0,) + (0.1,) * (M - 1)
        if len(w) != M:
            raise ValueError(f"es_weights: one per objective ({M})")
        fit = nan_as_worst(F) @ jnp.asarray(w, F.dtype)
        return jnp.where(jnp.isfinite(fit), fit, jnp.finfo(fit.dtype).max)

    def init(self, key, X, F):
        """The strategy started at the best controller of the first population."""
        mean = X[jnp.argmin(self.fitness(F))]
        state = self.es.init(key, mean, self.params)
        # evosax's "best so far" starts as NaN, which the checkpoint's NaN check takes
        # for a blow-up (a generation-0 checkpoint could not be restored); the first tell
        # replaces it whatever it holds (every fitness beats best_fitness's +inf)
        state = state.replace(best_solution=jnp.asarray(mean, state.best_solution.dtype))
        # evosax starts some leaves weakly typed (best_fitness, best_solution); ask and
        # tell return them strongly typed, which would compile both a second time.
        return jax.tree.map(lambda x: jnp.asarray(x, x.dtype), state)

    def ask(self, key, state):
        X, state = self.es.ask(key, state, self.params)
        return jnp.clip(X, self.lo, self.hi), state

    def tell(self, key, state, X, F):
        state, _ = self.es.tell(key, X, self.fitness(F), state, self.params)
        return state


def split_keys(key):
    return jax.random.split(key, 2)
