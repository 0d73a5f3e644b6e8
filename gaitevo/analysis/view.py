"""``gaitevo view RUN``: a walker in MuJoCo's interactive viewer, in real time.

The controller (:mod:`gaitevo.analysis.standalone`, the robot's own world)
runs on native MuJoCo in the main thread; MuJoCo's passive viewer draws it,
and its own tools work as usual (pause the drawing, slow motion, show
contacts and forces, double-click a body and Ctrl+drag to pull it). gaitevo
adds pushes on the torso from the arrow keys: ``push_n`` newtons for 0.1 s,
forward, back, left or right in the world frame (the robot starts facing
+x). An episode that ends (a fall, or the end of the reference) starts
again after a second; ``seconds`` bounds the whole session.
"""

from __future__ import annotations

import os
import time

import numpy as np

from gaitevo.errors import GaitevoError
from gaitevo.analysis import play_controller as P
from gaitevo.runner.build import chosen_walker, open_run
from gaitevo.analysis.standalone import controller_dict

PUSH_S = 0.1
# GLFW key codes of the arrow keys -> push direction (x, y) in the world frame
ARROWS = {265: (1.0, 0.0), 264: (-1.0, 0.0), 263: (0.0, 1.0), 262: (0.0, -1.0)}


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(run_dir, solution: int | None = None, seconds: float | None = None,
         push_n: float = 20.0, log=print, human: bool = False) -> None:
    """Run solution ``solution`` (default: the run's chosen walker) in the viewer;
    ``human``: the human's walk on the robot's body beside it, on the same clock
    (translucent, :func:`gaitevo.analysis.ghost.ghost_qpos`)."""
    import mujoco
    if not has_display():
        raise GaitevoError("gaitevo view needs a display (DISPLAY is not set); on a headless "
                           "machine use gaitevo export for its video, or run it under "
                           "xvfb-run")
    files = open_run(run_dir)
    if solution is not None and not 0 <= solution < len(files.X):
        raise GaitevoError(f"--solution {solution}: the front has {len(files.X)} solutions")
    k = chosen_walker(files) if solution is None else solution
    raw, res = controller_dict(files, k)
    c, model = P.arrays(raw), res.problem.model
    data = mujoco.MjData(model)
    from gaitevo.analysis.ghost import ghost_qpos
    from gaitevo.viz.video import add_ghost
    ghost = mujoco.MjData(model) if human and res.problem.reference.human_cycle is not None \
        else None
    pending = []

    def key(code):
        if code in ARROWS:
            pending.append(np.array(ARROWS[code]) * push_n)

    from mujoco import viewer as mjviewer
    try:
        v = mjviewer.launch_passive(model, data, key_callback=key)
    except Exception as e:  # noqa: BLE001 - no GL context, no window: one line
        raise GaitevoError(f"gaitevo view: MuJoCo's viewer could not open a window "
                           f"({type(e).__name__}: {e})") from None
    log(f"solution {k}: walks {raw['expected']['walked_s']:.2f} s in the robot's own world; "
        f"arrow keys push the torso {push_n:g} N for {PUSH_S:g} s; close the window to stop")
    start = time.perf_counter()
    torso = c["torso_body"]
    with v.lock():  # follow the torso from the front-left, about three body heights away
        v.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        v.cam.trackbodyid = torso
        v.cam.distance = 4.0 * float(c["qpos0"][c["root_qpos"] + 2])
        v.cam.azimuth, v.cam.elevation = 135.0, -15.0
    with v:
        while v.is_running() and (seconds is None or time.perf_counter() - start < seconds):
            t0, until = time.perf_counter(), [-1.0]

            def on_step(t, d, qpos, t0=t0, until=until):
                now = (t + 1) * c["control_dt"]
                if pending:
                    d.xfrc_applied[torso, :2] = pending.pop()
                    until[0] = now + PUSH_S
                elif now >= until[0]:
                    d.xfrc_applied[torso, :2] = 0.0
                if ghost is not None:
                    ghost.qpos[:] = ghost_qpos(res.problem, d.qpos[None], t)[0]
                    mujoco.mj_kinematics(model, ghost)
                    with v.lock():
                        v.user_scn.ngeom = 0
                        add_ghost(model, ghost, v.user_scn)
                v.sync()
                time.sleep(max(0.0, t0 + now - time.perf_counter()))
                if not v.is_running() or (seconds is not None
                                          and time.perf_counter() - start >= seconds):
                    raise StopIteration

            try:
                r = P.play(c, model, on_step=on_step, data=data)
                log(f"walked {r['walked_s']:.2f} s, {r['distance_m']:.2f} m, heading "
                    f"{r['heading_deg']:+.1f} deg; again in 1 s")
            except StopIteration:
                break
            data.xfrc_applied[:] = 0
            time.sleep(1.0)
