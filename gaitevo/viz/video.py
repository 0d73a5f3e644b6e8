"""Write RGB frames to mp4 (imageio + the ffmpeg binary that imageio-ffmpeg ships)."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def ensure_gl() -> None:
    """Pick a headless OpenGL backend (EGL) for MuJoCo's renderer on a Linux
    box without a display, unless ``MUJOCO_GL`` is set. MuJoCo reads the
    variable once, when it is first imported, so ``gaitevo/__init__.py``
    calls this before anything imports MuJoCo."""
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")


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
