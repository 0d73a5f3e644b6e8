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
  is peeled by a single parallel prefix-minimum scan (``O(N)`` work, ``O(log N)``
  depth per front), which suits GPUs far better than a sequential sweep.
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


def _lexmin(a, b):
    """Elementwise lexicographic minimum of ``(f2, f1)`` pairs."""
    take_b = (b[0] < a[0]) | ((b[0] == a[0]) & (b[1] < a[1]))
    return jnp.where(take_b, b[0], a[0]), jnp.where(take_b, b[1], a[1])


@jax.jit
def rank_2d(F):
    """Front index per point for two objectives, ``int32[N]``.

    Sort by ``(f1, f2)`` once; then each front is peeled with one parallel
    prefix scan: among the unranked points, point ``i`` is dominated iff some
    earlier point ``j`` has ``(f2_j, f1_j) <_lex (f2_i, f1_i)`` (an earlier
    point has ``f1_j <= f1_i``; equal ``f2`` dominates only with a smaller
    ``f1``; identical points never dominate each other). ``O(N log N)`` for
    the sort plus ``O(N)`` parallel work per front.
    """
    F = _clean(jnp.asarray(F))
    N = F.shape[0]
    order = jnp.lexsort((F[:, 1], F[:, 0]))
    f1, f2 = F[order, 0], F[order, 1]
    inf = jnp.full((1,), jnp.inf, F.dtype)

    def body(c):
        remaining, rank, k = c
        a2 = jnp.where(remaining, f2, jnp.inf)
        a1 = jnp.where(remaining, f1, jnp.inf)
        m2, m1 = jax.lax.associative_scan(_lexmin, (a2, a1))
        # Exclusive prefix: the best earlier point.
        p2 = jnp.concatenate([inf, m2[:-1]])
        p1 = jnp.concatenate([inf, m1[:-1]])
        dominated = (p2 < f2) | ((p2 == f2) & (p1 < f1))
        front = remaining & ~dominated
        return remaining & ~front, jnp.where(front, k, rank), k + 1

    init = (jnp.ones(N, bool), jnp.full(N, N, jnp.int32), jnp.int32(0))
    _, rank_sorted, _ = jax.lax.while_loop(lambda c: jnp.any(c[0]), body, init)
    return jnp.zeros(N, jnp.int32).at[order].set(rank_sorted)


def non_dominated_rank(F, block: int = 1024):
    """Front index (0 = first front) of each row of ``F[N, M]`` (minimised).

    Uses :func:`rank_2d` for two objectives and :func:`rank_general` otherwise.
    """
    F = jnp.asarray(F)
    if F.shape[1] == 2:
        return rank_2d(F)
    return rank_general(F, block=min(block, F.shape[0]))
