"""Checkpoints with orbax-checkpoint, and a lock so one process owns a run directory.

A checkpoint at generation ``g`` holds the whole algorithm state (a pytree of
arrays), the run's PRNG key data and, as JSON, the generation counter and the
metrics so far. orbax writes each step to a temporary folder and renames it
when complete, so a process killed mid-write leaves no step that looks
finished; :meth:`Checkpointer.restore_latest` also falls back, with a warning,
to an older step when the newest cannot be read.
"""

from __future__ import annotations

import fcntl
import os
import sys
import time
from pathlib import Path

import jax
import numpy as np

from gaitevo.errors import GaitevoError


class RunLock:
    """Exclusive advisory lock on ``RUN_DIR/.lock`` (released when the process dies)."""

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
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)


class Checkpointer:
    def __init__(self, directory: Path, max_to_keep: int = 2):
        import orbax.checkpoint as ocp
        self.ocp = ocp
        self.dir = Path(directory).resolve()
        self.mgr = ocp.CheckpointManager(
            self.dir, options=ocp.CheckpointManagerOptions(max_to_keep=max_to_keep, create=True))

    def save(self, generation: int, state, meta: dict) -> None:
        ocp = self.ocp
        self.mgr.save(int(generation), args=ocp.args.Composite(
            state=ocp.args.StandardSave(state), meta=ocp.args.JsonSave(meta)), force=True)
        hook = os.environ.get("GAITEVO_TEST_KILL_IN_SAVE")
        if hook and int(hook) == int(generation):  # test hook: die mid-write
            os.kill(os.getpid(), 9)
        self.mgr.wait_until_finished()

    def steps(self) -> list[int]:
        return sorted(self.mgr.all_steps())

    def restore_latest(self, abstract_state):
        """``(generation, state, meta)`` of the newest readable step, or ``None``."""
        ocp = self.ocp
        bad = []
        for step in reversed(self.steps()):
            try:
                r = self.mgr.restore(step, args=ocp.args.Composite(
                    state=ocp.args.StandardRestore(abstract_state), meta=ocp.args.JsonRestore()))
                state = r.state
                # Reject silently damaged arrays (a checkpoint must be finite where
                # the state was; NaN never enters one, see NSGA2.tell).
                leaves = [np.asarray(x) for x in jax.tree_util.tree_leaves(state)
                          if hasattr(x, "dtype") and np.issubdtype(np.asarray(x).dtype, np.floating)]
                if any(np.isnan(x).any() for x in leaves):
                    raise ValueError("NaN in restored state")
                self._set_aside(bad)
                return step, state, r.meta
            except Exception as e:  # noqa: BLE001 - any unreadable step: try an older one
                print(f"gaitevo: warning: checkpoint {step} in {self.dir} is unreadable "
                      f"({type(e).__name__}: {str(e).splitlines()[0][:120] if str(e) else ''}); "
                      "falling back to the previous one", file=sys.stderr)
                bad.append(step)
        self._set_aside(bad)
        return None

    def _set_aside(self, steps) -> None:
        """Move unreadable steps to ``checkpoints.corrupt/`` (kept, not deleted)."""
        if not steps:
            return
        import shutil
        aside = self.dir.parent / (self.dir.name + ".corrupt")
        aside.mkdir(exist_ok=True)
        for step in steps:
            src = self.dir / str(step)
            if src.exists():
                shutil.move(str(src), str(aside / f"{step}-{int(time.time())}"))
        self.mgr.reload()

    def close(self):
        self.mgr.close()
