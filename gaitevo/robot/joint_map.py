"""A robot's joint map: which anatomical channel drives which robot joint.

The channels are the robot-agnostic joint angles that
:func:`gaitevo.reference.retarget.human_channels` computes (robot-world
convention: X forward, Y left, Z up; pitch about +Y, roll about +X, yaw about
+Z). A robot joint takes ``sign * scale * channel + offset``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

CHANNELS = (
    "l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee", "l_ankle_pitch", "l_ankle_roll",
    "r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee", "r_ankle_pitch", "r_ankle_roll",
    "waist_yaw", "waist_pitch", "waist_roll", "neck_yaw", "neck_pitch",
    "l_shoulder_pitch", "l_shoulder_roll", "l_elbow", "r_shoulder_pitch", "r_shoulder_roll",
    "r_elbow",
)


@dataclasses.dataclass(frozen=True)
class JointMapEntry:
    """Robot joint angle = ``sign * scale * channel + offset`` (radians)."""

    channel: str | None  # None: the joint holds ``offset``
    sign: float = 1.0
    scale: float = 1.0
    offset: float = 0.0


def apply_joint_map(channels: dict[str, np.ndarray], joint_names: tuple[str, ...],
                    joint_map: dict[str, JointMapEntry], lower: np.ndarray, upper: np.ndarray,
                    margin_rad: float = 0.02):
    """Channels -> robot joint angles, clipped inside ``[lower + m, upper - m]``.

    Returns:
      ``(q_unclipped[T, J], q[T, J], clipped_fraction{joint: float})``.
    """
    T = len(next(iter(channels.values())))
    raw = np.zeros((T, len(joint_names)))
    for j, name in enumerate(joint_names):
        e = joint_map.get(name)
        if e is None:
            continue
        base = channels[e.channel] if e.channel else 0.0
        raw[:, j] = e.sign * e.scale * base + e.offset
    lo = np.asarray(lower) + margin_rad
    hi = np.asarray(upper) - margin_rad
    q = np.clip(raw, lo, hi)
    frac = {n: float(np.mean((raw[:, j] < lo[j]) | (raw[:, j] > hi[j])))
            for j, n in enumerate(joint_names)}
    return raw, q, frac
