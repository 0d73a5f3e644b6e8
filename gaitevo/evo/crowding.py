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


@jax.jit
def crowding_distance(F, rank):
    """``float[N]`` crowding distance of ``F[N, M]`` within the fronts ``rank[N]``."""
    F = jnp.where(jnp.isnan(F), jnp.inf, jnp.asarray(F))
    N, M = F.shape
    # Finite stand-ins so that infinite objectives do not give inf - inf.
    finite = jnp.isfinite(F)
    big = jnp.where(finite, jnp.abs(F), 0).max() + 1.0
    Fc = jnp.clip(F, -big, big)
    dist = jnp.zeros(N, F.dtype)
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
