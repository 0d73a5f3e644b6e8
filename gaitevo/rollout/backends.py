"""The backend registry: a name -> the class that runs a batch of episodes.

A backend is a class ``(problem, microbatch, n_devices)`` with
``episodes(X, keys, horizon, scale, member=None, on_step=None)``, ``physics_steps(xp,
steps_run, substeps)``, ``episode_bytes()``, ``auto_solver()`` (what
``physics.solver: auto`` means there) and flags: ``compiles_per_shape``
(a new batch shape costs a compile, so callers keep shapes fixed),
``multi_process`` (it splits a batch over ``jax.distributed`` processes) and,
optionally, ``wide_batches_are_cheap`` (a smaller batch is padded to a compiled size);
:func:`register_backend` adds one, and
``backend: NAME`` then selects it in any config.
"""

from __future__ import annotations

import importlib

import jax
import jax.numpy as jnp

#: Backend name -> ``"module:Class"`` (imported when first used: MJX is heavy).
BACKENDS = {"mjx": "gaitevo.rollout.mjx_backend:MjxBackend",
            "native": "gaitevo.rollout.native_backend:NativeBackend"}
BACKEND_CHOICES = ("auto", *BACKENDS)


def register_backend(name: str, target: str) -> None:
    """Make ``backend: name`` run on the class ``target`` (``"module:Class"``)."""
    BACKENDS[name] = target


def pick_backend(backend: str) -> str:
    """The backend ``backend`` names (``auto``: mjx where JAX sees a GPU, else native)."""
    if backend == "auto":
        return "mjx" if any(d.platform == "gpu" for d in jax.devices()) else "native"
    if backend not in BACKENDS:
        from gaitevo.errors import ConfigError
        raise ConfigError(f"backend must be one of {', '.join(BACKEND_CHOICES)}, "
                          f"got {backend!r}")
    return backend


def backend_class(name: str):
    """The class that runs backend ``name`` (``auto`` resolved)."""
    module, cls = BACKENDS[pick_backend(name)].split(":")
    return getattr(importlib.import_module(module), cls)


def auto_solver(name: str | None) -> str | None:
    """What ``physics.solver: auto`` means on backend ``name`` (None: not known)."""
    return None if name is None else backend_class(name).auto_solver()


def pad_batch(batch: tuple, E: int) -> tuple:
    """An episode batch ``(X, keys, horizon, scale[, member])`` of at most ``E``
    episodes padded to ``E``: zero weights in the first key's world, a horizon of
    one control step (a padding lane never holds the batch back), no perturbation,
    member 0. Callers drop the padding's stats."""
    X, keys, horizon, scale, *member = batch
    more = E - X.shape[0]
    if more <= 0:
        return batch
    out = (jnp.concatenate([X, jnp.zeros((more, X.shape[1]), X.dtype)]),
           jnp.concatenate([keys, jnp.repeat(keys[:1], more, axis=0)]),
           jnp.concatenate([horizon, jnp.ones(more, horizon.dtype)]),
           jnp.concatenate([scale, jnp.zeros((more,) + scale.shape[1:], scale.dtype)]))
    if member and member[0] is not None:
        out += (jnp.concatenate([member[0], jnp.zeros(more, member[0].dtype)]),)
    return out
