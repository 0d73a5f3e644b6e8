r"""Population evaluation: ``evaluate(X[N, P], key) -> stats[N, K]``.

Each controller is scored on ``K = episode.trials`` episodes. Their worlds
come from ``K`` trial keys ``split(key, K)`` shared by every controller
(common random numbers: within a generation all controllers face the same K
pushes, noises and physics draws, so selection compares like with like). The
batch of :math:`N K` episodes runs as one (:meth:`Evaluator.episodes`, the
same for any batch: a sweep concatenates its members' batches, each with its
own keys):

* ``"mjx"``: the episode of :mod:`gaitevo.rollout.mjx_backend`, vmapped, the
  batch split over every local device: each device runs the same jitted
  single-device program on its share (padded to a multiple of the device
  count). With ``microbatch`` set, each device runs its share in chunks of
  that many episodes, in a loop whose length XLA cannot see, so a chunk's code,
  and its floating-point results, are the same on 1 device and on 8. (An SPMD
  program over several devices, ``shard_map`` or ``pmap``, is compiled
  differently from the 1-device one, and contact dynamics amplify the last-bit
  differences.)
* ``"native"``: :class:`gaitevo.rollout.native_backend.NativeRunner` on host
  threads, with the episodes' draws (:func:`gaitevo.rollout.perturb.draw`) as
  arrays; statistics in float64.
* ``"auto"``: mjx where JAX sees a GPU, native otherwise.

The result is a deterministic function of its inputs on either backend; the
runner's generation step (:mod:`gaitevo.runner.loop`) is a jitted ask, this,
and a jitted tell.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np

from gaitevo.objectives import EpisodeStats, check_names, objective_matrix, objective_values
from gaitevo.rollout import perturb as P
from gaitevo.rollout.problem import Problem

BACKENDS = ("auto", "mjx", "native")


def pick_backend(backend: str) -> str:
    if backend == "auto":
        return "mjx" if any(d.platform == "gpu" for d in jax.devices()) else "native"
    if backend not in ("mjx", "native"):
        from gaitevo.errors import ConfigError
        raise ConfigError(f"backend must be auto, mjx or native, got {backend!r}")
    return backend


def diagnostics(xp, stats: EpisodeStats, pb: Problem) -> dict:
    """Human-unit figures per episode."""
    return {
        "duration_s": stats.alive_steps * pb.dt,
        "fell": stats.fell,
        "distance_m": stats.distance_m,
        "lateral_m": stats.lateral_m,
        "heading_deg": stats.heading_rad * (180 / np.pi),
        "mean_correction_rad": stats.sums["abs_correction_sum"] / xp.maximum(
            stats.alive_steps + stats.fell, 1),
        "energy_j": stats.sums["energy_j"],
    }


def simulated_steps(backend: str, steps_run, substeps: int) -> int:
    """Physics steps a batch took, from each episode's control steps run
    (``alive_steps + fell``): native steps each one until it stops; mjx steps
    the whole batch (stopped episodes frozen but computed) until its last one stops."""
    steps_run = np.asarray(steps_run)
    if backend == "mjx":
        return int(steps_run.size * steps_run.max(initial=0) * substeps)
    return int(steps_run.sum() * substeps)


def trial_keys(key, trials: int):
    """The generation's ``trials`` world keys, shared by every controller."""
    return jax.random.split(key, trials)


def episode_keys(key, n: int, trials: int):
    """Keys of the ``n * trials`` episodes of ``n`` controllers, controller-major:
    episode ``i * trials + k`` is controller ``i`` in world ``k``."""
    return trial_keys(key, trials)[jnp.arange(n * trials) % trials]


def _chunked(fn, mb: int, args):
    """``fn`` over ``args`` (leading axis ``n * mb``) in chunks of ``mb``, in a loop
    whose trip count XLA cannot see: the chunk's code is then the same whether a
    device runs one chunk or many, and so are its floating-point results (a loop
    of known length one is inlined, and fused differently, by XLA)."""
    n = jax.tree_util.tree_leaves(args)[0].shape[0] // mb
    first = jax.tree_util.tree_leaves(args)[2]  # the horizons: any value will do
    trips = jnp.where(first[0] > -2**30, n, n + 1)  # n, but not a constant
    shaped = jax.eval_shape(fn, *jax.tree_util.tree_map(lambda v: v[:mb], args))
    out = jax.tree_util.tree_map(lambda a: jnp.zeros((n * mb,) + a.shape[1:], a.dtype), shaped)

    def body(i, out):
        part = jax.tree_util.tree_map(lambda v: jax.lax.dynamic_slice_in_dim(v, i * mb, mb),
                                      args)
        res = fn(*part)
        return jax.tree_util.tree_map(
            lambda o, r: jax.lax.dynamic_update_slice_in_dim(o, r, i * mb, 0), out, res)

    return jax.lax.fori_loop(0, trips, body, out)


@dataclasses.dataclass
class Evaluator:
    """See the module docstring."""

    problem: Problem
    objectives: tuple[str, ...]
    backend: str
    microbatch: int | None = None
    n_devices: int | None = None  # None: all local devices
    last_wall_s: float = 0.0
    last_physics_steps: int = 0
    _native: object = None
    _episode: object = None

    def __post_init__(self):
        if self.backend == "mjx":  # built here, outside any trace (it puts the model)
            from gaitevo.rollout.mjx_backend import make_episode
            self._episode = jax.vmap(make_episode(self.problem))
        self._draws = jax.jit(self.draws)
        self._local = jax.jit(self._local_episodes)

    @property
    def trials(self) -> int:
        return self.problem.episode.trials

    # ------------------------------------------------------------- episodes
    def draws(self, keys, scale):
        pb = self.problem
        sizes = (len(pb.layout.qpos_joint), pb.model.nbody, pb.model.nu, pb.episode_s)
        return jax.vmap(lambda k, s: P.draw(k, pb.episode.perturb, *sizes, scale=s))(keys, scale)

    def host_draws(self, keys, scale) -> P.Draw:
        """The native backend's draws of episodes ``keys[E]``: without any
        perturbation (:func:`gaitevo.rollout.perturb.is_neutral`) the constant
        ones, with nothing to compile; else the jitted :meth:`draws`."""
        pb = self.problem
        if P.is_neutral(pb.episode.perturb):
            return P.neutral_draws(pb.episode.perturb, len(keys), len(pb.layout.qpos_joint),
                                   pb.model.nbody, pb.model.nu, pb.episode_s)
        return self._draws(keys, jnp.asarray(scale, jnp.float32))

    def obs_noise(self, draws: P.Draw):
        """``float[E, T, n_obs]`` scaled sensor noise (native backend), or None."""
        pb = self.problem
        if pb.episode.perturb.sensor_noise <= 0:
            return None
        t = jnp.arange(pb.n_steps)
        one = jax.vmap(lambda k: jax.vmap(lambda tt: P.obs_noise(k, tt, pb.n_obs))(t))
        return one(draws.k_obs) * draws.obs_scale[:, None, None]

    def episodes(self, X, keys, horizon, scale) -> EpisodeStats:
        """Stats ``[E]`` of episodes ``X[E, P]`` in worlds ``keys[E]``, each at most
        ``horizon[E]`` control steps, perturbations times ``scale[E]``: device
        arrays (mjx) or numpy (native)."""
        t0 = time.perf_counter()
        if self.backend == "mjx":
            st = self._on_devices(X, keys, horizon, scale)
        else:
            draws = self.host_draws(keys, scale)
            noise = self.obs_noise(draws)
            st = self.run_native(np.asarray(X), draws, np.asarray(horizon),
                                 None if noise is None else np.asarray(noise))
        self.last_wall_s = time.perf_counter() - t0
        return st

    def evaluate(self, X, key, horizon=None, scale=1.0) -> EpisodeStats:
        """Stats ``[N, K]`` of controllers ``X[N, P]``, K trials each."""
        N, K = X.shape[0], self.trials
        keys = episode_keys(key, N, K)
        h = jnp.full(N * K, self.problem.n_steps if horizon is None else horizon, jnp.int32)
        s = jnp.full(N * K, scale, jnp.float32)
        st = self.episodes(jnp.repeat(jnp.asarray(X), K, axis=0), keys, h, s)
        return jax.tree_util.tree_map(lambda a: a.reshape(N, K), st)

    # ---------------------------------------------------------------- native
    def _runner(self, E: int):
        if self._native is None or self._native.nsim < E:
            from gaitevo.rollout.native_backend import NativeRunner
            self._native = NativeRunner(self.problem, E)
        return self._native

    def run_native(self, X, draws, horizon, noise=None, on_step=None) -> EpisodeStats:
        """The native batch on host arrays (float64 statistics)."""
        draws = jax.tree_util.tree_map(np.asarray, draws._replace(k_obs=None))
        runner = self._runner(X.shape[0])
        st = runner.run(X, draws, horizon, noise, on_step=on_step)
        self.last_physics_steps = runner.last_steps
        return st

    # ------------------------------------------------------------------- mjx
    def devices(self):
        devs = jax.local_devices()
        return devs[: self.n_devices] if self.n_devices else devs

    def _local_episodes(self, X, keys, horizon, scale):
        """One device's share (jitted once per shape, the same code on every device)."""
        if not self.microbatch:
            return self._episode(X, keys, horizon, scale)
        return _chunked(self._episode, self.microbatch, (X, keys, horizon, scale))

    def _on_devices(self, X, keys, horizon, scale):
        devs = self.devices()
        E, n = X.shape[0], len(devs)
        unit = n * (self.microbatch or 1)
        pad = -(-E // unit) * unit - E
        X, horizon, scale = jnp.asarray(X), jnp.asarray(horizon), jnp.asarray(scale)
        if pad:
            X = jnp.concatenate([X, jnp.zeros((pad, X.shape[1]), X.dtype)])
            keys = jnp.concatenate([keys, jnp.repeat(keys[:1], pad, axis=0)])
            # Padding lanes take one step: they never hold the batch back.
            horizon = jnp.concatenate([horizon, jnp.ones(pad, horizon.dtype)])
            scale = jnp.concatenate([scale, jnp.zeros(pad, scale.dtype)])
        per = (E + pad) // n

        def launch(i):
            sl = slice(i * per, (i + 1) * per)
            return self._local(*jax.device_put((X[sl], keys[sl], horizon[sl], scale[sl]),
                                               devs[i]))

        # Each device compiles the same program for itself on its first call: in
        # threads, those compiles run side by side; after that, a call only
        # dispatches, and the devices run at once.
        if n == 1:
            outs = [launch(0)]
        else:
            with concurrent.futures.ThreadPoolExecutor(n) as pool:
                outs = list(pool.map(launch, range(n)))
        first = devs[0]
        out = jax.tree_util.tree_map(lambda *a: jnp.concatenate(jax.device_put(a, first)), *outs)
        return jax.tree_util.tree_map(lambda v: v[:E], out) if pad else out

    # ------------------------------------------------------------------ host
    def __call__(self, params, key, horizon=None, scale=1.0, on_step=None):
        """``F[N, k]`` (minimisation form, finite, aggregated over the trials)
        and diagnostics ``[N, K]`` (numpy; native statistics in float64);
        ``on_step``: as in :meth:`host_stats`."""
        X = np.asarray(params, np.float32)
        st = self.host_stats(X, key, horizon, scale, on_step=on_step)
        e = self.problem.episode
        ctx = self.problem.context
        F = objective_matrix(np, st, ctx, self.objectives, e.aggregate, e.aggregate_q)
        diag = diagnostics(np, st, self.problem)
        diag.update({f"obj_{k}": v for k, v in
                     objective_values(np, st, ctx, self.objectives).items()})
        return np.asarray(F, np.float32), diag

    def host_stats(self, X, key, horizon=None, scale=1.0, on_step=None,
                   keys=None) -> EpisodeStats:
        """:meth:`evaluate` as numpy stats ``[N, K]``; ``keys``: the ``N * K``
        episode keys instead of those of ``key``; ``on_step``: a native
        backend's per-step hook (recording, rendering)."""
        N, K = X.shape[0], self.trials
        keys = episode_keys(key, N, K) if keys is None else keys
        h = np.full(N * K, self.problem.n_steps if horizon is None else horizon, np.int32)
        s = np.full(N * K, scale, np.float32)
        Xe = np.repeat(np.asarray(X, np.float32), K, axis=0)
        if on_step is not None:
            if self.backend != "native":
                raise ValueError("on_step: native backend only")
            t0 = time.perf_counter()
            draws = self.host_draws(keys, s)
            noise = self.obs_noise(draws)
            st = self.run_native(Xe, draws, h, None if noise is None else np.asarray(noise),
                                 on_step=on_step)
            self.last_wall_s = time.perf_counter() - t0
        else:
            st = self.episodes(Xe, keys, h, s)
        st = jax.tree_util.tree_map(lambda a: np.asarray(a).reshape(N, K), st)
        if self.backend == "mjx":
            self.last_physics_steps = simulated_steps("mjx", st.alive_steps + st.fell,
                                                      self.problem.substeps)
        return st

    @property
    def steps_per_s(self) -> float:
        return self.last_physics_steps / max(self.last_wall_s, 1e-9)


def make_evaluator(problem: Problem, objectives=("duration", "modification"),
                   backend: str = "auto", microbatch: int | None = None) -> Evaluator:
    """``microbatch``: evaluate each device's share in chunks of this many
    episodes, which makes MJX results independent of the device count; ``None``
    vmaps each device's whole share at once (fastest)."""
    return Evaluator(problem=problem, objectives=check_names(objectives),
                     backend=pick_backend(backend), microbatch=microbatch)
