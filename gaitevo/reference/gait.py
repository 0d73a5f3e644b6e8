"""Gait events from kinematics: foot contacts, heel strikes and the stride period."""

from __future__ import annotations

import numpy as np

from gaitevo.mocap.kinematics import Kinematics


def debounce(flags: np.ndarray, min_run: int) -> np.ndarray:
    """Remove on/off runs shorter than ``min_run`` frames from ``bool[T]`` (per column)."""
    x = np.array(flags, dtype=bool, copy=True)
    if x.ndim == 2:
        return np.stack([debounce(x[:, k], min_run) for k in range(x.shape[1])], axis=1)
    while True:
        edges = np.flatnonzero(np.diff(x.astype(np.int8))) + 1
        bounds = np.concatenate([[0], edges, [len(x)]])
        runs = [(b - a, a, b) for a, b in zip(bounds[:-1], bounds[1:])
                if a > 0 and b < len(x)]  # interior runs only
        short = [r for r in runs if r[0] < min_run]
        if not short:
            break
        _, a, b = min(short)
        x[a:b] = ~x[a]  # merge the shortest run into its neighbours
    return x


def ground_height(kin: Kinematics, window_s: float = 0.6) -> np.ndarray:
    """Floor height under the subject per frame, ``float[T]``.

    The lowest foot point in each ``window_s`` window (one per step) is a floor
    sample; a line fitted to them over the root's forward travel gives the floor,
    which absorbs a tilted capture volume.
    """
    low = kin.foot_points()[..., 2].min(axis=(1, 2))
    root = kin.root_position()[:, :2]
    travel = root - root[0]
    d = travel[-1] / max(np.linalg.norm(travel[-1]), 1e-9)
    x = travel @ d
    w = max(2, int(window_s * kin.frame_rate_hz))
    xs, zs = [], []
    for a in range(0, len(low), w):
        i = a + int(np.argmin(low[a:a + w]))
        xs.append(x[i])
        zs.append(low[i])
    if len(xs) < 2 or np.ptp(xs) < 0.2:
        return np.full(len(low), np.min(low))
    slope, icpt = np.polyfit(xs, zs, 1)
    return slope * x + icpt


def near_floor(kin: Kinematics, height_m: float = 0.025) -> np.ndarray:
    """``bool[T, 2 feet, 2 points]``: each foot's ankle and toe within ``height_m``
    of that point's own floor level, its 5th-percentile height above
    :func:`ground_height` (capture floors are neither at z = 0 nor always level)."""
    pts = kin.foot_points()[..., 2]  # [T, 2 feet, 2 points]
    pts = pts - ground_height(kin)[:, None, None]
    floor = np.percentile(pts, 5, axis=0)
    return pts - floor < height_m


def foot_contacts(kin: Kinematics, height_m: float = 0.025, min_run_s: float = 0.15) -> np.ndarray:
    """Foot-ground contact per frame from ankle and toe heights.

    A foot is on the ground when its ankle (heel strike, flat foot) or its toe
    (push-off) is within ``height_m`` of that point's own floor level: its 5th
    percentile height above :func:`ground_height` (capture floors are neither
    at z = 0 nor always level).

    Returns:
      ``bool[T, 2]`` (left, right).
    """
    raw = np.any(near_floor(kin, height_m), axis=-1)
    return debounce(raw, max(1, int(round(min_run_s * kin.frame_rate_hz))))


def flat_feet(kin: Kinematics, height_m: float = 0.025) -> np.ndarray:
    """Frames where a foot is flat on the floor: ankle *and* toe within
    ``height_m`` of their floor levels (:func:`near_floor`), ``bool[T, 2]``."""
    return np.all(near_floor(kin, height_m), axis=-1)


def heel_strikes(contact: np.ndarray) -> list[int]:
    """Frames where ``contact[T]`` switches from off to on."""
    c = np.asarray(contact, dtype=bool)
    return [int(i) for i in np.flatnonzero(~c[:-1] & c[1:]) + 1]


def stride_period(signals: np.ndarray, rate_hz: float, min_s: float = 0.6,
                  max_s: float = 2.0) -> float:
    """Stride period by autocorrelation of joint-angle signals.

    Args:
      signals: ``float[T, K]`` joint angles at ``rate_hz``.
      min_s, max_s: search window for the period (human strides are about 1 s).

    Returns:
      The period in seconds, refined by parabolic interpolation of the peak.
    """
    x = np.asarray(signals, dtype=np.float64)
    x = (x - x.mean(0)) / np.maximum(x.std(0), 1e-9)
    T = len(x)
    lo = max(1, int(min_s * rate_hz))
    hi = min(T - int(0.2 * T) if T > 10 else T - 1, int(max_s * rate_hz))
    if hi <= lo + 2:
        raise ValueError(f"clip of {T / rate_hz:.2f} s is too short to find a stride "
                         f"of {min_s}-{max_s} s")
    lags = np.arange(lo, hi + 1)
    # Mean normalised correlation of the overlapping parts, over all signals.
    r = np.array([np.mean(np.sum(x[:-k] * x[k:], axis=0) / (T - k)) for k in lags])
    i = int(np.argmax(r))
    if 0 < i < len(r) - 1:
        a, b, c = r[i - 1], r[i], r[i + 1]
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
    else:
        shift = 0.0
    return float((lags[i] + shift) / rate_hz)
