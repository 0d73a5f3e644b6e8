"""What ``gaitevo.run`` returns: the final front, in natural units too."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from gaitevo.objectives import natural_values


@dataclasses.dataclass
class RunResult:
    """The outcome of one run (like pymoo's ``Result``).

    Attributes:
      config: the resolved :class:`~gaitevo.runner.config.Config`.
      run_dir: the run's folder.
      X: ``float32[K, P]`` the front's controller weights, ordered by objectives.
      F: ``float32[K, M]`` their objectives in minimisation form (what NSGA-II sorts).
      history: one metrics dict per generation (``metrics.jsonl``).
      generation: the last generation run.

    Natural units: :attr:`values` (each objective in its own sense and unit),
    :attr:`duration_s` and :attr:`mean_correction_rad` where those objectives
    are in the run.
    """

    config: object
    run_dir: Path
    X: np.ndarray
    F: np.ndarray
    history: list
    generation: int

    @classmethod
    def from_run(cls, cfg, run_dir: Path, history: list, generation: int) -> "RunResult":
        with np.load(Path(run_dir) / "front.npz") as z:
            X, F = z["X"], z["F"]
        return cls(cfg, Path(run_dir), X, F, history, int(generation))

    @property
    def values(self) -> dict[str, np.ndarray]:
        """``{objective: float[K]}`` in natural sense and unit (``duration``: a
        fraction of the episode; ``modification``: rad)."""
        v = natural_values(self.F, self.config.objectives)
        return {n: v[:, i] for i, n in enumerate(self.config.objectives)}

    @property
    def duration_s(self) -> np.ndarray | None:
        """``float[K]`` walking time of each front controller (aggregated over trials), s."""
        d = self.values.get("duration")
        return None if d is None else d * self.config.episode.duration_s

    @property
    def mean_correction_rad(self) -> np.ndarray | None:
        return self.values.get("modification")

    @property
    def last(self) -> dict:
        """The last generation's metrics row."""
        return self.history[-1]
