r"""Variation and selection operators on real vectors with bounds (pure JAX).

* :func:`sbx_crossover`: simulated binary crossover (Deb & Agrawal 1995) with
  the bounded spread factor of Deb & Beyer; distribution index :math:`\eta_c`.
* :func:`polynomial_mutation`: Deb's bounded polynomial mutation, index
  :math:`\eta_m`, per-gene probability ``p``.
* :func:`gaussian_mutation`: :math:`x + \sigma (hi - lo) z`, clipped.
* :func:`binary_tournament`: pairs drawn at random; lower rank wins, then
  larger crowding distance.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def binary_tournament(key, rank, crowd, n: int):
    """Indices ``int32[n]`` of tournament winners."""
    N = rank.shape[0]
    a, b = jax.random.randint(key, (2, n), 0, N)
    better_a = (rank[a] < rank[b]) | ((rank[a] == rank[b]) & (crowd[a] >= crowd[b]))
    return jnp.where(better_a, a, b)


def sbx_crossover(key, p1, p2, lo, hi, eta: float = 15.0, prob: float = 0.9,
                  gene_prob: float = 0.5):
    """Two children ``[n, D]`` each from parents ``p1, p2 [n, D]``."""
    k1, k2, k3, k4 = jax.random.split(key, 4)
    n, D = p1.shape
    y1, y2 = jnp.minimum(p1, p2), jnp.maximum(p1, p2)
    diff = jnp.maximum(y2 - y1, 1e-14)
    u = jax.random.uniform(k1, (n, D))

    def betaq(beta):
        alpha = 2.0 - beta ** -(eta + 1.0)
        return jnp.where(u <= 1.0 / alpha, (u * alpha) ** (1.0 / (eta + 1.0)),
                         (1.0 / (2.0 - u * alpha)) ** (1.0 / (eta + 1.0)))

    b1 = 1.0 + 2.0 * (y1 - lo) / diff
    b2 = 1.0 + 2.0 * (hi - y2) / diff
    c1 = 0.5 * ((y1 + y2) - betaq(b1) * diff)
    c2 = 0.5 * ((y1 + y2) + betaq(b2) * diff)
    c1, c2 = jnp.clip(c1, lo, hi), jnp.clip(c2, lo, hi)
    swap = jax.random.uniform(k2, (n, D)) < 0.5
    c1, c2 = jnp.where(swap, c2, c1), jnp.where(swap, c1, c2)
    do_gene = (jax.random.uniform(k3, (n, D)) < gene_prob) & (jnp.abs(p1 - p2) > 1e-14)
    do_pair = jax.random.uniform(k4, (n, 1)) < prob
    m = do_gene & do_pair
    return jnp.where(m, c1, p1), jnp.where(m, c2, p2)


def polynomial_mutation(key, x, lo, hi, eta: float = 20.0, prob: float | None = None):
    """Mutated copy of ``x[n, D]``; ``prob`` defaults to ``1 / D``."""
    n, D = x.shape
    prob = 1.0 / D if prob is None else prob
    k1, k2 = jax.random.split(key)
    span = jnp.maximum(hi - lo, 1e-14)
    d1, d2 = (x - lo) / span, (hi - x) / span
    u = jax.random.uniform(k1, (n, D))
    mp = 1.0 / (eta + 1.0)
    left = (2 * u + (1 - 2 * u) * (1 - d1) ** (eta + 1)) ** mp - 1
    right = 1 - (2 * (1 - u) + 2 * (u - 0.5) * (1 - d2) ** (eta + 1)) ** mp
    dq = jnp.where(u < 0.5, left, right)
    y = jnp.clip(x + dq * span, lo, hi)
    return jnp.where(jax.random.uniform(k2, (n, D)) < prob, y, x)


def gaussian_mutation(key, x, lo, hi, sigma: float = 0.05, prob: float = 1.0):
    k1, k2 = jax.random.split(key)
    y = jnp.clip(x + sigma * (hi - lo) * jax.random.normal(k1, x.shape), lo, hi)
    return jnp.where(jax.random.uniform(k2, x.shape) < prob, y, x)
