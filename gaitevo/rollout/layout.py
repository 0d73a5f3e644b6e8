"""Where things live in a compiled robot model: indices the episode reads.

Built once from a :class:`~gaitevo.robot.RobotSpec` and an ``MjModel``; every
field is a plain int or int array, so the same layout serves the MJX and the
native backends.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from gaitevo.robot import RobotSpec


@dataclasses.dataclass(frozen=True)
class ModelLayout:
    """Index maps into ``qpos``, ``qvel``, ``ctrl``, ``sensordata`` and bodies.

    Attributes:
      qpos_joint: ``int[J]`` qpos address of each actuated joint.
      qvel_joint: ``int[J]`` qvel address of each actuated joint.
      torso_body: body id whose height and tilt decide a fall.
      root_body: body id of the free-floating root.
      quat, gyro, acc: ``int[4] / int[3] / int[3]`` sensordata addresses.
      touch: ``int[2]`` sensordata addresses of (left, right) foot touch.
      weight_n: robot weight, N (normalises foot forces).
      foot_geoms: ``int[K]`` geoms that touch the floor (to set the start height).
    """

    qpos_joint: np.ndarray
    qvel_joint: np.ndarray
    torso_body: int
    root_body: int
    quat: np.ndarray
    gyro: np.ndarray
    acc: np.ndarray
    touch: np.ndarray
    weight_n: float
    foot_geoms: np.ndarray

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
        feet = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f) for f in spec.feet}
        pair_geoms = set(model.pair_geom1.tolist() + model.pair_geom2.tolist())
        foot_geoms = [g for g in pair_geoms if model.geom_bodyid[g] in feet]
        return cls(
            qpos_joint=np.array([model.jnt_qposadr[j] for j in joints]),
            qvel_joint=np.array([model.jnt_dofadr[j] for j in joints]),
            torso_body=int(torso), root_body=int(root),
            quat=sensor(spec.imu["quat"], 4), gyro=sensor(spec.imu["gyro"], 3),
            acc=sensor(spec.imu["accelerometer"], 3),
            touch=np.concatenate([sensor(spec.foot_touch[0], 1), sensor(spec.foot_touch[1], 1)]),
            weight_n=float(model.body_subtreemass[root] * -model.opt.gravity[2]),
            foot_geoms=np.array(sorted(foot_geoms)))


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
    g = layout.foot_geoms
    lowest = np.min(data.geom_xpos[g, 2] - model.geom_size[g, 0])
    root_qpos = model.jnt_qposadr[model.body_jntadr[layout.root_body]]
    qpos[root_qpos + 2] -= lowest
    return qpos
