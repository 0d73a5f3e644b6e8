"""Where things live in a compiled robot model: indices the episode reads.

Built once from a :class:`~gaitevo.robot.RobotSpec` and an ``MjModel``; every
field is a plain int or int array, so the same layout serves the MJX and the
native backends.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from gaitevo.robot import RobotSpec, touch_sensors
from gaitevo.robot.model import VELOCIMETER


@dataclasses.dataclass(frozen=True)
class ModelLayout:
    """Index maps into ``qpos``, ``qvel``, ``ctrl``, ``sensordata`` and bodies.

    Attributes:
      qpos_joint: ``int[J]`` qpos address of each actuated joint.
      qvel_joint: ``int[J]`` qvel address of each actuated joint.
      torso_body: body id whose height and tilt decide a fall.
      root_body: body id of the free-floating root.
      root_qpos: qpos address of the root's free joint (x, y, z, quaternion).
      quat, gyro, acc, vel: ``int[4] / int[3] / int[3] / int[3]`` sensordata
        addresses (``vel``: the velocimeter gaitevo adds at the IMU).
      touch: ``int[2]`` sensordata addresses of (left, right) foot touch.
      weight_n: robot weight, N (normalises foot forces).
      foot_geoms: ``int[K]`` geoms that touch the floor (to set the start height).
      feet_body: ``int[2]`` body ids of the (left, right) feet.
    """

    qpos_joint: np.ndarray
    qvel_joint: np.ndarray
    torso_body: int
    root_body: int
    root_qpos: int
    quat: np.ndarray
    gyro: np.ndarray
    acc: np.ndarray
    vel: np.ndarray
    touch: np.ndarray
    weight_n: float
    foot_geoms: np.ndarray
    feet_body: np.ndarray

    @classmethod
    def build(cls, spec: RobotSpec, model: mujoco.MjModel) -> "ModelLayout":
        def jid(n):
            return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)

        def sensor(n, dim):
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, n)
            if i < 0:
                raise ValueError(f"robot {spec.name}: no sensor {n!r}")
            a = model.sensor_adr[i]
            return np.arange(a, a + dim)

        joints = [jid(n) for n in spec.joint_names]
        torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, spec.torso_body)
        root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, spec.root_body)
        feet_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f) for f in spec.feet]
        feet = set(feet_ids)
        pair_geoms = set(model.pair_geom1.tolist() + model.pair_geom2.tolist())
        foot_geoms = [g for g in pair_geoms if model.geom_bodyid[g] in feet]
        if not foot_geoms:  # no explicit pairs: the feet's colliding geoms
            foot_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] in feet
                          and (model.geom_contype[g] or model.geom_conaffinity[g])]
        return cls(
            qpos_joint=np.array([model.jnt_qposadr[j] for j in joints]),
            qvel_joint=np.array([model.jnt_dofadr[j] for j in joints]),
            torso_body=int(torso), root_body=int(root),
            root_qpos=int(model.jnt_qposadr[model.body_jntadr[root]]),
            quat=sensor(spec.imu["quat"], 4), gyro=sensor(spec.imu["gyro"], 3),
            acc=sensor(spec.imu["accelerometer"], 3), vel=sensor(VELOCIMETER, 3),
            touch=np.concatenate([sensor(n, 1) for n in touch_sensors(spec)]),
            weight_n=float(model.body_subtreemass[root] * -model.opt.gravity[2]),
            foot_geoms=np.array(sorted(foot_geoms)), feet_body=np.array(feet_ids))


def initial_qpos(model: mujoco.MjModel, layout: ModelLayout, q0: np.ndarray) -> np.ndarray:
    """The reference's first pose, root level and upright, lowest foot on the floor.

    Returns:
      ``float[nq]`` qpos (root at the origin in x, y).
    """
    data = mujoco.MjData(model)
    qpos = model.qpos0.copy()
    qpos[layout.qpos_joint] = q0
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    lowest = min(lowest_point(model, data, g) for g in layout.foot_geoms)
    qpos[layout.root_qpos + 2] -= lowest
    return qpos


def lowest_point(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> float:
    """Height of the lowest point of geom ``g`` (sphere, capsule or box), m."""
    z, size = data.geom_xpos[g, 2], model.geom_size[g]
    R = data.geom_xmat[g].reshape(3, 3)
    t = model.geom_type[g]
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return float(z - np.abs(R[2]) @ size)
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return float(z - size[0] - size[1] * abs(R[2, 2]))
    return float(z - size[0])
