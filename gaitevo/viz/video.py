"""Write RGB frames to mp4 (imageio + the ffmpeg binary that imageio-ffmpeg ships)."""

from __future__ import annotations

import ctypes
import os
import sys
import warnings
from pathlib import Path


def ensure_gl() -> None:
    """Pick a headless OpenGL backend (EGL, else OSMesa, whichever library
    loads) for MuJoCo's renderer on a Linux box without a display, unless
    ``MUJOCO_GL`` is set; with neither, leave it unset. MuJoCo reads the
    variable once, when it is first imported, so ``gaitevo/__init__.py``
    calls this before anything imports MuJoCo."""
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY") \
            and "MUJOCO_GL" not in os.environ:
        # Only a backend whose library loads: MUJOCO_GL=egl without libEGL makes
        # `import mujoco` itself fail (PyOpenGL raises while MuJoCo imports).
        for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
            if _loads(lib):
                os.environ["MUJOCO_GL"] = backend
                return


def _loads(name: str) -> bool:
    """Whether ``lib<name>.so`` (or ``.so.N``) loads, as PyOpenGL will try it."""
    for filename in [f"lib{name}.so"] + [f"lib{name}.so.{i}" for i in range(9, -1, -1)]:
        try:
            ctypes.CDLL(filename)
            return True
        except OSError:
            continue
    return False


def renderer(model, height: int = 360, width: int = 480):
    """A ``mujoco.Renderer`` for videos, without shadows and multisampling: on the
    2-core dev box's software renderer a 480x360 frame took 28 ms, against 59 ms
    with shadows (1024 px map) and 166 ms at MuJoCo's defaults (4096 px map, 4
    samples; ``scripts/bench_export.py``). The scene's light is overhead, so the
    shadows were only a patch under the feet."""
    import mujoco
    model.vis.quality.offsamples = 0
    r = mujoco.Renderer(model, height=height, width=width)
    r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    return r


GHOST_RGBA = (0.85, 0.45, 0.2, 0.45)  # the human's walk beside the robot: translucent orange


def add_ghost(model, data, scene, rgba=GHOST_RGBA) -> None:
    """Add the model's geoms at ``data``'s pose to ``scene``, tinted ``rgba``
    (a second body in the same picture: the human's walk beside the robot)."""
    import mujoco
    n0 = scene.ngeom
    mujoco.mjv_addGeoms(model, data, mujoco.MjvOption(), mujoco.MjvPerturb(),
                        mujoco.mjtCatBit.mjCAT_DYNAMIC, scene)
    for i in range(n0, scene.ngeom):
        scene.geoms[i].rgba[:] = rgba


def render_qpos(model, qpos, camera: str | int = -1, height: int = 360, width: int = 480,
                ghost=None):
    """RGB frames ``uint8[height, width, 3]``, one per row of ``qpos[T, nq]`` (the
    model's kinematics at that pose, seen from ``camera``), made as they are
    consumed (:func:`write_video` encodes one while the next renders). The
    renderer is made here, so a missing OpenGL raises at the call. ``ghost``:
    ``qpos[T, nq]`` of a second, translucent body drawn in the same frames (the
    human's walk on the robot's body, :func:`gaitevo.analysis.ghost.ghost_qpos`)."""
    import mujoco
    r = renderer(model, height, width)
    data = mujoco.MjData(model)
    other = mujoco.MjData(model) if ghost is not None else None

    def frames():
        try:
            for i, q in enumerate(qpos):
                data.qpos[:] = q
                mujoco.mj_forward(model, data)
                r.update_scene(data, camera=camera)
                if other is not None:
                    other.qpos[:] = ghost[min(i, len(ghost) - 1)]
                    mujoco.mj_kinematics(model, other)
                    add_ghost(model, other, r.scene)
                yield r.render()
        finally:
            r.close()

    return frames()


def write_video(path: str | os.PathLike, frames, fps: int = 30) -> Path:
    import imageio.v2 as imageio
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".part" + path.suffix)
    # imageio starts ffmpeg with subprocess (fork + exec, no Python in the child):
    # JAX's warning that fork is unsafe in a threaded process does not apply.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*os.fork.*", category=RuntimeWarning)
        # constant quality 30: a 20 s walk at 480x360 in about 0.5 MB (its frames' edges
        # and the checker floor stay sharp; quality 7 of imageio's scale made 3 MB)
        with imageio.get_writer(tmp, fps=fps, codec="libx264", quality=None, macro_block_size=8,
                                ffmpeg_params=["-preset", "veryfast", "-crf", "30"]) as w:
            for f in frames:
                w.append_data(f)
    os.replace(tmp, path)
    return path
