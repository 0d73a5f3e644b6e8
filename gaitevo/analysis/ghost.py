"""The human's walk drawn beside the robot's, on the same clock (videos, the viewer)."""

from __future__ import annotations

import numpy as np

GHOST_SIDE_M = 2.5  # the human's walk is drawn this many leg lengths to the robot's left


def ghost_qpos(pb, robot_qpos: np.ndarray, t0: int = 0) -> np.ndarray | None:
    """``qpos[n, nq]``: the human's walk on the robot's body beside the robot's
    ``robot_qpos[n, nq]``, step by step on the episode's clock: the human's joint
    angles at the reference's gait phase (without the robot's stance, amplitude
    and crouch), level with the robot and :data:`GHOST_SIDE_M` leg lengths to its left, its lowest foot on the floor. None where the reference
    does not hold the human's gait cycle. ``t0``: the control step of the
    first row."""
    import mujoco
    from gaitevo.rollout.layout import lowest_point
    ref, L, m = pb.reference, pb.layout, pb.model
    if ref.human_cycle is None:
        return None
    n = len(robot_qpos)
    steps = np.minimum(np.arange(t0, t0 + n), len(ref.arrays.phase) - 1)
    phase = np.asarray(ref.arrays.phase, np.float64)[steps]
    q = ref.human_at(phase)
    xy = np.asarray(robot_qpos, np.float64)[:, L.root_qpos:L.root_qpos + 2]
    d = mujoco.MjData(m)
    out = np.tile(np.asarray(pb.qpos0, np.float64), (n, 1))
    for t in range(n):
        out[t, L.qpos_joint] = q[t]
        out[t, L.root_qpos:L.root_qpos + 3] = [xy[t, 0], xy[t, 1] + GHOST_SIDE_M
                                               * pb.spec.leg_length_m, 0.0]
        out[t, L.root_qpos + 3:L.root_qpos + 7] = [1, 0, 0, 0]
        d.qpos[:] = out[t]
        mujoco.mj_kinematics(m, d)
        out[t, L.root_qpos + 2] = -min(lowest_point(m, d, g) for g in L.foot_geoms)
    return out
