"""A run's outcome: what ``gaitevo.run`` returns and ``gaitevo.load_run`` reads back.

::

    import gaitevo
    run = gaitevo.load_run("results/qrio_default")
    k = run.best                                   # the longest walker on the front
    print(run.duration_s[k], run.mean_correction_rad[k])
    res = run.simulate(k)                          # native MuJoCo, float64
    print(res["duration_s"], res["distance_m"], res["heading_deg"])
    run.video(k, "walker.mp4")                     # real time
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from gaitevo.errors import GaitevoError
from gaitevo.objectives import longest_first, natural_values
from gaitevo.runner.build import open_run, resimulate
from gaitevo.analysis.evaluate import evaluate
from gaitevo.analysis.export import export, render_motion
from gaitevo.analysis.robustness import DEFAULT_TRIALS, robustness
from gaitevo.viz.video import write_video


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
    def from_outcome(cls, o) -> "RunResult":
        """Of a run's :class:`~gaitevo.runner.run.Outcome`."""
        return cls(o.cfg, Path(o.run_dir), o.X, o.F, o.history, int(o.generation))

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

    @property
    def best(self) -> int:
        """The run's chosen walker: the front's longest walker (the least-corrected
        among equals); in a randomised run stopped by the walker check, the
        controller that passed it (:func:`gaitevo.runner.build.chosen_walker`)."""
        k = self.history[-1].get("walker_check_solution") if self.history else None
        if k is not None and 0 <= k < len(self.X):
            return int(k)
        return int(longest_first(self.F, self.config.objectives)[0])

    def simulate(self, k: int | None = None, native: bool = True, perturb: dict | None = None,
                 trials: int = 1, seed: int = 0, world: str = "own") -> dict:
        """Re-simulate front controller ``k`` (default: :attr:`best`) in ``world``
        (``own``: the robot's unperturbed world; ``run``: the run's randomised
        ones) or the ``perturb`` worlds (:func:`gaitevo.analysis.evaluate.evaluate`):
        walking time, distance, heading, sideways drift, mean correction, share of
        trials walked, human-likeness and the gait's features."""
        return evaluate(self.run_dir, self.best if k is None else k, native=native,
                        perturb=perturb, trials=trials, seed=seed, world=world)

    def human_likeness(self, k: int | None = None) -> float | None:
        """Controller ``k``'s (default: :attr:`best`) human-likeness in the robot's
        own world, 0-100 (:mod:`gaitevo.objectives.gait`; None where the run's
        reference does not know the human's gait)."""
        return self.simulate(k)["human_likeness"]

    def robustness(self, k: int, trials: int = DEFAULT_TRIALS, seed: int = 0) -> dict:
        """Controller ``k``'s share of perturbed worlds walked, per kind and all at
        once, and where it fell (:func:`gaitevo.analysis.robustness.robustness`)."""
        return robustness(self.run_dir, k, trials, seed)

    def similarity(self, k: int) -> dict:
        """Controller ``k``'s gait against the human capture's
        (:func:`gaitevo.analysis.similarity.similarity`)."""
        from gaitevo.analysis.similarity import similarity
        return similarity(self.run_dir, k)

    def video(self, k: int, path, fps: int = 25) -> Path:
        """An mp4 of controller ``k`` walking, at real time; returns its path."""
        files = open_run(self.run_dir)
        res = resimulate(files.cfg, files.ref, files.X[k:k + 1], "native", record=True)
        _, shown = res.recorder.motion(0)
        frames, frame_dt = render_motion(res.problem, shown, fps)
        if not frame_dt:
            raise GaitevoError("no frames rendered (no OpenGL: try MUJOCO_GL=egl or osmesa)")
        return write_video(path, frames, fps=1.0 / frame_dt)

    def export(self, solutions=None, video: bool = True) -> Path:
        """``RUN_DIR/export/`` (:func:`gaitevo.analysis.export.export`)."""
        return export(self.run_dir, solutions=solutions, video=video, log=lambda *_: None)


def finish(outcome, log=print) -> RunResult:
    """A run's or resume's :class:`RunResult`, its front exported first where its
    config asks (``export: true``) and this process wrote the folder."""
    if outcome.writer and outcome.cfg.export:
        export(outcome.run_dir, log=log)
    return RunResult.from_outcome(outcome)


def load_run(path) -> RunResult:
    """A finished (or checkpointed) run read back from its folder."""
    files = open_run(path)
    metrics = Path(path) / "metrics.jsonl"
    history = [json.loads(line) for line in metrics.read_text().splitlines()] \
        if metrics.exists() else []
    return RunResult(files.cfg, Path(path), files.X, files.F, history, files.generation)
