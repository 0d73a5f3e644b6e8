r"""Non-dominated ranking (objectives minimised), pure JAX, fixed shapes.

``a`` dominates ``b`` iff :math:`a_m \le b_m \;\forall m` and
:math:`a_m < b_m` for some ``m``. Rank 0 is the first front. NaN objectives
are treated as :math:`+\infty` (worst). Identical points get the same rank.

Two paths:

* :func:`rank_general` (any number of objectives): fronts are peeled in a
  ``while_loop``; each peel counts, for every point, its dominators among the
  unranked points in row blocks of ``block`` points, so memory is
  ``O(block * N)`` rather than ``O(N^2)``.
* :func:`rank_2d` (two objectives): one sort by ``(f1, f2)``, then each front
  is peeled by a single integer prefix minimum (``O(N)`` work,
  ``O(log N)`` depth per front), which suits GPUs far better than a
  sequential sweep; survival can stop once enough points are ranked.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp


def _clean(F):
    return jnp.where(jnp.isnan(F), jnp.inf, F)


def dominates(a, b):
    """``bool[...]``: ``a[..., M]`` dominates ``b[..., M]``."""
    return jnp.all(a <= b, axis=-1) & jnp.any(a < b, axis=-1)


@functools.partial(jax.jit, static_argnames=("block",))
def rank_general(F, block: int = 1024):
    """Front index per point, ``int32[N]``, for ``F[N, M]``."""
    F = _clean(jnp.asarray(F))
    N = F.shape[0]
    nb = -(-N // block)
    pad = nb * block - N
    Fp = jnp.concatenate([F, jnp.full((pad, F.shape[1]), jnp.inf, F.dtype)]) if pad else F
    blocks = Fp.reshape(nb, block, -1)

    def dominated_by_remaining(remaining):
        rem_p = jnp.concatenate([remaining, jnp.zeros(pad, bool)]) if pad else remaining
        rem_b = rem_p.reshape(nb, block)

        def count(args):
            Fi, ri = args  # dominators: rows i in this block
            d = dominates(Fi[:, None, :], F[None, :, :]) & ri[:, None]
            return jnp.any(d, axis=0)

        return jnp.any(jax.lax.map(count, (blocks, rem_b)), axis=0)

    def cond(c):
        return jnp.any(c[0])

    def body(c):
        remaining, rank, k = c
        front = remaining & ~dominated_by_remaining(remaining)
        return remaining & ~front, jnp.where(front, k, rank), k + 1

    init = (jnp.ones(N, bool), jnp.full(N, N, jnp.int32), jnp.int32(0))
    _, rank, _ = jax.lax.while_loop(cond, body, init)
    return rank


@functools.partial(jax.jit, static_argnames=("stop_count", "unroll"))
def rank_2d(F, stop_count: int | None = None, unroll: int = 4):
    r"""Front index per point for two objectives, ``int32[N]``.

    Sort by :math:`(f_1, f_2)` once; identical points form groups ranked by
    their first member (the *leader*). Give each leader the position
    :math:`v_i` of its :math:`f_2` in a stable sort of :math:`f_2` (so ties in
    :math:`f_2` go by sort position). In the :math:`(f_1, f_2)` order an
    earlier leader :math:`j` dominates a later leader :math:`i` iff
    :math:`f_{2,j} \le f_{2,i}`, i.e. iff :math:`v_j < v_i`. So the next front
    is the set of prefix minima of :math:`v` over the unranked leaders: each
    peel is one ``lax.cummin`` and one comparison, over integers, so ties and
    infinities compare exactly. ``unroll`` peels run per loop iteration (fewer
    loop round trips on a GPU; a peel after the last front changes nothing).

    Args:
      stop_count: stop once at least this many points are ranked; the rest
        get the next front index (enough for survival of ``stop_count``
        points, whose ranks are exact). ``None``: rank every point.
    """
    F = _clean(jnp.asarray(F))
    N = F.shape[0]
    order = jnp.lexsort((F[:, 1], F[:, 0]))
    f1, f2 = F[order, 0], F[order, 1]
    ids = jnp.arange(N, dtype=jnp.int32)
    same = jnp.concatenate([jnp.zeros(1, bool), (f1[1:] == f1[:-1]) & (f2[1:] == f2[:-1])])
    g = jax.lax.cummax(jnp.where(same, 0, ids))  # leader (first index) of each identical group
    v = jnp.zeros(N, jnp.int32).at[jnp.argsort(f2, stable=True)].set(ids)
    size = jnp.zeros(N, jnp.int32).at[g].add(1)  # group size, at the leaders
    stop = N if stop_count is None else min(int(stop_count), N)

    def peel(c):
        remaining, rank, k = c
        m = jax.lax.cummin(jnp.where(remaining, v, N))
        front = remaining & (m == v)
        return remaining & ~front, jnp.where(front, k, rank), k + 1

    def body(c):
        for _ in range(unroll):
            c = peel(c)
        return c

    def cond(c):
        return jnp.sum(jnp.where(c[0], 0, size)) < stop

    init = (~same, jnp.full(N, N, jnp.int32), jnp.int32(0))
    remaining, rank_sorted, k = jax.lax.while_loop(cond, body, init)
    # Unranked leaders (stop_count reached) share the worst index used.
    rank_sorted = jnp.where(remaining, jnp.minimum(rank_sorted, k), rank_sorted)
    return jnp.zeros(N, jnp.int32).at[order].set(rank_sorted[g])


def non_dominated_rank(F, block: int = 1024, stop_count: int | None = None):
    """Front index (0 = first front) of each row of ``F[N, M]`` (minimised).

    Uses :func:`rank_2d` for two objectives and :func:`rank_general` otherwise.
    ``stop_count`` (two objectives): rank only the first fronts holding at
    least that many points, exactly; the others share the next index.
    """
    F = jnp.asarray(F)
    if F.shape[1] == 2:
        return rank_2d(F, stop_count=stop_count)
    return rank_general(F, block=min(block, F.shape[0]))
