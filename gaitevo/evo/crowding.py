r"""Crowding distance within fronts (Deb et al. 2002), pure JAX.

For each objective :math:`m`, points of one front sorted by :math:`f_m`
get :math:`\sum_m (f_m^{next} - f_m^{prev}) / (f_m^{max} - f_m^{min})`;
the two boundary points of every objective get :math:`+\infty`, so fronts of
one or two points are all infinite. An objective with zero range within a
front adds nothing (but its boundaries are still infinite). Ties are
symmetric inside a front: points with equal :math:`f_m` all take the gap
between the nearest *distinct* values below and above them; at a front's end
only the extreme point in sort order is infinite. Exact duplicates (equal in
every objective) keep one copy's distance and give the others 0, so the
truncation of the last front spends no slots on repeats. On distinct points this is pymoo's
``calc_crowding_distance`` times :math:`M` (pymoo averages over objectives,
and gives a one-point front 0 where Deb's rule gives infinity).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gaitevo.evo.ranking import nan_as_worst


def _finite_standins(F):
    """``F`` with NaN as ``+inf`` and infinities clipped to finite stand-ins
    beyond every finite value, so that no gap is ``inf - inf``."""
    F = nan_as_worst(jnp.asarray(F))
    big = jnp.where(jnp.isfinite(F), jnp.abs(F), 0).max() + 1.0
    return jnp.clip(F, -big, big)


@jax.jit
def crowding_distance(F, rank):
    """``float[N]`` crowding distance of ``F[N, M]`` within the fronts ``rank[N]``."""
    Fc = _finite_standins(F)
    N, M = Fc.shape
    dist = jnp.zeros(N, Fc.dtype)
    for m in range(M):
        # Ties in f_m broken by the other objectives, so no input order leaks in.
        others = tuple(Fc[:, k] for k in range(M) if k != m)
        order = jnp.lexsort(others + (Fc[:, m], rank))
        r = rank[order]
        f = Fc[order, m]
        first = jnp.concatenate([jnp.array([True]), r[1:] != r[:-1]])
        last = jnp.concatenate([r[1:] != r[:-1], jnp.array([True])])
        lo = jax.ops.segment_min(f, r, num_segments=N)[r]
        hi = jax.ops.segment_max(f, r, num_segments=N)[r]
        span = hi - lo
        idx = jnp.arange(N)
        run_start = first | jnp.concatenate([jnp.array([True]), f[1:] != f[:-1]])
        run_end = last | jnp.concatenate([f[1:] != f[:-1], jnp.array([True])])
        a = jax.lax.cummax(jnp.where(run_start, idx, 0))  # first index of my tie run
        b = jax.lax.cummin(jnp.where(run_end, idx, N - 1), reverse=True)  # last index
        # Nearest distinct values below and above the tie run (itself at a front end).
        prev = jnp.where(first[a], f, f[jnp.maximum(a - 1, 0)])
        nxt = jnp.where(last[b], f, f[jnp.minimum(b + 1, N - 1)])
        gap = jnp.where(span > 0, (nxt - prev) / jnp.where(span > 0, span, 1.0), 0.0)
        d = jnp.where(first | last, jnp.inf, gap)
        dist = dist.at[order].add(d)
    # Exact duplicates within a front: the first copy keeps the distance, the
    # others get 0, so truncation spends no slots on repeats.
    keys = [Fc[:, m] for m in reversed(range(M))] + [rank]
    order = jnp.lexsort(tuple(keys))
    Fs, rs = Fc[order], rank[order]
    dup = jnp.concatenate([jnp.array([False]),
                           jnp.all(Fs[1:] == Fs[:-1], axis=1) & (rs[1:] == rs[:-1])])
    return dist.at[order].set(jnp.where(dup, 0.0, dist[order]))


def crowding_2d_sorted(Fc, r):
    r"""Crowding distance for two objectives, of points already sorted by
    ``(rank, f1, f2, index)`` (``Fc`` from :func:`_finite_standins`), where
    ``r`` are true non-dominated fronts: the values of
    :func:`crowding_distance`, from one sort instead of three (survival).

    Inside a front of two objectives, distinct points have distinct :math:`f_1`
    and :math:`f_2`, :math:`f_2` falling as :math:`f_1` rises, and equal values
    mean identical points. So in this order each distinct point's neighbours
    in both objectives are the previous and next distinct points: its distance
    is :math:`(f_1^{next} - f_1^{prev}) / \mathrm{span}_1 +
    (f_2^{prev} - f_2^{next}) / \mathrm{span}_2`, infinite at the front's
    two ends; repeated copies get 0.
    """
    N = r.shape[0]
    a, b = Fc[:, 0], Fc[:, 1]
    idx = jnp.arange(N)
    first = jnp.concatenate([jnp.array([True]), r[1:] != r[:-1]])
    last = jnp.concatenate([r[1:] != r[:-1], jnp.array([True])])
    dup = ~first & jnp.concatenate([jnp.array([False]), (a[1:] == a[:-1]) & (b[1:] == b[:-1])])
    lead = ~dup
    lo_i = jax.lax.cummax(jnp.where(first, idx, 0))  # front's first index
    hi_i = jax.lax.cummin(jnp.where(last, idx, N - 1), reverse=True)  # front's last index
    prev_lead = jax.lax.cummax(jnp.where(lead, idx, 0))  # leader of my run
    prev_i = jnp.concatenate([jnp.zeros(1, idx.dtype), prev_lead[:-1]])  # previous leader
    next_i = jax.lax.cummin(jnp.where(lead, idx, N), reverse=True)
    next_i = jnp.concatenate([next_i[1:], jnp.full(1, N, idx.dtype)])  # next leader
    end = (next_i > hi_i)  # no distinct point after me in my front
    nx = jnp.minimum(next_i, N - 1)
    span1 = a[hi_i] - a[lo_i]
    span2 = b[lo_i] - b[hi_i]

    def gap(num, span):
        return jnp.where(span > 0, num / jnp.where(span > 0, span, 1.0), 0.0)

    d = gap(a[nx] - a[prev_i], span1) + gap(b[prev_i] - b[nx], span2)
    d = jnp.where(first | end, jnp.inf, d)
    return jnp.where(lead, d, 0.0)
