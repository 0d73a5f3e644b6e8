"""``gaitevo run``: one experiment from a config, with checkpoints, resume and metrics.

Run directory::

    RUN_DIR/config.yaml       resolved config (reference paths absolute)
    RUN_DIR/reference.npz     the reference arrays used (resume/export need no mocap files)
    RUN_DIR/checkpoints/      orbax steps, one per ``checkpoint.every`` generations
    RUN_DIR/metrics.jsonl     one row per generation (also metrics.csv)
    RUN_DIR/front.npz         final first front: X (weights), F (minimisation form)

Generation ``g`` draws its randomness from ``fold_in(key(seed), g)``, so how
the run is cut into chunks (checkpoints, a crash, a resume) never changes a
number. With ``backend: mjx`` a chunk of generations is one jitted
``lax.scan`` on the device (ask, vmapped episodes, objectives, tell, metrics);
with ``native`` rollouts run on host threads and selection in JAX.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from gaitevo.errors import ConfigError, GaitevoError
from gaitevo.evo import NSGA2, Islands, NSGA2Config, hypervolume
from gaitevo.evo.baselines import Baseline, BaselineConfig
from gaitevo.objectives import objective_matrix
from gaitevo.policy import PolicyConfig, init_params
from gaitevo.reference import (ReferenceOptions, build_reference, load_reference,
                               save_reference)
from gaitevo.robot import load_robot, resolve_solver
from gaitevo.rollout import EpisodeConfig, FallConfig, make_evaluator, make_problem, pick_backend
from gaitevo.rollout.engine import simulated_steps
from gaitevo.runner.checkpoint import Checkpointer, RunLock
from gaitevo.runner.config import Config, load_config, save_config

HV_REF = {"duration": 0.0, "progress": 0.0, "energy": 200.0, "tracking": 1.0}


@dataclasses.dataclass
class RunResult:
    config: Config
    run_dir: Path
    X: np.ndarray  # front weights [K, n_params]
    F: np.ndarray  # front objectives (minimisation form) [K, M]
    history: list
    generation: int


def make_reference(cfg: Config, robot):
    r = cfg.reference
    opts = ReferenceOptions(control_hz=r.control_hz, duration_s=r.duration_s,
                            time_scale=r.time_scale if r.time_scale == "froude"
                            else float(r.time_scale), speed=r.speed, ramp_in_s=r.ramp_in_s,
                            sole_tilt=r.sole_tilt, symmetric=r.symmetric,
                            amplitude=r.amplitude)
    if not r.files:
        from gaitevo.reference.normative import normative_reference
        return normative_reference(robot, opts)
    if len(r.files) == 1 and r.files[0].endswith(".npz"):
        return load_reference(r.files[0])
    for f in r.files:
        if not Path(f).exists():
            raise ConfigError(f"reference.files: {f}: file not found")
    return build_reference(list(r.files), robot, opts)


def resolved(cfg: Config) -> Config:
    """``cfg`` with its physics solver fixed for the backend it runs on, so the
    saved config re-simulates the same physics anywhere (``evaluate --native``)."""
    solver = resolve_solver(cfg.physics.solver, pick_backend(cfg.backend))
    return dataclasses.replace(cfg, physics=dataclasses.replace(cfg.physics, solver=solver))


def make_problem_from(cfg: Config, ref):
    robot = load_robot(cfg.robot)
    e, c = cfg.episode, cfg.controller
    episode = EpisodeConfig(duration_s=e.duration_s,
                            fall=FallConfig(height_frac=e.fall_height_frac, tilt_rad=e.fall_tilt_rad,
                                            max_lag_m=(float("inf") if e.fall_max_lag_m is None
                                                       else e.fall_max_lag_m),
                                            max_lag_frac=e.fall_max_lag_frac),
                            init_noise_rad=e.init_noise_rad, sensor_noise=e.sensor_noise,
                            friction_range=e.friction_range, mass_range=e.mass_range,
                            push_n=e.push_n)
    policy = PolicyConfig(hidden=c.hidden, activation=c.activation, max_delta_rad=c.max_delta_rad,
                          joints=c.joints, joint_errors=c.joint_errors)
    return make_problem(robot, ref, episode, policy, solver=resolved(cfg).physics.solver,
                        iterations=cfg.physics.iterations, ls_iterations=cfg.physics.ls_iterations)


def make_algorithm(cfg: Config, n_params: int):
    a = cfg.algorithm
    if a.name == "nsga2":
        nc = NSGA2Config(pop_size=cfg.population, n_dims=n_params, lo=-a.weight_bound,
                         hi=a.weight_bound, eta_c=a.eta_c, p_crossover=a.p_crossover,
                         eta_m=a.eta_m, p_mutation=a.p_mutation, mutation=a.mutation,
                         sigma=a.sigma)
        if a.islands > 1:
            return Islands(nc, a.islands, a.migrate_every, a.migrants)
        return NSGA2(nc)
    return Baseline(BaselineConfig(name=a.name, pop_size=cfg.population, n_dims=n_params,
                                   weights=a.weights, sigma=a.es_sigma,
                                   learning_rate=a.learning_rate, lo=-a.weight_bound,
                                   hi=a.weight_bound))


def hv_reference(cfg: Config) -> np.ndarray:
    ref = dict(HV_REF, modification=cfg.controller.max_delta_rad)
    return np.array([ref[o] for o in cfg.objectives], np.float32)


def initial_population(cfg: Config, pb) -> np.ndarray:
    rng = np.random.default_rng(cfg.seed)
    base = init_params(pb.policy, pb.n_obs, rng)
    X = base + cfg.algorithm.init_sigma * rng.normal(size=(cfg.population, pb.n_params))
    X[0] = base  # the "no correction" controller is always in the first population
    return np.clip(X, -cfg.algorithm.weight_bound, cfg.algorithm.weight_bound).astype(np.float32)


class Runner:
    """Holds everything of one run; :meth:`advance` moves it by a number of generations."""

    def __init__(self, cfg: Config, run_dir: Path, ref):
        self.cfg = cfg
        self.run_dir = run_dir
        self.pb = make_problem_from(cfg, ref)
        self.ev = make_evaluator(self.pb, cfg.objectives, cfg.backend, cfg.microbatch)
        self.algo = make_algorithm(cfg, self.pb.n_params)
        self.key = jax.random.key(cfg.seed)
        self.hv_ref = jnp.asarray(hv_reference(cfg))
        self.dur_col = cfg.objectives.index("duration") if "duration" in cfg.objectives else None
        self._ask = jax.jit(self.algo.ask)
        self._tell = jax.jit(self.algo.tell)
        self._chunks = {}

    def gen_keys(self, g):
        return jax.random.split(jax.random.fold_in(self.key, g), 3)

    def initial_state(self):
        X = initial_population(self.cfg, self.pb)
        _, ke, kt = self.gen_keys(0)
        F, diag = self.ev(X, ke)
        state = self.algo.init(jnp.asarray(X), jnp.asarray(F), kt)
        return state, self._row(0, state, diag["duration_s"].max(), self.ev.steps_per_s, 0.0)

    def start(self, ckpt: Checkpointer, restore: bool, log=print):
        """``(generation, state, history)``: the newest readable checkpoint when
        ``restore``, else generation 0 evaluated and checkpointed."""
        if restore:
            got = ckpt.restore_latest(jax.eval_shape(self._abstract_state))
            if got is not None:
                g, state, meta = got
                return g, state, meta["history"][: g + 1]
            log(f"gaitevo: warning: {self.run_dir}: no readable checkpoint, starting over")
        state, row = self.initial_state()
        ckpt.save(0, state, {"generation": 0, "history": [row]})
        return 0, state, [row]

    def _abstract_state(self):
        """A state of the right shapes (for orbax's restore), without simulating."""
        X = jnp.zeros((self.cfg.population, self.pb.n_params), jnp.float32)
        F = jnp.zeros((self.cfg.population, len(self.cfg.objectives)), jnp.float32)
        return self.algo.init(X, F)

    def _row(self, g, state, best_offspring_duration_s, steps_per_s, wall_s):
        F = np.asarray(state.F)
        best = (float(-F[:, self.dur_col].min() * self.pb.n_steps * self.pb.dt)
                if self.dur_col is not None else float(best_offspring_duration_s))
        return {"generation": int(g), "hypervolume": float(hypervolume(jnp.asarray(F),
                                                                          self.hv_ref)),
                "best_duration_s": best, "front_size": int((np.asarray(state.rank) == 0).sum()),
                "steps_per_s": float(steps_per_s), "wall_s": float(wall_s)}

    def advance(self, state, g0: int, n: int, t_start: float):
        """Generations ``g0 + 1 .. g0 + n``; returns the state and one metrics row each."""
        if self.ev.backend == "mjx":
            return self._advance_device(state, g0, n, t_start)
        rows = []
        for g in range(g0 + 1, g0 + n + 1):
            ka, ke, kt = self.gen_keys(g)
            X, state = self._ask(ka, state)
            F, diag = self.ev(np.asarray(X), ke)
            state = self._tell(state, X, jnp.asarray(F), kt)
            rows.append(self._row(g, state, diag["duration_s"].max(), self.ev.steps_per_s,
                                  time.perf_counter() - t_start))
        return state, rows

    def _advance_device(self, state, g0, n, t_start):
        from gaitevo.rollout.mjx_backend import make_episode
        if n not in self._chunks:
            episode = jax.vmap(make_episode(self.pb))
            pb, names, algo, hv_ref = self.pb, self.cfg.objectives, self.algo, self.hv_ref
            dur_col = self.dur_col

            def body(s, g):
                ka, ke, kt = self.gen_keys(g)
                X, s = algo.ask(ka, s)
                st = episode(X, jax.random.split(ke, X.shape[0]))
                F = objective_matrix(jnp, st, pb.context, names)
                s = algo.tell(s, X, F, kt)
                best = (-s.F[:, dur_col].min() * pb.n_steps * pb.dt if dur_col is not None
                        else st.alive_steps.max() * pb.dt)
                return s, (hypervolume(s.F, hv_ref), best, jnp.sum(s.rank == 0),
                           st.alive_steps + st.fell)

            self._chunks[n] = jax.jit(lambda s, g0: jax.lax.scan(body, s, g0 + 1 + jnp.arange(n)))
        t = time.perf_counter()
        state, (hv, best, size, steps_run) = self._chunks[n](state, jnp.int32(g0))
        hv, best, size, steps_run = (np.asarray(x) for x in (hv, best, size, steps_run))
        wall = time.perf_counter() - t
        sps = sum(simulated_steps("mjx", s, self.pb.substeps) for s in steps_run) / wall
        rows = [{"generation": g0 + 1 + i, "hypervolume": float(hv[i]),
                 "best_duration_s": float(best[i]), "front_size": int(size[i]),
                 "steps_per_s": sps, "wall_s": time.perf_counter() - t_start} for i in range(n)]
        return state, rows


def _write_metrics(run_dir: Path, history: list) -> None:
    tmp = run_dir / "metrics.jsonl.tmp"
    tmp.write_text("".join(json.dumps(r) + "\n" for r in history))
    tmp.replace(run_dir / "metrics.jsonl")
    tmp = run_dir / "metrics.csv.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(history[0]))
        w.writeheader()
        w.writerows(history)
    tmp.replace(run_dir / "metrics.csv")


def _write_front(run_dir: Path, state, cfg: Config) -> tuple[np.ndarray, np.ndarray]:
    front = np.asarray(state.rank) == 0
    X, F = np.asarray(state.X)[front], np.asarray(state.F)[front]
    # Distinct controllers only: elitism and migration keep copies of one
    # weight vector (the no-correction controller reaches every island).
    _, first = np.unique(X, axis=0, return_index=True)
    X, F = X[np.sort(first)], F[np.sort(first)]
    order = np.lexsort(F.T[::-1])
    X, F = X[order], F[order]
    tmp = run_dir / "front.tmp.npz"
    np.savez(tmp, X=X, F=F, objectives=np.array(cfg.objectives),
             generation=np.int32(int(state.generation)))
    tmp.replace(run_dir / "front.npz")
    return X, F


def _progress(total, initial, enabled):
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, unit="gen", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True, mininterval=0.5)


def execute(cfg: Config, run_dir: Path, resume: bool, generations: int | None = None,
            progress: bool = True, log=print) -> RunResult:
    run_dir = Path(run_dir)
    with RunLock(run_dir):
        ckpt_dir = run_dir / "checkpoints"
        if resume:
            ref = load_reference(run_dir / "reference.npz")
        else:
            if ckpt_dir.exists() and any(ckpt_dir.iterdir()):
                raise GaitevoError("already holds a run (checkpoints/); use 'gaitevo resume' "
                                   "or another --out", run_dir)
            ref = make_reference(cfg, load_robot(cfg.robot))
            cfg = resolved(cfg)
            save_config(cfg, run_dir / "config.yaml")
            save_reference(run_dir / "reference.npz", ref)
        runner = Runner(cfg, run_dir, ref)
        total = cfg.generations if generations is None else generations
        ckpt = Checkpointer(ckpt_dir, cfg.checkpoint.max_to_keep)
        try:
            t_start = time.perf_counter()
            g, state, history = runner.start(ckpt, restore=resume, log=log)
            _write_metrics(run_dir, history)
            bar = _progress(total, g, progress)
            every = cfg.checkpoint.every
            X = F = None
            limit = cfg.time_limit_s
            while g < total:
                n = min(every - g % every, total - g)
                state, rows = runner.advance(state, g, n, t_start)
                g += n
                history += rows
                ckpt.save(g, state, {"generation": g, "history": history})
                _write_metrics(run_dir, history)
                X, F = _write_front(run_dir, state, cfg)  # a killed run keeps its last front
                last = rows[-1]
                bar.update(n)
                bar.set_postfix_str(f"HV {last['hypervolume']:.4f} best "
                                    f"{last['best_duration_s']:.2f} s "
                                    f"{last['steps_per_s'] / 1e3:.0f}k steps/s")
                if limit and time.perf_counter() - t_start >= limit:
                    log(f"gaitevo: {run_dir}: time_limit_s {limit:g} reached at generation {g}")
                    break
            bar.close()
            if X is None:  # nothing left to run (a resumed, finished run)
                X, F = _write_front(run_dir, state, cfg)
        finally:
            ckpt.close()
    return RunResult(config=cfg, run_dir=run_dir, X=X, F=F, history=history, generation=g)


def run(config, out=None, overrides=(), progress: bool = True) -> RunResult:
    """Run an experiment: ``config`` is a YAML path, a dict or a :class:`Config`."""
    from gaitevo.runner.config import config_from_dict
    if isinstance(config, Config):
        cfg = config
    elif isinstance(config, dict):
        cfg = config_from_dict(config, overrides=overrides)
    else:
        cfg = load_config(config, overrides)
    run_dir = Path(out) if out else Path(cfg.output_dir) / cfg.name
    return execute(cfg, run_dir, resume=False, progress=progress)


def resume(run_dir, generations: int | None = None, progress: bool = True) -> RunResult:
    run_dir = Path(run_dir)
    if not (run_dir / "config.yaml").exists():
        raise GaitevoError("not a gaitevo run directory (no config.yaml)", run_dir)
    cfg = load_config(run_dir / "config.yaml")
    return execute(cfg, run_dir, resume=True, generations=generations, progress=progress)
