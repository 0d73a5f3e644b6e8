#!/usr/bin/env python
"""Play a gaitevo walker: the controller in controller.json on MuJoCo. Needs only mujoco, numpy.

    python play_controller.py controller.json            # prints time walked, distance, heading
    python play_controller.py controller.json --view     # MuJoCo's viewer, in real time

Every control step (``control_dt`` s) it reads the torso IMU (orientation, angular velocity,
velocimeter) and the feet's touch sensors, builds the observation ``o``, adds the network's
corrections ``0.5 tanh(W o + b)`` (rad) to the reference's targets, clips them to the actuators'
ranges and runs ``substeps`` physics steps; a phase-rate output reads the reference at a running
step ``s`` advancing ``1 + r``. It stops at a fall: torso low or tilted, behind the pace or off
course. Its heading is the torso's mean direction over the last stride, as gaitevo's."""
import argparse
import json
import math
import os
import time

import mujoco
import numpy as np


def load(path):
    """The controller (a dict of numpy arrays and numbers) and its MuJoCo model."""
    with open(path) as f:
        c = arrays(json.load(f))
    folder = os.path.dirname(os.path.abspath(path))
    return c, mujoco.MjModel.from_binary_path(os.path.join(folder, c["model_file"]))


def arrays(c):
    """``c`` (controller.json's content) with its tables and weights as float64 arrays
    (the reference's targets and phase, and the weights, are float32 values, as in gaitevo)."""
    c, f32 = dict(c), lambda v: np.asarray(v, dtype=np.float32).astype(np.float64)
    for k in ("pace_x", "qpos0", "ctrl_lo", "ctrl_hi", "q_ref", "phase"):
        c[k] = f32(c[k]) if k in ("q_ref", "phase") else np.asarray(c[k], dtype=np.float64)
    c["layers"] = [(f32(L["W"]), f32(L["b"])) for L in c["network"]["layers"]]
    return c


def reference_at(c, s):
    """The reference's targets and gait phase at running step ``s``, linearly between steps."""
    i = min(max(math.floor(s), 0), len(c["q_ref"]) - 2)
    f, ph = min(max(s - i, 0.0), 1.0), c["phase"]
    return c["q_ref"][i] * (1 - f) + c["q_ref"][i + 1] * f, ph[i] + f * ((ph[i + 1] - ph[i]) % 1.0)


def observe(c, sd, qpos, q_ref, phase):
    """The network's input from sensordata ``sd``, ``qpos`` and the reference's targets, phase."""
    s, a = c["observation"], c["sensors"]
    w, x, y, z = sd[a["quat"]]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    sc = np.stack([np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)])
    parts = [np.stack([roll, pitch]) / s["roll_pitch_scale_rad"],
             sd[a["gyro"]] / s["gyro_scale_radps"], sd[a["touch"]] / s["weight_n"], sc]
    if s["heading"]:
        parts.append(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))[None]
                     / s["heading_scale_rad"])
    if s["velocity"]:
        v = sd[a["vel"]][:2] / s["velocity_scale_mps"]  # then, with phase_velocity, v x sin, cos
        parts += [v, np.outer(v, sc).ravel()] if s.get("phase_velocity") else [v]
    if s["joint_errors"]:
        parts.append((q_ref - qpos[c["qpos_joint"]])[c["corrected"]] / s["joint_error_scale_rad"])
    o = np.concatenate(parts)
    return np.clip(np.where(np.isfinite(o), o, 0.0), -10.0, 10.0)


ACTIVATIONS = {"tanh": np.tanh, "relu": lambda v: np.maximum(v, 0), "sigmoid": lambda v: 1 / (
    1 + np.exp(-v)), "elu": lambda v: np.where(v > 0, v, np.exp(np.minimum(v, 0)) - 1)}


def corrections(c, o):
    """The network's corrections (rad) of the corrected joints, then its phase rate if any."""
    h, net = o, c["network"]
    for i, (W, b) in enumerate(c["layers"]):
        h = np.einsum("i,ij->j", h, W) + b  # h @ W, summed in the order gaitevo sums
        if i < len(c["layers"]) - 1:
            h = ACTIVATIONS[net["activation"]](h)
    d = np.where(np.arange(len(h)) < len(c["corrected"]), net["max_delta_rad"],
                 net.get("phase_rate", 0.0)) * np.tanh(h)
    return np.where(np.isfinite(d), d, 0.0)


def play(c, model, seconds=None, on_step=lambda t, data, qpos: None, data=None):
    """One episode from the start pose; returns what gaitevo reports of it."""
    data = mujoco.MjData(model) if data is None else data
    mujoco.mj_resetData(model, data)
    data.qpos[:], data.ctrl[:] = c["qpos0"], c["q_ref"][0]
    mujoco.mj_forward(model, data)
    f, torso, root = c["fall"], c["torso_body"], c["root_qpos"]
    lim = {k: f.get(k) or math.inf for k in ("max_lag_m", "max_drift_m", "max_heading_rad")}
    z0, x0, y0 = data.xpos[torso, 2], data.qpos[root], data.qpos[root + 1]
    qpos, sd = data.qpos.copy(), data.sensordata.copy()  # the last accepted state
    n = min(len(c["pace_x"]), math.inf if seconds is None else round(seconds / c["control_dt"]))
    steps, s, nj, rate = 0, 0.0, len(c["corrected"]), c["network"].get("phase_rate", 0.0) > 0
    hz, last = 0j, c.get("heading_from_step", n)  # the heading: the last stride's mean yaw
    for t in range(n):
        q_ref, phase = reference_at(c, s) if rate else (c["q_ref"][t], c["phase"][t])
        out = corrections(c, observe(c, sd, qpos, q_ref, phase))
        ctrl = q_ref.copy()
        ctrl[c["corrected"]] += out[:nj]
        s = s + 1 + (out[nj] if rate else 0.0)
        data.ctrl[:] = np.clip(ctrl, c["ctrl_lo"], c["ctrl_hi"])
        for _ in range(c["substeps"]):
            mujoco.mj_step(model, data)
        finite = np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
        tz, up, q = data.xpos[torso, 2], data.xmat[torso, 8], data.qpos
        fell = (tz < f["height_frac"] * z0 or up < math.cos(f["tilt_rad"]) or not finite
                or not (np.isfinite(tz) and np.isfinite(up))
                or not c["pace_x"][t] - (q[root] - x0) <= lim["max_lag_m"]  # behind the pace
                or not abs(q[root + 1] - y0) <= lim["max_drift_m"]  # off course: sideways
                or not abs(yaw(q, root)) <= lim["max_heading_rad"])  # off course: turned
        if finite:
            qpos, sd = data.qpos.copy(), data.sensordata.copy()
            hz += np.exp(1j * yaw(q, root)) * (t >= last)
        on_step(t, data, qpos)
        if fell:
            break
        steps += 1
    return {"walked_s": steps * c["control_dt"], "fell": steps < n,
            "distance_m": float(qpos[root] - x0), "lateral_m": float(qpos[root + 1] - y0),
            "heading_deg": math.degrees(np.angle(hz) if hz else yaw(qpos, root))}


def yaw(qpos, root: int) -> float:
    """The free root's heading (rad) from its quaternion at ``qpos[root + 3:]``."""
    w, x, y, z = qpos[root + 3:root + 7]
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("controller", help="controller.json (its model file beside it)")
    ap.add_argument("--seconds", type=float, default=None, help="at most this long (s)")
    ap.add_argument("--view", action="store_true", help="MuJoCo's passive viewer, real time")
    ap.add_argument("--qpos", help="save qpos after every control step (.npy)")
    a = ap.parse_args()
    c, model = load(a.controller)
    rows, data, viewer = [], mujoco.MjData(model), None
    if a.view:
        from mujoco import viewer as mjviewer
        viewer = mjviewer.launch_passive(model, data)
    start = time.perf_counter()

    def on_step(t, data, qpos):
        rows.append(qpos.copy())
        if viewer is not None:  # real time: wait for the wall clock to catch up
            viewer.sync()
            time.sleep(max(0.0, start + (t + 1) * c["control_dt"] - time.perf_counter()))
    r = play(c, model, a.seconds, on_step, data)
    if a.qpos:
        np.save(a.qpos, np.array(rows))
    print(f"walked {r['walked_s']:.2f} s ({'fell' if r['fell'] else 'did not fall'}), "
          f"{r['distance_m']:.2f} m forward, {r['lateral_m']:+.2f} m sideways, "
          f"heading {r['heading_deg']:+.1f} deg")


if __name__ == "__main__":
    main()
