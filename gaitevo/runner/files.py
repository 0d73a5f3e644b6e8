"""What a run writes into its folder, atomically, and the progress bar it shows."""

from __future__ import annotations

import csv
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np

from gaitevo.reference import save_reference
from gaitevo.runner.config import save_config


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_metrics(run_dir: Path, history: list) -> None:
    """``metrics.jsonl`` and ``metrics.csv``: one row per generation."""
    _atomic_text(run_dir / "metrics.jsonl", "".join(json.dumps(r) + "\n" for r in history))
    tmp = run_dir / "metrics.csv.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(history[0]))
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


def save_run_inputs(run_dir: Path, cfg, ref) -> None:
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
        self.bar.set_postfix_str(f"HV {r['hypervolume']:.4f} best {r['best_duration_s']:.2f} s "
                                 f"{r['best_distance_m']:.2f} m, horizon {r['horizon_s']:.1f} s, "
                                 f"{r['steps_per_s'] / 1e3:.0f}k steps/s")

    def close(self) -> None:
        self.bar.close()


def progress_bar(total: int, enabled: bool) -> _Bar:
    return _Bar(total, enabled)
