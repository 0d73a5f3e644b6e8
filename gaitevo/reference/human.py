"""The human's own walk, for comparison with the robot's: the capture (or the
built-in normative gait) retargeted onto the robot's joints exactly as the
reference is, but without the robot's changes (stance pose, amplitude,
crouch, time scaling), with the same walk stretch the reference took.

:func:`human_walk` returns per-frame arrays for
:func:`gaitevo.reference.gait_metrics.gait_metrics` and the joint curves.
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
    """

    q: np.ndarray
    contact: np.ndarray
    feet: np.ndarray | None
    root: np.ndarray
    torso_rp: np.ndarray | None
    fs: float
    leg_m: float
    source: str


def _roll_pitch(R: np.ndarray) -> np.ndarray:
    """Roll and pitch (rad) of frames ``R[T, 3, 3]`` (columns: x forward, y left, z up)."""
    x, y = R[:, :, 0], R[:, :, 1]
    pitch = -np.arcsin(np.clip(x[:, 2], -1, 1))
    roll = np.arcsin(np.clip(y[:, 2], -1, 1))
    return np.stack([roll, pitch], axis=1)


def human_walk(files, robot: RobotSpec, opts: ReferenceOptions = ReferenceOptions()) -> HumanWalk:
    """The capture ``files`` (``[asf, amc]`` or ``[bvh]``; empty: the built-in
    normative gait, six strides) as a :class:`HumanWalk`."""
    from gaitevo.reference.retarget import apply_joint_map
    inf = np.full(robot.n_joints, np.inf)
    if not files:
        from gaitevo.reference.normative import normative_cycle
        c = normative_cycle(robot, opts.sole_tilt)
        n = len(c.q)
        reps = 6
        fs = n / c.stride_s
        root = np.cumsum(np.tile(c.root_vel, (reps, 1)), axis=0) / fs
        return HumanWalk(q=np.tile(c.q, (reps, 1)), contact=np.tile(c.contact > 0.5, (reps, 1)),
                         feet=None, root=root, torso_rp=None, fs=fs, leg_m=c.leg_length_m,
                         source="built-in normative gait")
    from gaitevo.reference.build import walk_stretch
    from gaitevo.reference.gait import flat_feet, foot_contacts
    from gaitevo.reference.retarget import human_channels, trunk_frames
    kin, _, _ = walk_stretch(files, opts)
    fs = kin.frame_rate_hz
    ch = human_channels(kin, flat_feet(kin, opts.contact_height_m), opts.sole_tilt)
    q, _, _ = apply_joint_map(ch, robot.joint_names, robot.joint_map, -inf, inf, 0.0)
    _, chest = trunk_frames(kin)
    return HumanWalk(q=np.asarray(q, float), contact=foot_contacts(kin, opts.contact_height_m),
                     feet=kin.foot_points()[:, :, 0], root=kin.root_position(),
                     torso_rp=_roll_pitch(chest), fs=fs, leg_m=kin.leg_length_m(),
                     source=kin.source)
