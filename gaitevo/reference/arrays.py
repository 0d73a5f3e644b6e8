"""Fixed-length reference arrays: the pytree a jitted rollout indexes.

Saved as ``.npz`` (arrays plus a ``meta`` JSON string) and loaded back as a
:class:`Reference`, whose :attr:`Reference.arrays` is a JAX-ready NamedTuple.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path
from typing import NamedTuple

import numpy as np

from gaitevo.errors import InputFormatError

FORMAT_VERSION = 1


class ReferenceArrays(NamedTuple):
    """Per control step ``t < T`` (a pytree of arrays; ``J`` robot joints).

    Attributes:
      q: ``float32[T, J]`` joint position targets, radians, within joint limits.
      dq: ``float32[T, J]`` joint velocities of the targets, rad/s.
      phase: ``float32[T]`` gait phase in ``[0, 1)``, 0 at left heel strike.
      root_vel: ``float32[T, 3]`` expected root velocity, m/s, in the walking
        frame (forward, left, up), scaled to the robot.
      contact: ``float32[T, 2]`` expected foot contact (left, right), 0 or 1.
      mask: ``float32[T]`` 1 where the step is part of the reference.
      length: ``int32[]`` number of valid steps.
      dt: ``float32[]`` control period, s.
    """

    q: np.ndarray
    dq: np.ndarray
    phase: np.ndarray
    root_vel: np.ndarray
    contact: np.ndarray
    mask: np.ndarray
    length: np.ndarray
    dt: np.ndarray


class Reference(NamedTuple):
    """Reference arrays plus what produced them."""

    arrays: ReferenceArrays
    q_human: np.ndarray  # float32[T, J] mapped angles before clipping (for plots)
    meta: dict
    #: float32[N, J]: the human's gait cycle on the robot's joints, without the
    #: robot's stance, amplitude and crouch, at N phases i / N (None in files
    #: written before it was kept)
    human_cycle: np.ndarray | None = None

    def human_at(self, phase) -> np.ndarray:
        """``float[T, J]``: :attr:`human_cycle` at gait phases ``phase[T]`` (linear)."""
        c = np.asarray(self.human_cycle, np.float64)
        N = len(c)
        f = np.asarray(phase, np.float64) * N
        i0 = np.floor(f).astype(int) % N
        w = (f - np.floor(f))[:, None]
        return c[i0] * (1 - w) + c[(i0 + 1) % N] * w

    @property
    def stride_s(self) -> float:
        """Seconds a stride of the reference: from its gait phase (which advances
        ``dt / stride_s`` a step), so any reference file knows it."""
        d = np.mod(np.diff(np.asarray(self.arrays.phase, np.float64)), 1.0)
        rate = float(np.median(d)) if d.size else 0.0
        return self.control_dt / rate if rate > 1e-9 else float("inf")

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self.meta["joint_names"])

    @property
    def n_steps(self) -> int:
        return int(self.arrays.q.shape[0])

    @property
    def control_dt(self) -> float:
        return float(self.arrays.dt)

    def travel_m(self, n_steps: int | None = None) -> np.ndarray:
        """``float[n]``: expected forward root travel at the end of each of the
        first ``n_steps`` steps (what the distance guard compares with)."""
        return np.cumsum(self.arrays.root_vel[: n_steps or self.n_steps, 0]) * self.control_dt

    def distance_m(self, n_steps: int | None = None) -> float:
        """Expected forward root travel over the first ``n_steps`` steps."""
        v = self.arrays.root_vel[: n_steps or self.n_steps, 0]
        return float(np.sum(v) * self.control_dt)

    def as_jax(self) -> ReferenceArrays:
        import jax.numpy as jnp
        return ReferenceArrays(*(jnp.asarray(a) for a in self.arrays))


def sha256_file(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def save_reference(path: str | os.PathLike, ref: Reference) -> Path:
    """Write ``ref`` to ``path`` (.npz) atomically: a crash leaves no half file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    arrays = {k: np.asarray(v) for k, v in ref.arrays._asdict().items()}
    meta = dict(ref.meta, format_version=FORMAT_VERSION)
    with open(tmp, "wb") as f:
        extra = {} if ref.human_cycle is None else {"human_cycle": np.asarray(ref.human_cycle)}
        np.savez_compressed(f, q_human=np.asarray(ref.q_human), meta=np.array(json.dumps(meta)),
                            **arrays, **extra)
    os.replace(tmp, path)
    return path


def load_reference(path: str | os.PathLike) -> Reference:
    """Read a reference ``.npz``; InputFormatError names the file on any problem."""
    path = Path(path)
    if not path.exists():
        raise InputFormatError("file not found", path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as e:
        raise InputFormatError(f"not a gaitevo reference .npz ({type(e).__name__})", path) from None
    missing = [k for k in (*ReferenceArrays._fields, "q_human", "meta") if k not in data]
    if missing:
        raise InputFormatError(f"reference lacks array {missing[0]!r}", path)
    try:
        meta = json.loads(str(data["meta"]))
    except json.JSONDecodeError:
        raise InputFormatError("reference meta is not JSON", path) from None
    arrays = ReferenceArrays(**{k: data[k] for k in ReferenceArrays._fields})
    T, J = arrays.q.shape
    if len(meta.get("joint_names", [])) != J or arrays.phase.shape != (T,):
        raise InputFormatError("reference arrays have inconsistent shapes", path)
    for k in ReferenceArrays._fields:
        if not np.all(np.isfinite(getattr(arrays, k))):
            raise InputFormatError(f"reference array {k!r} has non-finite values", path)
    cyc = data.get("human_cycle")
    if cyc is not None and (cyc.ndim != 2 or cyc.shape[1] != J or len(cyc) < 2
                            or not np.all(np.isfinite(cyc))):
        raise InputFormatError("reference array 'human_cycle' is malformed", path)
    return Reference(arrays=arrays, q_human=data["q_human"], meta=meta, human_cycle=cyc)
