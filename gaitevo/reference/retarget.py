r"""Human segment kinematics -> robot joint angles.

Two steps, so that any robot with a joint map can be used:

1. :func:`human_channels` turns a :class:`~gaitevo.mocap.Kinematics` into
   *anatomical channels* in the robot-world convention (X forward, Y left,
   Z up; a positive pitch rotates about +Y, so a thigh swung forward has a
   negative hip pitch). The serial chains assumed are those of a typical small
   humanoid: hip yaw-roll-pitch :math:`R_z R_x R_y`, knee pitch, ankle
   pitch-roll :math:`R_y R_x`, waist yaw-pitch, neck yaw-pitch, shoulder
   pitch-roll :math:`R_y R_x`, elbow pitch. Pitch and roll come from segment
   *directions* (thigh, shank, foot, upper arm, forearm), so the rest pose of
   the capture (CMU's 20-degree-abducted legs, T-pose arms) does not leak in;
   the trunk comes from rest-relative segment rotations. With flat-foot frames
   (:func:`sole_frames`, what the reference builder passes) the legs hang
   from the pelvis's level heading frame, hip yaw is the sole's heading and
   the ankles put the robot's sole where the human's is; without them, yaw
   comes from the thigh's rotation and the ankles from the rest pose.
2. :func:`gaitevo.robot.joint_map.apply_joint_map` maps channels onto the robot's joints with each
   entry's ``sign``, ``scale`` and ``offset``, and clips to the joint limits,
   reporting the clipped fraction per joint.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitevo.mocap.kinematics import Kinematics
from gaitevo.mocap.rotations import axis_rotation, matrix_to_euler
from gaitevo.robot.joint_map import CHANNELS, JointMapEntry, apply_joint_map  # noqa: F401

def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _in(frame: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``frame^T @ v`` batched: world vector ``v[T,3]`` in ``frame[T,3,3]``."""
    return np.einsum("tji,tj->ti", frame, v)


def _heading(R: np.ndarray, axis: int = 0) -> np.ndarray:
    """The yaw-only part of rotations ``R[T, 3, 3]``: their x axis (``axis=0``)
    or y axis (``axis=1``; a sole's, level through heel strikes and toe-offs)
    projected on the floor."""
    a = R[:, :, axis].copy()
    a[:, 2] = 0
    a = _unit(a)
    z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), a.shape)
    x = a if axis == 0 else np.cross(a, z)
    return np.stack([x, np.cross(z, x), z], axis=2)


def _rest_pose(kin: Kinematics) -> Kinematics | None:
    """The capture's all-zero-channel pose as a one-frame Kinematics."""
    if kin.rest_start is None:
        return None
    B = len(kin.names)
    return dataclasses.replace(kin, start=kin.rest_start[None], end=kin.rest_end[None],
                               rot=np.broadcast_to(np.eye(3), (1, B, 3, 3)).copy(),
                               rest_start=None, rest_end=None)


def sole_frames(kin: Kinematics, flat: np.ndarray, tilt: float = 1.0) -> dict[str, np.ndarray]:
    r"""World rotation of each human sole, ``{side: float[T, 3, 3]}``.

    A foot segment runs from the ankle to the toe base, so a flat foot points
    some 20 degrees down and its frame is not the sole's. The sole frame is
    the segment frame times a constant :math:`C` found from the frames where
    that foot is flat on the floor (``flat[T, 2]``, left and right):
    :math:`z_C` is the segment-local direction closest to world up over those
    frames, :math:`x_C` the segment direction made orthogonal to it, so a
    flat human foot has a level sole frame whose x axis points along the foot.

    ``tilt`` scales each sole's tilt away from level (its rotation vector
    relative to the level frame of the same heading): 1 keeps the human's heel
    strikes and toe-offs, 0 keeps every sole level, as a flat-footed robot
    gait does.
    """
    seg = kin.seg
    out = {}
    for k, side in enumerate("lr"):
        ft = seg(f"{side}_foot")
        R = kin.rot[:, ft]
        w = flat[:, k].astype(bool)
        if not w.any():
            w = np.ones(len(R), bool)
        up = _unit(np.einsum("tji,j->ti", R[w], np.array([0.0, 0.0, 1.0])).mean(0))
        d = _unit(np.einsum("tji,tj->ti", R[w], _unit(kin.end[w, ft] - kin.start[w, ft])).mean(0))
        x = _unit(d - (d @ up) * up)
        C = np.stack([x, np.cross(up, x), up], axis=1)
        S = R @ C
        if tilt != 1.0:
            from scipy.spatial.transform import Rotation
            H = _heading(S, axis=1)
            D = Rotation.from_matrix(np.einsum("tji,tjk->tik", H, S)).as_rotvec()
            S = H @ Rotation.from_rotvec(tilt * D).as_matrix()
        out[side] = S
    return out


def _frame_from(y: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Frames ``[T, 3, 3]`` with z along ``up``, y along ``y`` made orthogonal to it."""
    z = _unit(up)
    y = _unit(y - np.sum(y * z, axis=-1, keepdims=True) * z)
    return np.stack([np.cross(y, z), y, z], axis=2)


def trunk_frames(kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis and chest frames ``[T, 3, 3]`` (x forward, y left, z up) from the
    skeleton's geometry, not its bone rotations (whose rest orientations differ
    between conventions): the pelvis's y runs from the right hip to the left, its
    z from the hips' midpoint up to the chest; the chest's y runs from the right
    shoulder to the left, its z up the chest segment to the neck."""
    seg, c = kin.seg, kin.canonical
    hips = kin.start[:, seg("l_thigh")], kin.start[:, seg("r_thigh")]
    chest0 = kin.start[:, seg("chest")]
    Fp = _frame_from(hips[0] - hips[1], chest0 - 0.5 * (hips[0] + hips[1]))
    neck = kin.start[:, c["neck"]] if "neck" in c else kin.end[:, seg("chest")]
    up = neck - chest0
    short = np.linalg.norm(up, axis=-1) < 1e-6  # a chest of no length: up from the hips
    up[short] = (neck - 0.5 * (hips[0] + hips[1]))[short]
    Ft = _frame_from(kin.start[:, seg("l_upperarm")] - kin.start[:, seg("r_upperarm")], up)
    return Fp, Ft


def human_channels(kin: Kinematics, flat: np.ndarray | None = None,
                   sole_tilt: float = 1.0) -> dict[str, np.ndarray]:
    """Anatomical joint angles per frame.

    The ankle angles put the robot's sole where the human's is. With
    ``flat[T, 2]`` (frames where each foot is flat on the floor) the human
    sole frame comes from :func:`sole_frames`, so a foot flat on the floor
    maps to a robot sole flat on the floor whatever the bone conventions of
    the capture; without it, the angles are measured from the capture's rest
    pose (where CMU's foot is rolled and pitched with its 20-degree-abducted
    leg).

    Returns:
      ``{channel: float[T]}`` radians, for every name in :data:`CHANNELS`.
    """
    seg = kin.seg
    Fp, Ft = trunk_frames(kin)
    soles = sole_frames(kin, flat, sole_tilt) if flat is not None else None
    # With soles, the legs hang from the pelvis's level heading frame, so the
    # robot's pelvis stays level over flat soles (the capture's pelvic tilt
    # and obliquity, often asymmetric, would otherwise lean the whole robot).
    Fl = _heading(Fp) if soles is not None else Fp
    out: dict[str, np.ndarray] = {}
    for side in ("l", "r"):
        th, sh, ft = seg(f"{side}_thigh"), seg(f"{side}_shank"), seg(f"{side}_foot")
        # Hip: yaw from the thigh's rotation (or, with soles, the heading of
        # the sole in the pelvis frame: the robot has no shank rotation, and a
        # thigh twist that the capture measures poorly would turn its feet
        # and so its walk), pitch/roll from the thigh's direction.
        if soles is not None:
            y = _in(Fl, soles[side][:, :, 1])  # the lateral axis: level through toe-offs
            yaw = np.arctan2(-y[:, 0], y[:, 1])
        else:
            rel = np.einsum("tji,tjk->tik", Fp, kin.rot[:, th])
            yaw = matrix_to_euler(rel, "ZXY")[:, 0]
        d = _in(Fl, _unit(kin.end[:, th] - kin.start[:, th]))
        d = np.einsum("tij,tj->ti", axis_rotation("Z", -yaw), d)
        pitch = np.arcsin(np.clip(-d[:, 0], -1, 1))
        roll = np.arctan2(d[:, 1], -d[:, 2])
        F_thigh = Fl @ axis_rotation("Z", yaw) @ axis_rotation("X", roll) @ axis_rotation("Y", pitch)
        # Knee: shank direction in the robot thigh frame.
        s = _in(F_thigh, _unit(kin.end[:, sh] - kin.start[:, sh]))
        knee = np.arctan2(-s[:, 0], -s[:, 2])
        F_shank = F_thigh @ axis_rotation("Y", knee)
        # Ankle: foot direction (pitch) and lateral axis (roll) in the shank frame.
        f = _in(F_shank, _unit(kin.end[:, ft] - kin.start[:, ft]))
        foot_pitch = np.arctan2(-f[:, 2], f[:, 0])
        lat = _in(F_shank, kin.rot[:, ft][:, :, 1])
        lat = np.einsum("tij,tj->ti", axis_rotation("Y", -foot_pitch), lat)
        ankle_roll = np.arctan2(lat[:, 2], lat[:, 1])
        if soles is not None:
            # Sole in the shank frame, A = R_y(pitch) R_x(roll): a sole flat
            # on the human's floor is flat on the robot's.
            A = np.einsum("tji,tjk->tik", F_shank, soles[side])
            foot_pitch = np.arctan2(-A[:, 2, 0], A[:, 0, 0])
            ankle_roll = np.arctan2(-A[:, 1, 2], A[:, 1, 1])
        out[f"{side}_hip_yaw"] = yaw
        out[f"{side}_hip_roll"] = roll
        out[f"{side}_hip_pitch"] = pitch
        out[f"{side}_knee"] = knee
        out[f"{side}_ankle_pitch"] = foot_pitch
        out[f"{side}_ankle_roll"] = ankle_roll
    waist = matrix_to_euler(np.einsum("tji,tjk->tik", Fp, Ft), "ZYX")
    out["waist_yaw"], out["waist_pitch"], out["waist_roll"] = waist[:, 0], waist[:, 1], waist[:, 2]
    hd = _in(Ft, _unit(kin.end[:, seg("head")] - kin.start[:, seg("head")]))
    out["neck_yaw"] = np.zeros(len(hd))  # a direction has no twist; the head's turn is left out
    out["neck_pitch"] = np.arctan2(hd[:, 0], hd[:, 2])
    for side in ("l", "r"):
        ua, fa = seg(f"{side}_upperarm"), seg(f"{side}_forearm")
        a = _in(Ft, _unit(kin.end[:, ua] - kin.start[:, ua]))
        roll = np.arcsin(np.clip(a[:, 1], -1, 1))
        pitch = np.arctan2(-a[:, 0], -a[:, 2])
        F_ua = Ft @ axis_rotation("Y", pitch) @ axis_rotation("X", roll)
        e = _in(F_ua, _unit(kin.end[:, fa] - kin.start[:, fa]))
        out[f"{side}_shoulder_pitch"] = pitch
        out[f"{side}_shoulder_roll"] = roll
        out[f"{side}_elbow"] = np.arctan2(-e[:, 0], -e[:, 2])
    rest = _rest_pose(kin) if soles is None else None
    if rest is not None:
        at_rest = human_channels(rest)
        for side in ("l", "r"):
            for j in ("ankle_pitch", "ankle_roll"):
                out[f"{side}_{j}"] = out[f"{side}_{j}"] - at_rest[f"{side}_{j}"][0]
    return out


