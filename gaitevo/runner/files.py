"""What a run writes into its folder, atomically, and the progress bar it shows."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np

from gaitevo.errors import GaitevoError
from gaitevo.reference import save_reference
from gaitevo.runner.config import save_config


def atomic_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file: never a half file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_metrics(run_dir: Path, history: list) -> None:
    """``metrics.jsonl`` and ``metrics.csv``: one row per generation."""
    atomic_text(run_dir / "metrics.jsonl", "".join(json.dumps(r) + "\n" for r in history))
    tmp = run_dir / "metrics.csv.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(dict.fromkeys(k for r in history for k in r)),
                           restval="")
        w.writeheader()
        w.writerows(history)
    os.replace(tmp, run_dir / "metrics.csv")


def front_arrays(algo_state):
    """``(X, F)`` of the first front: distinct controllers only, sorted by F."""
    front = np.asarray(algo_state.rank) == 0
    X, F = np.asarray(algo_state.X)[front], np.asarray(algo_state.F)[front]
    # Elitism and migration keep copies of one weight vector (the
    # no-correction controller reaches every island).
    _, first = np.unique(X, axis=0, return_index=True)
    X, F = X[np.sort(first)], F[np.sort(first)]
    order = np.lexsort(F.T[::-1])
    return X[order], F[order]


def write_front(run_dir: Path, algo_state, objectives) -> None:
    """``front.npz``: the first front's weights ``X`` and objectives ``F``."""
    X, F = front_arrays(algo_state)
    tmp = run_dir / "front.tmp.npz"
    np.savez(tmp, X=X, F=F, objectives=np.array(objectives),
             generation=np.int32(int(algo_state.generation)))
    os.replace(tmp, run_dir / "front.npz")


ROBOT_COPY_LIMIT_BYTES = 64 * 2**20


def portable_robot(robot: str, run_dir: Path) -> str:
    """How a run folder names its robot so that it re-simulates wherever it is
    moved: a built-in name, ``menagerie:NAME`` or ``data:PATH`` as it is; a file
    below a data folder as ``data:PATH``; any other file as a copy of its
    folder (the MJCF with its includes, meshes and robot YAML) in
    ``RUN_DIR/robot/``, named relative to the run folder (run folders below the
    robot's, this one included, are not part of it)."""
    from gaitevo.mocap.data import data_name
    from gaitevo.robot.spec import builtin
    if robot in builtin() or robot.split(":", 1)[0] in ("menagerie", "data"):
        return robot
    src = Path(robot)
    name = data_name(src)
    if name is not None:
        return name
    dest = run_dir / "robot"

    def skip(d: Path) -> bool:  # this run's folder, or another run's, below the robot's
        return d.resolve() == Path(run_dir).resolve() or (
            (d / "config.yaml").is_file() and (d / "reference.npz").is_file())

    def ignore(folder, names):
        return [n for n in names if n in ("__pycache__", ".git")
                or ((Path(folder) / n).is_dir() and skip(Path(folder) / n))]

    files = []
    for folder, dirs, names in os.walk(src.parent):
        left_out = set(ignore(folder, dirs))
        dirs[:] = [d for d in dirs if d not in left_out]
        files += [Path(folder) / n for n in names]
    size = sum(f.stat().st_size for f in files if f.is_file())
    if size > ROBOT_COPY_LIMIT_BYTES:
        raise GaitevoError(f"robot folder {src.parent} holds {size / 2**20:.0f} MiB, more than "
                           f"the {ROBOT_COPY_LIMIT_BYTES / 2**20:.0f} MiB a run folder copies; "
                           "put it below a data folder (GAITEVO_DATA) to name it as data:PATH")
    shutil.rmtree(dest, ignore_errors=True)
    shutil.copytree(src.parent, dest, ignore=ignore)
    return f"robot/{src.name}"


def save_run_inputs(run_dir: Path, cfg, ref) -> None:
    """``config.yaml`` (the robot named portably: :func:`portable_robot`) and
    ``reference.npz``: what the folder needs to resume, export and evaluate."""
    cfg = dataclasses.replace(cfg, robot=portable_robot(cfg.robot, run_dir))
    save_config(cfg, run_dir / "config.yaml")
    save_reference(run_dir / "reference.npz", ref)


class Created:
    """Remembers whether a run folder existed, to remove only what a failed run made."""

    def __init__(self, run_dir: Path):
        self.dir = Path(run_dir)
        self.existed = self.dir.exists()
        self.before = set(self.dir.iterdir()) if self.existed else set()
        self.kept = False

    def keep(self) -> None:
        self.kept = True

    def undo(self) -> None:
        if self.kept:
            return
        if not self.existed:
            shutil.rmtree(self.dir, ignore_errors=True)
            return
        for p in set(self.dir.iterdir()) - self.before:
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)


class _Bar:
    def __init__(self, total: int, enabled: bool):
        from tqdm import tqdm
        self.bar = tqdm(total=total, unit="gen", disable=not enabled, file=sys.stderr,
                        dynamic_ncols=True, mininterval=0.5)
        self.done = 0

    def set_initial(self, g: int) -> None:
        self.bar.n = self.done = g
        self.bar.refresh()

    def update_to(self, g: int, r: dict) -> None:
        """Generation ``g`` finished with metrics row ``r``."""
        if g <= self.done:
            return
        self.bar.update(g - self.done)
        self.done = g
        hl = r.get("human_likeness", float("nan"))
        self.bar.set_postfix_str(f"HV {r['hypervolume']:.4f} best {r['best_duration_s']:.2f} s "
                                 f"{r['best_distance_m']:.2f} m"
                                 + (f", human-likeness {hl:.0f}" if hl == hl else "")
                                 + f", horizon {r['horizon_s']:.1f} s, "
                                 f"{r['steps_per_s'] / 1e3:.0f}k steps/s")

    def close(self) -> None:
        self.bar.close()


def progress_bar(total: int, enabled: bool) -> _Bar:
    return _Bar(total, enabled)
