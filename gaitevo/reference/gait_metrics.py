r"""Gait analysis with one set of definitions for a human capture and a robot's walk.

Inputs are per-frame arrays at ``fs`` Hz in a Z-up world: foot contact
``contact[T, 2]`` (left, right), foot points ``feet[T, 2, 3]`` (m), the root
``root[T, 3]`` (m), the torso's roll and pitch ``torso_rp[T, 2]`` (rad), and
the leg length ``leg_m`` (hip to ankle, m). A stride runs from one left heel
strike (contact onset) to the next.

:func:`gait_metrics` returns the clinical figures, each dimensionless where a
0.58 m robot and a 1.7 m human must compare (Froude scaling, with
:math:`g = 9.81` m/s²):

- ``stride_length``: forward root travel per stride over ``leg_m``;
- ``stride_time``: stride duration times :math:`\sqrt{g / L}` (the
  dimensionless stride time; ``cadence_spm`` is the raw steps a minute);
- ``step_width``: sideways distance between the feet at each heel strike,
  over ``leg_m``;
- ``stance_left``, ``stance_right``, ``double_support``: shares of the cycle
  with the left, the right and both feet on the ground;
- ``step_symmetry_pct``: :math:`100\,|t_{LR} - t_{RL}| / \bar t`, the step
  times left-to-right and right-to-left;
- ``foot_clearance``: the swing foot's highest point above its own stance
  level, over ``leg_m``;
- ``torso_pitch_sway_deg``, ``torso_roll_sway_deg``: peak-to-peak in a stride.

:func:`cycle_curves` resamples joint angles of each stride over a normalised
gait cycle (0-100 %), :func:`dtw` is the dynamic-time-warping distance of two
such curves.
"""

from __future__ import annotations

import numpy as np

CURVE_SAMPLES = 101
G = 9.81


def onsets(flags) -> np.ndarray:
    """Indices where ``flags[T]`` turns on (:func:`gaitevo.reference.gait.heel_strikes`)."""
    from gaitevo.reference.gait import heel_strikes
    return np.asarray(heel_strikes(flags), dtype=int)


def strides(contact_left, min_frames: int = 2) -> list[tuple[int, int]]:
    """``(a, b)`` frame spans between successive left heel strikes."""
    s = onsets(contact_left)
    return [(int(a), int(b)) for a, b in zip(s[:-1], s[1:]) if b - a >= min_frames]


def cycle_curves(q: np.ndarray, spans, n: int = CURVE_SAMPLES) -> np.ndarray:
    """``float[S, n, J]``: ``q[T, J]`` over each stride, resampled to ``n`` phases."""
    out = []
    for a, b in spans:
        t = np.linspace(a, b, n)
        out.append(np.stack([np.interp(t, np.arange(len(q)), q[:, j])
                             for j in range(q.shape[1])], axis=1))
    return np.array(out).reshape(len(out), n, q.shape[1])


def dtw(a: np.ndarray, b: np.ndarray) -> float:
    """Dynamic-time-warping distance of two 1-D curves: the mean ``|a_i - b_j|``
    along the cheapest monotone alignment (same units as the curves)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n, m = len(a), len(b)
    cost = np.abs(a[:, None] - b[None, :])
    D = np.full((n + 1, m + 1), np.inf)
    L = np.zeros((n + 1, m + 1))
    D[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            k = np.argmin((D[i - 1, j - 1], D[i - 1, j], D[i, j - 1]))
            pi, pj = ((i - 1, j - 1), (i - 1, j), (i, j - 1))[k]
            D[i, j] = cost[i - 1, j - 1] + D[pi, pj]
            L[i, j] = L[pi, pj] + 1
    return float(D[n, m] / L[n, m])


def gait_metrics(fs: float, contact, feet, root, leg_m: float, torso_rp=None,
                 spans=None) -> dict:
    """The module docstring's figures (``nan`` where there is no full stride);
    ``spans``: the strides, if not the left heel strikes of ``contact``."""
    contact = np.asarray(contact, bool)
    feet, root = np.asarray(feet, float), np.asarray(root, float)
    spans = strides(contact[:, 0]) if spans is None else list(spans)
    nan = float("nan")
    out = {k: nan for k in ("stride_length", "stride_time", "cadence_spm", "step_width",
                            "stance_left", "stance_right", "double_support",
                            "step_symmetry_pct", "foot_clearance", "torso_pitch_sway_deg",
                            "torso_roll_sway_deg")}
    out["strides"] = len(spans)
    if not spans:
        return out
    a0, b1 = spans[0][0], spans[-1][1]
    d = (root[b1] - root[a0])[:2]
    fwd = d / max(np.linalg.norm(d), 1e-9)
    left = np.array([-fwd[1], fwd[0]])
    T_s = np.array([(b - a) / fs for a, b in spans])
    length = np.array([(root[b] - root[a])[:2] @ fwd for a, b in spans])
    out["stride_length"] = float(np.mean(length) / leg_m)
    out["stride_time"] = float(np.mean(T_s) * np.sqrt(G / leg_m))
    out["cadence_spm"] = float(120.0 / np.mean(T_s))
    sl = slice(a0, b1)
    out["stance_left"] = float(contact[sl, 0].mean())
    out["stance_right"] = float(contact[sl, 1].mean())
    out["double_support"] = float((contact[sl, 0] & contact[sl, 1]).mean())
    widths, sym = [], []
    r_on = onsets(contact[:, 1])
    for a, b in spans:
        r = r_on[(r_on > a) & (r_on < b)]
        if len(r):
            t_lr, t_rl = (r[0] - a) / fs, (b - r[0]) / fs
            sym.append(100 * abs(t_lr - t_rl) / (0.5 * (t_lr + t_rl)))
            widths.append(abs((feet[r[0], 1] - feet[r[0], 0])[:2] @ left))
        widths.append(abs((feet[a, 0] - feet[a, 1])[:2] @ left))
    out["step_width"] = float(np.mean(widths) / leg_m)
    if sym:
        out["step_symmetry_pct"] = float(np.mean(sym))
    clear = []
    for f in range(2):
        z = feet[:, f, 2]
        floor = np.percentile(z[sl][contact[sl, f]], 50) if contact[sl, f].any() \
            else np.min(z[sl])
        for a, b in spans:
            swing = ~contact[a:b, f]
            if swing.any():
                clear.append(np.max(z[a:b][swing]) - floor)
    if clear:
        out["foot_clearance"] = float(np.mean(clear) / leg_m)
    if torso_rp is not None:
        rp = np.degrees(np.asarray(torso_rp, float))
        out["torso_roll_sway_deg"] = float(np.mean([np.ptp(rp[a:b + 1, 0]) for a, b in spans]))
        out["torso_pitch_sway_deg"] = float(np.mean([np.ptp(rp[a:b + 1, 1])
                                                     for a, b in spans]))
    return out


def heading_and_drift(root, fs: float | None = None) -> tuple[float, float]:
    """Heading change (deg) between the first and the last quarter of the path,
    and the largest sideways deviation (m) from the line from start to end."""
    xy = np.asarray(root, float)[:, :2]
    n = len(xy)
    q = max(2, n // 4)
    h0, h1 = xy[q] - xy[0], xy[-1] - xy[-q - 1]
    turn = np.degrees(np.arctan2(h0[0] * h1[1] - h0[1] * h1[0], h0 @ h1))
    d = xy[-1] - xy[0]
    u = d / max(np.linalg.norm(d), 1e-9)
    side = (xy - xy[0]) @ np.array([-u[1], u[0]])
    return float(turn), float(side[np.argmax(np.abs(side))])
