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


TOGETHER_S = 0.15  # feet landing this close in time land together (a hop, not a step)
TOGETHER_PHASE = 0.2  # ... or this close in the stride (a step lands about half-way)
MAX_FLIGHT = 0.15  # walking has no flight phase: both feet off the floor at most this share
HUMAN_STRIDE_S = (0.8, 1.6)  # stride times of human walking, s


def check_alternation(contact: np.ndarray, fs: float, source: str) -> dict:
    """Refuse a stretch whose feet do not take turns; ``contact[T, 2]`` (left, right).

    Walking puts one foot down while the other swings, in turn: between two
    landings of one foot the other lands once, about half a stride away, and
    one foot is always on the floor. Feet that land together (within
    :data:`TOGETHER_PHASE` of a stride, or :data:`TOGETHER_S` without a whole
    stride) at most landings, or both off the floor more than
    :data:`MAX_FLIGHT` of the time, hop or jump; a foot that never lands
    shuffles or stands."""
    from gaitevo.reference.gait_metrics import onsets
    c = np.asarray(contact, bool)
    on = [onsets(c[:, f]) for f in range(2)]
    nL, nR = len(on[0]), len(on[1])
    if nL == 0 or nR == 0:
        side = "left" if nL == 0 else "right"
        raise InputFormatError(
            f"no walk to learn from: in the walking stretch the {side} foot never lands "
            f"(landings: {nL} left, {nR} right); standing, shuffling or sliding, not walking; "
            "pick a walking span with reference.trim_s", source)
    # where the right foot lands within each left stride: half-way when walking
    phases = []
    for a, b in zip(on[0][:-1], on[0][1:]):
        r = on[1][(on[1] >= a) & (on[1] < b)]
        phases += [float((t - a) / (b - a)) for t in r]
    if phases:
        together = float(np.mean([min(p, 1 - p) < TOGETHER_PHASE for p in phases]))
        n_land = len(phases)
    else:  # no whole stride: how close in time the feet land
        gaps = np.array([np.min(np.abs(on[1] - t)) for t in on[0]]) / fs
        together, n_land = float(np.mean(gaps < TOGETHER_S)), nL
    flight = float(np.mean(~c[:, 0] & ~c[:, 1]))
    if together >= 0.5 or flight > MAX_FLIGHT:
        what = (f"the left and right feet land together at {int(round(together * n_land))} "
                f"of {n_land} landings" if together >= 0.5 else
                f"both feet are off the floor {100 * flight:.0f} % of the time")
        raise InputFormatError(
            f"no walk to learn from: both feet move together ({what}): hopping or jumping, "
            "not walking; pick a walking span with reference.trim_s", source)
    return {"walk_landings": [nL, nR], "walk_feet_together": together,
            "walk_flight_share": flight}


def frame_rate_hint(heights: np.ndarray, fs: float) -> str | None:
    """A hint when the feet's rhythm says the frame time is wrong: ``heights[T, 2]``
    (the ankles' heights, m) rise and fall once a stride; a stride far outside
    human walking at the file's frame time names the frame time that would
    make it 1.1 s."""
    x = np.asarray(heights, float)
    T = len(x)
    if T < 20 or np.ptp(x) < 1e-3:
        return None
    x = (x - x.mean(0)) / np.maximum(x.std(0), 1e-9)
    r = np.array([np.mean(np.sum(x[:-k] * x[k:], axis=0) / (T - k)) for k in range(1, T // 2)])
    below = np.flatnonzero(r < 0)
    if not len(below):
        return None
    k0 = below[0]
    k = k0 + int(np.argmax(r[k0:]))
    if r[k] < 0.3:  # no clear rhythm
        return None
    period = (k + 1) / fs
    lo, hi = HUMAN_STRIDE_S
    if lo / 2 <= period <= hi * 2:
        return None
    suggested = (1.0 / fs) * 1.1 / period
    return (f"its feet repeat every {period:.2f} s at the file's frame time of {1 / fs:.4g} s, "
            f"far from a human stride ({lo:g}-{hi:g} s): the frame time is likely wrong; "
            f"set reference.frame_time_s (about {suggested:.4g} s would make a 1.1 s stride)")
