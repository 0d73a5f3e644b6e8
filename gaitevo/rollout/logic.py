r"""Episode logic written once over an array namespace (numpy or jax.numpy).

The MJX backend calls these with ``jax.numpy``, the native backend with
``numpy``, so the fall test, observations, controller and objectives cannot
drift apart between the two.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class FallConfig:
    """A fall: torso below ``height_frac`` of its start height, or its up axis
    tilted more than ``tilt_rad`` from vertical, or a non-finite state; and,
    with ``max_lag_m``, falling behind: forward root travel :math:`x` short of
    the reference's expected travel :math:`x_r(t)` by more than
    ``max_lag_m + max_lag_frac * x_r(t)`` (a robot that stands or shuffles is
    not walking the reference; ``max_lag_frac`` lets a slower walk go on).

    Attributes:
      height_frac: fraction of the initial torso height (dimensionless).
      tilt_rad: maximum torso tilt, radians.
      max_lag_m: allowed lag behind the reference, m (``inf``: none).
      max_lag_frac: allowed lag as a fraction of the reference's travel so far.
    """

    height_frac: float = 0.7
    tilt_rad: float = 0.8
    max_lag_m: float = float("inf")
    max_lag_frac: float = 0.0


def fallen(xp, torso_z, torso_z0, up_z, finite, cfg: FallConfig, lag_m=None):
    """Boolean fall test; works elementwise on batches.

    Args:
      torso_z: torso height now, m. torso_z0: at the start, m.
      up_z: z component of the torso's up axis (cos of its tilt).
      finite: whether the whole state is finite.
      lag_m: ``(1 - max_lag_frac) * x_r(t) - x``, m (only used with a finite
        ``cfg.max_lag_m``; ``Problem.pace_x[t]`` is its first term).
    """
    low = torso_z < cfg.height_frac * torso_z0
    tilted = up_z < np.cos(cfg.tilt_rad)
    out = low | tilted | ~finite | ~xp.isfinite(torso_z) | ~xp.isfinite(up_z)
    if lag_m is not None and np.isfinite(cfg.max_lag_m):
        out = out | ~(lag_m <= cfg.max_lag_m)
    return out


def fallen_np(torso_z, torso_z0, up_z, finite, cfg: FallConfig) -> bool:
    return bool(fallen(np, np.asarray(torso_z), torso_z0, np.asarray(up_z), np.asarray(finite),
                       cfg))


@dataclasses.dataclass(frozen=True)
class EpisodeConfig:
    """One episode, identical for both backends.

    Attributes:
      duration_s: episode length, s (at most the reference's).
      fall: fall thresholds.
      init_noise_rad: std of Gaussian noise on the initial joint angles, rad.
      sensor_noise: std of Gaussian noise added to the normalised observation.
      friction_range: per-episode floor/foot friction scale, uniform in [lo, hi].
      mass_range: per-episode scale of every body mass, uniform in [lo, hi].
      push_n: horizontal push on the torso, N (0: none), applied for ``push_s``
        seconds every ``push_every_s`` seconds, in a random direction per push.
    """

    duration_s: float = 20.0
    fall: FallConfig = FallConfig()
    init_noise_rad: float = 0.0
    sensor_noise: float = 0.0
    friction_range: tuple[float, float] = (1.0, 1.0)
    mass_range: tuple[float, float] = (1.0, 1.0)
    push_n: float = 0.0
    push_s: float = 0.1
    push_every_s: float = 2.0

    @property
    def randomised(self) -> bool:
        return self.friction_range != (1.0, 1.0) or self.mass_range != (1.0, 1.0)


def stats_update(xp, st, alive, delta, q_ref, q, tau, qvel, dt):
    """Accumulate one control step's statistics where ``alive`` (before the step).

    ``st`` is ``(abs_correction_sum, energy_j, sq_tracking_sum)``; every term
    is zeroed where not alive or not finite, so a blow-up adds nothing.
    """
    a = alive.astype(delta.dtype)

    def clean(x):
        return xp.where(xp.isfinite(x), x, 0.0)

    corr = clean(xp.mean(xp.abs(delta), axis=-1))
    power = clean(xp.sum(xp.abs(tau * qvel), axis=-1))
    track = clean(xp.mean((q_ref - q) ** 2, axis=-1))
    return (st[0] + a * corr, st[1] + a * power * dt, st[2] + a * track)


def push_force(xp, t_s, direction_rad, cfg: EpisodeConfig):
    """Horizontal push ``[..., 2]`` (N) at time ``t_s``; ``direction_rad`` per push index."""
    k = xp.floor(t_s / cfg.push_every_s).astype(int)  # t_s is one time for the batch
    on = (t_s - k * cfg.push_every_s < cfg.push_s) & (k > 0)
    ang = direction_rad[..., xp.clip(k, 0, direction_rad.shape[-1] - 1)]
    f = cfg.push_n * on
    return xp.stack([f * xp.cos(ang), f * xp.sin(ang)], axis=-1)
