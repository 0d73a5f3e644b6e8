"""Write a robot motion as Acclaim ASF + AMC (CMU viewers) and as BVH (Blender, bvhio).

ASF/AMC: the robot's kinematic tree becomes an ASF skeleton (CMU axes: Y up,
the robot facing +Z): every body offset is a dof-less bone and every hinge
joint a one-dof bone of negligible length, rotating about the CMU axis that
the joint's axis maps to (robot X, Y, Z are CMU Z, X, Y). Lengths are in
metres (``:units length 0.0254``), angles in degrees. CMU viewers play AMC at
120 frames per second, so the motion is resampled to 120 Hz (linear in joint
angles and root position, spherical in the root's orientation).

BVH: one joint per body, Y up and facing +Z like the ASF, offsets in metres,
each joint's rotation relative to its parent as ``Zrotation Xrotation
Yrotation`` (intrinsic), the root with its position; one frame per control
step, its period as ``Frame Time``.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np

from gaitevo.mocap.kinematics import P_CMU_TO_ROBOT as P
from gaitevo.mocap.rotations import matrix_to_euler

_AXIS_NAME = {0: "rx", 1: "ry", 2: "rz"}


def _bones(model: mujoco.MjModel):
    """(name, parent, direction_cmu, length_m, dof or None) in topological order."""
    out = []
    bone_of_body = {}
    for b in range(1, model.nbody):
        parent = model.body_parentid[b]
        pname = "root" if parent == 0 or model.body_jntnum[parent] and \
            model.jnt_type[model.body_jntadr[parent]] == mujoco.mjtJoint.mjJNT_FREE and \
            parent == 1 else bone_of_body.get(parent, "root")
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
        if model.body_jntnum[b] and model.jnt_type[model.body_jntadr[b]] == mujoco.mjtJoint.mjJNT_FREE:
            bone_of_body[b] = "root"
            continue
        off = model.body_pos[b]
        last = pname
        if np.linalg.norm(off) > 1e-9:
            d = P.T @ off
            out.append((f"{name}_offset", pname, d / np.linalg.norm(d), float(np.linalg.norm(off)),
                        None))
            last = f"{name}_offset"
        for k in range(model.body_jntnum[b]):
            j = model.body_jntadr[b] + k
            axis = P.T @ model.jnt_axis[j]
            ax = int(np.argmax(np.abs(axis)))
            jname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            out.append((jname, last, np.array([0.0, 1.0, 0.0]), 1e-6,
                        (_AXIS_NAME[ax], float(np.sign(axis[ax])), j)))
            last = jname
        bone_of_body[b] = last
    return out


def write_asf(path, model: mujoco.MjModel, name: str = "robot") -> Path:
    bones = _bones(model)
    lines = ["# gaitevo robot skeleton", ":version 1.10", f":name {name}", ":units",
             "  mass 1.0", "  length 0.0254", "  angle deg", ":root", "   order TX TY TZ RX RY RZ",
             "   axis XYZ", "   position 0 0 0", "   orientation 0 0 0", ":bonedata"]
    for i, (bname, _, d, length, dof) in enumerate(bones, start=1):
        lines += ["  begin", f"     id {i}", f"     name {bname}",
                  f"     direction {d[0]:.9g} {d[1]:.9g} {d[2]:.9g}", f"     length {length:.9g}",
                  "     axis 0 0 0 XYZ"]
        if dof:
            lo, hi = np.degrees(model.jnt_range[dof[2]])
            if dof[1] < 0:
                lo, hi = -hi, -lo
            lines += [f"    dof {dof[0]}", f"    limits ({lo:.6g} {hi:.6g})"]
        lines.append("  end")
    lines += [":hierarchy", "  begin"]
    parents = {}
    for bname, parent, *_ in bones:
        parents.setdefault(parent, []).append(bname)
    for parent, kids in parents.items():
        lines.append(f"    {parent} {' '.join(kids)}")
    lines += ["  end"]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


AMC_HZ = 120.0


def resample(qpos: np.ndarray, dt: float, rate_hz: float, root_adr: int = 0) -> np.ndarray:
    """``qpos[T, nq]`` sampled every ``dt`` s, at ``rate_hz`` over the same span."""
    from scipy.spatial.transform import Rotation, Slerp
    qpos = np.asarray(qpos, dtype=np.float64)
    T = len(qpos)
    t = np.arange(T) * dt
    tn = np.arange(int(np.floor(t[-1] * rate_hz + 1e-9)) + 1) / rate_hz if T > 1 else t
    out = np.stack([np.interp(tn, t, qpos[:, j]) for j in range(qpos.shape[1])], axis=1)
    if T > 1:
        q = qpos[:, root_adr + 3:root_adr + 7]
        rot = Slerp(t, Rotation.from_quat(q[:, [1, 2, 3, 0]]))(tn).as_quat()
        out[:, root_adr + 3:root_adr + 7] = rot[:, [3, 0, 1, 2]]
    return out


def write_amc(path, model: mujoco.MjModel, qpos: np.ndarray, dt: float) -> Path:
    """``qpos[T, nq]`` (a free root first, one row every ``dt`` s) as 120 Hz AMC
    frames for :func:`write_asf`'s skeleton."""
    bones = [b for b in _bones(model) if b[4]]
    lines = ["# gaitevo robot motion: 120 frames per second (resampled from the "
             f"{1 / dt:g} Hz control rate)", ":FULLY-SPECIFIED", ":DEGREES"]
    for t, q in enumerate(resample(qpos, dt, AMC_HZ), start=1):
        pos = P.T @ q[:3]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q[3:7])
        Rc = P.T @ R.reshape(3, 3) @ P
        c, b, a = np.degrees(matrix_to_euler(Rc, "ZYX"))  # Rz(c) Ry(b) Rx(a)
        lines.append(str(t))
        lines.append(f"root {pos[0]:.6f} {pos[1]:.6f} {pos[2]:.6f} {a:.6f} {b:.6f} {c:.6f}")
        for bname, _, _, _, (ax, sign, j) in bones:
            lines.append(f"{bname} {sign * np.degrees(q[model.jnt_qposadr[j]]):.6f}")
    return _write(path, lines)


def _write(path, lines) -> Path:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, path)
    return path


def _subtree(model: mujoco.MjModel, root: int) -> list[int]:
    """Bodies of ``root``'s subtree in depth-first order (parents first)."""
    kids = {b: [] for b in range(model.nbody)}
    for b in range(1, model.nbody):
        kids[int(model.body_parentid[b])].append(b)
    out, stack = [], [root]
    while stack:
        b = stack.pop()
        out.append(b)
        stack.extend(reversed(kids[b]))
    return out


def bvh_rotations(model: mujoco.MjModel, qpos: np.ndarray, root: int = 1):
    """``(bodies, pos[T, 3], euler_deg[T, B, 3])``: the root's position and each
    body's rotation relative to its parent, in BVH axes (Y up), intrinsic ZXY."""
    from scipy.spatial.transform import Rotation
    bodies = _subtree(model, root)
    parents = np.array([model.body_parentid[b] for b in bodies])
    data = mujoco.MjData(model)
    T = len(qpos)
    pos, local = np.zeros((T, 3)), np.zeros((T, len(bodies), 3, 3))
    for t, q in enumerate(np.asarray(qpos)):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        pos[t] = P.T @ data.xpos[root]
        xmat = data.xmat.reshape(-1, 3, 3)
        local[t] = np.swapaxes(xmat[parents], -1, -2) @ xmat[bodies]
        local[t, 0] = xmat[root]  # the root's rotation is its world rotation
    eul = Rotation.from_matrix((P.T @ local @ P).reshape(-1, 3, 3)).as_euler("ZXY", degrees=True)
    return bodies, pos, eul.reshape(T, len(bodies), 3)


def write_bvh(path, model: mujoco.MjModel, qpos: np.ndarray, dt: float, root: int = 1) -> Path:
    """``qpos[T, nq]`` (one row every ``dt`` s) as a BVH file (module docstring)."""
    bodies, pos, eul = bvh_rotations(model, qpos, root)
    kids = {b: [c for c in bodies if model.body_parentid[c] == b] for b in bodies}
    lines = ["HIERARCHY"]

    def joint(b, depth):
        pad = "  " * depth
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        off = np.zeros(3) if b == root else P.T @ model.body_pos[b]
        lines.append(f"{pad}{'ROOT' if b == root else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}")
        ch = "6 Xposition Yposition Zposition " if b == root else "3 "
        lines.append(f"{pad}  CHANNELS {ch}Zrotation Xrotation Yrotation")
        for c in kids[b]:
            joint(c, depth + 1)
        if not kids[b]:
            lines.extend([f"{pad}  End Site", pad + "  {",
                          f"{pad}    OFFSET 0.000000 0.000000 0.000000", pad + "  }"])
        lines.append(pad + "}")

    joint(root, 0)
    lines += ["MOTION", f"Frames: {len(pos)}", f"Frame Time: {dt:.6f}"]
    for t in range(len(pos)):
        vals = list(pos[t]) + list(eul[t].ravel())
        lines.append(" ".join(f"{v:.6f}" for v in vals))
    return _write(path, lines)
