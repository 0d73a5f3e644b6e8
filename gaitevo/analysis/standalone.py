"""A walker that leaves gaitevo: ``controller.json``, the compiled robot and a reference player.

:func:`write_controller` writes, for one front solution:

- ``controller.json``: the network's weights (per layer ``W[in, out]`` and
  ``b[out]``, float32 values as JSON numbers), its activation and correction
  bound, the observation's scales and sensor addresses, the corrected joints'
  and the actuators' names and indices, the control period and physics
  substeps, the reference joint targets ``q_ref[T, nu]`` and gait phase at the
  control rate, the pace the fall test compares with, the start pose, the fall
  test's limits, and what gaitevo's native re-simulation of it in the robot's
  own world gave (``expected``);
- ``robot.mjb``: the compiled MuJoCo model it runs on (gaitevo's sensors, the
  run's solver, iterations and timestep), bit for bit (``mj_loadModel`` in C);
- ``play_controller.py``: :mod:`gaitevo.analysis.play_controller`, a player of
  about 140 lines that needs only ``mujoco`` and ``numpy``.

The player reproduces gaitevo's native re-simulation of the robot's own
world (no perturbation, one trial) step for step (tests/test_standalone.py
runs it in a virtual environment without gaitevo).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import mujoco
import numpy as np

from gaitevo.policy import observation as O
from gaitevo.policy.mlp import layer_sizes
from gaitevo.policy.symmetry import expand
from gaitevo.rollout import PerturbConfig
from gaitevo.rollout.step import stride_steps
from gaitevo.runner.build import RunFiles, resimulate

PLAYER = Path(__file__).with_name("play_controller.py")
FORMAT = 1


def own_world(cfg):
    """``cfg`` with one trial in the robot's own world (no perturbation)."""
    return dataclasses.replace(cfg, episode=dataclasses.replace(
        cfg.episode, perturb=PerturbConfig(), trials=1))


def float32_list(a):
    """Nested lists of float32 array ``a``'s values, each in its shortest decimal that
    reads back as the same float32 (the player reads these tables as float32): about
    half the characters of their float64 digits."""
    a = np.asarray(a, np.float32)
    if a.ndim == 0:
        return float(str(a))
    return [float32_list(v) for v in a]


def _layers(policy, n_obs: int, x: np.ndarray) -> list[dict]:
    sizes, k, out = layer_sizes(policy, n_obs), 0, []
    for a, b in zip(sizes[:-1], sizes[1:]):
        W = x[k:k + a * b].reshape(a, b)
        k += a * b
        out.append({"W": float32_list(W), "b": float32_list(x[k:k + b])})
        k += b
    return out


def controller_dict(files: RunFiles, k: int, resim=None) -> tuple[dict, object]:
    """Solution ``k``'s ``controller.json`` content and the native
    re-simulation (:class:`~gaitevo.runner.build.Resim`, motion recorded) it
    was checked against."""
    cfg = own_world(files.cfg)
    res = resim or resimulate(cfg, files.ref, files.X[k:k + 1], "native", record=True)
    pb, L, row = res.problem, res.problem.layout, res.row(0)
    m = pb.model
    name = lambda obj, i: mujoco.mj_id2name(m, obj, int(i))  # noqa: E731
    f = pb.episode.fall
    c = {
        "format": FORMAT, "what": "a gaitevo walker; play it with play_controller.py",
        "run": Path(files.run_dir).resolve().name, "solution": int(k),
        "generation": int(files.generation),
        "robot": cfg.robot, "model_file": "robot.mjb",
        "control_dt": float(pb.dt), "substeps": int(pb.substeps),
        "physics": {"timestep_s": float(m.opt.timestep), "solver": cfg.physics.solver,
                    "iterations": int(m.opt.iterations),
                    "ls_iterations": int(m.opt.ls_iterations)},
        "actuators": [name(mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)],
        "corrected": [int(i) for i in pb.corrected],
        "corrected_joints": [pb.spec.joint_names[i] for i in pb.corrected],
        "qpos_joint": [int(i) for i in L.qpos_joint],
        "torso_body": int(L.torso_body), "root_qpos": int(L.root_qpos),
        "sensors": {"quat": L.quat.tolist(), "gyro": L.gyro.tolist(), "touch": L.touch.tolist(),
                    "vel": L.vel.tolist()},
        "observation": {"roll_pitch_scale_rad": O.ROLL_PITCH_SCALE_RAD,
                        "gyro_scale_radps": O.GYRO_SCALE_RADPS, "weight_n": float(L.weight_n),
                        "heading": bool(pb.policy.heading),
                        "heading_scale_rad": O.HEADING_SCALE_RAD,
                        "velocity": bool(pb.policy.velocity),
                        "phase_velocity": bool(pb.policy.phase_velocity),
                        "velocity_scale_mps": O.VELOCITY_SCALE_MPS,
                        "joint_errors": bool(pb.policy.joint_errors),
                        "joint_error_scale_rad": O.JOINT_ERROR_SCALE_RAD, "n_obs": int(pb.n_obs),
                        "order": "roll, pitch, gyro xyz, touch L R, sin/cos 2 pi phase, "
                                 "[yaw], [v_x v_y], [v_x sin, v_x cos, v_y sin, v_y cos "
                                 "of the phase], [joint errors]; clipped to +-10"},
        "network": {"sizes": layer_sizes(pb.policy, pb.n_obs),
                    "activation": pb.policy.activation,
                    "max_delta_rad": float(pb.policy.max_delta_rad),
                    "phase_rate": float(pb.policy.phase_rate),
                    "symmetric": bool(pb.policy.symmetric),
                    "layers": _layers(pb.policy, pb.n_obs,
                                      expand(np, pb.expansion,
                                             np.asarray(files.X[k], np.float32)))},
        "fall": {"height_frac": f.height_frac, "tilt_rad": f.tilt_rad,
                 **{k: float(getattr(f, k)) if np.isfinite(getattr(f, k)) else None
                    for k in ("max_lag_m", "max_drift_m", "max_heading_rad")}},
        "qpos0": np.asarray(pb.qpos0, float).tolist(),
        "ctrl_lo": np.asarray(pb.ctrl_lo, float).tolist(),
        "ctrl_hi": np.asarray(pb.ctrl_hi, float).tolist(),
        "q_ref": float32_list(pb.reference.arrays.q[:pb.ref_steps]),
        "phase": float32_list(pb.reference.arrays.phase[:pb.ref_steps]),
        "pace_x": np.asarray(pb.pace_x, float).tolist(),
        "heading_from_step": max(pb.n_steps - stride_steps(pb), int(pb.ramp_steps)),
        "expected": {"walked_s": row["duration_s"], "distance_m": row["distance_m"],
                     "lateral_m": row["lateral_m"], "heading_deg": row["heading_deg"],
                     "human_likeness": row.get("human_likeness")},
    }
    return c, res


def shipped_model(cfg, model):
    """``model`` (the run's) as ``robot.mjb`` ships it: its built-in textures at most
    64 px a side (the physics, and every option gaitevo set, the same)."""
    from gaitevo.robot import load_model
    from gaitevo.runner.build import load_robot_of
    small = load_model(load_robot_of(cfg), cfg.physics, texture_px=64)
    for name in ("timestep", "iterations", "ls_iterations", "solver", "disableflags"):
        setattr(small.opt, name, getattr(model.opt, name))
    same = small.nq == model.nq and small.nu == model.nu and small.nsensordata == \
        model.nsensordata and small.ngeom == model.ngeom
    return small if same else model


def write_controller(out_dir, files: RunFiles, k: int) -> dict:
    """``controller.json``, ``robot.mjb`` and ``play_controller.py`` in ``out_dir`` (module docstring); returns the dict."""
    out = Path(out_dir)
    c, res = controller_dict(files, k)
    mujoco.mj_saveModel(shipped_model(files.cfg, res.problem.model), str(out / c["model_file"]),
                        None)
    (out / "controller.json").write_text(json.dumps(c))
    shutil.copyfile(PLAYER, out / "play_controller.py")
    return c
