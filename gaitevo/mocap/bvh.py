"""Biovision BVH reader.

A joint's rotation channels compose intrinsically in the listed order
(``Zrotation Yrotation Xrotation`` gives ``Rz @ Ry @ Rx``); a child's position is
``parent_pos + R_parent @ offset``. The all-zero channel pose (offsets only) is
the rest pose. Lengths are converted to metres with ``length_unit_m``;
``"auto"`` picks the unit (m, cm, mm, inch or CMU's ``0.0254/0.45`` m) that
makes the rest-pose leg (hip to ankle) closest to 0.85 m.

Every malformed input raises :class:`gaitevo.errors.InputFormatError` naming
the file and line.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from gaitevo.errors import InputFormatError
from gaitevo.mocap.textio import Lines as _Lines
from gaitevo.mocap.textio import floats as _floats

_CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
UNIT_CANDIDATES_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.0254 / 0.45}


@dataclasses.dataclass(frozen=True)
class BvhJoint:
    name: str
    parent: str | None
    offset: np.ndarray  # float[3], file units
    channels: tuple[str, ...]
    end_site: np.ndarray | None  # float[3] offset of an End Site child, file units


@dataclasses.dataclass(frozen=True)
class BvhMotion:
    """A parsed BVH file; ``values`` are raw file values (file units, degrees)."""

    joints: dict[str, BvhJoint]  # in file (topological) order
    values: np.ndarray  # float[T, n_channels]
    frame_time_s: float
    source: str

    @property
    def n_frames(self) -> int:
        return int(self.values.shape[0])

    @property
    def frame_rate_hz(self) -> float:
        return 1.0 / self.frame_time_s

    def channel_slices(self) -> dict[str, slice]:
        out, k = {}, 0
        for j in self.joints.values():
            out[j.name] = slice(k, k + len(j.channels))
            k += len(j.channels)
        return out


def read_bvh(path: str | os.PathLike) -> BvhMotion:
    """Parse a BVH file (HIERARCHY then MOTION)."""
    path = Path(path)
    L = _Lines(path)
    s = L.next()
    if s is None or s.split()[0].upper() != "HIERARCHY":
        raise L.error("expected 'HIERARCHY' (is this a BVH file?)")
    joints: dict[str, BvhJoint] = {}
    stack: list[dict] = []
    pending: dict | None = None
    n_channels = 0
    while True:
        s = L.next()
        if s is None:
            raise L.error("file ends inside the hierarchy")
        tok = s.split()
        key = tok[0].upper()
        if key in ("ROOT", "JOINT"):
            if (key == "ROOT") != (not stack):
                raise L.error(f"{tok[0]} out of place")
            if len(tok) < 2:
                raise L.error(f"{tok[0]} without a name")
            pending = {"name": tok[1], "parent": stack[-1]["name"] if stack else None,
                       "offset": None, "channels": (), "end": None, "site": False}
        elif key == "END":
            pending = {"name": None, "site": True, "offset": None}
        elif key == "{":
            if pending is None:
                raise L.error("'{' without a joint")
            stack.append(pending)
            pending = None
        elif key == "}":
            if not stack:
                raise L.error("unbalanced '}'")
            node = stack.pop()
            if node["offset"] is None:
                raise L.error("joint without OFFSET")
            if node["site"]:
                stack[-1]["end"] = node["offset"]
                continue
            # Register on close so that End Site offsets are known; order stays
            # topological because we insert a placeholder on CHANNELS.
            joints[node["name"]] = BvhJoint(node["name"], node["parent"], node["offset"],
                                            node["channels"], node["end"])
            if not stack:
                break
        elif key == "OFFSET":
            if not stack:
                raise L.error("OFFSET outside a joint")
            stack[-1]["offset"] = _floats(L, tok[1:], 3, "OFFSET")
        elif key == "CHANNELS":
            if not stack or stack[-1]["site"]:
                raise L.error("CHANNELS outside a joint")
            if len(tok) < 2 or not tok[1].isdigit():
                raise L.error("CHANNELS needs a count")
            n = int(tok[1])
            chans = tuple(tok[2:])
            if len(chans) != n:
                raise L.error(f"CHANNELS says {n}, lists {len(chans)}")
            for c in chans:
                if c not in _CHANNELS:
                    raise L.error(f"unknown channel {c!r}")
            stack[-1]["channels"] = chans
            joints.setdefault(stack[-1]["name"], None)  # placeholder keeps file order
            n_channels += n
        else:
            raise L.error(f"unexpected {tok[0]!r} in the hierarchy")
    s = L.next()
    if s is None or s.upper() != "MOTION":
        raise L.error("expected 'MOTION'")
    s = L.next()
    if s is None or not s.lower().startswith("frames:"):
        raise L.error("expected 'Frames: N'")
    try:
        n_frames = int(s.split(":", 1)[1])
    except ValueError:
        raise L.error("'Frames:' needs an integer") from None
    if not 0 <= n_frames <= 10**7:
        raise L.error(f"'Frames: {n_frames}' is not a frame count")
    s = L.next()
    if s is None or not s.lower().startswith("frame time:"):
        raise L.error("expected 'Frame Time: T'")
    frame_time = float(_floats(L, s.split(":", 1)[1].split(), 1, "Frame Time")[0])
    if not 1e-4 <= frame_time <= 1.0:
        raise L.error(f"Frame Time {frame_time:g} s is not a capture's (0.0001 to 1 s a frame; "
                      "120 Hz is 0.00833)")
    rows = []
    while True:
        s = L.next()
        if s is None:
            break
        vals = _floats(L, s.split(), None, "frame")
        if len(vals) != n_channels:
            raise L.error(f"frame {len(rows)}: expected {n_channels} values "
                          f"(the hierarchy's channels), got {len(vals)}")
        if not np.all(np.isfinite(vals)):
            raise L.error(f"frame {len(rows)}: non-finite value")
        rows.append(vals)
    if len(rows) != n_frames:
        raise InputFormatError(f"'Frames: {n_frames}' but {len(rows)} frames found (truncated?)",
                               path, L.i)
    if n_frames == 0:
        raise InputFormatError("no frames", path)
    # Fill joints that have no channels (placeholder never set) in order.
    ordered = {k: v for k, v in joints.items() if v is not None}
    return BvhMotion(joints=ordered, values=np.stack(rows), frame_time_s=frame_time,
                     source=str(path))
