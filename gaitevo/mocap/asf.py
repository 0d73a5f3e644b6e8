"""Acclaim ASF skeleton and AMC motion readers (CMU MoCap flavour).

What is honoured, per the Acclaim spec and the CMU files:

* ``:units``: ``length L`` means one file length unit is ``0.0254 / L`` metres
  (CMU's inches scaled by ``L``); ``angle deg|rad``; ``mass`` is ignored.
* ``:root``: ``order`` of the six root channels in AMC lines, ``axis`` order,
  ``position`` and ``orientation``.
* each bone's ``direction`` (unit, global frame of the rest pose), ``length``,
  ``axis ax ay az ORDER`` (the bone's axis frame ``C``), ``dof`` (channel
  order of its AMC values) and ``limits``.
* ``:hierarchy``: parent of each bone.

A bone's local rotation is ``L = C @ M @ C^-1`` where ``C`` composes the
``axis`` angles and ``M`` the AMC values, both fixed-axis in listed order
(``rx ry rz`` gives ``M = Rz @ Ry @ Rx``).

Every malformed input raises :class:`gaitevo.errors.InputFormatError` naming
the file and line.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from gaitevo.errors import InputFormatError
from gaitevo.mocap.rotations import euler_matrix
from gaitevo.mocap.textio import Lines as _Lines
from gaitevo.mocap.textio import floats as _floats

INCH_M = 0.0254
_ROT_DOFS = ("rx", "ry", "rz")
_ALL_DOFS = ("tx", "ty", "tz", "rx", "ry", "rz", "l")


@dataclasses.dataclass(frozen=True)
class Bone:
    """One ASF bone. Lengths in metres, angles in radians."""

    name: str
    direction: np.ndarray  # float[3], unit, rest-pose global frame (Y-up)
    length_m: float
    axis_rad: np.ndarray  # float[3]
    axis_order: str  # e.g. "XYZ"
    dofs: tuple[str, ...]  # AMC channel order, e.g. ("rx", "ry", "rz")
    limits_rad: np.ndarray  # float[len(rotational dofs), 2]
    parent: str | None

    @property
    def axis_matrix(self) -> np.ndarray:
        """``C``: the bone's axis frame, ``float[3, 3]``."""
        return euler_matrix(self.axis_rad, self.axis_order)


@dataclasses.dataclass(frozen=True)
class Skeleton:
    """A parsed ASF file."""

    name: str
    bones: dict[str, Bone]  # in file order; parents precede children after `order`
    root_order: tuple[str, ...]  # AMC root channels, e.g. ("tx","ty","tz","rx","ry","rz")
    root_axis_order: str
    root_position_m: np.ndarray
    root_orientation_rad: np.ndarray
    length_unit_m: float
    angle_unit: str  # "deg" or "rad"
    source: str

    def children(self, name: str) -> list[str]:
        return [b.name for b in self.bones.values() if b.parent == name]

    def topological_order(self) -> list[str]:
        """Bones ordered so that each parent precedes its children."""
        out: list[str] = []
        stack = list(reversed(self.children("root")))
        while stack:
            n = stack.pop()
            out.append(n)
            stack.extend(reversed(self.children(n)))
        return out


@dataclasses.dataclass(frozen=True)
class AmcMotion:
    """A parsed AMC file: per-channel values, converted to metres and radians."""

    skeleton: Skeleton
    root: np.ndarray  # float[T, 6]: tx ty tz (m), rx ry rz (rad), in root_order
    channels: dict[str, np.ndarray]  # bone -> float[T, len(dofs)] (rad, or m for tx/ty/tz/l)
    frame_rate_hz: float
    source: str

    @property
    def n_frames(self) -> int:
        return int(self.root.shape[0])


def read_asf(path: str | os.PathLike) -> Skeleton:
    """Parse an Acclaim ASF skeleton file."""
    path = Path(path)
    L = _Lines(path)
    name = path.stem
    length_unit = 1.0
    angle_unit = "deg"
    root_order: tuple[str, ...] = ("tx", "ty", "tz", "rx", "ry", "rz")
    root_axis = "XYZ"
    root_pos = np.zeros(3)
    root_ori = np.zeros(3)
    raw_bones: list[dict] = []
    hierarchy: dict[str, str] = {}
    section = None
    saw_bonedata = False
    saw_units = False
    while True:
        s = L.next()
        if s is None:
            break
        if s.startswith(":"):
            tok = s.split()
            section = tok[0][1:].lower()
            if section == "name" and len(tok) > 1:
                name = tok[1]
            elif section == "bonedata":
                saw_bonedata = True
                raw_bones = _read_bonedata(L)
                section = None
            elif section == "hierarchy":
                hierarchy = _read_hierarchy(L)
                section = None
            elif section not in ("version", "name", "units", "documentation", "root"):
                raise L.error(f"unknown ASF section {tok[0]!r}")
            continue
        tok = s.split()
        if section == "units":
            if tok[0] == "length":
                length_unit = float(_floats(L, tok[1:], 1, "units length")[0])
                if not 1e-3 <= length_unit <= 1e3:
                    raise L.error(f"units length {length_unit:g} is not a length unit "
                                  "(CMU's is 0.45: one unit = 0.0254/0.45 m)")
                saw_units = True
            elif tok[0] == "angle":
                if len(tok) < 2 or tok[1].lower() not in ("deg", "rad"):
                    raise L.error("units angle must be 'deg' or 'rad'")
                angle_unit = tok[1].lower()
        elif section == "root":
            key = tok[0].lower()
            if key == "order":
                root_order = tuple(t.lower() for t in tok[1:])
                if sorted(root_order) != sorted(("tx", "ty", "tz", "rx", "ry", "rz")):
                    raise L.error(f"root order must list TX TY TZ RX RY RZ, got {' '.join(tok[1:])}")
            elif key == "axis":
                root_axis = _axis_order(L, tok[1] if len(tok) > 1 else "")
            elif key == "position":
                root_pos = _floats(L, tok[1:], 3, "root position")
            elif key == "orientation":
                root_ori = _floats(L, tok[1:], 3, "root orientation")
        elif section in ("documentation", "version", "name"):
            continue
        else:
            raise L.error(f"unexpected line {s[:40]!r}")
    if not saw_bonedata:
        raise InputFormatError("no :bonedata section (is this an ASF file?)", path)
    if not hierarchy:
        raise InputFormatError("no :hierarchy section", path)
    if not saw_units:
        from gaitevo.errors import warn
        warn(f"{path}: no ':units length' line; lengths are read as inches (length 1.0), "
             "CMU files give 0.45")

    unit_m = INCH_M / length_unit
    ang = np.pi / 180.0 if angle_unit == "deg" else 1.0
    names = {b["name"] for b in raw_bones}
    for child, (parent, line) in hierarchy.items():
        if child not in names:
            raise InputFormatError(f"hierarchy names unknown bone {child!r}", path, line)
        if parent != "root" and parent not in names:
            raise InputFormatError(f"hierarchy names unknown bone {parent!r}", path, line)
    bones: dict[str, Bone] = {}
    for b in raw_bones:
        if b["name"] not in hierarchy:
            raise InputFormatError(f"bone {b['name']!r} is not in the hierarchy", path, b["line"])
        direction = b["direction"]
        norm = np.linalg.norm(direction)
        if norm > 0:
            direction = direction / norm
        bones[b["name"]] = Bone(
            name=b["name"], direction=direction, length_m=b["length"] * unit_m,
            axis_rad=b["axis"] * ang, axis_order=b["axis_order"], dofs=b["dofs"],
            limits_rad=np.asarray(b["limits"], dtype=np.float64).reshape(-1, 2) * ang,
            parent=hierarchy[b["name"]][0])
    return Skeleton(name=name, bones=bones, root_order=root_order, root_axis_order=root_axis,
                    root_position_m=root_pos * unit_m, root_orientation_rad=root_ori * ang,
                    length_unit_m=unit_m, angle_unit=angle_unit, source=str(path))


def _axis_order(L: _Lines, s: str) -> str:
    s = s.upper()
    if len(s) != 3 or sorted(s) != ["X", "Y", "Z"]:
        raise L.error(f"axis order must be a permutation of XYZ, got {s!r}")
    return s


def _read_bonedata(L: _Lines) -> list[dict]:
    bones = []
    cur: dict | None = None
    while True:
        s = L.peek()
        if s is None or s.startswith(":"):
            if cur is not None:
                raise L.error("bone without 'end'")
            return bones
        s = L.next()
        tok = s.split()
        key = tok[0].lower()
        if key == "begin":
            if cur is not None:
                raise L.error("'begin' inside a bone")
            cur = {"line": L.i, "name": None, "direction": None, "length": None,
                   "axis": np.zeros(3), "axis_order": "XYZ", "dofs": (), "limits": []}
            continue
        if cur is None:
            raise L.error(f"expected 'begin', got {s[:40]!r}")
        if key == "end":
            for field in ("name", "direction", "length"):
                if cur[field] is None:
                    raise InputFormatError(f"bone has no {field}", L.path, cur["line"])
            if cur["length"] > 0 and not np.linalg.norm(cur["direction"]) > 1e-9:
                raise InputFormatError(f"bone {cur['name']!r} has length {cur['length']:g} "
                                       "but direction 0 0 0", L.path, cur["line"])
            n_rot = sum(d in _ROT_DOFS for d in cur["dofs"])
            if cur["limits"] and len(cur["limits"]) != len(cur["dofs"]):
                raise L.error(f"bone {cur['name']!r}: {len(cur['limits'])} limits for "
                              f"{len(cur['dofs'])} dofs")
            # Keep limits of rotational dofs only.
            cur["limits"] = [lim for d, lim in zip(cur["dofs"], cur["limits"]) if d in _ROT_DOFS] \
                if cur["limits"] else [(-np.inf, np.inf)] * n_rot
            bones.append(cur)
            cur = None
        elif key == "id":
            continue
        elif key == "name":
            if len(tok) < 2:
                raise L.error("bone name missing")
            cur["name"] = tok[1]
        elif key == "direction":
            cur["direction"] = _floats(L, tok[1:], 3, "direction")
        elif key == "length":
            cur["length"] = float(_floats(L, tok[1:], 1, "length")[0])
            if cur["length"] < 0:
                raise L.error(f"bone length {cur['length']:g} is negative")
        elif key == "axis":
            cur["axis"] = _floats(L, tok[1:], 3, "axis")
            cur["axis_order"] = _axis_order(L, tok[4] if len(tok) > 4 else "XYZ")
        elif key == "dof":
            dofs = tuple(t.lower() for t in tok[1:])
            for d in dofs:
                if d not in _ALL_DOFS:
                    raise L.error(f"unknown dof {d!r}")
            cur["dofs"] = dofs
        elif key == "limits" or s.startswith("("):
            body = s[len("limits"):] if key == "limits" else s
            nums = body.replace("(", " ").replace(")", " ").split()
            vals = _floats(L, nums, 2, "limits")
            cur["limits"].append((vals[0], vals[1]))
        elif key in ("bodymass", "cofmass"):
            continue
        else:
            raise L.error(f"unknown bone field {tok[0]!r}")


def _read_hierarchy(L: _Lines) -> dict[str, tuple[str, int]]:
    parents: dict[str, tuple[str, int]] = {}
    s = L.next()
    if s is None or s.lower() != "begin":
        raise L.error("hierarchy must start with 'begin'")
    while True:
        s = L.next()
        if s is None:
            raise L.error("hierarchy without 'end'")
        if s.lower() == "end":
            return parents
        tok = s.split()
        for child in tok[1:]:
            if child in parents:
                raise L.error(f"bone {child!r} has two parents")
            parents[child] = (tok[0], L.i)


def read_amc(path: str | os.PathLike, skeleton: Skeleton, frame_rate_hz: float = 120.0) -> AmcMotion:
    """Parse an AMC motion for ``skeleton``; every frame must list every bone with dofs.

    Raises:
      InputFormatError: on a truncated file, a frame missing a bone, a bone the
        ASF lacks, a wrong value count or text where a number belongs.
    """
    path = Path(path)
    L = _Lines(path)
    need = {n: b for n, b in skeleton.bones.items() if b.dofs}
    ang = np.pi / 180.0 if skeleton.angle_unit == "deg" else 1.0
    unit = skeleton.length_unit_m
    root_rows: list[np.ndarray] = []
    rows: dict[str, list[np.ndarray]] = {n: [] for n in need}
    frame: dict[str, np.ndarray] | None = None
    frame_line = 0
    expected_index = None

    def close_frame():
        missing = [n for n in ["root", *need] if n not in frame]
        if missing:
            raise InputFormatError(f"frame {expected_index} lacks bone {missing[0]!r}",
                                   path, frame_line)
        root_rows.append(frame["root"])
        for n in need:
            rows[n].append(frame[n])

    while True:
        s = L.next()
        if s is None:
            break
        if s.startswith(":"):
            if frame is not None:
                raise L.error("header line inside the motion")
            continue
        tok = s.split()
        if len(tok) == 1 and tok[0].isdigit():
            if frame is not None:
                close_frame()
            idx = int(tok[0])
            if expected_index is not None and idx != expected_index + 1:
                raise L.error(f"frame {idx} follows frame {expected_index}")
            expected_index = idx
            frame = {}
            frame_line = L.i
            continue
        if frame is None:
            raise L.error(f"expected a frame number, got {s[:40]!r}")
        bone = tok[0]
        if bone == "root":
            vals = _floats(L, tok[1:], None, "root")
            if len(vals) != 6:
                raise L.error(f"root: expected 6 values, got {len(vals)}")
        elif bone in skeleton.bones:
            nd = len(skeleton.bones[bone].dofs)
            vals = _floats(L, tok[1:], None, bone)
            if len(vals) != nd:
                raise L.error(f"bone {bone!r}: expected {nd} values, got {len(vals)}")
        else:
            raise L.error(f"bone {bone!r} is not in the skeleton {Path(skeleton.source).name}")
        if bone in frame:
            raise L.error(f"bone {bone!r} twice in frame {expected_index}")
        if not np.all(np.isfinite(vals)):
            raise L.error(f"bone {bone!r}: non-finite value")
        frame[bone] = vals
    if frame is None:
        raise InputFormatError("no frames", path)
    # A truncated last frame (file cut mid-frame) is an error, not a short clip.
    close_frame()

    root_raw = np.stack(root_rows)
    order = skeleton.root_order
    root = np.empty_like(root_raw)
    for j, ch in enumerate(("tx", "ty", "tz", "rx", "ry", "rz")):
        root[:, j] = root_raw[:, order.index(ch)] * (unit if ch.startswith("t") else ang)
    channels = {}
    for n, b in need.items():
        arr = np.stack(rows[n])
        scale = np.array([unit if d in ("tx", "ty", "tz", "l") else ang for d in b.dofs])
        channels[n] = arr * scale
    return AmcMotion(skeleton=skeleton, root=root, channels=channels,
                     frame_rate_hz=float(frame_rate_hz), source=str(path))


def check_amc_fits_asf(motion: AmcMotion) -> list[str]:
    """Warnings where an AMC seems not to belong to its ASF (bones that do not
    match are errors already, in :func:`read_amc`): a CMU trial ``SS_TT.amc`` read
    against another subject's ``RR.asf``, or a root height that does not fit the
    skeleton's legs (standing and walking keep the pelvis at 1.0-1.35 leg lengths)."""
    import re
    sk = motion.skeleton
    out = []
    a = re.fullmatch(r"(\d+)", Path(sk.source).stem)
    m = re.fullmatch(r"(\d+)_\d+", Path(motion.source).stem)
    if a and m and int(a.group(1)) != int(m.group(1)):
        out.append(f"{Path(motion.source).name} is a trial of CMU subject {int(m.group(1))} "
                   f"but {Path(sk.source).name} is subject {int(a.group(1))}'s skeleton; its "
                   "bone lengths will be wrong")
    bones = sk.bones
    if "lfemur" in bones and "ltibia" in bones and motion.n_frames:
        leg = bones["lfemur"].length_m + bones["ltibia"].length_m
        ratio = float(np.median(motion.root[:, 1])) / leg if leg else 0.0
        if leg and not 1.0 <= ratio <= 1.35:
            out.append(f"{Path(motion.source).name}: the root is {ratio:.2f} leg lengths of "
                       f"{Path(sk.source).name} above the floor (1.0-1.35 expected): is it "
                       "this skeleton's motion?")
    return out
