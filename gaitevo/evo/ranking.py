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

Everything here is portable XLA. GPU kernels for the peeling (one Pallas/Triton
program, or a chain of them) are an explicit option: ``impl="pallas"`` or
``"chain"``, from :mod:`gaitevo.evo.ranking_kernels`, which registers them in
:data:`KERNELS` when imported.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp


def nan_as_worst(F):
    """``F`` with NaN objectives (a blown-up episode) as the worst, ``+inf``: every
    ranking, crowding and fitness of :mod:`gaitevo.evo` reads objectives through it."""
    return jnp.where(jnp.isnan(F), jnp.inf, F)


def _clean(F):
    """NaN as ``+inf``; ``-0.0`` as ``0.0`` (a radix sort would order them apart)."""
    F = nan_as_worst(F)
    return jnp.where(F == 0, jnp.zeros_like(F), F)


def _sortable(x):
    """Integers in the order of ``x`` (floats: their bits, negatives flipped, so
    ``-0.0`` and ``0.0`` map alike; NaN must be gone). Sorting integers lets
    XLA:GPU use a radix sort; a float sort's comparator does not qualify."""
    if not jnp.issubdtype(x.dtype, jnp.floating):
        return x
    it = jnp.int64 if x.dtype == jnp.float64 else jnp.int32
    b = jax.lax.bitcast_convert_type(jnp.where(x == 0, jnp.zeros_like(x), x), it)
    return jnp.where(b < 0, b ^ jnp.iinfo(it).max, b)


def stable_lexsort(keys):
    """``jnp.lexsort(keys)`` (last key primary, ties by index; no NaN) as a
    chain of stable single-key integer argsorts (radix sorts on a GPU)."""
    order = jnp.arange(keys[0].shape[0], dtype=jnp.int32)
    for k in keys:
        order = order[jnp.argsort(_sortable(k)[order], stable=True)]
    return order


def dominates(a, b):
    """``bool[...]``: ``a[..., M]`` dominates ``b[..., M]``."""
    return jnp.all(a <= b, axis=-1) & jnp.any(a < b, axis=-1)


@functools.partial(jax.jit, static_argnames=("block", "stop_count"))
def rank_general(F, block: int = 1024, stop_count: int | None = None):
    """Front index per point, ``int32[N]``, for ``F[N, M]``; with
    ``stop_count``, fronts are peeled only until that many points are ranked
    and the rest get the next index (as in :func:`rank_2d`)."""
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

    stop = N if stop_count is None else min(int(stop_count), N)

    def cond(c):
        return jnp.sum(~c[0]) < stop

    def body(c):
        remaining, rank, k = c
        front = remaining & ~dominated_by_remaining(remaining)
        return remaining & ~front, jnp.where(front, k, rank), k + 1

    init = (jnp.ones(N, bool), jnp.full(N, N, jnp.int32), jnp.int32(0))
    remaining, rank, k = jax.lax.while_loop(cond, body, init)
    return jnp.where(remaining, k, rank)


def _next_front(remaining, v, big: int):
    """The next front: the unranked leaders whose ``v`` is a prefix minimum."""
    return remaining & (jax.lax.cummin(jnp.where(remaining, v, big), axis=0) == v)


def _peel_xla(v, size, stop: int, unroll: int):
    """Fronts of the leaders (``size > 0``) by prefix minima of ``v``, in a
    ``while_loop`` of ``unroll`` peels per trip, until ``stop`` points are ranked."""
    N = v.shape[0]

    def peel(c):
        remaining, rank, k = c
        front = _next_front(remaining, v, N)
        return remaining & ~front, jnp.where(front, k, rank), k + 1

    def body(c):
        for _ in range(unroll):
            c = peel(c)
        return c

    def cond(c):
        return jnp.sum(jnp.where(c[0], 0, size)) < stop

    init = (size > 0, jnp.full(N, N, jnp.int32), jnp.int32(0))
    remaining, rank, k = jax.lax.while_loop(cond, body, init)
    return jnp.where(remaining, jnp.minimum(rank, k), rank)


IMPLS = ("xla", "pallas", "chain")

#: Peelings other than XLA's: ``impl -> peel(v, size, stop)``, filled by
#: :mod:`gaitevo.evo.ranking_kernels` when it is imported (it builds on this
#: module, so this one never imports it).
KERNELS: dict = {}


def _check_impl(impl: str) -> None:
    if impl not in IMPLS:
        raise ValueError(f"unknown ranking impl {impl!r} (one of {', '.join(IMPLS)}; 'auto' is "
                         "resolved once by gaitevo.evo.ranking_kernels.resolve)")
    if impl != "xla" and impl not in KERNELS:
        raise ValueError(f"ranking impl {impl!r}: import gaitevo.evo.ranking_kernels first "
                         "(algorithm.ranking does)")


@functools.partial(jax.jit, static_argnames=("stop_count", "unroll", "impl"))
def rank_2d(F, stop_count: int | None = None, unroll: int = 4, impl: str = "xla"):
    r"""Front index per point for two objectives, ``int32[N]``.

    Sort by :math:`(f_1, f_2)` once; identical points form groups ranked by
    their first member (the *leader*). Give each leader the position
    :math:`v_i` of its :math:`f_2` in a stable sort of :math:`f_2` (so ties in
    :math:`f_2` go by sort position). In the :math:`(f_1, f_2)` order an
    earlier leader :math:`j` dominates a later leader :math:`i` iff
    :math:`f_{2,j} \le f_{2,i}`, i.e. iff :math:`v_j < v_i`. So the next front
    is the set of prefix minima of :math:`v` over the unranked leaders: each
    peel is one prefix minimum and one comparison, over integers, so ties and
    infinities compare exactly.

    Args:
      stop_count: stop once at least this many points are ranked; the rest
        get the next front index (enough for survival of ``stop_count``
        points, whose ranks are exact). ``None``: rank every point.
      unroll: peels per ``while_loop`` trip in the XLA paths (fewer loop round
        trips on a GPU; a peel after the last front changes nothing).
      impl: ``"xla"`` (``lax.cummin`` per peel, the default, portable);
        ``"pallas"`` or ``"chain"``: the GPU kernels of
        :mod:`gaitevo.evo.ranking_kernels` (interpreted off a GPU, for tests).
    """
    order, rank_sorted = rank_2d_sorted(_clean(jnp.asarray(F)), stop_count, unroll, impl)
    return jnp.zeros(F.shape[0], jnp.int32).at[order].set(rank_sorted)


def peel_inputs(F):
    """What the peeling needs from a cleaned ``F[N, 2]``: ``order`` (sorting by
    ``(f1, f2, index)``), and in that order ``g`` (each point's leader),
    ``v`` (the stable f2 position) and ``size`` (group sizes, at the leaders)."""
    N = F.shape[0]
    order = stable_lexsort((F[:, 1], F[:, 0]))
    f1, f2 = F[order, 0], F[order, 1]
    ids = jnp.arange(N, dtype=jnp.int32)
    same = jnp.concatenate([jnp.zeros(1, bool), (f1[1:] == f1[:-1]) & (f2[1:] == f2[:-1])])
    g = jax.lax.cummax(jnp.where(same, 0, ids))  # leader (first index) of each identical group
    v = jnp.zeros(N, jnp.int32).at[jnp.argsort(_sortable(f2), stable=True)].set(ids)
    size = jnp.zeros(N, jnp.int32).at[g].add(1)
    return order, g, v, size


def rank_2d_sorted(F, stop_count, unroll, impl):
    """:func:`rank_2d` of a cleaned ``F[N, 2]`` in its sort order:
    ``(order, rank[order])``, ``order`` sorting by ``(f1, f2, index)``."""
    N = F.shape[0]
    order, g, v, size = peel_inputs(F)
    stop = N if stop_count is None else min(int(stop_count), N)
    return order, peel(v, size, stop, impl, unroll)[g]


def peel(v, size, stop: int, impl: str = "xla", unroll: int = 4):
    """Fronts of the leaders from :func:`peel_inputs`' ``v`` and ``size``, until
    ``stop`` points are ranked, by the peeling ``impl`` (see :func:`rank_2d`)."""
    _check_impl(impl)
    if impl == "xla":
        return _peel_xla(v, size, stop, unroll)
    return KERNELS[impl](v, size, stop)


def non_dominated_rank(F, block: int = 1024, stop_count: int | None = None, impl: str = "xla"):
    """Front index (0 = first front) of each row of ``F[N, M]`` (minimised).

    Uses :func:`rank_2d` for two objectives and :func:`rank_general` otherwise.
    ``stop_count``: rank only the first fronts holding at least that many
    points, exactly; the others share the next index.
    """
    F = jnp.asarray(F)
    if F.shape[1] == 2:
        return rank_2d(F, stop_count=stop_count, impl=impl)
    return rank_general(F, block=min(block, F.shape[0]), stop_count=stop_count)
