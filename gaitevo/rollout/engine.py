"""Population evaluation: ``evaluate(params[pop, n_params], key) -> F[pop, k], diagnostics``.

:func:`make_evaluator` picks a backend:

* ``"mjx"``: the episode of :mod:`gaitevo.rollout.mjx_backend`, vmapped over
  the population and jitted once per population size, with the population
  sharded over every local device (``shard_map`` over a ``("pop",)`` mesh; the
  population is padded to a multiple of the device count). Per-individual
  keys are ``split(key, pop)``. XLA's float results can depend on the batch
  shape, and contact dynamics amplify that; with ``microbatch`` set, every
  device runs the same fixed-size chunks, so 1 and N devices give identical
  numbers.
* ``"native"``: :class:`gaitevo.rollout.native_backend.NativeRunner`.
* ``"auto"``: mjx where JAX sees a GPU, native otherwise.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np

from gaitevo.objectives import EpisodeStats, check_names, objective_matrix, objective_values
from gaitevo.rollout.problem import Problem


def _global(x, sharding):
    """``x`` (the same value in every process) laid out by ``sharding``."""
    if jax.process_count() == 1:
        return jax.device_put(x, sharding)
    if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key):
        data = np.asarray(jax.random.key_data(x))
        arr = jax.make_array_from_callback(data.shape, sharding, lambda i: data[i])
        return jax.random.wrap_key_data(arr)
    x = np.asarray(x)
    return jax.make_array_from_callback(x.shape, sharding, lambda i: x[i])


def pick_backend(backend: str) -> str:
    if backend == "auto":
        return "mjx" if any(d.platform == "gpu" for d in jax.devices()) else "native"
    if backend not in ("mjx", "native"):
        from gaitevo.errors import ConfigError
        raise ConfigError(f"backend must be auto, mjx or native, got {backend!r}")
    return backend


def diagnostics(xp, stats: EpisodeStats, pb: Problem) -> dict:
    """Human-unit figures per individual."""
    return {
        "duration_s": stats.alive_steps * pb.dt,
        "fell": stats.fell,
        "distance_m": stats.distance_m,
        "mean_correction_rad": stats.abs_correction_sum / xp.maximum(stats.alive_steps
                                                                     + stats.fell, 1),
        "energy_j": stats.energy_j,
    }


def simulated_steps(backend: str, steps_run, substeps: int):
    """Physics steps a batch took, from each individual's control steps run
    (``alive_steps + fell``): native steps each one until it falls; mjx steps
    the whole batch (fallen individuals frozen but computed) until its last
    individual falls or the episode ends."""
    steps_run = np.asarray(steps_run)
    if backend == "mjx":
        return int(steps_run.size * steps_run.max(initial=0) * substeps)
    return int(steps_run.sum() * substeps)


@dataclasses.dataclass
class Evaluator:
    """Callable population evaluator; see the module docstring."""

    problem: Problem
    objectives: tuple[str, ...]
    backend: str
    _fn: object = None
    _native: object = None
    microbatch: int | None = None
    n_devices: int | None = None  # None: all local devices
    last_wall_s: float = 0.0
    last_physics_steps: int = 0

    @property
    def n_params(self) -> int:
        return self.problem.n_params

    def stats(self, params, key) -> EpisodeStats:
        pop = params.shape[0]
        t0 = time.perf_counter()
        if self.backend == "mjx":
            out = self._mjx_stats(params, key)
        else:
            if self._native is None or self._native.nsim < pop:
                from gaitevo.rollout.native_backend import NativeRunner
                self._native = NativeRunner(self.problem, pop)
            seed = int(jax.random.randint(key, (), 0, 2**31 - 1))
            out = self._native.run(np.asarray(params), seed=seed)
        self.last_wall_s = time.perf_counter() - t0
        self.last_physics_steps = simulated_steps(self.backend, out.alive_steps + out.fell,
                                                  self.problem.substeps)
        return out

    def _mjx_stats(self, params, key):
        if self._fn is None:
            from gaitevo.rollout.mjx_backend import make_episode
            self._fn = jax.vmap(make_episode(self.problem))
            self._jit = {}
        pop = params.shape[0]
        devices = jax.devices()[: self.n_devices] if self.n_devices else jax.devices()
        nd = len(devices)
        unit = nd * (self.microbatch or 1)
        padded = -(-pop // unit) * unit
        keys = jax.random.split(key, pop)
        params = jnp.asarray(params)
        if padded != pop:
            params = jnp.concatenate([params, jnp.zeros((padded - pop, params.shape[1]),
                                                        params.dtype)])
            keys = jnp.concatenate([keys, jnp.resize(keys, (padded - pop,) + keys.shape[1:])])
        if padded not in self._jit:
            from jax.sharding import Mesh, NamedSharding, PartitionSpec as P
            mesh = Mesh(np.array(devices), ("pop",))
            sh = NamedSharding(mesh, P("pop"))
            local = self._fn
            mb = self.microbatch
            if mb:
                # Fixed-size chunks per device, so the numbers do not depend on
                # how many devices share the population.
                def local(p, k, _f=self._fn):
                    chunks = jax.lax.map(lambda a: _f(*a), (p.reshape(-1, mb, p.shape[-1]),
                                                            k.reshape((-1, mb) + k.shape[1:])))
                    return jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[2:]),
                                                  chunks)
            sm = jax.shard_map(local, mesh=mesh, in_specs=(P("pop"), P("pop")),
                               out_specs=P("pop"), check_vma=False)
            self._jit[padded] = (jax.jit(sm, in_shardings=(sh, sh), out_shardings=sh), sh)
        fn, sh = self._jit[padded]
        out = fn(_global(params, sh), _global(keys, sh))
        if jax.process_count() > 1:  # several processes: each gets the whole result
            from jax.experimental import multihost_utils
            out = multihost_utils.process_allgather(out, tiled=True)
        out = jax.tree_util.tree_map(lambda x: np.asarray(x)[:pop], out)
        return EpisodeStats(*out)

    def __call__(self, params, key):
        """``F[pop, k]`` (minimisation form, finite) and diagnostics (numpy)."""
        st = self.stats(params, key)
        F = objective_matrix(np, st, self.problem.context, self.objectives)
        diag = diagnostics(np, st, self.problem)
        diag.update({f"obj_{k}": v for k, v in
                     objective_values(np, st, self.problem.context, self.objectives).items()})
        return np.asarray(F, np.float32), diag

    @property
    def steps_per_s(self) -> float:
        return self.last_physics_steps / max(self.last_wall_s, 1e-9)


def make_evaluator(problem: Problem, objectives=("duration", "modification"),
                   backend: str = "auto", microbatch: int | None = None) -> Evaluator:
    """``microbatch``: evaluate each device's share in chunks of this many
    individuals (``lax.map`` over ``vmap``), which makes results independent of
    the device count; ``None`` vmaps the whole share at once (fastest)."""
    return Evaluator(problem=problem, objectives=check_names(objectives),
                     backend=pick_backend(backend), microbatch=microbatch)
