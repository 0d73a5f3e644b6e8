"""Rotation helpers shared by the ASF/AMC and BVH readers (numpy, batched).

Conventions: right-handed frames, column vectors, angles in radians.
``euler_matrix(a, "XYZ", extrinsic=True)`` returns ``Rz(a2) @ Ry(a1) @ Rx(a0)``
(rotate about fixed X first, then Y, then Z), the Acclaim convention;
``extrinsic=False`` returns ``Rx(a0) @ Ry(a1) @ Rz(a2)`` (intrinsic, the BVH
convention, where channels are listed outermost first).
"""

from __future__ import annotations

import numpy as np


def axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about one coordinate axis.

    Args:
      axis: ``"X"``, ``"Y"`` or ``"Z"`` (case-insensitive).
      angle: angles in radians, any shape ``S``.

    Returns:
      ``float[S, 3, 3]``.
    """
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(angle), np.zeros_like(angle)
    axis = axis.upper()
    if axis == "X":
        rows = [[o, z, z], [z, c, -s], [z, s, c]]
    elif axis == "Y":
        rows = [[c, z, s], [z, o, z], [-s, z, c]]
    elif axis == "Z":
        rows = [[c, -s, z], [s, c, z], [z, z, o]]
    else:
        raise ValueError(f"unknown rotation axis {axis!r}")
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def euler_matrix(angles: np.ndarray, order: str, extrinsic: bool = True) -> np.ndarray:
    """Compose per-axis rotations.

    Args:
      angles: ``float[..., k]`` radians, one per letter of ``order``.
      order: axis letters, e.g. ``"XYZ"``; ``k = len(order)`` (1 to 3).
      extrinsic: fixed-axis composition (first letter applied first, so it is
        the rightmost factor); otherwise intrinsic (first letter leftmost).

    Returns:
      ``float[..., 3, 3]``.
    """
    angles = np.asarray(angles, dtype=np.float64)
    out = np.broadcast_to(np.eye(3), angles.shape[:-1] + (3, 3)).copy()
    for i, ax in enumerate(order):
        r = axis_rotation(ax, angles[..., i])
        out = r @ out if extrinsic else out @ r
    return out


def matrix_to_euler(rot: np.ndarray, order: str) -> np.ndarray:
    """Intrinsic Euler angles of ``rot`` for a three-letter ``order`` of distinct axes.

    Inverse of ``euler_matrix(a, order, extrinsic=False)`` for the middle angle in
    ``(-pi/2, pi/2)``. Used to split a relative segment rotation into the joint
    angles of a serial chain (e.g. hip yaw-roll-pitch is ``"ZXY"``).

    Args:
      rot: ``float[..., 3, 3]``.
      order: e.g. ``"ZXY"``.

    Returns:
      ``float[..., 3]`` radians.
    """
    idx = {"X": 0, "Y": 1, "Z": 2}
    i, j, k = (idx[c] for c in order.upper())
    if len({i, j, k}) != 3:
        raise ValueError("matrix_to_euler needs three distinct axes")
    # Sign of the permutation (i, j, k): +1 for cyclic orders.
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    r = np.asarray(rot, dtype=np.float64)
    b = np.arcsin(np.clip(sign * r[..., i, k], -1.0, 1.0))
    a = np.arctan2(-sign * r[..., j, k], r[..., k, k])
    c = np.arctan2(-sign * r[..., i, j], r[..., i, i])
    return np.stack([a, b, c], axis=-1)
