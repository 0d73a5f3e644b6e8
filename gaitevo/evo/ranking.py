r"""Non-dominated ranking (objectives minimised), pure JAX, fixed shapes.

``a`` dominates ``b`` iff :math:`a_m \le b_m \;\forall m` and
:math:`a_m < b_m` for some ``m``. Rank 0 is the first front. NaN objectives
are treated as :math:`+\infty` (worst). Identical points get the same rank.

Two paths:

* :func:`rank_general` (any number of objectives): fronts are peeled in a
  ``while_loop``; each peel counts, for every point, its dominators among the
  unranked points in row blocks of ``block`` points, so memory is
  ``O(block * N)`` rather than ``O(N^2)``.
* :func:`rank_2d` (two objectives): points sorted by ``(f1, f2)``; a point's
  front is the first front whose members seen so far all have a larger ``f2``
  (binary search over per-front minima), an ``O(N log N)`` scan.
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


@jax.jit
def rank_2d(F):
    """Front index per point for two objectives, ``int32[N]``."""
    F = _clean(jnp.asarray(F))
    N = F.shape[0]
    order = jnp.lexsort((F[:, 1], F[:, 0]))
    Fs = F[order]

    def step(carry, i):
        mins, used, prev_rank = carry  # mins[k]: smallest f2 of front k so far
        f1, f2 = Fs[i, 0], Fs[i, 1]
        j = jnp.maximum(i - 1, 0)
        same = (i > 0) & (Fs[j, 0] == f1) & (Fs[j, 1] == f2)
        # First used front k with mins[k] > f2 (no member dominates the point),
        # else a new front.
        k = jnp.minimum(jnp.searchsorted(mins, f2, side="right"), used).astype(jnp.int32)
        k = jnp.where(same, prev_rank, k)
        mins = mins.at[k].min(f2)
        return (mins, jnp.maximum(used, k + 1), k), k

    init = (jnp.full(N + 1, jnp.inf, F.dtype), jnp.int32(0), jnp.int32(0))
    _, ranks_sorted = jax.lax.scan(step, init, jnp.arange(N))
    return jnp.zeros(N, jnp.int32).at[order].set(ranks_sorted.astype(jnp.int32))


def non_dominated_rank(F, block: int = 1024):
    """Front index (0 = first front) of each row of ``F[N, M]`` (minimised).

    Uses :func:`rank_2d` for two objectives and :func:`rank_general` otherwise.
    """
    F = jnp.asarray(F)
    if F.shape[1] == 2:
        return rank_2d(F)
    return rank_general(F, block=min(block, F.shape[0]))
