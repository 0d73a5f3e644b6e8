r"""Episode logic written once over an array namespace (numpy or jax.numpy).

The MJX backend calls these with ``jax.numpy``, the native backend with
``numpy``, so the fall test, the statistics and the episode settings cannot
drift apart between the two.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gaitevo.objectives import STEP_STATS, StepInputs
from gaitevo.objectives.gait import SUM_KEYS as GAIT_KEYS
from gaitevo.objectives.gait import step_sums
from gaitevo.rollout.perturb import PerturbConfig
from gaitevo.schema import finite, param, require

AGGREGATES = ("mean", "min", "quantile")


@dataclasses.dataclass(frozen=True)
class FallConfig:
    r"""When an episode ends early (config ``episode.fall``).

    A fall: torso below ``height_frac`` of its start height, or its up axis
    tilted more than ``tilt_rad`` from vertical, or a non-finite state; and
    falling behind: forward root travel :math:`x` short of the reference's
    expected travel :math:`x_r(t)` by more than
    ``max_lag_m + max_lag_frac * x_r(t)``; and going off course: the root more
    than ``max_drift_m`` sideways of the reference's straight path (the start's
    forward axis), or the torso's heading more than ``max_heading_rad`` from it
    (both off by default). The lag test is the distance guard:
    a robot that stands, shuffles or walks away sideways is not walking the
    reference, however long it stays up; ``max_lag_frac`` is the share of the
    reference's pace a walker may give up. At the defaults (0.2 m + 25 %) a
    controller that walks a whole 20 s episode has covered at least
    :math:`0.75\,x_r - 0.2` m: 71 % of a 6 m reference. A looser guard lets
    walkers ride it at a shorter stride than the human's.
    """

    height_frac: float = param(0.7, "", "a fall: torso below this share of its start height")
    tilt_rad: float = param(0.8, "rad", "a fall: torso tilted this far from vertical")
    max_lag_m: float = param(0.2, "m", "a fall: this far behind the paced reference "
                             "(.inf: no distance guard)", allow_inf=True)
    max_lag_frac: float = param(0.25, "", "share of the reference's travel a walker may lag "
                                "on top of max_lag_m")
    max_drift_m: float = param(float("inf"), "m", "a fall: the root this far sideways of "
                               "the reference's straight path (.inf: no such guard)",
                               allow_inf=True)
    max_heading_rad: float = param(float("inf"), "rad", "a fall: the torso's heading this far "
                                   "from the reference's direction (.inf: no such guard)",
                                   allow_inf=True)

    def pace_x(self, ref_x):
        """The pace a walker must keep: ``(1 - max_lag_frac) * ref_x`` (m); it falls
        behind when it is more than ``max_lag_m`` short of it."""
        return (1.0 - self.max_lag_frac) * ref_x

    def check(self):
        require(finite(self.height_frac) and 0 < self.height_frac < 1, "height_frac",
                "must be in (0, 1)")
        require(finite(self.tilt_rad) and 0 < self.tilt_rad < math.pi, "tilt_rad",
                "must be in (0, pi)")
        require(self.max_lag_m > 0, "max_lag_m", "must be > 0 (.inf: no limit)")
        require(finite(self.max_lag_frac) and 0 <= self.max_lag_frac < 1, "max_lag_frac",
                "must be in [0, 1)")
        require(self.max_drift_m > 0, "max_drift_m", "must be > 0 (.inf: no limit)")
        require(0 < self.max_heading_rad <= math.pi or self.max_heading_rad == float("inf"),
                "max_heading_rad", "must be in (0, pi] (.inf: no limit)")


@dataclasses.dataclass(frozen=True)
class EpisodeConfig:
    """One evaluation of one controller (config ``episode``), identical for
    both backends. Each controller is scored on ``trials`` episodes; within a
    generation every controller sees the same ``trials`` worlds (common random
    numbers), drawn anew each generation from the run's key."""

    duration_s: float = param(20.0, "s", "episode length (at most the reference's)",
                              max_value=3600.0)
    fall: FallConfig = FallConfig()
    perturb: PerturbConfig = PerturbConfig()
    trials: int = param(1, "", "episodes per controller and generation", max_value=1024)
    aggregate: str = param("mean", "", "how the trials' walking times make the duration "
                           "objective: mean, min or quantile")
    aggregate_q: float = param(0.25, "", "the quantile, for aggregate: quantile")
    nominal_trial: bool = param(False, "", "in evolution, the first of the trials is the "
                                "robot's own world (no perturbation), so a walker of the "
                                "randomised worlds also walks the unperturbed one")

    def check(self):
        require(finite(self.duration_s) and self.duration_s > 0, "duration_s", "must be > 0")
        require(1 <= self.trials <= 1024, "trials", "must be in [1, 1024]")
        require(self.aggregate in AGGREGATES, "aggregate", f"one of {', '.join(AGGREGATES)}")
        require(finite(self.aggregate_q) and 0 <= self.aggregate_q <= 1, "aggregate_q",
                "must be in [0, 1]")


def fallen(xp, torso_z, torso_z0, up_z, finite_state, cfg: FallConfig, lag_m=None,
           drift_m=None, yaw=None):
    """Boolean fall test; works elementwise on batches.

    Args:
      torso_z: torso height now, m. torso_z0: at the start, m.
      up_z: z component of the torso's up axis (cos of its tilt).
      finite_state: whether the whole state is finite.
      lag_m: ``(1 - max_lag_frac) * x_r(t) - x``, m (only used with a finite
        ``cfg.max_lag_m``; ``Problem.pace_x[t]`` is its first term).
      drift_m: the root's sideways offset from its start, m; yaw: the root's
        heading, rad (used with a finite ``max_drift_m`` / ``max_heading_rad``).
    """
    low = torso_z < cfg.height_frac * torso_z0
    tilted = up_z < np.cos(cfg.tilt_rad)
    out = low | tilted | ~finite_state | ~xp.isfinite(torso_z) | ~xp.isfinite(up_z)
    if lag_m is not None and np.isfinite(cfg.max_lag_m):
        out = out | ~(lag_m <= cfg.max_lag_m)
    if drift_m is not None and np.isfinite(cfg.max_drift_m):
        out = out | ~(xp.abs(drift_m) <= cfg.max_drift_m)
    if yaw is not None and np.isfinite(cfg.max_heading_rad):
        out = out | ~(xp.abs(yaw) <= cfg.max_heading_rad)
    return out


def fallen_np(torso_z, torso_z0, up_z, finite_state, cfg: FallConfig, lag_m=None,
              drift_m=None, yaw=None) -> bool:
    def a(v):
        return None if v is None else np.asarray(v)
    return bool(fallen(np, np.asarray(torso_z), torso_z0, np.asarray(up_z),
                       np.asarray(finite_state), cfg, a(lag_m), a(drift_m), a(yaw)))


def stats_zero(xp, shape=()) -> dict:
    """The per-step sums of :data:`gaitevo.objectives.STEP_STATS` and the gait's
    (:func:`gaitevo.objectives.gait.step_sums`), all zero."""
    return {k: xp.zeros(shape) for k in (*STEP_STATS, *GAIT_KEYS)}


def stats_update(xp, sums: dict, alive, inputs: StepInputs) -> dict:
    """Add one control step's statistics where ``alive`` (before the step).

    Every term is zeroed where not alive or not finite, so a blow-up adds nothing.
    """
    a = alive.astype(inputs.delta.dtype)
    terms = {k: fn(xp, inputs) for k, fn in STEP_STATS.items()}
    if inputs.gait is not None:
        terms.update(step_sums(xp, inputs.gait))
    out = dict(sums)
    for k, x in terms.items():
        out[k] = sums[k] + a * xp.where(xp.isfinite(x), x, 0.0)
    return out


def root_pose(xp, qpos, adr: int):
    """``(x, y, yaw)`` of the free root at qpos address ``adr`` (batched over ``[...]``)."""
    w, x, y, z = (qpos[..., adr + 3 + i] for i in range(4))
    yaw = xp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return qpos[..., adr], qpos[..., adr + 1], yaw
