r"""Population evaluation: ``evaluate(X[N, P], key) -> stats[N, K]``.

Each controller is scored on ``K = episode.trials`` episodes. Their worlds
come from ``K`` trial keys ``split(key, K)`` shared by every controller
(common random numbers: within a generation all controllers face the same K
pushes, noises and physics draws, so selection compares like with like). The
batch of :math:`N K` episodes runs as one (:meth:`Evaluator.episodes`, the
same for any batch: a sweep concatenates its members' batches, each with its
own keys) on a backend of :data:`BACKENDS`, each running the one episode of
:mod:`gaitevo.rollout.step`:

* ``"mjx"``: :class:`gaitevo.rollout.mjx_backend.MjxBackend`, vmapped, the
  batch split over every local device;
* ``"native"``: :class:`gaitevo.rollout.native_backend.NativeBackend`, MuJoCo's
  C batch on host threads, statistics in float64;
* ``"auto"``: mjx where JAX sees a GPU, native otherwise.

A backend is a class ``(problem, microbatch, n_devices)`` with
``episodes(X, keys, horizon, scale, member=None, on_step=None)``, ``physics_steps(xp,
steps_run, substeps)`` and ``episode_bytes()``; :func:`register_backend` adds
one. The result is a deterministic function of its inputs on either backend;
the runner's generation step (:mod:`gaitevo.runner.loop`) is a jitted ask,
this, and a jitted tell.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np

from gaitevo.objectives import EpisodeStats, check_names, objective_matrix, objective_values
from gaitevo.rollout.backends import backend_class, pick_backend  # noqa: F401 (re-exported)
from gaitevo.rollout.problem import Problem

def diagnostics(xp, stats: EpisodeStats, pb: Problem) -> dict:
    """Human-unit figures per episode: walking time, distance, heading, correction,
    energy, the gait's features (``gait_<name>``, :mod:`gaitevo.objectives.gait`)
    and, where the reference knows the human's gait, its human-likeness."""
    ctx = pb.context
    out = {
        "duration_s": stats.alive_steps * pb.dt,
        "fell": stats.fell,
        "distance_m": stats.distance_m,
        "lateral_m": stats.lateral_m,
        "heading_deg": stats.heading_rad * (180 / np.pi),
        "mean_correction_rad": stats.sums["abs_correction_sum"] / xp.maximum(
            stats.alive_steps + stats.fell, 1),
        "energy_j": stats.sums["energy_j"],
        "human_likeness": ctx.human_likeness(xp, stats),
    }
    out.update({f"gait_{k}": v for k, v in ctx.gait_features(xp, stats).items()})
    return out


def trial_keys(key, trials: int):
    """The generation's ``trials`` world keys, shared by every controller."""
    return jax.random.split(key, trials)


def episode_keys(key, n: int, trials: int):
    """Keys of the ``n * trials`` episodes of ``n`` controllers, controller-major:
    episode ``i * trials + k`` is controller ``i`` in world ``k``."""
    return trial_keys(key, trials)[jnp.arange(n * trials) % trials]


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
    impl: object = None

    def __post_init__(self):
        self.impl = backend_class(self.backend)(self.problem, self.microbatch, self.n_devices)

    @property
    def trials(self) -> int:
        return self.problem.episode.trials

    def physics_steps(self, xp, steps_run):
        """Physics steps of a batch whose episodes ran ``steps_run`` control steps
        (``alive_steps + fell``) each, on this backend."""
        return self.impl.physics_steps(xp, steps_run, self.problem.substeps)

    def episodes(self, X, keys, horizon, scale, member=None, on_step=None) -> EpisodeStats:
        """Stats ``[E]`` of episodes ``X[E, P]`` in worlds ``keys[E]``, each at most
        ``horizon[E]`` control steps, perturbations times ``scale[E]`` (or per kind,
        ``scale[E, 7]``, :func:`gaitevo.rollout.perturb.draw`), each of reference
        ``member[E]`` of a problem of several
        (:func:`~gaitevo.rollout.problem.stack_problems`; None: the first): device
        arrays (mjx) or numpy (native). ``on_step(t, runner, alive)``: a native
        backend's per-step hook (recording, rendering)."""
        t0 = time.perf_counter()
        more = {} if member is None else {"member": member}  # a backend of before takes none
        st = self.impl.episodes(X, keys, horizon, scale, on_step=on_step, **more)
        self.last_wall_s = time.perf_counter() - t0
        return st

    def evaluate(self, X, key, horizon=None, scale=1.0) -> EpisodeStats:
        """Stats ``[N, K]`` of controllers ``X[N, P]``, K trials each; ``scale``:
        every world's, or each trial's per kind (``[K, 7]``, :func:`trial_scales`)."""
        N, K = X.shape[0], self.trials
        keys = episode_keys(key, N, K)
        h = jnp.full(N * K, self.problem.n_steps if horizon is None else horizon, jnp.int32)
        s = jnp.asarray(trial_scales(scale, N, K))
        st = self.episodes(jnp.repeat(jnp.asarray(X), K, axis=0), keys, h, s)
        return jax.tree_util.tree_map(lambda a: a.reshape(N, K), st)

    # ------------------------------------------------------------------ host
    def __call__(self, params, key, horizon=None, scale=1.0, on_step=None, keys=None):
        """``F[N, k]`` (minimisation form, finite, aggregated over the trials)
        and diagnostics ``[N, K]`` (numpy; native statistics in float64);
        ``on_step``, ``keys``: as in :meth:`host_stats`."""
        X = np.asarray(params, np.float32)
        st = self.host_stats(X, key, horizon, scale, on_step=on_step, keys=keys)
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
        episode keys instead of those of ``key``; ``on_step``: as in
        :meth:`episodes`."""
        N, K = X.shape[0], self.trials
        keys = episode_keys(key, N, K) if keys is None else keys
        h = np.full(N * K, self.problem.n_steps if horizon is None else horizon, np.int32)
        s = trial_scales(scale, N, K)
        Xe = np.repeat(np.asarray(X, np.float32), K, axis=0)
        st = self.episodes(Xe, keys, h, s, on_step=on_step)
        st = jax.tree_util.tree_map(lambda a: np.asarray(a).reshape(N, K), st)
        self.last_physics_steps = int(self.physics_steps(np, st.alive_steps + st.fell))
        return st

    @property
    def steps_per_s(self) -> float:
        return self.last_physics_steps / max(self.last_wall_s, 1e-9)


def trial_scales(scale, N: int, K: int) -> np.ndarray:
    """The perturbation scales of ``N`` controllers' ``K`` trials each (controller
    major): ``float[N * K]`` of one ``scale``, or ``float[N * K, 7]`` of per-kind
    scales ``scale[K, 7]`` (trial k's at row k, :func:`gaitevo.rollout.perturb.draw`)."""
    s = np.asarray(scale, np.float32)
    if s.ndim == 0:
        return np.full(N * K, s, np.float32)
    if s.ndim != 2 or s.shape[0] != K:
        raise ValueError(f"per-kind scales must be [trials={K}, kinds], not {s.shape}")
    return np.tile(s, (N, 1))


def make_evaluator(problem: Problem, objectives=("duration", "modification"),
                   backend: str = "auto", microbatch: int | None = None) -> Evaluator:
    """``microbatch``: evaluate each device's share in chunks of this many
    episodes, which makes MJX results independent of the device count; ``None``
    vmaps each device's whole share at once (fastest)."""
    return Evaluator(problem=problem, objectives=check_names(objectives),
                     backend=pick_backend(backend), microbatch=microbatch)
