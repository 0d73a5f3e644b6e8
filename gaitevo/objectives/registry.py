r"""Objectives: a registry the config picks one to three from.

Each :class:`Objective` turns per-episode statistics (:class:`EpisodeStats`)
into one number per episode, with a *sense* (``+1`` maximise, ``-1``
minimise), a unit and its own hypervolume reference point.
:func:`objective_matrix` returns them in minimisation form
(``F = -sense * value``) for NSGA-II, always finite, aggregated over each
controller's trials.

============  =========  ======  ===================================================
name          sense      unit    definition
============  =========  ======  ===================================================
duration      maximise   1       steps alive / episode steps (the thesis's DO)
modification  minimise   rad     mean over alive steps and corrected joints of |δ|
                                 (the thesis's MO)
progress      maximise   1       forward root travel / the reference's over the episode
energy        minimise   W       mean mechanical power Σ|τ·q̇| over alive time
tracking      minimise   rad     RMS of (target - measured) over alive steps, all joints
human         minimise   rad     RMS of (human - measured) over alive steps, all joints:
                                 the human's angle at the same gait phase, without the
                                 robot's stance, amplitude and crouch changes
sway          minimise   deg     the torso's pitch sway over the steps walked past the
                                 ramp-in (:func:`gaitevo.objectives.gait.sway`; 90 where
                                 the episode walked none of them)
gait          maximise   1       human-likeness H / 100 of the episode's gait
                                 (:mod:`gaitevo.objectives.gait`: stride, step width,
                                 double support, stance, symmetry, clearance, torso
                                 sway, heading, drift and joints against the human's)
============  =========  ======  ===================================================

Per-step sums the backends accumulate are the table :data:`STEP_STATS`
(name -> function of :class:`StepInputs`); an objective that needs a new
statistic adds one entry there and reads ``stats.sums[name]``. Adding an
objective is one :func:`register_objective` call::

    register_objective(Objective("lateral", -1, "m", lambda xp, s, c: xp.abs(s.lateral_m),
                                 worst=1e3, doc="sideways drift", hv_ref=lambda c: 1.0))
"""

from __future__ import annotations

import dataclasses
from typing import Callable, NamedTuple

import numpy as np


class StepInputs(NamedTuple):
    """What one control step offers the per-step statistics (batched ``[..., ·]``).

    Attributes:
      delta: corrections, rad. q_ref: reference targets, rad. q: measured
      joint angles after the step, rad. tau: actuator forces, N·m.
      qvel: joint velocities, rad/s. dt: control period, s. q_human: the
      human's joint angles at this step's gait phase, rad (None: not known).
      gait: the step's :class:`~gaitevo.objectives.gait.GaitStep` (None: none).
    """

    delta: object
    q_ref: object
    q: object
    tau: object
    qvel: object
    dt: float
    q_human: object = None
    gait: object = None


#: Per-step sums over alive steps: name -> ``fn(xp, StepInputs) -> float[...]``.
STEP_STATS: dict[str, Callable] = {
    "abs_correction_sum": lambda xp, s: xp.mean(xp.abs(s.delta), axis=-1),
    "energy_j": lambda xp, s: xp.sum(xp.abs(s.tau * s.qvel), axis=-1) * s.dt,
    "sq_tracking_sum": lambda xp, s: _row_mean(xp, (s.q_ref - s.q) ** 2),
    "sq_human_sum": lambda xp, s: _row_mean(
        xp, ((s.q_ref if s.q_human is None else s.q_human) - s.q) ** 2),
}


def _row_mean(xp, a):
    """The mean over the last axis, summed in one order whatever ``a``'s layout: numpy
    gives ``one_row - batch`` the batch's transposed layout, whose mean rounds
    otherwise than a batch of rows (an episode's table row or its member's, the same
    numbers: :func:`gaitevo.rollout.problem.stack_problems`)."""
    return xp.mean(np.ascontiguousarray(a) if xp is np else a, axis=-1)


class EpisodeStats(NamedTuple):
    """Per-episode statistics (arrays of shape ``[...]``).

    Attributes:
      alive_steps: control steps completed before the fall (or all).
      fell: 1.0 if it fell.
      distance_m: forward (x) root travel until the fall or the end, m.
      lateral_m: sideways (y, to the left) root travel, m.
      heading_rad: the torso's heading over the last stride (its mean direction;
        at the last step where the episode ended sooner), rad.
      sums: ``{name: float[...]}`` the :data:`STEP_STATS` over alive steps.
    """

    alive_steps: np.ndarray
    fell: np.ndarray
    distance_m: np.ndarray
    lateral_m: np.ndarray
    heading_rad: np.ndarray
    sums: dict


@dataclasses.dataclass(frozen=True)
class EpisodeContext:
    """What objectives may read besides the statistics: the full episode's
    length ``n_steps`` of ``dt_s`` seconds, the reference's travel over it, the
    controller's correction bound, the reference's stride time ``stride_s``, the
    robot's leg length ``leg_m`` and the human's gait
    (:func:`gaitevo.objectives.gait.target_from`; None: not known)."""

    n_steps: int
    dt_s: float
    reference_distance_m: float
    max_delta_rad: float
    stride_s: float = 1.0
    leg_m: float = 1.0
    gait_target: tuple | None = None
    human_joints: bool = True  # the episode knows the human's joint angles (``joints``)

    def gait_features(self, xp, s: "EpisodeStats") -> dict:
        """:func:`gaitevo.objectives.gait.features` of episodes ``s`` (``joints``
        NaN where the episode does not know the human's angles)."""
        from gaitevo.objectives.gait import features
        out = features(xp, s.sums, s.lateral_m, s.heading_rad, self.dt_s, self.stride_s,
                       self.leg_m)
        if not self.human_joints:
            out["joints"] = xp.full(xp.shape(out["joints"]), xp.nan)
        return out

    def human_likeness(self, xp, s: "EpisodeStats"):
        """:func:`gaitevo.objectives.gait.human_likeness` of episodes ``s`` (NaN
        without a target)."""
        from gaitevo.objectives.gait import human_likeness
        if not self.gait_target:
            return xp.full(xp.shape(s.alive_steps), xp.nan)
        return human_likeness(xp, self.gait_features(xp, s), self.gait_target)


@dataclasses.dataclass(frozen=True)
class Objective:
    """One objective: ``fn(xp, stats, ctx)`` in its natural ``sense`` and ``unit``;
    ``worst`` replaces a non-finite value; ``hv_ref(ctx)`` is the hypervolume
    reference in the natural unit (a value no useful controller is worse than)."""

    name: str
    sense: int  # +1 maximise, -1 minimise
    unit: str
    fn: Callable
    worst: float
    doc: str
    hv_ref: Callable = lambda ctx: 0.0


def _alive(xp, s):
    """Steps the controller acted in: the ones survived plus the falling one."""
    return xp.maximum(s.alive_steps + s.fell, 1)


def _sway(xp, s):
    from gaitevo.objectives.gait import sway
    return xp.where(s.sums["gait_steps"] >= 1, sway(xp, s.sums, "pitch"), 90.0)


REGISTRY: dict[str, Objective] = {}


def register_objective(obj: Objective) -> Objective:
    """Add ``obj`` to :data:`REGISTRY` (configs then name it in ``objectives``)."""
    if obj.sense not in (1, -1):
        raise ValueError("sense must be +1 or -1")
    REGISTRY[obj.name] = obj
    return obj


for _o in [
    Objective("duration", +1, "1", lambda xp, s, c: s.alive_steps / c.n_steps, 0.0,
              "fraction of the episode walked before falling", lambda c: 0.0),
    Objective("modification", -1, "rad",
              lambda xp, s, c: s.sums["abs_correction_sum"] / _alive(xp, s), 1e3,
              "mean magnitude of the corrections", lambda c: c.max_delta_rad),
    Objective("progress", +1, "1",
              lambda xp, s, c: s.distance_m / max(c.reference_distance_m, 1e-6), -1e3,
              "forward distance relative to the reference's", lambda c: 0.0),
    Objective("energy", -1, "W", lambda xp, s, c: s.sums["energy_j"] / (_alive(xp, s) * c.dt_s),
              1e6, "mean mechanical power of the actuators", lambda c: 200.0),
    Objective("tracking", -1, "rad",
              lambda xp, s, c: xp.sqrt(s.sums["sq_tracking_sum"] / _alive(xp, s)), 1e3,
              "RMS joint tracking error", lambda c: 1.0),
    Objective("human", -1, "rad",
              lambda xp, s, c: xp.sqrt(s.sums["sq_human_sum"] / _alive(xp, s)), 1e3,
              "RMS distance of the joints to the human's at the same gait phase",
              lambda c: 1.0),
    Objective("sway", -1, "deg", lambda xp, s, c: _sway(xp, s), 1e3,
              "torso pitch sway (2 sqrt 2 standard deviations of its pitch)",
              lambda c: 45.0),
    Objective("gait", +1, "1", lambda xp, s, c: c.human_likeness(xp, s) / 100.0, 0.0,
              "human-likeness of the gait (H / 100: 1 is the human's own)",
              lambda c: 0.0),
]:
    register_objective(_o)


def check_names(names) -> tuple[str, ...]:
    from gaitevo.errors import ConfigError
    names = tuple(names)
    if not 1 <= len(names) <= 3:
        raise ConfigError("objectives: choose one to three")
    for n in names:
        if n not in REGISTRY:
            raise ConfigError(f"objectives: unknown objective {n!r} (valid: {', '.join(REGISTRY)})")
    if len(set(names)) != len(names):
        raise ConfigError("objectives: listed twice")
    return names


def objective_values(xp, stats: EpisodeStats, ctx: EpisodeContext, names) -> dict:
    """Objective values per episode, in their natural sense and unit, finite."""
    out = {}
    for n in names:
        o = REGISTRY[n]
        v = o.fn(xp, stats, ctx)
        out[n] = xp.where(xp.isfinite(v), v, o.worst)
    return out


def aggregate_trials(xp, values, sense: int, how: str = "mean", q: float = 0.25):
    r"""One value per controller from ``values[..., K]`` over its K trials.

    ``mean``; ``min``: the worst trial (lowest if maximised, highest if
    minimised); ``quantile``: the ``q``-quantile of the worst side (the
    ``q``-quantile of a maximised objective, the ``1 - q``-quantile of a
    minimised one), a robust lower bound that one lucky trial cannot lift.
    """
    if how == "mean" or values.shape[-1] == 1:
        return xp.mean(values, axis=-1)
    if how == "min":
        return xp.min(values, axis=-1) if sense > 0 else xp.max(values, axis=-1)
    return xp.quantile(values, q if sense > 0 else 1 - q, axis=-1)


def objective_matrix(xp, stats: EpisodeStats, ctx: EpisodeContext, names, how: str = "mean",
                     q: float = 0.25):
    """``float[N, k]`` in minimisation form (``F = -sense * value``) from
    stats of shape ``[N, K]`` (K trials each; ``[N]`` counts as one)."""
    vals = objective_values(xp, stats, ctx, names)
    cols = []
    for n in names:
        v = vals[n]
        v = v[..., None] if v.ndim == 1 else v
        cols.append(-REGISTRY[n].sense * aggregate_trials(xp, v, REGISTRY[n].sense, how, q))
    return xp.stack(cols, axis=-1)


def hv_reference(names, ctx: EpisodeContext) -> np.ndarray:
    """The hypervolume reference point in minimisation form."""
    return np.array([-REGISTRY[n].sense * REGISTRY[n].hv_ref(ctx) + 0.0 for n in names], np.float32)


def natural_values(F: np.ndarray, names) -> np.ndarray:
    """The inverse of :func:`objective_matrix`: ``F[..., k]`` (minimisation
    form) back to each objective's natural sense and unit."""
    sense = np.array([REGISTRY[n].sense for n in names], dtype=np.float64)
    return -sense * np.asarray(F, dtype=np.float64)


def longest_first(F: np.ndarray, names) -> np.ndarray:
    """Row order of ``F`` (minimisation form): the longest walk first (the
    ``duration`` column, else the first), the least ``modification`` first among
    equals, then by row: the order in which a run names its best walker and the
    walker check takes its candidates."""
    F, names = np.asarray(F), list(names)
    d = F[:, names.index("duration")] if "duration" in names else F[:, 0]
    m = F[:, names.index("modification")] if "modification" in names else np.zeros(len(F))
    return np.lexsort((m, d))
