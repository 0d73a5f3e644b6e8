"""Forward kinematics of ASF/AMC and BVH motions into one common form.

Both readers' motions become a :class:`Kinematics`: for every segment (an ASF
bone, or a BVH joint and the bone to its first child) its start and end points
and its global rotation relative to the rest pose, per frame, in the robot's
world convention: **Z up, X forward at rest, Y to the subject's left**, metres.

CMU captures are Y-up with the subject facing +Z and +X to its left at rest,
so the change of frame is the cyclic permutation ``P``: ``(x, y, z)_robot =
(z, x, y)_cmu``, applied as ``p' = P p`` and ``R' = P R P^T``.

Rest-relative rotations make the two formats interchangeable: at the rest
pose every segment's rotation is the identity, and a segment's rotation
relative to its parent is ``G_parent^T @ G_child``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitevo.errors import InputFormatError
from gaitevo.mocap.asf import AmcMotion
from gaitevo.mocap.bvh import UNIT_CANDIDATES_M, BvhMotion
from gaitevo.mocap.rotations import euler_matrix

#: CMU (Y-up, facing +Z) to robot world (Z-up, facing +X).
P_CMU_TO_ROBOT = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])

@dataclasses.dataclass(frozen=True)
class Kinematics:
    """Per-frame segment geometry, robot world frame (Z-up), metres.

    Attributes:
      names: segment names, ``B`` of them, in the source's own naming.
      parents: parent index per segment (``-1`` for the root).
      start, end: ``float[T, B, 3]`` proximal and distal points.
      rot: ``float[T, B, 3, 3]`` global rotation relative to the rest pose.
      frame_rate_hz: capture rate.
      canonical: semantic segment (:data:`gaitevo.mocap.skeleton.SEGMENTS`) -> index;
        empty until :func:`with_segments` maps the skeleton.
      source: file path(s) it came from.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    start: np.ndarray
    end: np.ndarray
    rot: np.ndarray
    frame_rate_hz: float
    canonical: dict[str, int]
    source: str
    rest_start: np.ndarray | None = None  # float[B, 3]: the all-zero-channel pose
    rest_end: np.ndarray | None = None

    def drop_frames(self, n: int) -> "Kinematics":
        """The same motion without its first ``n`` frames."""
        return self.frames(n, self.n_frames)

    def frames(self, a: int, b: int) -> "Kinematics":
        """The same motion, frames ``a`` to ``b`` only."""
        return dataclasses.replace(self, start=self.start[a:b], end=self.end[a:b],
                                   rot=self.rot[a:b])

    def scaled(self, unit_m: float) -> "Kinematics":
        """Lengths times ``unit_m`` (rotations unchanged)."""
        rs = None if self.rest_start is None else self.rest_start * unit_m
        re_ = None if self.rest_end is None else self.rest_end * unit_m
        return dataclasses.replace(self, start=self.start * unit_m, end=self.end * unit_m,
                                   rest_start=rs, rest_end=re_)

    @property
    def n_frames(self) -> int:
        return int(self.start.shape[0])

    def seg(self, canonical: str) -> int:
        return self.canonical[canonical]

    def leg_length_rest(self) -> float:
        """Rest-pose hip-to-ankle length (mean of both legs), in the file's units."""
        if self.rest_start is None:
            return self.leg_length_m()
        seg = np.linalg.norm(self.rest_end - self.rest_start, axis=1)
        return float(np.mean([seg[self.seg(f"{s}_thigh")] + seg[self.seg(f"{s}_shank")]
                              for s in "lr"]))

    def root_position(self) -> np.ndarray:
        """``float[T, 3]``: the pelvis (root) point."""
        return self.start[:, self.seg("pelvis")]

    def foot_points(self) -> np.ndarray:
        """``float[T, 2, 2, 3]``: (left, right) x (ankle, toe) points."""
        out = []
        for side in ("l", "r"):
            f = self.seg(f"{side}_foot")
            out.append(np.stack([self.start[:, f], self.end[:, f]], axis=1))
        return np.stack(out, axis=1)

    def leg_length_m(self) -> float:
        """Rest-pose hip-to-ankle length (mean of both legs)."""
        lens = []
        for side in ("l", "r"):
            a = self.seg(f"{side}_thigh")
            b = self.seg(f"{side}_shank")
            lens.append(np.linalg.norm(self.end[0, a] - self.start[0, a])
                        + np.linalg.norm(self.end[0, b] - self.start[0, b]))
        return float(np.mean(lens))


def with_segments(kin: Kinematics, user_map: str | None = None) -> Kinematics:
    """``kin`` with its skeleton mapped onto semantic segments
    (:func:`gaitevo.mocap.skeleton.map_segments`)."""
    from gaitevo.mocap.skeleton import map_segments
    canonical, _ = map_segments(kin.names, kin.parents, kin.rest_start, kin.rest_end,
                                kin.source, user_map, motion=(kin.start, kin.end))
    return dataclasses.replace(kin, canonical=canonical)


def _to_robot(pos: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    P = P_CMU_TO_ROBOT
    return pos @ P.T, P @ rot @ P.T


def amc_kinematics(motion: AmcMotion, _rest: bool = True) -> Kinematics:
    """Forward kinematics of an AMC motion on its ASF skeleton.

    ``G_bone = G_parent @ C @ M @ C^-1`` and ``end = start + length * G_bone @ direction``.
    """
    rest = None
    if _rest:
        zero = dataclasses.replace(
            motion, root=np.zeros((1, 6)),
            channels={k: np.zeros((1, v.shape[1])) for k, v in motion.channels.items()})
        rest = amc_kinematics(zero, _rest=False)
    sk = motion.skeleton
    T = motion.n_frames
    order = ["root", *sk.topological_order()]
    index = {n: i for i, n in enumerate(order)}
    B = len(order)
    start = np.zeros((T, B, 3))
    end = np.zeros((T, B, 3))
    rot = np.zeros((T, B, 3, 3))
    parents = np.full(B, -1)
    # Root: translation plus the root rotation, axis-framed like a bone.
    root_rot_order = "".join(c[1].upper() for c in sk.root_order if c.startswith("r"))
    c_root = euler_matrix(sk.root_orientation_rad, sk.root_axis_order)
    rxyz = motion.root[:, 3:6]
    angles = np.stack([rxyz[:, "XYZ".index(a)] for a in root_rot_order], axis=-1)
    m_root = euler_matrix(angles, root_rot_order)
    rot[:, 0] = c_root @ m_root @ c_root.T
    start[:, 0] = end[:, 0] = motion.root[:, 0:3] + sk.root_position_m
    for name in order[1:]:
        b = sk.bones[name]
        i, p = index[name], index[b.parent]
        parents[i] = p
        C = b.axis_matrix
        rot_dofs = [d for d in b.dofs if d.startswith("r")]
        if rot_dofs:
            vals = motion.channels[name]
            cols = [vals[:, b.dofs.index(d)] for d in rot_dofs]
            M = euler_matrix(np.stack(cols, axis=-1), "".join(d[1].upper() for d in rot_dofs))
            local = C @ M @ C.T
        else:
            local = np.broadcast_to(np.eye(3), (T, 3, 3))
        rot[:, i] = rot[:, p] @ local
        start[:, i] = end[:, p]
        length = b.length_m
        if "l" in b.dofs:
            length = length + motion.channels[name][:, b.dofs.index("l")]
        end[:, i] = start[:, i] + np.asarray(length)[..., None] * (rot[:, i] @ b.direction)
    start, rot = _to_robot(start, rot)
    end = end @ P_CMU_TO_ROBOT.T
    names_t = tuple(order)
    return Kinematics(names=names_t, parents=parents, start=start, end=end, rot=rot,
                      frame_rate_hz=motion.frame_rate_hz,
                      canonical={},
                      source=f"{sk.source} + {motion.source}",
                      rest_start=None if rest is None else rest.start[0],
                      rest_end=None if rest is None else rest.end[0])


def bvh_kinematics(motion: BvhMotion, length_unit_m: float = 1.0,
                   rest_pose: bool = False) -> Kinematics:
    """Forward kinematics of a BVH motion (see :mod:`gaitevo.mocap.bvh`), lengths
    times ``length_unit_m`` (:func:`guess_unit` finds it from the mapped skeleton).

    A joint's position channels, where it has them, are its translation from
    its parent (they replace the OFFSET on their axes, as Blender's importer and
    bvhio read them; Bandai-Namco files repeat every OFFSET there). The rest pose
    (``rest_pose=True``, and :attr:`Kinematics.rest_start`) is the OFFSETs with
    no rotation."""
    joints = list(motion.joints.values())
    index = {j.name: i for i, j in enumerate(joints)}
    rest = None
    if not rest_pose:
        zero = dataclasses.replace(motion, values=np.zeros((1, motion.values.shape[1])))
        rest = bvh_kinematics(zero, length_unit_m, rest_pose=True)
    T, B = motion.n_frames, len(joints)
    slices = motion.channel_slices()
    pos = np.zeros((T, B, 3))
    rot = np.zeros((T, B, 3, 3))
    parents = np.array([index[j.parent] if j.parent else -1 for j in joints])
    for i, j in enumerate(joints):
        vals = motion.values[:, slices[j.name]]
        rot_ch = [(k, c[0]) for k, c in enumerate(j.channels) if c.endswith("rotation")]
        if rot_ch:
            ang = np.deg2rad(np.stack([vals[:, k] for k, _ in rot_ch], axis=-1))
            local = euler_matrix(ang, "".join(a for _, a in rot_ch), extrinsic=False)
        else:
            local = np.broadcast_to(np.eye(3), (T, 3, 3))
        trans = np.broadcast_to(j.offset * length_unit_m, (T, 3)).copy()
        for k, c in enumerate(j.channels):
            if c.endswith("position") and not rest_pose:
                trans[:, "XYZ".index(c[0])] = vals[:, k] * length_unit_m
        if parents[i] < 0:
            pos[:, i] = trans
            rot[:, i] = local
        else:
            p = parents[i]
            pos[:, i] = pos[:, p] + (rot[:, p] @ trans[..., None])[..., 0]
            rot[:, i] = rot[:, p] @ local
    # Segment end: first child's position, or the End Site.
    end = pos.copy()
    for i, j in enumerate(joints):
        kids = [k for k in range(B) if parents[k] == i]
        if kids:
            end[:, i] = pos[:, kids[0]]
        elif j.end_site is not None:
            end[:, i] = pos[:, i] + rot[:, i] @ (j.end_site * length_unit_m)
    start, rot = _to_robot(pos, rot)
    end = end @ P_CMU_TO_ROBOT.T
    return Kinematics(names=tuple(index), parents=parents, start=start, end=end, rot=rot,
                      frame_rate_hz=motion.frame_rate_hz, canonical={},
                      source=motion.source,
                      rest_start=None if rest is None else rest.start[0],
                      rest_end=None if rest is None else rest.end[0])


def guess_unit(kin: Kinematics) -> float:
    """The BVH unit (:data:`UNIT_CANDIDATES_M`) that makes the rest leg (thigh +
    shank of a mapped skeleton in file units) closest to 0.85 m."""
    leg = kin.leg_length_rest()
    if not np.isfinite(leg) or leg <= 0:
        raise InputFormatError("the rest pose's legs have no length; cannot infer the length "
                               "unit (give --bvh-unit)", kin.source)
    return min(UNIT_CANDIDATES_M.values(), key=lambda u: abs(np.log(leg * u / 0.85)))
