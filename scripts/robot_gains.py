"""How well a robot's position gains track a reference: the measurement behind a robot
YAML's ``gains`` (docs/ROBOT.md).

For each scale of the robot's gains (kp and kv of every listed actuator times the
scale) it measures, natively:

* **tracking**: the reference played with the robot's root held in the air (reset
  to the start pose every physics step), RMS and peak error of the leg joints
  (degrees) and the peak actuator torque as a share of its limit;
* **standing**: the reference's first pose (or with ``--key`` the model's keyframe of
  that name, its controls) held for 3 s on the floor: the torso's height lost and
  its peak tilt;
* **playback**: the raw reference on the floor, no controller: seconds until the
  torso tilts past 45 degrees or drops below half its height (20 s: never).

A gain that tracks within a few degrees, stands, and keeps under the torque limits
is the one to ship; more stiffness is not free (contact chatter, a stiffer search).

    python scripts/robot_gains.py --robot ../shared/robots/unitree_g1/scene.xml \\
        --scales 0.5 0.67 1 1.33 2 --key knees_bent --json gains.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gaitevo.reference.normative import normative_reference  # noqa: E402
from gaitevo.robot import load_model, load_robot  # noqa: E402
from gaitevo.rollout.layout import ModelLayout, initial_qpos  # noqa: E402


def _tilt_deg(d, body) -> float:
    z = d.xmat[body].reshape(3, 3)[:, 2]
    return float(np.degrees(np.arccos(np.clip(z[2], -1, 1))))


def measure(spec, ref, seconds: float = 5.0, key: str | None = None) -> dict:
    m = load_model(spec)
    layout = ModelLayout.build(spec, m)
    q0 = initial_qpos(m, layout, ref.arrays.q[0])
    sub = int(round(ref.control_dt / m.opt.timestep))
    legs = [j for j, n in enumerate(spec.joint_names) if any(k in n for k in (
        "hip", "knee", "ank"))]
    qadr = m.jnt_qposadr[m.actuator_trnid[:, 0]]
    torso = m.body(spec.torso_body).id
    free = m.jnt_qposadr[m.body_jntadr[m.body(spec.root_body).id]]
    lim = np.where(m.actuator_forcelimited, m.actuator_forcerange[:, 1], np.inf)
    lim = np.where(np.isfinite(lim), lim, np.abs(m.jnt_actfrcrange[m.actuator_trnid[:, 0], 1]))
    # tracking, root held in the air
    d = mujoco.MjData(m)
    d.qpos[:] = q0
    d.qpos[free + 2] += 0.3
    hold = d.qpos[free:free + 7].copy()
    err, peak = [], 0.0
    steps = int(seconds / ref.control_dt)
    for t in range(steps):
        d.ctrl[:] = ref.arrays.q[t]
        for _ in range(sub):
            d.qpos[free:free + 7] = hold
            d.qvel[:6] = 0
            mujoco.mj_step(m, d)
        peak = max(peak, float(np.max(np.abs(d.actuator_force) / np.maximum(lim, 1e-9))))
        if t * ref.control_dt >= 1.0:  # after the ramp-in
            err.append(d.qpos[qadr[legs]] - ref.arrays.q[t + 1 if t + 1 < steps else t][legs])
    err = np.degrees(np.asarray(err))
    # standing
    d = mujoco.MjData(m)
    d.qpos[:] = q0 if key is None else m.key_qpos[m.key(key).id]
    hold_ctrl = ref.arrays.q[0] if key is None else m.key_ctrl[m.key(key).id]
    mujoco.mj_forward(m, d)
    h0, tilt = d.xpos[torso, 2], 0.0
    for _ in range(int(3.0 / m.opt.timestep)):
        d.ctrl[:] = hold_ctrl
        mujoco.mj_step(m, d)
        tilt = max(tilt, _tilt_deg(d, torso))
    drop = float(h0 - d.xpos[torso, 2])
    # playback
    d = mujoco.MjData(m)
    d.qpos[:] = q0
    mujoco.mj_forward(m, d)
    fell = None
    for t in range(min(ref.arrays.q.shape[0], int(20 / ref.control_dt))):
        d.ctrl[:] = ref.arrays.q[t]
        for _ in range(sub):
            mujoco.mj_step(m, d)
        if _tilt_deg(d, torso) > 45 or d.xpos[torso, 2] < 0.5 * h0:
            fell = (t + 1) * ref.control_dt
            break
    return {"rms_deg": float(np.sqrt(np.mean(err ** 2))), "peak_deg": float(np.abs(err).max()),
            "torque_share": peak, "stand_drop_m": drop, "stand_tilt_deg": tilt,
            "playback_s": 20.0 if fell is None else float(fell)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="qrio")
    ap.add_argument("--scales", type=float, nargs="+", default=[0.5, 1.0, 2.0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--key", help="stand from this keyframe of the model (default: the "
                    "reference's first pose)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    spec = load_robot(a.robot)
    ref = normative_reference(spec)
    rows = []
    print(f"{spec.name}: the built-in gait, {a.seconds:g} s held in the air; kp of the hips")
    print(f"{'scale':>6} {'hip kp':>7} {'rms deg':>8} {'peak deg':>9} {'torque':>7} "
          f"{'stand drop m':>13} {'tilt deg':>9} {'playback s':>11}")
    for s in a.scales:
        g = tuple((i, kp * s, kv * s) for i, kp, kv in spec.gains)
        r = measure(dataclasses.replace(spec, gains=g), ref, a.seconds, a.key) if g \
            else measure(spec, ref, a.seconds, a.key)
        r["scale"] = s
        r["hip_kp"] = g[0][1] if g else None
        rows.append(r)
        print(f"{s:6g} {r['hip_kp'] or 0:7.0f} {r['rms_deg']:8.2f} {r['peak_deg']:9.2f} "
              f"{r['torque_share']:7.2f} {r['stand_drop_m']:13.3f} {r['stand_tilt_deg']:9.1f} "
              f"{r['playback_s']:11.2f}")
    if a.json:
        a.json.write_text(json.dumps({"robot": spec.name, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
