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
    tilted more than ``tilt_rad`` from vertical, or a non-finite state.

    Attributes:
      height_frac: fraction of the initial torso height (dimensionless).
      tilt_rad: maximum torso tilt, radians.
    """

    height_frac: float = 0.7
    tilt_rad: float = 0.8


def fallen(xp, torso_z, torso_z0, up_z, finite, cfg: FallConfig):
    """Boolean fall test; works elementwise on batches.

    Args:
      torso_z: torso height now, m. torso_z0: at the start, m.
      up_z: z component of the torso's up axis (cos of its tilt).
      finite: whether the whole state is finite.
    """
    low = torso_z < cfg.height_frac * torso_z0
    tilted = up_z < np.cos(cfg.tilt_rad)
    return low | tilted | ~finite | ~xp.isfinite(torso_z) | ~xp.isfinite(up_z)


def fallen_np(torso_z, torso_z0, up_z, finite, cfg: FallConfig) -> bool:
    return bool(fallen(np, np.asarray(torso_z), torso_z0, np.asarray(up_z), np.asarray(finite),
                       cfg))
