r"""A curriculum over episode length and perturbation strength (pure functions).

Early in a run every controller falls within seconds, so simulating the full
episode wastes nothing but also learns nothing past the first fall; later,
what separates walkers is the whole episode. The curriculum starts with a
horizon of ``start_s`` seconds and multiplies it by ``grow`` (up to the full
episode) in the generation after at least ``max(1, share * N)`` of the ``N``
controllers evaluated walked the whole current horizon (by default one: once a
controller walks the horizon, the duration objective can no longer tell it
from a better one, so the horizon must grow). Perturbations scale with it:
at horizon :math:`h` of :math:`H` steps, by
:math:`s = p_0 + (1 - p_0)\,(h - h_0)/(H - h_0)` (``p_0 = perturb_start``), so
they reach full strength with the full episode.

The reference's stride can grow with the horizon too (``stride_start`` below
1): at horizon :math:`h` the episodes walk the share
:math:`p = p_s + (1 - p_s)\,(h - h_0)/(H - h_0)` of it (``p_s = stride_start``;
:func:`gaitevo.rollout.step.stride_share`), every joint's excursion from the
stance scaled by :math:`p`, so a search for a long human stride starts from a
short one that is easy to balance and ends at the stride asked for.

Past the full episode the curriculum can go on to harder worlds than the
walker check's (``perturb_max`` above 1): once a controller walks the full
episode at full strength and the run goes on (a walker check failed), the
horizon counter keeps growing by ``grow`` while the episodes stay at their
full length, and the strength rises with it, reaching ``perturb_max`` two
steps later. With :math:`h_1 = \lceil g H \rceil`, :math:`h_2 = \lceil g h_1 \rceil`:
:math:`s = 1 + (s_{max} - 1)\,(h - H)/(h_2 - H)` for :math:`H < h \le h_2`.
Walkers of the wider worlds keep being selected for margin once the four
worlds of a generation no longer tell them apart, while the walker check and
every robustness table stay at full strength (1).

The horizon is part of the run's state (checkpointed, so resume is exact) and
is logged per generation (``horizon_s``, ``perturb_scale`` in metrics.csv).
Objectives are always measured against the full episode (a duration of
:math:`h/H` at most while the horizon is :math:`h`), so scores from different
horizons stay comparable and a longer horizon can only raise them.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp

from gaitevo.schema import finite, param, require


@dataclasses.dataclass(frozen=True)
class CurriculumConfig:
    """Config section ``curriculum`` (``start_s: null`` turns it off)."""

    start_s: float | None = param(2.0, "s", "first horizon (null: full episodes from the "
                                  "start)")
    grow: float = param(1.5, "", "horizon factor at each step of the curriculum")
    share: float = param(0.0, "", "share of the controllers that must walk the whole horizon "
                         "before it grows (at least one)")
    perturb_start: float = param(1.0, "", "perturbation strength at the first horizon "
                                 "(grows to 1 with the horizon)")
    stride_start: float = param(1.0, "", "share of the reference's stride walked at the first "
                                "horizon (grows to 1 with the horizon, as the perturbations "
                                "do; 1: the whole stride from the start)")
    perturb_max: float = param(1.0, "", "strength the curriculum goes on to after the full "
                               "episode at full strength, two growth steps later (above 1: "
                               "harder worlds than the walker check's; 1: none)")

    def check(self):
        require(self.start_s is None or (finite(self.start_s) and self.start_s > 0), "start_s",
                "must be > 0 s (or null)")
        require(finite(self.grow) and 1 < self.grow <= 100, "grow", "must be in (1, 100]")
        require(finite(self.share) and 0 <= self.share <= 1, "share", "must be in [0, 1]")
        require(finite(self.perturb_start) and 0 <= self.perturb_start <= 1, "perturb_start",
                "must be in [0, 1]")
        require(finite(self.perturb_max) and 1 <= self.perturb_max <= 2, "perturb_max",
                "must be in [1, 2]")
        require(finite(self.stride_start) and 0.2 <= self.stride_start <= 1, "stride_start",
                "must be in [0.2, 1]")


def initial_horizon(cfg: CurriculumConfig, n_steps: int, dt: float) -> int:
    """The first horizon in control steps."""
    if cfg.start_s is None:
        return n_steps
    return int(min(n_steps, max(1, round(cfg.start_s / dt))))


def stride_ramp(cfg: CurriculumConfig, n_steps: int, dt: float) -> tuple:
    """:attr:`gaitevo.rollout.Problem.stride_ramp` of ``cfg``: ``()`` where the stride
    does not grow (``stride_start`` 1, or no curriculum)."""
    if cfg.start_s is None or cfg.stride_start >= 1:
        return ()
    return (float(cfg.stride_start), initial_horizon(cfg, n_steps, dt))


def last_horizon(cfg: CurriculumConfig, n_steps: int) -> int:
    """The horizon counter's last value: the episode's ``n_steps``, or two growth
    steps past it when the curriculum goes on to ``perturb_max`` (module docstring)."""
    if cfg.start_s is None or cfg.perturb_max <= 1:
        return n_steps
    return int(math.ceil(math.ceil(n_steps * cfg.grow) * cfg.grow))


def episode_horizon(horizon, n_steps: int):
    """Control steps an episode runs at ``horizon``: at most the whole episode."""
    return jnp.minimum(horizon, n_steps).astype(jnp.int32)


def next_horizon(cfg: CurriculumConfig, horizon, reached, n_steps: int):
    """The next generation's horizon (int32) from how many controllers of ``N``
    walked this one (``reached = (count, N)``)."""
    if cfg.start_s is None:
        return jnp.asarray(horizon, jnp.int32)
    count, n = reached
    cap = jnp.where(horizon < n_steps, n_steps, last_horizon(cfg, n_steps))
    grown = jnp.minimum(jnp.ceil(horizon * cfg.grow), cap).astype(jnp.int32)
    need = max(1, int(math.ceil(cfg.share * n)))
    return jnp.where(count >= need, grown, horizon).astype(jnp.int32)


def perturb_scale(cfg: CurriculumConfig, horizon, n_steps: int, dt: float):
    """Perturbation strength at ``horizon``: in ``[perturb_start, 1]`` up to the
    full episode, then up to ``perturb_max``."""
    if cfg.start_s is None:
        return jnp.ones((), jnp.float32)
    h0 = initial_horizon(cfg, n_steps, dt)
    frac = jnp.clip((horizon - h0) / max(n_steps - h0, 1), 0.0, 1.0)
    s = cfg.perturb_start + (1 - cfg.perturb_start) * frac
    top = last_horizon(cfg, n_steps)
    if top > n_steps:
        s = s + (cfg.perturb_max - 1) * jnp.clip((horizon - n_steps) / (top - n_steps), 0.0, 1.0)
    return jnp.asarray(s, jnp.float32)
