r"""NSGA-II (Deb et al. 2002) with one ask/tell interface, pure JAX, fixed shapes.

State is a pytree (:class:`NSGA2State`), so a whole run is one ``lax.scan``::

    algo = NSGA2(NSGA2Config(pop_size=64, n_dims=30, lo=0.0, hi=1.0))
    state = algo.init(key, X0, F0)          # X0[N, D], F0[N, M]
    X, state = algo.ask(key, state)        # offspring[N, D]
    state = algo.tell(state, X, F)         # (mu + lambda) survival

Survival sorts the 2N parents and offspring by (rank ascending, crowding
distance descending) and keeps the first N: the last front is truncated by
the crowding *distance values*, keeping its most spread-out points.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gaitevo.evo.crowding import _finite_standins, crowding_2d_sorted, crowding_distance
from gaitevo.evo.operators import (binary_tournament, gaussian_mutation, polynomial_mutation,
                                   sbx_crossover)
from gaitevo.evo.ranking import _clean, non_dominated_rank, rank_2d_sorted, stable_lexsort


@dataclasses.dataclass(frozen=True)
class NSGA2Config:
    """Build-time settings.

    Attributes:
      pop_size: N (even). n_dims: D. lo, hi: box bounds of every gene.
      eta_c, p_crossover: SBX index and per-pair probability.
      eta_m, p_mutation: polynomial mutation index and per-gene probability
        (``None``: 1/D). mutation: ``"polynomial"`` or ``"gaussian"``.
      sigma: Gaussian mutation std as a fraction of ``hi - lo``.
    """

    pop_size: int
    n_dims: int
    lo: float = -1.0
    hi: float = 1.0
    eta_c: float = 15.0
    p_crossover: float = 0.9
    eta_m: float = 20.0
    p_mutation: float | None = None
    mutation: str = "polynomial"
    sigma: float = 0.05


class NSGA2State(NamedTuple):
    X: jax.Array  # float[N, D]
    F: jax.Array  # float[N, M], minimised
    rank: jax.Array  # int32[N]
    crowd: jax.Array  # float[N]
    generation: jax.Array  # int32[]


def survive(X, F, n: int, impl: str = "auto"):
    """Elitist survival: the best ``n`` rows of ``X, F`` by (rank, -crowding),
    ties by index.

    Fronts are ranked only until ``n`` points are ranked. Two objectives:
    in the ranking's own sort order, and crowding reuses it (one more stable sort
    by rank); ``impl`` picks the ranking's peeling (:func:`rank_2d`). The
    returned ranks and distances of the survivors are exact.
    """
    if F.shape[1] != 2:
        rank = non_dominated_rank(F, stop_count=n)
        crowd = crowding_distance(F, rank)
    else:
        Fc = _finite_standins(F)
        order, r = rank_2d_sorted(_clean(F), n, 4, impl)
        o = jnp.argsort(r, stable=True)
        by_rank = order[o]  # (rank, f1, f2, index)
        cd = crowding_2d_sorted(Fc[by_rank], r[o])
        N = F.shape[0]
        rank = jnp.zeros(N, jnp.int32).at[order].set(r)
        crowd = jnp.zeros(N, Fc.dtype).at[by_rank].set(cd)
    order = stable_lexsort((-crowd, rank))[:n]
    return X[order], F[order], rank[order], crowd[order]


class NSGA2:
    def __init__(self, cfg: NSGA2Config):
        if cfg.pop_size % 2:
            raise ValueError("pop_size must be even")
        self.cfg = cfg

    def init(self, X, F, key=None) -> NSGA2State:
        """State from an evaluated first population (``key`` unused; the
        baselines' ``init`` takes one)."""
        X, F = jnp.asarray(X), jnp.where(jnp.isnan(F), jnp.inf, jnp.asarray(F))
        rank = non_dominated_rank(F)
        return NSGA2State(X, F, rank, crowding_distance(F, rank), jnp.int32(0))

    def ask(self, key, state: NSGA2State):
        """``(offspring[N, D], state)``: tournament, SBX, mutation."""
        c = self.cfg
        N = c.pop_size
        kt, kx, km = jax.random.split(key, 3)
        idx = binary_tournament(kt, state.rank, state.crowd, N)
        p = state.X[idx]
        c1, c2 = sbx_crossover(kx, p[: N // 2], p[N // 2:], c.lo, c.hi, c.eta_c, c.p_crossover)
        kids = jnp.concatenate([c1, c2])
        if c.mutation == "gaussian":
            kids = gaussian_mutation(km, kids, c.lo, c.hi, c.sigma,
                                     1.0 if c.p_mutation is None else c.p_mutation)
        else:
            kids = polynomial_mutation(km, kids, c.lo, c.hi, c.eta_m, c.p_mutation)
        return kids, state

    def tell(self, state: NSGA2State, X, F, key=None) -> NSGA2State:
        F = jnp.where(jnp.isnan(F), jnp.inf, F)
        Xa = jnp.concatenate([state.X, X])
        Fa = jnp.concatenate([state.F, F])
        Xs, Fs, r, cd = survive(Xa, Fa, self.cfg.pop_size)
        return NSGA2State(Xs, Fs, r, cd, state.generation + 1)

    def run(self, key, state: NSGA2State, evaluate, generations: int):
        """``generations`` ask/evaluate/tell steps as one ``lax.scan``.

        ``evaluate(X[N, D], key) -> F[N, M]`` must be a JAX function.
        """
        from gaitevo.evo.baselines import _run
        return _run(self, key, state, evaluate, generations)


def pareto_front(state: NSGA2State):
    """Mask of the first front in the population."""
    return state.rank == 0
