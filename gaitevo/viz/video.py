"""Write RGB frames to mp4 (imageio + the ffmpeg binary that imageio-ffmpeg ships)."""

from __future__ import annotations

import ctypes
import os
import sys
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


SHADOW_MAP_PX = 1024  # MuJoCo's default 4096 costs 3x the frame on a software renderer


def renderer(model, height: int = 360, width: int = 480):
    """A ``mujoco.Renderer`` for videos: a 1024 px shadow map and no multisampling
    (``model.vis.quality``), 44 ms a 480x360 frame on a 2-core software renderer
    instead of 128 ms with MuJoCo's defaults (4096 px, 4 samples)."""
    import mujoco
    model.vis.quality.shadowsize = SHADOW_MAP_PX
    model.vis.quality.offsamples = 0
    return mujoco.Renderer(model, height=height, width=width)


def write_video(path: str | os.PathLike, frames, fps: int = 30) -> Path:
    import imageio.v2 as imageio
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".part" + path.suffix)
    with imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7,
                            macro_block_size=8) as w:
        for f in frames:
            w.append_data(f)
    os.replace(tmp, path)
    return path
