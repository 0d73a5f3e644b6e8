r"""Gait features measured inside the episode, and one human-likeness score.

The same per-step quantities are summed over an episode's steps (robot, either
backend, through :data:`GAIT_STATS` in :data:`~gaitevo.objectives.STEP_STATS`)
and over a capture's frames (the human, :func:`walk_sums`), and the same
:func:`features` turns the sums into the gait's figures, so robot and human are
measured alike. Steps of the reference's ramp-in (standing up into the gait)
are left out.

=================  ======  ======================================================
feature            unit    definition (over the steps walked)
=================  ======  ======================================================
stride_length      leg     forward travel per stride (the reference's stride
                           time for the robot, the capture's for the human) over
                           the leg length (Froude-scaled)
step_width         leg     the feet's sideways distance (across the heading), mean
double_support     1       share of steps with both feet on the ground
stance             1       share of steps each foot is on the ground (mean of both)
asymmetry          %       :math:`100\,|s_L - s_R| / \bar s` of the two stances
                           (a limp keeps one foot down longer)
clearance          leg     the swing foot's mean height above the stance foot's
                           in single support, over the leg length
pitch_sway         deg     torso pitch, :math:`2\sqrt2` standard deviations (the
                           peak-to-peak of a sine)
roll_sway          deg     torso roll, likewise
heading            deg     the torso's heading over the last stride (its mean
                           direction: the torso yaws to and fro with each step,
                           up to 10 deg either way on the QRIO, so its heading at
                           the last step is mostly where in the stride the
                           episode ends); the reference walks straight: the
                           human's is 0
lateral            m       sideways travel at the end (human: 0)
joints             deg     RMS of the leg joints against the human's angles at the
                           same gait phase (human: 0)
=================  ======  ======================================================

**Human-likeness** :math:`H`. Each feature :math:`f` of the robot, :math:`r_f`,
is compared with the human's, :math:`h_f`, in units of a tolerance
:math:`s_f = \sqrt{\tau_f^2 + \sigma_f^2}`: :math:`\sigma_f` the human's own
spread from stride to stride, :math:`\tau_f` the feature's floor
(:data:`FEATURES`; set so that :math:`z_f = 1` is the target a walker is held
to: a stride 0.85 of the human's, a step width, double support 1.5 times,
torso sway twice the human's, 10 points of asymmetry, 5 degrees of heading,
0.3 m sideways, 5 degrees RMS at the joints). Ratio features compare in logs,
:math:`z_f = \ln(r_f / h_f) / s_f` (:math:`s_f` then a log tolerance), the
others as differences, :math:`z_f = (r_f - h_f) / s_f`; each :math:`|z_f|` is
capped at 10. Then

.. math:: D = \sqrt{\tfrac1n \textstyle\sum_f z_f^2}, \qquad H = 100 / \sqrt{1 + D^2}:

100 for the human's own walk, 71 with every feature one tolerance off, about
:math:`100 / D` far away; features the human's data cannot give (no feet or
torso in a built-in gait) are left out of the mean.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

CONTACT_SHARE = 0.05  # a robot foot is on the ground when it bears this share of the weight
Z_CAP = 10.0


class Feature(NamedTuple):
    """One gait feature: ``log`` compares ratios, else differences; ``tol`` is
    :math:`\\tau_f` (a log for ``log`` features); ``human_zero``: the human's value
    is 0 by definition (the reference walks straight, the human matches itself)."""

    name: str
    unit: str
    log: bool
    tol: float
    human_zero: bool = False


FEATURES = (
    Feature("stride_length", "leg", True, math.log(1 / 0.85)),
    Feature("step_width", "leg", True, math.log(1.5)),
    Feature("double_support", "1", True, math.log(1.5)),
    Feature("stance", "1", False, 0.05),
    Feature("asymmetry", "%", False, 10.0),
    Feature("clearance", "leg", True, math.log(1.5)),
    Feature("pitch_sway", "deg", True, math.log(2.0)),
    Feature("roll_sway", "deg", True, math.log(2.0)),
    Feature("heading", "deg", False, 5.0, human_zero=True),
    Feature("lateral", "m", False, 0.3, human_zero=True),
    Feature("joints", "deg", False, 5.0, human_zero=True),
)
BY_NAME = {f.name: f for f in FEATURES}


class GaitStep(NamedTuple):
    """One step's (or frame's) gait inputs, batched ``[...]``.

    Attributes:
      on: 1 where the step counts (alive, past the ramp-in), else 0.
      contact: ``[..., 2]`` 1 where the (left, right) foot is on the ground.
      feet: ``[..., 2, 3]`` foot points, m. yaw: heading, rad.
      rp: ``[..., 2]`` torso roll and pitch, rad. dx: forward travel this step, m.
      joint_sq: mean squared leg-joint distance to the human's angles, rad², or None.
      last: 1 in the episode's last stride (its heading's steps), else 0; None: none.
    """

    on: object
    contact: object
    feet: object
    yaw: object
    rp: object
    dx: object
    joint_sq: object = None
    last: object = None


def step_sums(xp, g: GaitStep) -> dict:
    """The per-step terms :func:`features` needs (each times ``g.on``)."""
    cl, cr = g.contact[..., 0], g.contact[..., 1]
    both = cl * cr
    sep = g.feet[..., 0, :2] - g.feet[..., 1, :2]
    width = xp.abs(-xp.sin(g.yaw) * sep[..., 0] + xp.cos(g.yaw) * sep[..., 1])
    dz = g.feet[..., 1, 2] - g.feet[..., 0, 2]  # right above left
    single = cl + cr - 2 * both
    pitch, roll = g.rp[..., 1], g.rp[..., 0]
    out = {"gait_steps": xp.ones_like(cl), "gait_dx": g.dx, "gait_contact_l": cl,
           "gait_contact_r": cr, "gait_double": both, "gait_width": width,
           "gait_single": single, "gait_swing_h": single * (cl - cr) * dz,
           "gait_pitch": pitch, "gait_pitch2": pitch * pitch, "gait_roll": roll,
           "gait_roll2": roll * roll,
           "gait_joint_sq": xp.zeros_like(cl) if g.joint_sq is None else g.joint_sq}
    last = xp.zeros_like(cl) if g.last is None else g.last
    out["gait_yaw_cos"], out["gait_yaw_sin"] = last * xp.cos(g.yaw), last * xp.sin(g.yaw)
    return {k: g.on * v for k, v in out.items()}


def heading(xp, sums: dict, yaw_end):
    """The torso's heading over the last stride, rad: the mean direction of its yaw
    there (:func:`step_sums`' ``gait_yaw_cos``, ``gait_yaw_sin``); ``yaw_end`` (its
    yaw at the last step) where the episode ended before its last stride (a fall)."""
    c, s = sums["gait_yaw_cos"], sums["gait_yaw_sin"]
    return xp.where(c * c + s * s > 1e-12, xp.arctan2(s, c), yaw_end)


SUM_KEYS = tuple(step_sums(np, GaitStep(np.ones(1), np.ones((1, 2)), np.zeros((1, 2, 3)),
                                        np.zeros(1), np.zeros((1, 2)), np.zeros(1))))


def sway(xp, sums: dict, axis: str):
    """The torso's ``axis`` (``pitch`` or ``roll``) sway, deg: :math:`2\\sqrt2`
    standard deviations of its angle over the steps walked (0 where none were)."""
    n = xp.maximum(sums["gait_steps"], 1.0)
    var = xp.maximum(sums[f"gait_{axis}2"] / n - (sums[f"gait_{axis}"] / n) ** 2, 0.0)
    return 2 * math.sqrt(2) * xp.sqrt(var) * (180 / math.pi)


def features(xp, sums: dict, lateral_m, heading_rad, dt: float, stride_s: float,
             leg_m: float) -> dict:
    """The module docstring's features from summed :func:`step_sums` (``[...]``
    each); ``dt``: seconds a step, ``stride_s``: seconds a stride."""
    n = xp.maximum(sums["gait_steps"], 1.0)
    sl, sr = sums["gait_contact_l"] / n, sums["gait_contact_r"] / n
    strides = n * dt / stride_s
    return {
        "stride_length": sums["gait_dx"] / strides / leg_m,
        "step_width": sums["gait_width"] / n / leg_m,
        "double_support": sums["gait_double"] / n,
        "stance": 0.5 * (sl + sr),
        "asymmetry": 100 * xp.abs(sl - sr) / xp.maximum(0.5 * (sl + sr), 1e-6),
        "clearance": sums["gait_swing_h"] / xp.maximum(sums["gait_single"], 1.0) / leg_m,
        "pitch_sway": sway(xp, sums, "pitch"),
        "roll_sway": sway(xp, sums, "roll"),
        "heading": heading_rad * (180 / math.pi),
        "lateral": lateral_m,
        "joints": xp.sqrt(sums["gait_joint_sq"] / n) * (180 / math.pi),
    }


# ------------------------------------------------------------------ the score


def target_from(human: dict, spread: dict | None = None) -> tuple:
    """The score's target, ``((name, value, tolerance), ...)`` (hashable, for an
    :class:`~gaitevo.objectives.EpisodeContext`): the human's features
    ``human`` and their stride-to-stride spread ``spread`` (both in natural
    units; a log feature's spread is that of its log), for every feature the
    human's data give (finite and, for a log feature, positive)."""
    out = []
    for f in FEATURES:
        h = 0.0 if f.human_zero else human.get(f.name)
        if h is None or not np.isfinite(h) or (f.log and h <= 0):
            continue
        s = (spread or {}).get(f.name)
        s = 0.0 if s is None or not np.isfinite(s) else float(s)
        out.append((f.name, float(h), float(math.hypot(f.tol, s))))
    return tuple(out)


def deviations(xp, feats: dict, target) -> dict:
    """:math:`z_f` of each target feature (``[...]``; capped, finite)."""
    out = {}
    for name, h, s in target:
        r = feats[name]
        if BY_NAME[name].log:
            z = xp.log(xp.maximum(r, 1e-9) / h) / s
        else:
            z = (r - h) / s
        out[name] = xp.clip(xp.where(xp.isfinite(z), z, Z_CAP), -Z_CAP, Z_CAP)
    return out


def human_likeness(xp, feats: dict, target):
    """:math:`H` (module docstring) of features ``feats`` against ``target``."""
    z = deviations(xp, feats, target)
    if not z:
        return xp.full(xp.shape(feats["stride_length"]), xp.nan)
    d2 = sum(v * v for v in z.values()) / len(z)
    return 100.0 / xp.sqrt(1.0 + d2)


def target_table(target) -> dict:
    """``{name: {"value", "tolerance"}}`` of a target, JSON-ready."""
    return {n: {"value": h, "tolerance": s} for n, h, s in target}


def parse_target(raw, where: str = "reference") -> tuple | None:
    """A target read back from JSON (:func:`target_table`), checked: ``None``
    where there is none; ``ValueError`` naming the feature where it is malformed."""
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise ValueError(f"{where}: human_gait is not a mapping")
    out = []
    for f in FEATURES:
        v = raw.get(f.name)
        if v is None:
            continue
        try:
            h, s = float(v["value"]), float(v["tolerance"])
        except (TypeError, KeyError, ValueError):
            raise ValueError(f"{where}: human_gait.{f.name} is malformed") from None
        if not (np.isfinite(h) and np.isfinite(s) and s > 0 and (h > 0 or not f.log)):
            raise ValueError(f"{where}: human_gait.{f.name} is out of range")
        out.append((f.name, h, s))
    unknown = set(raw) - set(BY_NAME)
    if unknown:
        raise ValueError(f"{where}: human_gait.{sorted(unknown)[0]} is not a gait feature")
    return tuple(out)
