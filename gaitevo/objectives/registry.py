r"""Objectives: a small registry the config picks two or three from.

Each objective turns per-episode statistics (:class:`EpisodeStats`) into one
number per individual, with a *sense* (``+1`` maximise, ``-1`` minimise) and a
unit. :func:`objective_matrix` returns them in minimisation form
(``F = -sense * value``) for NSGA-II, always finite.

============  =========  ======  ===================================================
name          sense      unit    definition
============  =========  ======  ===================================================
duration      maximise   1       steps alive / episode steps (the thesis's DO)
modification  minimise   rad     mean over alive steps and corrected joints of |δ|
                                 (the thesis's MO)
progress      maximise   1       forward root travel / the reference's over the episode
energy        minimise   W       mean mechanical power Σ|τ·q̇| over alive time
tracking      minimise   rad     RMS of (target - measured) over alive steps, all joints
============  =========  ======  ===================================================
"""

from __future__ import annotations

import dataclasses
from typing import Callable, NamedTuple

import numpy as np


class EpisodeStats(NamedTuple):
    """Per-individual episode statistics (arrays of shape ``[...]``).

    Attributes:
      alive_steps: control steps completed before the fall (or all).
      fell: 1.0 if it fell.
      distance_m: forward (x) root travel until the fall or the end, m.
      abs_correction_sum: Σ over alive steps of mean_j |δ_j|, rad.
      energy_j: Σ |τ·q̇| dt over alive time, J.
      sq_tracking_sum: Σ over alive steps of mean_j (q_target - q)^2, rad^2.
    """

    alive_steps: np.ndarray
    fell: np.ndarray
    distance_m: np.ndarray
    abs_correction_sum: np.ndarray
    energy_j: np.ndarray
    sq_tracking_sum: np.ndarray


@dataclasses.dataclass(frozen=True)
class EpisodeContext:
    n_steps: int
    dt_s: float
    reference_distance_m: float


@dataclasses.dataclass(frozen=True)
class Objective:
    name: str
    sense: int  # +1 maximise, -1 minimise
    unit: str
    fn: Callable  # (xp, stats, ctx) -> value
    worst: float  # value given to a non-finite result
    doc: str


def _alive(xp, s):
    """Steps the controller acted in: the ones survived plus the falling one."""
    return xp.maximum(s.alive_steps + s.fell, 1)


REGISTRY: dict[str, Objective] = {o.name: o for o in [
    Objective("duration", +1, "1", lambda xp, s, c: s.alive_steps / c.n_steps, 0.0,
              "fraction of the episode walked before falling"),
    Objective("modification", -1, "rad", lambda xp, s, c: s.abs_correction_sum / _alive(xp, s),
              1e3, "mean magnitude of the corrections"),
    Objective("progress", +1, "1",
              lambda xp, s, c: s.distance_m / max(c.reference_distance_m, 1e-6), -1e3,
              "forward distance relative to the reference's"),
    Objective("energy", -1, "W", lambda xp, s, c: s.energy_j / (_alive(xp, s) * c.dt_s), 1e6,
              "mean mechanical power of the actuators"),
    Objective("tracking", -1, "rad",
              lambda xp, s, c: xp.sqrt(s.sq_tracking_sum / _alive(xp, s)), 1e3,
              "RMS joint tracking error"),
]}


def check_names(names) -> tuple[str, ...]:
    from gaitevo.errors import ConfigError
    names = tuple(names)
    if not 1 <= len(names) <= 3:
        raise ConfigError("objectives: choose one to three", "objectives")
    for n in names:
        if n not in REGISTRY:
            raise ConfigError(f"objectives: unknown objective {n!r} (valid: {', '.join(REGISTRY)})")
    if len(set(names)) != len(names):
        raise ConfigError("objectives: listed twice")
    return names


def objective_values(xp, stats: EpisodeStats, ctx: EpisodeContext, names) -> dict:
    """Objective values in their natural sense and unit, finite."""
    out = {}
    for n in names:
        o = REGISTRY[n]
        v = o.fn(xp, stats, ctx)
        out[n] = xp.where(xp.isfinite(v), v, o.worst)
    return out


def objective_matrix(xp, stats: EpisodeStats, ctx: EpisodeContext, names):
    """``float[..., k]`` in minimisation form: ``F = -sense * value``."""
    vals = objective_values(xp, stats, ctx, names)
    return xp.stack([-REGISTRY[n].sense * vals[n] for n in names], axis=-1)


def natural_values(F: np.ndarray, names) -> np.ndarray:
    """The inverse of :func:`objective_matrix`: ``F[..., k]`` (minimisation
    form) back to each objective's natural sense and unit."""
    sense = np.array([REGISTRY[n].sense for n in names], dtype=np.float64)
    return -sense * np.asarray(F, dtype=np.float64)
