r"""Front quality metrics (objectives minimised), in JAX.

* IGD: :math:`\frac1{|Z|}\sum_{z \in Z} \min_{f} \lVert f - z\rVert`.
* IGD+: as IGD with :math:`d^+(f, z) = \lVert \max(f - z, 0) \rVert`
  (Ishibuchi et al. 2015), weakly Pareto compliant.
* number of fronts: ``max(rank) + 1``.
* spread (Deb's :math:`\Delta` for 2 objectives, without extreme terms):
  :math:`\sum |d_i - \bar d| / ((n-1) \bar d)` over consecutive gaps.
"""

from __future__ import annotations

import jax.numpy as jnp


def igd(F, Z):
    d = jnp.linalg.norm(F[None, :, :] - Z[:, None, :], axis=-1)
    return jnp.mean(jnp.min(d, axis=1))


def igd_plus(F, Z):
    d = jnp.linalg.norm(jnp.maximum(F[None, :, :] - Z[:, None, :], 0), axis=-1)
    return jnp.mean(jnp.min(d, axis=1))


def n_fronts(rank):
    return jnp.max(rank) + 1


def spread_2d(F):
    F = F[jnp.argsort(F[:, 0])]
    gaps = jnp.linalg.norm(F[1:] - F[:-1], axis=1)
    mean = jnp.mean(gaps)
    return jnp.sum(jnp.abs(gaps - mean)) / jnp.maximum((len(gaps)) * mean, 1e-12)
