"""Checkpoints with orbax-checkpoint, checksummed, and a lock so one process owns a run.

A checkpoint at generation ``g`` holds the whole run state (a pytree of
arrays: the algorithm's state and the curriculum's horizon) and, as JSON, the
generation counter and the metrics so far. orbax writes each step to a
temporary folder and renames it when complete, so a process killed mid-write
leaves no step that looks finished. orbax does not checksum the data, so once
a step is final gaitevo records the SHA-256 of each of its files in
``checkpoints.sha256/<g>.json`` and checks them before restoring:
:meth:`Checkpointer.restore_latest` treats a step whose files do not match
(or that has no digest, or that orbax cannot read, or that holds NaN) as
corrupt, moves it to ``checkpoints.corrupt/`` with one warning, and falls back
to the previous one.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import gc
import hashlib
import json
import logging
import os
import shutil
import sys
import time
from pathlib import Path

import jax
import numpy as np

from gaitevo.errors import GaitevoError
from gaitevo.schema import param, require


@dataclasses.dataclass(frozen=True)
class CheckpointConfig:
    """Config section ``checkpoint``."""

    every: int = param(5, "", "generations between checkpoints")
    max_to_keep: int = param(2, "", "checkpoints kept (older ones deleted)")

    def check(self):
        require(1 <= self.every <= 10**6, "every", "must be >= 1")
        require(1 <= self.max_to_keep <= 1000, "max_to_keep", "must be in [1, 1000]")


class RunLock:
    """Exclusive advisory lock on ``RUN_DIR/.lock`` (released when the process dies;
    the file is removed on a clean exit)."""

    def __init__(self, run_dir: Path):
        self.path = Path(run_dir) / ".lock"
        self.fd = None

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = os.pread(self.fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(self.fd)
            raise GaitevoError(f"run directory is in use by another gaitevo process "
                               f"(pid {other}); wait for it or choose another --out",
                               self.path.parent) from None
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, str(os.getpid()).encode(), 0)
        return self

    def __exit__(self, *exc):
        with contextlib.suppress(OSError):
            self.path.unlink()
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)


def is_locked(run_dir: Path) -> int | None:
    """The pid of a live process holding ``run_dir``'s lock, or ``None``."""
    path = Path(run_dir) / ".lock"
    if not path.exists():
        return None
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
        return int(text) if text.isdigit() else -1
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def _digest(folder: Path) -> dict[str, str]:
    out = {}
    for f in sorted(p for p in folder.rglob("*") if p.is_file()):
        h = hashlib.sha256()
        with open(f, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        out[str(f.relative_to(folder))] = h.hexdigest()
    return out


@contextlib.contextmanager
def _quiet_unraisable():
    """Swallow 'Exception ignored in <coroutine ...>' noise from a failed orbax read."""
    old = sys.unraisablehook
    sys.unraisablehook = lambda *_: None
    try:
        yield
    finally:
        gc.collect()
        sys.unraisablehook = old


class Checkpointer:
    """The run's checkpoints. In a run of several processes (``jax.distributed``)
    every process holds the whole state, process 0 alone writes (``writer``) and
    the others only read, each through an orbax manager of its own process (no
    barriers between processes: the steps are on a file system they share)."""

    def __init__(self, directory: Path, max_to_keep: int = 2, writer: bool = True):
        import orbax.checkpoint as ocp
        self.ocp = ocp
        self.writer = writer
        self.dir = Path(directory).resolve()
        self.sums = self.dir.parent / (self.dir.name + ".sha256")
        me = jax.process_index()
        opts = dict(max_to_keep=max_to_keep, create=writer, read_only=not writer)
        if jax.process_count() > 1:
            opts["multiprocessing_options"] = ocp.options.MultiprocessingOptions(
                primary_host=me, active_processes={me})
        absl = logging.getLogger("absl")
        level = absl.level
        if not writer:  # a reader: orbax's notes that read-only changes its options
            absl.setLevel(logging.ERROR)
        try:
            self.mgr = ocp.CheckpointManager(self.dir, options=ocp.CheckpointManagerOptions(
                **opts)) if writer or self.dir.is_dir() else None
        finally:
            absl.setLevel(level)

    def save(self, generation: int, state, meta: dict) -> None:
        if not self.writer:
            return
        ocp = self.ocp
        if jax.process_count() > 1:  # orbax writes only global arrays across processes:
            state = jax.tree_util.tree_map(np.asarray, state)  # this process's copy, as numpy
        if int(generation) in self.mgr.all_steps():
            # written again (walker_in_batch: a run that goes back a generation to stop
            # there); a crash before the new one is whole leaves the older steps
            self.mgr.delete(int(generation))
        self.mgr.save(int(generation), args=ocp.args.Composite(
            state=ocp.args.StandardSave(state), meta=ocp.args.JsonSave(meta)), force=True)
        hook = os.environ.get("GAITEVO_TEST_KILL_IN_SAVE")
        if hook and int(hook) == int(generation):  # test hook: die mid-write
            os.kill(os.getpid(), 9)
        self.mgr.wait_until_finished()
        self._record(int(generation))

    def _record(self, step: int) -> None:
        self.sums.mkdir(exist_ok=True)
        tmp = self.sums / f"{step}.json.tmp"
        tmp.write_text(json.dumps(_digest(self.dir / str(step))))
        os.replace(tmp, self.sums / f"{step}.json")
        live = {str(s) for s in self.steps()}
        for f in self.sums.glob("*.json"):
            if f.stem not in live:
                f.unlink(missing_ok=True)

    def steps(self) -> list[int]:
        return [] if self.mgr is None else sorted(self.mgr.all_steps())

    def verify(self, step: int) -> str | None:
        """``None`` if step's files match their recorded digest, else what is wrong."""
        f = self.sums / f"{step}.json"
        if not f.exists():
            return "no digest (written before it finished?)"
        try:
            want = json.loads(f.read_text())
        except (OSError, ValueError):
            return "its digest file is unreadable"
        got = _digest(self.dir / str(step))
        bad = sorted(k for k in set(want) | set(got) if want.get(k) != got.get(k))
        return None if not bad else f"checksum mismatch in {bad[0]}"

    def restore(self, step: int, abstract_state, host: bool = False):
        """``(state, meta)`` of checkpoint ``step``: its files checked against their
        digest, its floating-point leaves free of NaN; raises ``ValueError`` (what is
        wrong) otherwise. With ``host`` its arrays come as numpy, whatever devices
        wrote them (a GPU run's checkpoints read on a CPU)."""
        ocp = self.ocp
        why = self.verify(step)
        if why is not None:
            raise ValueError(why)
        if host or jax.process_count() > 1:  # as numpy (as written by several processes)
            abstract_state = jax.tree_util.tree_map(lambda a: np.zeros(a.shape, a.dtype),
                                                    abstract_state)
        try:
            with _quiet_unraisable():
                r = self.mgr.restore(step, args=ocp.args.Composite(
                    state=ocp.args.StandardRestore(abstract_state),
                    meta=ocp.args.JsonRestore()))
        except Exception as e:  # noqa: BLE001 - any damage: what it was, on one line
            raise ValueError(f"{type(e).__name__}: "
                             f"{str(e).splitlines()[0][:120] if str(e) else ''}") from None
        leaves = [np.asarray(x) for x in jax.tree_util.tree_leaves(r.state)
                  if hasattr(x, "dtype") and np.issubdtype(np.asarray(x).dtype, np.floating)]
        if any(np.isnan(x).any() for x in leaves):
            raise ValueError("NaN in restored state")
        return r.state, r.meta

    def restore_latest(self, abstract_state, host: bool = False):
        """``(generation, state, meta)`` of the newest sound step, or ``None``
        (``host``: as in :meth:`restore`). A writer warns of each unusable step and
        sets it aside; a reader (``writer=False``) passes over it and changes nothing."""
        bad = []
        for step in reversed(self.steps()):
            try:
                state, meta = self.restore(step, abstract_state, host)
                self._set_aside(bad)
                return step, state, meta
            except ValueError as e:  # an unreadable step: try an older one
                why = str(e)
            if self.writer:
                print(f"gaitevo: warning: checkpoint {step} in {self.dir} is unusable "
                      f"({why}); falling back to the previous one", file=sys.stderr)
            bad.append(step)
        self._set_aside(bad)
        return None

    def _set_aside(self, steps) -> None:
        """Move unusable steps to ``checkpoints.corrupt/`` (kept, not deleted)."""
        if not steps or not self.writer:
            return
        aside = self.dir.parent / (self.dir.name + ".corrupt")
        aside.mkdir(exist_ok=True)
        for step in steps:
            src = self.dir / str(step)
            if src.exists():
                shutil.move(str(src), str(aside / f"{step}-{int(time.time())}"))
            (self.sums / f"{step}.json").unlink(missing_ok=True)
        self.mgr.reload()

    def close(self):
        if self.mgr is not None:
            self.mgr.close()
