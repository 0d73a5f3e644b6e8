r"""NSGA-II (Deb et al. 2002) with one ask/tell interface, pure JAX, fixed shapes.

State is a pytree (:class:`NSGA2State`), so a whole run is one ``lax.scan``::

    algo = NSGA2(NSGA2Config(), pop_size=64, n_dims=30, lo=0.0, hi=1.0)
    state = algo.init(X0, F0)              # X0[N, D], F0[N, M]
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

from gaitevo.evo.base import AlgorithmConfig
from gaitevo.evo.crowding import _finite_standins, crowding_2d_sorted, crowding_distance
from gaitevo.evo.es_offspring import STRATEGIES, ESOffspring
from gaitevo.evo.operators import (binary_tournament, gaussian_mutation, polynomial_mutation,
                                   sbx_crossover)
from gaitevo.evo.ranking import (_clean, nan_as_worst, non_dominated_rank, rank_2d_sorted,
                                 stable_lexsort)
from gaitevo.schema import finite, param, require


MUTATIONS = ("gaussian", "polynomial")


@dataclasses.dataclass(frozen=True)
class NSGA2Config(AlgorithmConfig):
    """NSGA-II settings (config ``algorithm`` with ``name: nsga2``).

    ``islands > 1`` splits the population into that many sub-populations
    evolved side by side in one batch, with the best ``migrants`` of each
    moving to the next every ``migrate_every`` generations
    (:mod:`gaitevo.evo.islands`).
    """

    name: str = param("nsga2", "", "nsga2")
    eta_c: float = param(15.0, "", "SBX crossover distribution index")
    p_crossover: float = param(0.9, "", "probability that a pair is crossed")
    mutation: str = param("gaussian", "", "gaussian or polynomial")
    sigma: float = param(0.02, "", "gaussian mutation std, as a share of the weight range")
    p_mutation: float | None = param(0.1, "", "per-weight mutation probability (null: 1/D)")
    eta_m: float = param(20.0, "", "polynomial mutation distribution index")
    islands: int = param(1, "", "sub-populations evolved side by side (ring migration)")
    migrate_every: int = param(10, "", "generations between migrations")
    migrants: int = param(2, "", "individuals each island sends per migration")
    ranking: str = param("xla", "", "front peeling: xla (portable), or the GPU kernels pallas, "
                         "chain or auto (probed once at start-up; opt-in)")
    es: str = param("none", "", "a share of each generation's candidates from an evolution "
                    "strategy on a duration-first weighted sum: none, snes or cmaes")
    es_share: float = param(0.5, "", "that share (es other than none)")
    es_sigma: float = param(0.1, "", "the strategy's initial step size (weight units)")
    es_weights: tuple[float, ...] = param((), "", "its weights of the objectives in "
                                          "minimisation form (empty: 1, then 0.1 each)")
    reevaluate: bool = param(False, "", "evaluate the parents again each generation, in the "
                             "offspring's worlds, and select on those scores (randomised "
                             "worlds: no parent keeps a lucky score; twice the episodes; "
                             "one population: islands keep their scores)")
    reevaluate_top: int = param(0, "", "with reevaluate: only this many parents, the best by "
                                "rank and crowding (the first front's most spread first); 0: "
                                "every parent")

    def check(self):
        super().check()
        require(self.mutation in MUTATIONS, "mutation", "gaussian or polynomial")
        require(finite(self.p_crossover) and 0 <= self.p_crossover <= 1, "p_crossover",
                "must be in [0, 1]")
        require(self.p_mutation is None or (finite(self.p_mutation) and 0 <= self.p_mutation <= 1),
                "p_mutation", "must be in [0, 1] (or null)")
        require(finite(self.sigma) and 0 < self.sigma <= 10, "sigma", "must be in (0, 10]")
        require(finite(self.eta_c) and 0 <= self.eta_c <= 1e3, "eta_c", "must be in [0, 1000]")
        require(finite(self.eta_m) and 0 <= self.eta_m <= 1e3, "eta_m", "must be in [0, 1000]")
        require(1 <= self.islands <= 4096, "islands", "must be in [1, 4096]")
        require(0 <= self.reevaluate_top <= 10**6, "reevaluate_top", "must be >= 0")
        require(1 <= self.migrate_every <= 10**6, "migrate_every", "must be >= 1")
        require(0 <= self.migrants <= 10**6, "migrants", "must be >= 0")
        require(self.ranking in ("xla", "pallas", "chain", "auto"), "ranking",
                "xla, pallas, chain or auto")
        require(self.es in STRATEGIES, "es", ", ".join(STRATEGIES))
        require(finite(self.es_share) and 0 < self.es_share < 1, "es_share",
                "must be in (0, 1)")
        require(finite(self.es_sigma) and 0 < self.es_sigma <= 10, "es_sigma",
                "must be in (0, 10]")
        require(all(finite(w) for w in self.es_weights), "es_weights", "finite numbers")

    def check_run(self, population: int, objectives) -> None:
        n = population // self.islands
        require(population % self.islands == 0 and n % 2 == 0 and n >= 4, "islands",
                f"must split population {population} into even islands of >= 4")
        require(self.islands == 1 or self.migrants < n // 2, "migrants",
                "must be >= 0 and less than half an island")
        require(not self.es_weights or len(self.es_weights) == len(objectives), "es_weights",
                f"one weight per objective ({len(objectives)}), or none")


class NSGA2State(NamedTuple):
    X: jax.Array  # float[N, D]
    F: jax.Array  # float[N, M], minimised
    rank: jax.Array  # int32[N]
    crowd: jax.Array  # float[N]
    generation: jax.Array  # int32[]
    es: object = None  # the evolution strategy's state (algorithm.es), or None


def survive(X, F, n: int, impl: str = "xla"):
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
    """NSGA-II on ``pop_size`` real vectors of ``n_dims`` in ``[lo, hi]``."""

    def __init__(self, cfg: NSGA2Config, pop_size: int, n_dims: int, lo: float = -1.0,
                 hi: float = 1.0, impl: str | None = None):
        if pop_size % 2:
            raise ValueError("pop_size must be even")
        self.cfg, self.pop_size, self.n_dims, self.lo, self.hi = cfg, pop_size, n_dims, lo, hi
        # The ranking's kernels are probed here, once, outside any trace.
        self.impl = impl if impl is not None else resolve_ranking(cfg.ranking, 2 * pop_size)
        self.n_es = 0 if cfg.es == "none" else 2 * max(1, int(round(cfg.es_share * pop_size / 2)))
        self.es = ESOffspring(cfg, self.n_es, n_dims, lo, hi) if self.n_es else None

    def init(self, X, F, key=None) -> NSGA2State:
        """State from an evaluated first population (``key``: the strategy's, if any)."""
        X, F = jnp.asarray(X), nan_as_worst(jnp.asarray(F))
        rank = non_dominated_rank(F)
        es = None
        if self.n_es:
            es = self.es.init(
                jax.random.key(0) if key is None else key, X, F)
        return NSGA2State(X, F, rank, crowding_distance(F, rank), jnp.int32(0), es)

    def ask(self, key, state: NSGA2State):
        """``(offspring[N, D], state)``: tournament, SBX, mutation (and the
        strategy's samples in the last rows, with ``algorithm.es``)."""
        if self.n_es:
            ka, ke = jax.random.split(key)
            kids, state = self._ask_ga(ka, state, self.pop_size - self.n_es)
            X_es, es = self.es.ask(ke, state.es)
            return jnp.concatenate([kids, X_es]), state._replace(es=es)
        return self._ask_ga(key, state, self.pop_size)

    def _ask_ga(self, key, state: NSGA2State, N: int):
        c = self.cfg
        kt, kx, km = jax.random.split(key, 3)
        idx = binary_tournament(kt, state.rank, state.crowd, N)
        p = state.X[idx]
        c1, c2 = sbx_crossover(kx, p[: N // 2], p[N // 2:], self.lo, self.hi, c.eta_c,
                               c.p_crossover)
        kids = jnp.concatenate([c1, c2])
        if c.mutation == "gaussian":
            kids = gaussian_mutation(km, kids, self.lo, self.hi, c.sigma,
                                     1.0 if c.p_mutation is None else c.p_mutation)
        else:
            kids = polynomial_mutation(km, kids, self.lo, self.hi, c.eta_m, c.p_mutation)
        return kids, state

    def reevaluated(self) -> int:
        """How many parents each generation evaluates again (``algorithm.reevaluate``,
        ``reevaluate_top``): the first rows of the state, which :func:`survive`
        orders by rank and crowding."""
        if not self.cfg.reevaluate:
            return 0
        top = self.cfg.reevaluate_top
        return self.pop_size if top == 0 else min(top, self.pop_size)

    def rescore(self, state: NSGA2State, F) -> NSGA2State:
        """``state`` with its first ``len(F)`` parents' objectives replaced by ``F``
        (evaluated again, ``algorithm.reevaluate``); ``tell`` then selects on them."""
        return state._replace(F=state.F.at[: F.shape[0]].set(nan_as_worst(F)))

    def rescore_rows(self, state: NSGA2State, rows, F) -> NSGA2State:
        """``state`` with the objectives of parents ``rows`` replaced by ``F`` (scored
        again elsewhere: the walker check's worlds), ranked and ordered again as
        :func:`survive` orders a population."""
        Fn = state.F.at[jnp.asarray(rows)].set(nan_as_worst(jnp.asarray(F, state.F.dtype)))
        Xs, Fs, r, cd = survive(state.X, Fn, self.pop_size, self.impl)
        return state._replace(X=Xs, F=Fs, rank=r, crowd=cd)

    def tell(self, state: NSGA2State, X, F, key=None) -> NSGA2State:
        F = nan_as_worst(F)
        es = state.es
        if self.n_es:
            k = jax.random.key(0) if key is None else key
            es = self.es.tell(k, es, X[-self.n_es:], F[-self.n_es:])
        Xa = jnp.concatenate([state.X, X])
        Fa = jnp.concatenate([state.F, F])
        Xs, Fs, r, cd = survive(Xa, Fa, self.pop_size, self.impl)
        return NSGA2State(Xs, Fs, r, cd, state.generation + 1, es)


def resolve_ranking(impl: str, n_points: int) -> str:
    """The peeling NSGA-II uses for a requested ``ranking``: the kernels only
    where they pass their probe (warning otherwise)."""
    if impl == "xla":
        return "xla"
    from gaitevo.evo import ranking_kernels
    got, why = ranking_kernels.resolve(impl, n_points)
    if why is not None and impl != "auto":
        import warnings
        warnings.warn(f"algorithm.ranking: {impl} unavailable ({why}); using xla", stacklevel=2)
    return got


def pareto_front(state: NSGA2State):
    """Mask of the first front in the population."""
    return state.rank == 0
