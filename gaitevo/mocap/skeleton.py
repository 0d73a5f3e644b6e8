"""Skeletons by meaning: any capture's joints onto gaitevo's semantic segments.

Retargeting reads *segments* (a segment runs from its joint to its child's:
the thigh from hip to knee). Each capture names them its own way, so a
skeleton is mapped onto :data:`SEGMENTS` by, in this order:

1. a user mapping (``--skeleton-map map.yaml``, config ``reference.skeleton_map``):
   ``{segment: bone name}`` for any segments, on top of what 2 or 3 find;
2. the alias table of a known convention (:data:`CONVENTIONS`: CMU ASF, CMU
   BVH (cgspeed), CMU 3dsMax-friendly BVH, SFU/MotionBuilder, Mixamo
   (``mixamorig:`` prefix), LAFAN1, Truebones/Bandai-Namco ``UpperLeg_L``),
   the one that names the most segments; names compare without case, without a
   ``prefix:`` namespace and without ``_``, ``-``, ``.`` and spaces;
3. the topology of a pose of the walk (:func:`by_topology`): the two chains
   that go down from the pelvis are the legs, their two long links thigh and
   shank, then foot and toes (the feet point forward, so left is up x
   forward); the chain that goes up is the trunk, whose branching joint is
   the chest; the chains that leave the chest are the arms, from their first
   link that hangs (a clavicle does not).

A skeleton that leaves required segments unmapped gets one line naming them,
the bones found and the option.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from gaitevo.errors import InputFormatError

#: Required segments (retargeting reads them) and optional ones.
REQUIRED = ("pelvis", "chest", "head", "l_thigh", "l_shank", "l_foot", "r_thigh", "r_shank",
            "r_foot", "l_upperarm", "l_forearm", "r_upperarm", "r_forearm")
OPTIONAL = ("lower_trunk", "neck", "l_toes", "r_toes", "l_hand", "r_hand")
SEGMENTS = REQUIRED + OPTIONAL


def _sided(left: dict, mirror) -> dict:
    """``l_*`` entries and their ``r_*`` twins by ``mirror(name)``."""
    out = dict(left)
    for k, v in left.items():
        if k.startswith("l_"):
            out["r_" + k[2:]] = mirror(v)
    return out


def _lr(name: str) -> str:  # Left -> Right
    return name.replace("Left", "Right").replace("left", "right")


CONVENTIONS: dict[str, dict[str, str]] = {
    "cmu_asf": _sided({"pelvis": "root", "lower_trunk": "lowerback", "chest": "thorax",
                       "neck": "lowerneck", "head": "head", "l_thigh": "lfemur",
                       "l_shank": "ltibia", "l_foot": "lfoot", "l_toes": "ltoes",
                       "l_upperarm": "lhumerus", "l_forearm": "lradius", "l_hand": "lhand"},
                      lambda n: "r" + n[1:]),
    "cmu_bvh": _sided({"pelvis": "Hips", "lower_trunk": "LowerBack", "chest": "Spine1",
                       "neck": "Neck", "head": "Head", "l_thigh": "LeftUpLeg",
                       "l_shank": "LeftLeg", "l_foot": "LeftFoot", "l_toes": "LeftToeBase",
                       "l_upperarm": "LeftArm", "l_forearm": "LeftForeArm", "l_hand": "LeftHand"},
                      _lr),
    "cmu_3dsmax": _sided({"pelvis": "Hips", "lower_trunk": "lowerback", "chest": "Chest2",
                          "neck": "Neck", "head": "Head", "l_thigh": "LeftHip",
                          "l_shank": "LeftKnee", "l_foot": "LeftAnkle", "l_toes": "LeftToe",
                          "l_upperarm": "LeftShoulder", "l_forearm": "LeftElbow",
                          "l_hand": "LeftWrist"}, _lr),
    "sfu": _sided({"pelvis": "Hips", "lower_trunk": "Spine", "chest": "Spine1", "neck": "Neck",
                   "head": "Head", "l_thigh": "LeftUpLeg", "l_shank": "LeftLeg",
                   "l_foot": "LeftFoot", "l_toes": "LeftToeBase", "l_upperarm": "LeftArm",
                   "l_forearm": "LeftForeArm", "l_hand": "LeftHand"}, _lr),
    "mixamo": _sided({"pelvis": "Hips", "lower_trunk": "Spine", "chest": "Spine2",
                      "neck": "Neck", "head": "Head", "l_thigh": "LeftUpLeg",
                      "l_shank": "LeftLeg", "l_foot": "LeftFoot", "l_toes": "LeftToeBase",
                      "l_upperarm": "LeftArm", "l_forearm": "LeftForeArm",
                      "l_hand": "LeftHand"}, _lr),
    "lafan1": _sided({"pelvis": "Hips", "lower_trunk": "Spine", "chest": "Spine2",
                      "neck": "Neck", "head": "Head", "l_thigh": "LeftUpLeg",
                      "l_shank": "LeftLeg", "l_foot": "LeftFoot", "l_toes": "LeftToe",
                      "l_upperarm": "LeftArm", "l_forearm": "LeftForeArm",
                      "l_hand": "LeftHand"}, _lr),
    "truebones": _sided({"pelvis": "Hips", "lower_trunk": "Spine", "chest": "Chest",
                         "neck": "Neck", "head": "Head", "l_thigh": "UpperLeg_L",
                         "l_shank": "LowerLeg_L", "l_foot": "Foot_L", "l_toes": "Toes_L",
                         "l_upperarm": "UpperArm_L", "l_forearm": "LowerArm_L",
                         "l_hand": "Hand_L"}, lambda n: n[:-1] + "R"),
}


def norm(name: str) -> str:
    """A bone name without case, namespace prefix (``mixamorig:``) or separators."""
    return re.sub(r"[_\-. ]", "", name.rsplit(":", 1)[-1]).lower()


def by_convention(names) -> tuple[str | None, dict[str, int]]:
    """``(convention, {segment: index})`` of the table that names the most segments."""
    index = {}
    for i, n in enumerate(names):
        index.setdefault(norm(n), i)
    best, found = None, {}
    for conv, table in CONVENTIONS.items():
        got = {seg: index[norm(n)] for seg, n in table.items() if norm(n) in index}
        if (sum(s in got for s in REQUIRED), len(got)) > \
                (sum(s in found for s in REQUIRED), len(found)):
            best, found = conv, got
    return best, found


def _children(parents) -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {i: [] for i in range(len(parents))}
    for i, p in enumerate(parents):
        if p >= 0:
            kids[int(p)].append(i)
    return kids


def _chain(kids, start, pick):
    """Joints from ``start`` following ``pick(children)`` until a leaf."""
    out = [start]
    while kids[out[-1]]:
        out.append(pick(kids[out[-1]]))
    return out


def _longest_pair(chain, seg_len) -> int:
    """Index in ``chain`` of the two consecutive links that are both long (the
    largest shorter-of-the-two): thigh and shank, not hip link and thigh;
    upper arm and forearm, not clavicle and upper arm."""
    pairs = [min(seg_len[a], seg_len[b]) for a, b in zip(chain, chain[1:])]
    return int(np.argmax(pairs)) if pairs else 0


def by_topology(parents, start, end, hang=None) -> dict[str, int]:
    """Segments from the skeleton's shape in one upright pose (``start``/``end``:
    ``float[B, 3]``, z up; a frame of the walk, since some conventions' rest pose
    is not a human shape); see the module docstring. Left is found from the
    feet: they point forward, and left is up x forward. ``hang[B]``: how much
    each link points down over the motion (mean downward component of its
    direction): arms hang while walking and a clavicle does not, so the upper
    arm is the arm chain's first link with ``hang > 0.5``."""
    parents = np.asarray(parents)
    kids = _children(parents)
    seg_len = np.linalg.norm(end - start, axis=1)
    pelvis = int(np.flatnonzero(parents < 0)[0])
    while len(kids[pelvis]) == 1:  # a bare root above the hips (Bandai's joint_Root)
        pelvis = kids[pelvis][0]
    sub_low: dict[int, float] = {}

    def lowest(i):
        if i not in sub_low:
            sub_low[i] = min([end[i, 2], *[lowest(k) for k in kids[i]]])
        return sub_low[i]

    legs = sorted(kids[pelvis], key=lowest)[:2]
    chains = [_chain(kids, leg, lambda ks: min(ks, key=lowest)) for leg in legs]
    ks = [_longest_pair(c, seg_len) for c in chains]  # thigh and shank
    feet = [c[k + 2] for c, k in zip(chains, ks) if k + 2 < len(c)]
    fwd = np.sum([end[f] - start[f] for f in feet], axis=0) if feet else np.array([1.0, 0, 0])
    left = np.cross([0.0, 0.0, 1.0], fwd)

    def side(i, centre):
        return "l" if (start[i] - start[centre]) @ left > 0 else "r"

    out = {"pelvis": pelvis}
    for chain, k in zip(chains, ks):
        s_ = side(chain[k], pelvis)
        for name, j in zip(("thigh", "shank", "foot", "toes"), chain[k:k + 4]):
            out[f"{s_}_{name}"] = j
    trunk = [k for k in kids[pelvis] if k not in legs]
    if not trunk:
        return out
    up = _chain(kids, max(trunk, key=lambda i: end[i, 2]),
                lambda ks_: max(ks_, key=lambda i: end[i, 2]))
    branch = next((i for i in up if len(kids[i]) >= 3), None)
    if branch is None:
        return out
    out["lower_trunk"], out["chest"] = up[0], branch
    rest = up[up.index(branch) + 1:]
    if rest:
        out["neck"] = rest[0]
        long_ = [i for i in rest if seg_len[i] > 1e-3]
        out["head"] = long_[-1] if long_ else rest[-1]
    for arm in (k for k in kids[branch] if k not in up):
        chain = _chain(kids, arm, lambda ks_: max(ks_, key=lambda i: seg_len[i]))
        hanging = [i for i, j in enumerate(chain) if hang is not None and hang[j] > 0.5]
        k = hanging[0] if hanging else _longest_pair(chain, seg_len)  # upper arm, forearm
        s_ = side(chain[min(k + 1, len(chain) - 1)], branch)
        for name, j in zip(("upperarm", "forearm", "hand"), chain[k:k + 3]):
            out[f"{s_}_{name}"] = j
    return out


def read_map(path) -> dict[str, str]:
    """A user mapping file: ``{segment: bone name}``."""
    from gaitevo.yamlio import read_yaml_mapping
    raw = read_yaml_mapping(Path(path), InputFormatError, "skeleton map")
    for k, v in raw.items():
        if k not in SEGMENTS:
            raise InputFormatError(f"unknown segment {k!r} (segments: {', '.join(SEGMENTS)})",
                                   path)
        if not isinstance(v, str):
            raise InputFormatError(f"{k}: expected a bone name, got {v!r}", path)
    return raw


def hang(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """``float[B]``: mean downward component of each link's direction over frames
    ``start``/``end[T, B, 3]`` (z up)."""
    d = end - start
    n = np.linalg.norm(d, axis=-1)
    return np.mean(np.where(n > 1e-9, -d[..., 2] / np.maximum(n, 1e-9), 0.0), axis=0)


def map_segments(names, parents, rest_start, rest_end, source: str,
                 user_map: str | None = None, motion=None) -> tuple[dict[str, int], str]:
    """``({segment: index}, how)``; how: ``convention name``, ``topology`` or ``map``.
    ``motion``: ``(start, end)`` over frames, for :func:`hang`."""
    names = list(names)
    conv, found = by_convention(names)
    how = conv or "topology"
    if not all(s in found for s in REQUIRED) and motion is not None:
        mid = len(motion[0]) // 2
        topo = by_topology(parents, motion[0][mid], motion[1][mid], hang(*motion))
        found = {**topo, **found} if conv and len(found) > 4 else {**found, **topo}
        how = "topology" if not conv else f"{conv}+topology"
    if user_map:
        index = {n: i for i, n in enumerate(names)}
        for seg, bone in read_map(user_map).items():
            if bone not in index:
                raise InputFormatError(f"{seg}: no bone {bone!r} in {Path(source).name}",
                                       user_map)
            found[seg] = index[bone]
        how += "+map"
    missing = [s for s in REQUIRED if s not in found]
    if missing:
        shown = ", ".join(names[:40]) + (", ..." if len(names) > 40 else "")
        raise InputFormatError(f"skeleton lacks segments {', '.join(missing)} (bones found: "
                               f"{shown}); name them in a map file given as --skeleton-map "
                               "(config reference.skeleton_map)", source)
    return found, how
