"""How much memory a run would take, checked before anything is allocated.

The estimate counts what grows with the config: each episode's simulation
state (an ``mjx.Data`` per lane for MJX, with the scan's temporaries, about
three copies; an ``mjData`` per simulation natively), the native backend's
per-step sensor noise, and the population's arrays (weights of parents and
offspring, their objectives, the algorithm's copies). It is an order of
magnitude, not a promise; the check refuses only configs well beyond what the
machine has, with the number.
"""

from __future__ import annotations

import os

import jax
import numpy as np

from gaitevo.errors import ConfigError


def _mjx_data_bytes(model) -> int:
    from gaitevo.rollout.mjx_backend import mjx
    mx = mjx.put_model(model)
    shapes = jax.eval_shape(lambda: mjx.make_data(mx))
    return int(sum(np.prod(x.shape) * x.dtype.itemsize for x in jax.tree_util.tree_leaves(shapes)))


def estimate_bytes(engine) -> int:
    """Bytes a run of ``engine`` needs, about."""
    pb, ev = engine.pb, engine.ev
    pop = sum(m.cfg.population for m in engine.members)
    episodes = pop * pb.episode.trials
    if ev.backend == "mjx":
        per_episode = 3 * _mjx_data_bytes(pb.model)
    else:
        import mujoco
        data = mujoco.MjData(pb.model)
        per_episode = int(data.nbuffer) + 8 * (pb.model.nq + pb.model.nv) * 4
        if pb.episode.perturb.sensor_noise > 0:
            per_episode += 4 * pb.n_steps * pb.n_obs
    population = 4 * pop * pb.n_params * 8
    return int(episodes * per_episode + population + 4 * pb.reference.arrays.q.size * 8)


def available_bytes(backend: str) -> int:
    """What the evaluating device holds: GPU memory for MJX on a GPU, else RAM."""
    if backend == "mjx":
        try:
            stats = jax.local_devices()[0].memory_stats() or {}
            if stats.get("bytes_limit"):
                return int(stats["bytes_limit"]) * len(jax.local_devices())
        except Exception:  # noqa: BLE001 - no memory stats on this platform
            pass
    return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def _human(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if n < 1024 or unit == "EiB":
            return f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} EiB"


def check_memory(engine) -> None:
    need, have = estimate_bytes(engine), available_bytes(engine.ev.backend)
    if need > 0.8 * have:
        cfg = engine.members[0].cfg
        raise ConfigError(f"population {cfg.population} x {cfg.episode.trials} trials of "
                          f"{engine.pb.episode_s:g} s would need about {_human(need)}; this "
                          f"machine has {_human(have)} (lower population or episode.trials)")
