"""Open-loop playback of a reference on native MuJoCo, with optional video."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from gaitevo.reference.arrays import Reference
from gaitevo.robot import PhysicsConfig, RobotSpec, load_model
from gaitevo.rollout.layout import ModelLayout, initial_qpos
from gaitevo.rollout.logic import FallConfig, fallen_np


@dataclasses.dataclass(frozen=True)
class ReplayResult:
    fell: bool
    fall_time_s: float | None  # None when it never fell
    duration_s: float
    distance_m: float  # forward (x) root travel until the fall or the end
    reference_distance_m: float
    frames: list | None  # RGB frames when rendering
    frame_dt_s: float = 0.0  # simulated time between frames (the video's real-time rate)
    behind: bool = False  # the fall was the distance guard: it lagged the reference's pace


def replay(ref: Reference, spec: RobotSpec, duration_s: float | None = None,
           fall: FallConfig = FallConfig(), render: bool = False, width: int = 480,
           height: int = 360, fps: int = 30, continue_after_fall_s: float = 0.25,
           solver: str = "newton") -> ReplayResult:
    """Play ``ref`` open loop (targets = reference) and report when it falls,
    by the episode's rules (``fall``, the distance guard included).

    A video goes on ``continue_after_fall_s`` past the fall (only the feet collide
    with the floor, so a fallen body would then sink through it).
    """
    model = load_model(spec, PhysicsConfig(solver=solver))
    layout = ModelLayout.build(spec, model)
    data = mujoco.MjData(model)
    data.qpos[:] = initial_qpos(model, layout, ref.arrays.q[0])
    mujoco.mj_forward(model, data)
    dt = ref.control_dt
    substeps = max(1, int(round(dt / model.opt.timestep)))
    n = ref.n_steps if duration_s is None else min(ref.n_steps, int(round(duration_s / dt)))
    z0 = data.xpos[layout.torso_body, 2]
    pace_x = fall.pace_x(ref.travel_m(n))  # the episode's distance guard
    frames = [] if render else None
    renderer = None
    every = max(1, int(round(1.0 / (fps * dt))))
    if render:
        from gaitevo.viz.video import renderer as make_renderer
        renderer = make_renderer(model, height, width)
    fall_t, behind = None, False
    x0 = data.qpos[0]
    x_fall = None
    extra = int(round(continue_after_fall_s / dt))
    for t in range(n):
        data.ctrl[:] = ref.arrays.q[t]
        for _ in range(substeps):
            mujoco.mj_step(model, data)
        if fall_t is None:
            up_z = data.xmat[layout.torso_body].reshape(3, 3)[2, 2]
            sensed = (data.xpos[layout.torso_body, 2], z0, up_z, np.all(np.isfinite(data.qpos)))
            if fallen_np(*sensed, fall, pace_x[t] - (data.qpos[0] - x0)):
                fall_t = t * dt  # steps completed without falling, as in the episode
                x_fall = data.qpos[0]
                behind = not fallen_np(*sensed, fall)  # up and unharmed: the guard
        if render and t % every == 0:
            renderer.update_scene(data, camera="track")
            frames.append(renderer.render().copy())
        if fall_t is not None and (not render or t * dt > fall_t + continue_after_fall_s
                                   or extra <= 0):
            break
    if renderer is not None:
        renderer.close()
    x_end = x_fall if x_fall is not None else data.qpos[0]
    return ReplayResult(fell=fall_t is not None, fall_time_s=fall_t,
                        duration_s=fall_t if fall_t is not None else n * dt,
                        distance_m=float(x_end - x0),
                        reference_distance_m=ref.distance_m(n), frames=frames,
                        frame_dt_s=every * dt, behind=behind)
