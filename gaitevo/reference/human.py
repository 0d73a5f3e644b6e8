"""The human's own walk, for comparison with the robot's: the capture (or the
built-in normative gait) retargeted onto the robot's joints exactly as the
reference is, but without the robot's changes (stance pose, amplitude,
crouch, time scaling), with the same walk stretch the reference took.

:func:`walk_of` makes a :class:`HumanWalk` of a capture's walk stretch
(:func:`gaitevo.reference.capture.human_walk` of its files or the built-in
gait): per-frame arrays for :func:`gaitevo.reference.gait_metrics.gait_metrics`,
the joint curves and the gait features (:func:`gait_features`,
:func:`gait_target`, :func:`human_gait_meta`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitevo.reference.options import ReferenceOptions
from gaitevo.robot import RobotSpec


@dataclasses.dataclass(frozen=True)
class HumanWalk:
    """A walk sampled at ``fs`` Hz (module docstring).

    Attributes:
      q: ``float[T, J]`` robot-joint angles of the human (rad).
      contact: ``bool[T, 2]``. feet: ``float[T, 2, 3]`` ankle points (m) or None.
      root: ``float[T, 3]`` (m). torso_rp: ``float[T, 2]`` roll, pitch (rad) or None.
      leg_m: hip-to-ankle length (m). source: what it came from.
      yaw: ``float[T]`` the pelvis's heading (rad) or None (straight ahead).
      stride_s: seconds a stride (the gait cycle's period).
    """

    q: np.ndarray
    contact: np.ndarray
    feet: np.ndarray | None
    root: np.ndarray
    torso_rp: np.ndarray | None
    fs: float
    leg_m: float
    source: str
    yaw: np.ndarray | None = None
    stride_s: float = float("nan")


def _roll_pitch(R: np.ndarray) -> np.ndarray:
    """Roll and pitch (rad) of frames ``R[T, 3, 3]`` (columns: x forward, y left, z up)."""
    x, y = R[:, :, 0], R[:, :, 1]
    pitch = -np.arcsin(np.clip(x[:, 2], -1, 1))
    roll = np.arcsin(np.clip(y[:, 2], -1, 1))
    return np.stack([roll, pitch], axis=1)


def walk_of(kin, robot: RobotSpec, opts: ReferenceOptions = ReferenceOptions(),
            stride_s: float | None = None) -> HumanWalk:
    """The walk stretch ``kin`` (:class:`~gaitevo.mocap.kinematics.Kinematics`) as a
    :class:`HumanWalk`; ``stride_s``: its gait cycle's period, if known (else found)."""
    from gaitevo.reference.gait import flat_feet, foot_contacts, stride_period
    from gaitevo.reference.retarget import apply_joint_map, human_channels, trunk_frames
    inf = np.full(robot.n_joints, np.inf)
    fs = kin.frame_rate_hz
    ch = human_channels(kin, flat_feet(kin, opts.contact_height_m), opts.sole_tilt)
    q, _, _ = apply_joint_map(ch, robot.joint_names, robot.joint_map, -inf, inf, 0.0)
    pelvis, chest = trunk_frames(kin)
    if stride_s is None:
        legs = np.stack([ch[f"{s}_{j}"] for s in "lr" for j in ("hip_pitch", "knee",
                                                                 "ankle_pitch")], 1)
        try:
            stride_s = stride_period(legs, fs)
        except ValueError:
            stride_s = float("nan")
    return HumanWalk(q=np.asarray(q, float), contact=foot_contacts(kin, opts.contact_height_m),
                     feet=kin.foot_points()[:, :, 0], root=kin.root_position(),
                     torso_rp=_roll_pitch(chest), fs=fs, leg_m=kin.leg_length_m(),
                     source=kin.source, yaw=np.arctan2(pelvis[:, 1, 0], pelvis[:, 0, 0]),
                     stride_s=float(stride_s))


#: What the built-in normative gait's curves cannot give (it has no feet or
#: trunk): ``feature: (value, spread)``, the geometric mean of six real walks'
#: own values (CMU 35_01, 02_01 and 16_15, SFU 0007, Bandai-Namco 1 and 2, by
#: :func:`gait_features` on each capture) and the spread of their logs between
#: walks; ``python scripts/human_gait.py`` prints them.
NORMATIVE_EXTRA = {"step_width": (0.133, 0.340), "clearance": (0.137, 0.112),
                   "pitch_sway": (3.175, 0.224), "roll_sway": (3.306, 0.427)}


def _sums(walk: HumanWalk, a: int, b: int) -> dict:
    """:func:`gaitevo.objectives.gait.step_sums` over frames ``a:b`` of ``walk``."""
    from gaitevo.objectives.gait import GaitStep, step_sums
    n = b - a
    root = walk.root[a:b + 1]
    d = root[-1, :2] - root[0, :2]
    fwd = d / max(np.linalg.norm(d), 1e-9)
    dx = np.diff(walk.root[a:b + 1, :2], axis=0) @ fwd
    feet = walk.feet[a:b] if walk.feet is not None else np.zeros((n, 2, 3))
    rp = walk.torso_rp[a:b] if walk.torso_rp is not None else np.zeros((n, 2))
    yaw = walk.yaw[a:b] if walk.yaw is not None else np.full(n, np.arctan2(fwd[1], fwd[0]))
    g = GaitStep(np.ones(n), walk.contact[a:b].astype(float), feet, yaw, rp, dx)
    return {k: float(np.sum(v)) for k, v in step_sums(np, g).items()}


def gait_features(walk: HumanWalk, a: int = 0, b: int | None = None) -> dict:
    """The human's :func:`gaitevo.objectives.gait.features` over frames ``a:b``
    (the whole walk by default), measured as the robot's are; NaN where its data
    cannot give one (no feet, no trunk)."""
    from gaitevo.objectives.gait import features
    b = len(walk.root) - 1 if b is None else b
    f = features(np, _sums(walk, a, b), 0.0, 0.0, 1.0 / walk.fs, walk.stride_s, walk.leg_m)
    out = {k: float(v) for k, v in f.items()}
    if walk.feet is None:
        out["step_width"] = out["clearance"] = float("nan")
    if walk.torso_rp is None:
        out["pitch_sway"] = out["roll_sway"] = float("nan")
    return out


def gait_target(walk: HumanWalk) -> tuple[dict, dict, tuple]:
    """``(features, spread, target)``: the human's gait features
    (:func:`gait_features`), their spread from stride to stride (the standard
    deviation over its strides, of the log for a ratio feature; none with fewer
    than two strides) and the score's target
    (:func:`gaitevo.objectives.gait.target_from`). The built-in gait takes
    :data:`NORMATIVE_EXTRA` for what it cannot give."""
    from gaitevo.objectives.gait import BY_NAME, target_from
    from gaitevo.reference.gait_metrics import strides
    feats = gait_features(walk)
    spans = strides(walk.contact[:, 0], min_frames=max(2, int(0.3 * walk.stride_s * walk.fs)))
    spread = {}
    if len(spans) >= 2:
        per = [gait_features(walk, a, b) for a, b in spans]
        for k in feats:
            v = np.array([p[k] for p in per], float)
            if BY_NAME[k].log:
                v = np.log(np.where(v > 0, v, np.nan))
            v = v[np.isfinite(v)]
            if len(v) >= 2:
                spread[k] = float(np.std(v, ddof=1))
    for k, (value, sd) in NORMATIVE_EXTRA.items() if walk.feet is None else ():
        if not np.isfinite(feats.get(k, np.nan)):
            feats[k] = value
            spread[k] = sd
    return feats, spread, target_from(feats, spread)


def human_gait_meta(walk: HumanWalk) -> dict:
    """The reference meta's ``human_gait`` (the human-likeness score's target,
    :func:`gaitevo.objectives.gait.target_table`) and ``human_gait_features``
    (the human's features and their stride-to-stride spread) of ``walk``."""
    from gaitevo.objectives.gait import target_table
    feats, spread, target = gait_target(walk)
    return {"human_gait": target_table(target),
            "human_gait_features": {k: {"value": v, "spread": spread.get(k)}
                                    for k, v in feats.items() if np.isfinite(v)}}
