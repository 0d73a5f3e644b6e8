r"""Island-model NSGA-II: ``I`` sub-populations evolved side by side, one ask/tell.

Why: in NSGA-II the two ends of the front are one individual each, and a
binary tournament draws any one individual about twice per generation,
whatever the population size. So the end of the front that matters most here
(the longest walker) gets about two offspring per generation at ``N = 128``
and at ``N = 4096`` alike, and a larger population alone does not push it
faster. ``I`` islands of ``N / I`` each have ``I`` ends of their own, all
evaluated in the same batch (one rollout of ``N``), and regular migration
spreads the best of each island to the next.

Each generation every island runs plain :class:`~gaitevo.evo.nsga2.NSGA2`
ask/tell on its own ``n = N / I`` (vmapped, so the islands cost one jitted
program). Every ``migrate_every`` generations, island ``i``'s best
``migrants`` (first in its (rank, -crowding) order) replace the worst
``migrants`` of island ``(i + 1) mod I`` (a ring), which is then re-sorted.

The state exposes the whole population like :class:`NSGA2State`:
``X[N, D]``, ``F[N, M]`` and ``rank[N]``, the rank in the union of all
islands (``rank == 0`` is the run's Pareto front), so runners, checkpoints
and exports treat one island and many alike::

    algo = Islands(NSGA2Config(islands=8), pop_size=1024, n_dims=D)
    state = algo.init(X0, F0)            # X0[1024, D]
    X, state = algo.ask(key, state)      # offspring[1024, D]
    state = algo.tell(state, X, F)
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gaitevo.evo.base import register_algorithm
from gaitevo.evo.nsga2 import NSGA2, NSGA2Config, NSGA2State, resolve_ranking, survive
from gaitevo.evo.ranking import non_dominated_rank


def _flat(a):
    """``a[I, n, ...] -> a[I * n, ...]``, island-major."""
    return a.reshape((-1,) + a.shape[2:])


class IslandState(NamedTuple):
    islands: NSGA2State  # every leaf with a leading island axis: X[I, n, D], ...
    rank: jax.Array  # int32[N]: rank in the union of all islands
    generation: jax.Array  # int32[]

    @property
    def X(self):  # noqa: N802 - float[N, D], island-major
        return _flat(self.islands.X)

    @property
    def F(self):  # noqa: N802 - float[N, M], island-major
        return _flat(self.islands.F)


class Islands:
    """See the module docstring. ``pop_size`` is the whole population ``N``;
    it must split into ``cfg.islands`` even sub-populations."""

    def __init__(self, cfg: NSGA2Config, pop_size: int, n_dims: int, lo: float = -1.0,
                 hi: float = 1.0):
        n_islands, migrants = cfg.islands, cfg.migrants
        n, r = divmod(pop_size, n_islands)
        if r or n % 2 or n < 4:
            raise ValueError(f"population {pop_size} does not split into {n_islands} "
                             "even islands of >= 4")
        if not 0 <= migrants < n // 2:
            raise ValueError(f"migrants must be in [0, {n // 2})")
        self.cfg, self.pop_size = cfg, pop_size
        self.n_islands, self.n = n_islands, n
        self.migrate_every, self.migrants = cfg.migrate_every, migrants
        self.impl = resolve_ranking(cfg.ranking, 2 * n)
        self.inner = NSGA2(cfg, n, n_dims, lo, hi, impl=self.impl)

    def _split(self, A):
        return A.reshape((self.n_islands, self.n) + A.shape[1:])

    def _whole(self, islands: NSGA2State, generation) -> IslandState:
        return IslandState(islands, non_dominated_rank(_flat(islands.F)), generation)

    def init(self, X, F, key=None) -> IslandState:
        X, F = jnp.asarray(X), jnp.asarray(F)
        isl = jax.vmap(self.inner.init)(self._split(X), self._split(F))
        return self._whole(isl, jnp.int32(0))

    def ask(self, key, state: IslandState):
        keys = jax.random.split(key, self.n_islands)
        kids, _ = jax.vmap(self.inner.ask)(keys, state.islands)
        return _flat(kids), state

    def migrate(self, islands: NSGA2State) -> NSGA2State:
        """Ring migration: the best ``migrants`` of island ``i`` replace the
        worst of island ``i + 1``; every island is re-sorted (survival of its
        ``n`` rows, which only re-ranks them)."""
        k = self.migrants
        X, F = islands.X, islands.F
        X = X.at[:, -k:].set(jnp.roll(X[:, :k], 1, axis=0))
        F = F.at[:, -k:].set(jnp.roll(F[:, :k], 1, axis=0))
        Xs, Fs, r, cd = jax.vmap(lambda x, f: survive(x, f, self.n, self.impl))(X, F)
        return NSGA2State(Xs, Fs, r, cd, islands.generation, islands.es)

    def tell(self, state: IslandState, X, F, key=None) -> IslandState:
        isl = jax.vmap(self.inner.tell)(state.islands, self._split(X), self._split(F))
        g = state.generation + 1
        if self.migrants and self.n_islands > 1:
            isl = jax.lax.cond(g % self.migrate_every == 0, self.migrate, lambda s: s, isl)
        return self._whole(isl, g)


def make_nsga2(cfg: NSGA2Config, pop_size: int, n_dims: int, lo: float, hi: float):
    """The ``nsga2`` algorithm: NSGA-II, or its island model when ``cfg.islands > 1``
    (registered here, above both, so neither module needs the other's name)."""
    if cfg.islands > 1:
        return Islands(cfg, pop_size, n_dims, lo, hi)
    return NSGA2(cfg, pop_size, n_dims, lo, hi)


register_algorithm("nsga2", NSGA2Config, make_nsga2)
