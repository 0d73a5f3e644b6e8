"""From a config and a reference to a problem and an evaluator, and back from a run folder.

The one place the runner builds what it simulates: :func:`make_reference`,
:func:`make_problem_from` and :func:`resolved` for a new run; :func:`open_run`
for a run folder; and :func:`resimulate`, the re-simulation of a front that
``gaitevo evaluate``, ``gaitevo export`` and :class:`~gaitevo.analysis.result.RunResult`
all use, with its one result row (:meth:`Resim.row`).

Evaluation worlds are drawn from a key of their own
(``fold_in(key(seed), EVAL_TAG)``, a tag no generation reaches), so the
pushes, noise and physics a controller is tested in are independent of
those it was evolved in.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import numpy as np

from gaitevo.errors import ConfigError, GaitevoError, InputFormatError
from gaitevo.reference import build_reference, load_reference
from gaitevo.robot import load_robot, resolve_solver
from gaitevo.rollout.backends import auto_solver
from gaitevo.rollout import make_evaluator, make_problem, pick_backend
from gaitevo.rollout.curriculum import stride_ramp
from gaitevo.rollout.problem import reference_steps
from gaitevo.runner.config import Config, load_run_config

MIN_LEGS_PER_S = 0.5  # a walk covers at least half a leg length a second
EVAL_TAG = 2**31 - 1


def load_robot_of(cfg: Config):
    """``cfg.robot`` loaded, its errors under the key ``robot``."""
    try:
        return load_robot(cfg.robot)
    except ConfigError as e:
        raise ConfigError(f"robot: {e}") from None


def make_reference(cfg: Config, robot):
    """The run's reference: built-in, a saved ``.npz``, or built from a capture.
    With a phase-rate output (``controller.phase_rate``) a built reference covers
    the episode at the fastest gait, ``episode.duration_s * (1 + phase_rate)``
    (its gait cycle looped further); a saved one holds its last pose past its end."""
    r = cfg.reference
    need = reference_steps(round(cfg.episode.duration_s * r.control_hz),
                           cfg.controller.phase_rate)
    if cfg.controller.phase_rate > 0 and r.duration_s * r.control_hz < need:
        r = dataclasses.replace(r, duration_s=need / r.control_hz)
    if not r.files:
        from gaitevo.reference.normative import normative_reference
        return normative_reference(robot, r)
    from gaitevo.mocap.data import resolve_files
    files = resolve_files(r.files)
    if len(files) == 1 and files[0].suffix == ".npz":
        return load_reference(files[0])
    return build_reference(files, robot, r)


def resolved(cfg: Config) -> Config:
    """``cfg`` with its physics solver fixed for the backend it runs on, so the
    saved config re-simulates the same physics anywhere (``evaluate --native``)."""
    solver = resolve_solver(cfg.physics.solver, auto_solver(cfg.backend))
    return dataclasses.replace(cfg, physics=dataclasses.replace(cfg.physics, solver=solver))


def make_problem_from(cfg: Config, ref, backend: str | None = None):
    """The :class:`~gaitevo.rollout.Problem` of ``cfg`` on ``ref``; refuses a
    reference that does not travel (it cannot teach walking)."""
    robot = load_robot_of(cfg)
    pb = make_problem(robot, ref, cfg.episode, cfg.controller, cfg.physics,
                      backend or pick_backend(cfg.backend),
                      human_targets="human" in cfg.objectives)
    # the first horizon as the engine takes it (runner.loop: initial_horizon of pb)
    pb = dataclasses.replace(pb, stride_ramp=stride_ramp(cfg.curriculum, pb.n_steps, pb.dt))
    span = ref.n_steps * ref.control_dt
    speed, need = ref.distance_m() / span, MIN_LEGS_PER_S * robot.leg_length_m
    if speed < need:
        raise ConfigError(f"reference: it travels {ref.distance_m():.2f} m in {span:g} s "
                          f"({speed:.3f} m/s), under the {need:.3f} m/s a walk of this robot's "
                          "legs covers; a reference that does not travel cannot teach walking")
    return pb


# ------------------------------------------------------------ run folders


@dataclasses.dataclass
class RunFiles:
    """What a run folder holds: its config, reference and first front."""

    run_dir: Path
    cfg: Config
    ref: object
    X: np.ndarray
    F: np.ndarray
    generation: int


def open_run(run_dir) -> RunFiles:
    """A finished (or checkpointed) run's config, reference and front."""
    run_dir = Path(run_dir)
    for f in ("config.yaml", "reference.npz", "front.npz"):
        if not (run_dir / f).exists():
            raise GaitevoError(f"not a finished gaitevo run (no {f})", run_dir)
    cfg = load_run_config(run_dir / "config.yaml")
    ref = with_human_gait(cfg, load_reference(run_dir / "reference.npz"))
    try:
        with np.load(run_dir / "front.npz") as z:
            X, F, g = z["X"], z["F"], int(z["generation"])
    except Exception as e:  # noqa: BLE001 - any damage: one line
        raise InputFormatError(f"front.npz unreadable ({type(e).__name__})", run_dir) from None
    if X.ndim != 2 or len(X) == 0 or len(X) != len(F) or not np.all(np.isfinite(X)):
        raise InputFormatError("front.npz holds no finite front", run_dir)
    return RunFiles(run_dir, cfg, ref, X, F, g)


def with_human_gait(cfg: Config, ref):
    """``ref`` knowing the human's gait (its meta's ``human_gait``, the
    human-likeness score's target): a reference written before gaitevo kept it
    gets it from its capture (or the built-in gait), in memory; where the capture
    cannot be read any more, it stays without (no human-likeness)."""
    if "human_gait" in ref.meta:
        return ref
    from gaitevo.reference.capture import human_walk
    from gaitevo.reference.human import human_gait_meta
    try:
        files = []
        if cfg.reference.files:
            from gaitevo.mocap.data import resolve_files
            files = [str(p) for p in resolve_files(cfg.reference.files)]
            if len(files) == 1 and files[0].endswith(".npz"):
                return ref
        extra = human_gait_meta(human_walk(files, load_robot_of(cfg), cfg.reference))
    except GaitevoError:
        return ref
    return ref._replace(meta={**ref.meta, **extra})


def checked_walker(files: RunFiles, passed: bool = False) -> int | None:
    """The front solution the run's last walker check tried (with ``passed``: only
    if it walked ``walker_share`` of the check's worlds), or None."""
    import json
    m = files.run_dir / "metrics.jsonl"
    lines = [ln for ln in m.read_text().splitlines() if ln.strip()] if m.exists() else []
    try:
        last = json.loads(lines[-1]) if lines else {}
    except json.JSONDecodeError:
        return None
    k, share = last.get("walker_check_solution"), last.get("walker_check_share")
    if not (isinstance(k, int) and 0 <= k < len(files.X)):
        return None
    if passed and not (share is not None and share >= files.cfg.walker_share):
        return None
    return k


def chosen_walker(files: RunFiles) -> int:
    """The run's chosen walker, the one ``evaluate``, ``view`` and the API name when
    no solution is given: the controller the walker check passed (or last
    checked), else the front's longest walk (least modification among equals)."""
    from gaitevo.objectives import longest_first
    k = checked_walker(files)
    return k if k is not None else int(longest_first(files.F, files.cfg.objectives)[0])


# ----------------------------------------------------------- re-simulation


def eval_key(cfg: Config, seed: int = 0):
    """The key of the evaluation worlds (module docstring)."""
    return jax.random.fold_in(jax.random.key(cfg.seed + seed), EVAL_TAG)


class Recorder:
    """A native run's ``on_step`` hook keeping ``qpos`` of episodes ``ids`` after
    every control step: ``q[t, i]`` (float64, frozen once episode ``ids[i]``
    has fallen), ``alive[i]``, the steps it ended standing, and ``active[i]``,
    the steps it was simulated (its fall step included), and with a phase-rate
    output ``s[t, i]``, the reference position (control steps) read after step ``t``."""

    def __init__(self, ids, n_steps: int, nq: int):
        self.ids = np.asarray(ids)
        self.q = np.zeros((n_steps, len(self.ids), nq))
        self.s = None
        self.alive = np.zeros(len(self.ids), int)
        self.active = np.zeros(len(self.ids), int)
        self._up = np.ones(len(self.ids), bool)

    def __call__(self, t, runner, alive):
        self.q[t] = runner.qpos[self.ids]
        pos = runner.ref_pos
        if pos is not None:
            if self.s is None:
                self.s = np.zeros(self.q.shape[:2])
            self.s[t] = pos[self.ids]
        self.active += self._up
        self._up = alive[self.ids].copy()
        self.alive += self._up

    def motion(self, i: int):
        """Episode ``ids[i]``: ``(qpos[T, nq]`` of the ``T`` steps it ended
        standing, ``qpos[n, nq]`` of all ``n`` steps it was simulated``)``."""
        return self.q[:self.alive[i], i], self.q[:self.active[i], i]

    def ref_positions(self, i: int):
        """Episode ``ids[i]``'s reference position at each step it ended standing
        (a phase-rate output's running ``s``, minus the step it reads next), or None."""
        return None if self.s is None else self.s[:self.alive[i], i] - 1.0


@dataclasses.dataclass
class Resim:
    """Controllers re-simulated in the evaluation worlds (:func:`resimulate`).

    Attributes:
      problem: the problem simulated. backend: its backend's name.
      F: ``float32[N, M]`` their objectives (minimisation form, aggregated over trials).
      diag: ``{name: [N, K]}`` per-trial figures (:func:`gaitevo.rollout.engine.diagnostics`).
      recorder: every controller's motion in its first world, or ``None``.
    """

    problem: object
    backend: str
    F: np.ndarray
    diag: dict
    recorder: Recorder | None

    def row(self, k: int) -> dict:
        """Controller ``k``'s result over its trials (means; ``fell``: in any
        trial), every key with its unit."""
        d = {name: np.asarray(v)[k] for name, v in self.diag.items()}
        return {"duration_s": float(d["duration_s"].mean()),
                "fell": bool(d["fell"].max() > 0),
                "distance_m": float(d["distance_m"].mean()),
                "reference_distance_m": float(self.problem.context.reference_distance_m),
                "heading_deg": float(d["heading_deg"].mean()),
                "lateral_m": float(d["lateral_m"].mean()),
                "mean_correction_rad": float(d["mean_correction_rad"].mean()),
                "energy_j": float(d["energy_j"].mean()),
                "walk_share": float(np.mean(d["fell"] == 0)),
                "human_likeness": _finite(d["human_likeness"].mean()),
                **{k: _finite(v.mean()) for k, v in d.items() if k.startswith("gait_")}}


def _finite(v) -> float | None:
    v = float(v)
    return v if np.isfinite(v) else None


def world_keys(cfg: Config, seed: int = 0, worlds=None):
    """The evaluation worlds' keys of ``cfg``'s ``episode.trials`` (module docstring),
    or of only the worlds ``worlds`` (indices into them: each world the same as in
    the whole set)."""
    from gaitevo.rollout.engine import trial_keys
    keys = trial_keys(eval_key(cfg, seed), cfg.episode.trials)
    return keys if worlds is None else keys[np.asarray(worlds, int)]


def resimulate(cfg: Config, ref, X, backend: str = "native", seed: int = 0,
               record: bool = False, record_limit_bytes: int | None = None,
               worlds=None) -> Resim:
    """Controllers ``X[N, P]`` in ``cfg``'s episode, each in the ``K =
    episode.trials`` evaluation worlds of ``seed`` (the same K for all), or with
    ``worlds`` in only those of them (indices; ``K = len(worlds)``, each world as
    in the whole set); ``record``: keep each controller's motion in its first
    world (native backend; ``T * nq`` float64 a controller), unless they would
    take more than ``record_limit_bytes`` (then ``recorder`` is ``None``)."""
    X = np.asarray(X, np.float32)
    keys = None
    if worlds is not None:
        w = world_keys(cfg, seed, worlds)
        cfg = dataclasses.replace(cfg, episode=dataclasses.replace(cfg.episode,
                                                                   trials=len(worlds)))
        keys = w[np.arange(len(X) * len(worlds)) % len(worlds)]
    pb = make_problem_from(cfg, ref, backend)
    ev = make_evaluator(pb, cfg.objectives, backend, cfg.microbatch)
    N, K = len(X), cfg.episode.trials
    rec = None
    size = N * pb.n_steps * pb.model.nq * 8
    if record and (record_limit_bytes is None or size <= record_limit_bytes):
        rec = Recorder(np.arange(N) * K, pb.n_steps, pb.model.nq)
    F, d = ev(X, eval_key(cfg, seed), on_step=rec, keys=keys)
    return Resim(pb, ev.backend, F, d, rec)

