r"""Exact hypervolume (objectives minimised) in JAX, for two and three objectives.

:math:`HV(F; r) = \lambda\left(\bigcup_{f \in F,\, f < r} [f, r]\right)`.
Points not strictly better than ``r`` in every objective contribute nothing.

* 2-D: sort by :math:`f_1`; sweep keeping the running minimum of :math:`f_2`:
  :math:`\sum_i (f_1^{(i+1)} - f_1^{(i)}) (r_2 - \min_{j \le i} f_2^{(j)})`.
* 3-D: slice along :math:`f_3`: between consecutive distinct :math:`f_3`
  levels the covered area is the 2-D hypervolume of the points at or below the
  slice, :math:`O(N^2 \log N)`, exact.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def _hv2d_masked(F, ref, mask):
    x = jnp.where(mask, F[:, 0], ref[0])
    y = jnp.where(mask, F[:, 1], ref[1])
    order = jnp.argsort(x)
    x, y = x[order], y[order]
    ymin = jax.lax.cummin(y)
    width = jnp.concatenate([x[1:], ref[:1]]) - x
    return jnp.sum(jnp.maximum(width, 0) * jnp.maximum(ref[1] - ymin, 0))


@jax.jit
def hypervolume_2d(F, ref):
    F, ref = jnp.asarray(F), jnp.asarray(ref, F.dtype)
    ok = jnp.all(F < ref, axis=1) & jnp.all(jnp.isfinite(F), axis=1)
    return _hv2d_masked(F, ref, ok)


@jax.jit
def hypervolume_3d(F, ref):
    F, ref = jnp.asarray(F), jnp.asarray(ref, F.dtype)
    ok = jnp.all(F < ref, axis=1) & jnp.all(jnp.isfinite(F), axis=1)
    z = jnp.where(ok, F[:, 2], ref[2])
    zs = jnp.sort(z)
    nxt = jnp.concatenate([zs[1:], ref[2:3]])

    def slab(i):
        active = ok & (z <= zs[i])
        return _hv2d_masked(F[:, :2], ref[:2], active) * (nxt[i] - zs[i])

    return jnp.sum(jax.lax.map(slab, jnp.arange(F.shape[0])))


def hypervolume(F, ref):
    """Exact hypervolume of ``F[N, M]`` (M = 2 or 3) against ``ref[M]``."""
    F = jnp.asarray(F)
    if F.shape[1] == 2:
        return hypervolume_2d(F, ref)
    if F.shape[1] == 3:
        return hypervolume_3d(F, ref)
    raise ValueError("hypervolume: 2 or 3 objectives")
