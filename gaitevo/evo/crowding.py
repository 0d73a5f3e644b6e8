r"""Crowding distance within fronts (Deb et al. 2002), pure JAX.

For each objective :math:`m`, points of one front sorted by :math:`f_m`
get :math:`\sum_m (f_m^{next} - f_m^{prev}) / (f_m^{max} - f_m^{min})`;
the two boundary points of every objective get :math:`+\infty`, so fronts of
one or two points are all infinite. An objective with zero range within a
front adds nothing (but its boundaries are still infinite). Duplicates sit
next to each other in the sort and so share their neighbours' gap.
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
        order = jnp.lexsort((Fc[:, m], rank))
        r = rank[order]
        f = Fc[order, m]
        first = jnp.concatenate([jnp.array([True]), r[1:] != r[:-1]])
        last = jnp.concatenate([r[1:] != r[:-1], jnp.array([True])])
        lo = jax.ops.segment_min(f, r, num_segments=N)[r]
        hi = jax.ops.segment_max(f, r, num_segments=N)[r]
        span = hi - lo
        prev = jnp.concatenate([f[:1], f[:-1]])
        nxt = jnp.concatenate([f[1:], f[-1:]])
        gap = jnp.where(span > 0, (nxt - prev) / jnp.where(span > 0, span, 1.0), 0.0)
        d = jnp.where(first | last, jnp.inf, gap)
        dist = dist.at[order].add(d)
    return dist
