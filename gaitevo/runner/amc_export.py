"""Write a robot motion as Acclaim ASF + AMC, so CMU mocap viewers can play it.

The robot's kinematic tree becomes an ASF skeleton (CMU axes: Y up, the robot
facing +Z): every body offset is a dof-less bone and every hinge joint a
one-dof bone of negligible length, rotating about the CMU axis that the
joint's axis maps to (robot X, Y, Z are CMU Z, X, Y). Lengths are in metres
(``:units length 0.0254``), angles in degrees. The AMC has one frame per
control step: the root's position and orientation and each joint's angle.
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


def write_amc(path, model: mujoco.MjModel, qpos: np.ndarray) -> Path:
    """``qpos[T, nq]`` (a free root first) as AMC frames for :func:`write_asf`'s skeleton."""
    bones = [b for b in _bones(model) if b[4]]
    lines = ["# gaitevo robot motion", ":FULLY-SPECIFIED", ":DEGREES"]
    for t, q in enumerate(np.asarray(qpos), start=1):
        pos = P.T @ q[:3]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q[3:7])
        Rc = P.T @ R.reshape(3, 3) @ P
        c, b, a = np.degrees(matrix_to_euler(Rc, "ZYX"))  # Rz(c) Ry(b) Rx(a)
        lines.append(str(t))
        lines.append(f"root {pos[0]:.6f} {pos[1]:.6f} {pos[2]:.6f} {a:.6f} {b:.6f} {c:.6f}")
        for bname, _, _, _, (ax, sign, j) in bones:
            lines.append(f"{bname} {sign * np.degrees(q[model.jnt_qposadr[j]]):.6f}")
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, path)
    return path
