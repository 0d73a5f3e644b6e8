r"""Walk detection: the longest steady walking stretch of a capture.

Captures hold more than a walk: a T-pose, standing before and after, speeding
up, stopping, turning. A reference built from those parts does not travel,
and a robot that stands still would then "walk" it. :func:`walk_span` finds
the stretch the gait cycle is taken from:

1. the root's horizontal path, smoothed over a second (about a stride: the
   sway within it averaged out), gives a speed :math:`v(t)` and a turn rate :math:`\dot\psi(t)`;
2. walking is :math:`v > v_{min} = 0.12\sqrt{g L}` (:math:`L` the leg length:
   a Froude number of 0.014, far below any human walk, about 0.35 m/s for an
   adult) and, for a straight walk, :math:`|\dot\psi| < 20` deg/s; the longest
   such stretch is then cut to where the speed stays within 25 % of its median
   (starts and stops excluded);
3. it must last ``min_s`` (1.5 s: more than a stride) — where no straight one
   does, a curving one is accepted (it is reported, and ``symmetric`` removes
   a constant turn from the stride);
4. the stride found in it must be long enough (:func:`check_stride`).

``reference.trim_s: [a, b]`` replaces 1-3 with a span the user picks (checked
by 4 alike). Every refusal is one sentence with the numbers.
"""

from __future__ import annotations

import numpy as np

from gaitevo.errors import InputFormatError

G = 9.81
MIN_FROUDE_SPEED = 0.12  # v_min / sqrt(g L)
MAX_TURN_DEG_S = 20.0
STEADY_BAND = 0.25
MIN_WALK_S = 1.5
MIN_STRIDE_LEGS = 0.4  # a stride shorter than this many leg lengths is no walk
SMOOTH_S = 1.0  # about one stride: the sway within it averaged out


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over ``n`` samples (edges use what exists)."""
    if n <= 1 or len(x) < 2:
        return x
    k = np.ones(n) / n
    pad = np.concatenate([np.repeat(x[:1], n // 2, 0), x, np.repeat(x[-1:], n - 1 - n // 2, 0)])
    return np.stack([np.convolve(pad[:, j], k, mode="valid") for j in range(x.shape[1])], 1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[(start, end)]`` of the True runs of ``mask`` (end exclusive)."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _longest(mask) -> tuple[int, int]:
    runs = _runs(mask)
    return max(runs, key=lambda r: r[1] - r[0]) if runs else (0, 0)


def speed_and_turn(root_xy: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """``(speed m/s, turn rate deg/s)`` per frame of a root path ``[T, 2]`` (m)."""
    p = _smooth(np.asarray(root_xy, float), max(1, int(round(SMOOTH_S * fs))))
    v = np.gradient(p, 1.0 / fs, axis=0) if len(p) > 1 else np.zeros_like(p)
    speed = np.linalg.norm(v, axis=1)
    heading = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    turn = np.degrees(np.gradient(heading, 1.0 / fs)) if len(p) > 1 else np.zeros(len(p))
    return speed, np.where(speed > 1e-3, turn, 0.0)


def walk_span(root_xy: np.ndarray, fs: float, leg_m: float, source: str,
              min_s: float = MIN_WALK_S) -> tuple[int, int, dict]:
    """``(first frame, end frame, info)`` of the longest steady walk."""
    T = len(root_xy)
    dur = T / fs
    if dur < min_s:
        raise InputFormatError(f"the capture is {dur:.2f} s long; a walk to learn from needs "
                               f"at least {min_s:g} s (more than one stride)", source)
    speed, turn = speed_and_turn(root_xy, fs)
    v_min = MIN_FROUDE_SPEED * np.sqrt(G * leg_m)
    moving = speed > v_min
    curving = False
    a, b = _longest(moving & (np.abs(turn) < MAX_TURN_DEG_S))
    if (b - a) / fs < min_s:
        a, b = _longest(moving)
        curving = True
    if (b - a) / fs < min_s:
        raise InputFormatError(
            f"no steady walk: the root moves faster than {v_min:.2f} m/s (what a leg of "
            f"{leg_m:.2f} m implies for walking) for at most {(b - a) / fs:.2f} s of "
            f"{dur:.2f} s, and a walk needs {min_s:g} s; its top speed is "
            f"{speed.max(initial=0):.2f} m/s", source)
    med = float(np.median(speed[a:b]))
    steady = np.zeros(T, bool)
    steady[a:b] = np.abs(speed[a:b] - med) < STEADY_BAND * med
    a2, b2 = _longest(steady)
    if (b2 - a2) / fs >= min_s:
        a, b = a2, b2
    info = {"walk_span_s": [a / fs, b / fs], "walk_speed_mps": float(np.mean(speed[a:b])),
            "walk_turn_deg_s": float(np.mean(turn[a:b])), "walk_curving": bool(curving)}
    return int(a), int(b), info


def trim_span(trim_s, T: int, fs: float, source: str) -> tuple[int, int, dict]:
    """Frames of a user's ``reference.trim_s`` span, checked against the capture."""
    t0, t1 = trim_s
    dur = T / fs
    if t1 > dur + 1e-6:
        raise InputFormatError(f"reference.trim_s ends at {t1:g} s but the capture is "
                               f"{dur:.2f} s long", source)
    a, b = int(round(t0 * fs)), min(T, int(round(t1 * fs)))
    if (b - a) / fs < MIN_WALK_S:
        raise InputFormatError(f"reference.trim_s keeps {(b - a) / fs:.2f} s; a walk needs at "
                               f"least {MIN_WALK_S:g} s", source)
    return a, b, {"walk_span_s": [a / fs, b / fs], "walk_trimmed": True}


def check_stride(stride_length_m: float, stride_s: float, leg_m: float, source: str) -> None:
    """Refuse a 'stride' that does not travel like a walk of this leg length."""
    need = MIN_STRIDE_LEGS * leg_m
    if not stride_length_m >= need:
        raise InputFormatError(
            f"no walk to learn from: the stride found ({stride_s:.2f} s) covers "
            f"{stride_length_m:.3f} m, far below the {need:.2f} m a leg of {leg_m:.2f} m "
            "implies for walking (a standing, shuffling or turning-on-the-spot capture?); "
            "pick a walking span with reference.trim_s", source)
