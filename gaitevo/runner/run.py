"""``gaitevo run`` / ``resume``: runs in their folders, driven by the one generation loop.

Run directory::

    RUN_DIR/config.yaml       resolved config (reference paths absolute, solver fixed)
    RUN_DIR/reference.npz     the reference arrays used (resume/export need no mocap files)
    RUN_DIR/checkpoints/      orbax steps, one per ``checkpoint.every`` generations
    RUN_DIR/metrics.jsonl     one row per generation (also metrics.csv)
    RUN_DIR/front.npz         the first front: X (weights), F (minimisation form)

:func:`drive` is the checkpointed loop that ``run``, ``resume`` and ``sweep``
share (:mod:`gaitevo.runner.loop` holds the generation step). A new run checks
everything it can (config, robot, reference, physics) before it creates its
folder, and removes what it created if it fails before its first checkpoint.

Several processes (``jax.distributed``, ``gaitevo run --coordinator``, MJX
backend): every process runs the same loop and holds the whole state; each
generation's episodes are split over all the processes' devices and gathered
by every process (:class:`gaitevo.rollout.mjx_backend.MjxBackend`); process 0
alone writes the run folder (on a file system they share) and the others read
it to resume; each returns the front from its own copy.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
from pathlib import Path

import jax
import numpy as np

from gaitevo.errors import ConfigError, GaitevoError
from gaitevo.objectives import longest_first
from gaitevo.reference import load_reference
from gaitevo.rollout import make_evaluator
from gaitevo.rollout.problem import stack_problems
from gaitevo.runner import files as io
from gaitevo.runner.build import load_robot_of, make_problem_from, make_reference, resolved
from gaitevo.runner.checkpoint import Checkpointer, RunLock
from gaitevo.runner.config import (Config, config_from_dict, load_config, load_run_config,
                                   to_dict)
from gaitevo.runner.loop import Engine, initial_population, make_member, rows_to_host
from gaitevo.runner.memory import check_memory, estimate_bytes
from gaitevo.runner.walker_check import WalkerCheck
from gaitevo.runner import RESUME_KEYS, xla_cache


@dataclasses.dataclass
class Outcome:
    """What a run or resume ends with: its config, folder, first front (weights
    ``X``, objectives ``F`` in minimisation form), metrics rows and last
    generation; ``writer``: whether this process wrote the folder (process 0).
    :class:`gaitevo.analysis.result.RunResult` reads it for the user."""

    cfg: Config
    run_dir: Path
    X: np.ndarray
    F: np.ndarray
    history: list
    generation: int
    writer: bool = True


def make_engine(cfgs: list[Config], ref) -> Engine:
    """One engine for runs that share every shape (a run, or a sweep group);
    ``ref``: their reference, or a list of one per run (a sweep of several captures: one
    batch of their episodes, each run reading its own,
    :func:`~gaitevo.rollout.problem.stack_problems`)."""
    refs = list(ref) if isinstance(ref, list) else [ref] * len(cfgs)
    if len(refs) != len(cfgs):
        raise ValueError("make_engine: one reference, or one per config")
    if all(r is refs[0] for r in refs):
        pb = make_problem_from(cfgs[0], refs[0])
        pbs = [pb] * len(cfgs)
    else:
        pbs = [make_problem_from(c, r) for c, r in zip(cfgs, refs)]
        try:
            pb = stack_problems(pbs)
        except ValueError as e:  # a sweep's group of references that cannot share a batch
            raise ConfigError(f"{cfgs[0].name} and the runs batched with it: {e}") from None
    ev = make_evaluator(pb, cfgs[0].objectives, cfgs[0].backend, cfgs[0].microbatch)
    return Engine([make_member(c, p) for c, p in zip(cfgs, pbs)], ev)


def read_checkpoints(run_dir, cfg: Config | None = None, ref=None):
    """``(ckpt, abstract)``: run ``run_dir``'s checkpoints opened for reading (nothing
    written or set aside) and the abstract state that restores any of them on this host,
    whatever devices wrote them: ``ckpt.restore(step, abstract, host=True)``. ``cfg``
    and ``ref``: the run's, if already read."""
    run_dir = Path(run_dir)
    cfg = cfg or load_run_config(run_dir / "config.yaml")
    ref = ref if ref is not None else load_reference(run_dir / "reference.npz")
    # the states' shapes only: a native engine (a GPU run's checkpoints read on a CPU)
    engine = make_engine([dataclasses.replace(cfg, backend="native")], ref)
    return Checkpointer(run_dir / "checkpoints", writer=False), engine.abstract_states()[0]


def population_from(run_dir, pb) -> np.ndarray:
    """``init_from``'s controllers ``[n, P]``: the population of run ``run_dir``'s
    newest readable checkpoint, longest walkers first (then least modification:
    :func:`~gaitevo.objectives.longest_first`); refused, naming the folder, unless
    they have ``pb``'s weights (the same controller on the same robot's sensors)."""
    src = Path(run_dir)
    for f in ("config.yaml", "reference.npz"):
        if not (src / f).is_file():
            raise ConfigError(f"init_from: {src}: not a run folder (no {f})")
    scfg = load_run_config(src / "config.yaml")
    ckpt, abstract = read_checkpoints(src, scfg)
    try:
        got = ckpt.restore_latest(abstract, host=True)  # a reader: the source stays as it is
    finally:
        ckpt.close()
    if got is None:
        raise ConfigError(f"init_from: {src}: no readable checkpoint")
    state = got[1]
    X, F = np.asarray(state.algo.X), np.asarray(state.algo.F)
    if X.ndim != 2 or X.shape[1] != pb.n_params:
        raise ConfigError(f"init_from: {src}: its controllers have {X.shape[-1]} weights, "
                          f"this run's {pb.n_params} (the controller and the robot must be "
                          "the same)")
    return X[longest_first(F, scfg.objectives)]


def seed_members(engine: Engine) -> None:
    """Each member with ``init_from`` gets that run's controllers as ``parents``
    (read before a run folder is touched, so a bad source leaves nothing behind)."""
    engine.members = [dataclasses.replace(m, parents=population_from(m.cfg.init_from, engine.pb))
                      if m.cfg.init_from and m.parents is None else m for m in engine.members]


def start(engine: Engine, ckpts, restore: bool, log=print):
    """``(generation, states, histories)``: with ``restore``, the newest sound
    checkpoint of every member (all at one generation), else generation 0."""
    if restore and any(ck.steps() for ck in ckpts):
        abstract = engine.abstract_states()
        got = [ck.restore_latest(a) for ck, a in zip(ckpts, abstract)]
        if all(x is not None for x in got):
            gens = {x[0] for x in got}
            if len(gens) > 1:
                raise GaitevoError(f"runs of one group stopped at different generations "
                                   f"{sorted(gens)}; resume them one by one")
            g = gens.pop()
            return g, tuple(x[1] for x in got), [x[2]["history"][: g + 1] for x in got]
        for ck, x in zip(ckpts, got):
            if x is None:
                log(f"gaitevo: warning: {ck.dir.parent}: no readable checkpoint, starting over")
    seed_members(engine)
    X0s = [initial_population(m.cfg, engine.pb, m.parents) for m in engine.members]
    states, rows = engine.run_initial(X0s)
    hist = [rows_to_host(r, [0], [0.0]) for r in rows]
    for h in hist:
        h[0]["steps_per_s"] = 0.0
    for ck, s, h in zip(ckpts, states, hist):
        ck.save(0, s, {"generation": 0, "history": h})
    return 0, states, hist


def writes() -> bool:
    """Whether this process writes the run folder: process 0 of a ``jax.distributed``
    run, or the only process."""
    return jax.process_index() == 0


def join_processes(coordinator: str | None, processes: int | None,
                   process_id: int | None) -> None:
    """Start ``jax.distributed`` for a run of ``processes`` processes (this one is
    ``process_id``) that meet at ``coordinator`` (``HOST:PORT``, process 0's
    address); nothing when none is given. On CPUs the processes exchange data
    through gloo."""
    given = [v is not None for v in (coordinator, processes, process_id)]
    if not any(given):
        return
    if not all(given):
        raise GaitevoError("--coordinator, --num-processes and --process-id go together")
    host, _, port = coordinator.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise GaitevoError(f"--coordinator {coordinator!r}: expected HOST:PORT")
    if not 1 <= processes <= 4096:
        raise GaitevoError(f"--num-processes {processes}: must be in [1, 4096]")
    if not 0 <= process_id < processes:
        raise GaitevoError(f"--process-id {process_id}: must be in [0, {processes})")
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(coordinator_address=coordinator, num_processes=processes,
                               process_id=process_id)


def drive(engine: Engine, dirs, ckpts, states, g: int, hist, total: int, t_start: float,
          bar=None, log=print, writer: bool = True):
    """Advance every member from generation ``g`` to ``total``, one compiled step
    per generation and a checkpoint every ``checkpoint.every``; stop at the first
    checkpoint past ``time_limit_s``, or with ``stop_at_walker`` at the generation
    whose best controller walked the whole episode (checkpointed there).

    In randomised worlds such a walker must also pass the walker check
    (:class:`~gaitevo.runner.walker_check.WalkerCheck`). With ``walker_in_batch`` the
    check of generation ``g``'s candidate runs in generation ``g + 1``'s batch;
    if it passes, the run goes back to generation ``g`` (its states, rows and
    checkpoint) and stops there; if not, its candidates are scored again where
    generation ``g + 1`` still holds them. What is due next follows from the
    states and rows alone, so a resumed run checks what the uninterrupted one did. A
    resumed run's ``wall_s`` goes on from its last row (the search's time over its
    processes, start-up left out); ``time_limit_s`` counts from process 0's start, and
    every process stops where it does (:func:`agreed`).

    Members of a group stop one by one: a member whose walker passed keeps its
    state, rows and checkpoint of that generation (its lanes leave the batch:
    :meth:`Engine.step_with`) while the others go on, and a
    check's verdict touches only the members it was due for, so each member ends
    as its solo run does. Returns ``(g, states)``: the last generation run and every member's
    final state."""
    cfg = engine.members[0].cfg
    every, limit = cfg.checkpoint.every, cfg.time_limit_s
    check = WalkerCheck(engine, cfg)
    M = len(hist)
    # the rows' clock goes on from a resumed run's last row (the search's time over
    # every process); time_limit_s counts process 0's, every process stopping with it
    clock0 = t_start - (max(h[-1].get("wall_s", 0.0) for h in hist) if g > 0 else 0.0)
    done = [False] * M  # stopped at its walker

    def walked(i):  # member i's best so far walked the whole episode in every trial
        return cfg.stop_at_walker and not done[i] and walked_row(hist[i][-1],
                                                                 engine.pb.episode_s)

    def due_for():
        return [walked(i) for i in range(M)]

    def due(states, g):  # walker_in_batch: the check generation g's rows call for
        who = due_for()
        return check.plan(states, g, due=who) if check.in_batch and any(who) else None

    def record(v, states, steps, who):
        for i, (h, share, w, hl, s) in enumerate(zip(hist, v.shares, v.winners, v.likeness,
                                                     states)):
            if not who[i]:
                continue
            Xf, _ = io.front_arrays(s.algo)
            h[-1]["walker_check_share"] = share
            if np.isfinite(hl):
                h[-1]["walker_check_human_likeness"] = hl
            h[-1]["physics_steps"] += steps / sum(who)
            at = np.flatnonzero(np.all(Xf == w, axis=1))
            if at.size:  # a rescored candidate may have left the front
                h[-1]["walker_check_solution"] = int(at[0])

    def save(i, g_i, s):
        ckpts[i].save(g_i, s, {"generation": g_i, "history": hist[i]})
        if writer:
            io.write_metrics(dirs[i], hist[i])
            io.write_front(dirs[i], s.algo, cfg.objectives)

    def stopped(i, g_i):
        row = hist[i][-1]
        share = row.get("walker_check_share")
        log(f"gaitevo: {dirs[i]}: a walker of the whole episode at generation {g_i} "
            f"({row['wall_s']:.0f} s)" + (
                "" if share is None else f"; it walked {100 * share:.0f} % of "
                f"{cfg.walker_worlds} fresh worlds"))

    plan_for = due_for()  # the members the pending plan's check is due for
    plan = due(states, g)
    last = time.perf_counter()
    kill_after = int(os.environ.get("GAITEVO_TEST_KILL_AFTER", "-1"))  # a test hook (below)
    gens = [g] * M  # each member's generation
    while g < total and not all(done):
        g += 1
        before = states
        stepped, rows, xst = engine.step_with(states, g, plan, stopped=done)
        states = tuple(s if done[i] else n for i, (s, n) in enumerate(zip(states, stepped)))
        if g == kill_after:  # test hook: die between checkpoints, as a killed run does
            os.kill(os.getpid(), 9)
        rows = jax.device_get(rows)
        now = time.perf_counter()
        new = [rows_to_host(r, [g], [now - clock0])[0] for r in rows]
        speed = sum(r["physics_steps"] for r in new) / max(now - last, 1e-9)
        last = now
        for i, (h, r) in enumerate(zip(hist, new)):
            if not done[i]:
                r["steps_per_s"] = speed
                h.append(r)
                gens[i] = g
        if bar is not None:
            bar.update_to(g, next((r for r, d in zip(new, done) if not d), new[0]))
        passed, who, verdict = [False] * M, [False] * M, None
        if check.in_batch:  # the check of generation g - 1's candidates rode in this batch
            if plan is not None:
                who = plan_for
                verdict = check.outcome(states, plan, xst, locate=True)
        else:
            who = due_for()
            if any(who) and check.active:  # a walker of K worlds must also walk fresh ones
                verdict = check.now(states, g, due=who)
            elif any(who):  # the robot's own world only: its walker is the run's
                passed = list(who)
        if verdict is not None:
            steps = verdict.steps
            passed = [w and v >= check.share for w, v in zip(who, verdict.shares)]
            states = list(states)
            for i in range(M):
                if passed[i] and check.in_batch:  # back to the generation checked
                    steps += hist[i].pop()["physics_steps"]
                    hist[i][-1]["walker_check_wall_s"] = now - clock0
                    gens[i], states[i] = plan.generation, before[i]
                elif who[i] and not passed[i]:  # walker_rescore: its candidates scored again
                    states[i] = verdict.states[i]
            states = tuple(states)
            record(verdict, states, steps, who)
        for i in range(M):
            if passed[i]:
                save(i, gens[i], states[i])
                done[i] = True
                if gens[i] < total:
                    stopped(i, gens[i])
        plan_for = due_for()
        plan = due(states, g)
        if g % every == 0 or g == total:
            for i in range(M):
                if not done[i]:
                    save(i, g, states[i])
            if limit and g < total and not all(done) and \
                    agreed(time.perf_counter() - t_start >= limit):
                log(f"gaitevo: {dirs[0]}: time_limit_s {limit:g} reached at generation {g}")
                break
    return max(gens), states


def agreed(flag: bool) -> bool:
    """Process 0's ``flag``, on every process of a run over several
    (``jax.distributed``): a stop one process's clock calls for is every process's,
    where each deciding by its own would leave the others waiting in the next
    generation's collectives until the distributed service's time-outs."""
    if jax.process_count() == 1:
        return bool(flag)
    from jax.experimental import multihost_utils
    return bool(multihost_utils.broadcast_one_to_all(np.int32(bool(flag))))


def walked_row(row: dict, episode_s: float) -> bool:
    """Whether a metrics row's best controller so far walked the whole episode
    (``episode_s``) in all its trials."""
    return row["best_duration_s"] >= episode_s - 1e-6 and row["best_walk_share"] >= 1.0


def check_run_dir(run_dir: Path, resume: bool) -> None:
    """The run folder can be made and written, and holds no other run."""
    if run_dir.exists() and not run_dir.is_dir():
        raise GaitevoError("is a file, not a run folder", run_dir)
    if not resume and (run_dir / "checkpoints").is_dir() and any(
            (run_dir / "checkpoints").iterdir()):
        raise GaitevoError("already holds a run (checkpoints/); use 'gaitevo resume' or "
                           "another --out", run_dir)
    parent = next((p for p in [run_dir, *run_dir.parents] if p.exists()), None)
    if parent is None or not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK) \
            or str(parent.resolve()).startswith(("/proc", "/sys", "/dev")):
        raise GaitevoError(f"cannot create a run folder here ({parent} is not a writable "
                           "folder)", run_dir)


def prepare(cfg: Config, run_dir: Path | None, resume: bool = False):
    """Everything a run checks before it touches its folder: ``(cfg, reference, engine)``."""
    if run_dir is not None and writes():
        check_run_dir(Path(run_dir), resume)
    if resume:
        ref = load_reference(Path(run_dir) / "reference.npz")
    else:
        cfg = resolved(cfg)
        ref = make_reference(cfg, load_robot_of(cfg))
    engine = make_engine([cfg], ref)
    if not resume:
        seed_members(engine)
    if jax.process_count() > 1 and not engine.ev.impl.multi_process:
        raise ConfigError("backend: several processes (--num-processes) split the episodes "
                          "on the mjx backend only; set backend: mjx")
    check_memory(engine)
    return cfg, ref, engine


def orchestrate(engine: Engine, dirs, ref, restore: bool, total: int, t_start: float,
                bar=None, log=print, writer: bool = True):
    """The one orchestration of a run, a resume and a sweep's group of runs: lock
    every run folder, save its inputs where it is new, open its checkpoints,
    start (or, with ``restore``, restore each member's newest checkpoint), drive
    the generations (:func:`drive`) and write each front; a folder this made, or
    what this added to one, is removed again if it fails before its first
    checkpoint. ``writer``: this process writes the folders (process 0).
    Returns ``(generation, states, histories)``."""
    dirs = [Path(d) for d in dirs]
    refs = list(ref) if isinstance(ref, list) else [ref] * len(dirs)
    created = [io.Created(d) for d in dirs] if writer else []
    try:
        with contextlib.ExitStack() as stack:
            if writer:
                for d in dirs:
                    stack.enter_context(RunLock(d))
            ckpts = []
            for m, d, r in zip(engine.members, dirs, refs):
                if writer and (not restore or not (d / "config.yaml").exists()):
                    io.save_run_inputs(d, m.cfg, r)
                ck = Checkpointer(d / "checkpoints", m.cfg.checkpoint.max_to_keep, writer)
                stack.callback(ck.close)
                ckpts.append(ck)
            g, states, hist = start(engine, ckpts, restore=restore, log=log)
            for c in created:
                c.keep()  # a checkpoint exists: the folder is a run now
            if bar is not None:
                bar.set_initial(g)
            if writer:
                for d, h in zip(dirs, hist):
                    io.write_metrics(d, h)
            g, states = drive(engine, dirs, ckpts, states, g, hist, total, t_start, bar, log,
                              writer)
            if writer:
                for m, d, s in zip(engine.members, dirs, states):
                    io.write_front(d, s.algo, m.cfg.objectives)
    except BaseException:
        for c in created:
            c.undo()
        raise
    return g, states, hist


def execute(cfg: Config, run_dir: Path, resume: bool, generations: int | None = None,
            progress: bool = True, log=print, source: str | None = None) -> Outcome:
    run_dir = Path(run_dir)
    try:
        cfg, ref, engine = prepare(cfg, run_dir, resume)
    except ConfigError as e:  # name the config file, as the loader does
        raise ConfigError(str(e), source) if source and source not in str(e) else e from None
    total = cfg.generations if generations is None else generations
    t_start = time.perf_counter()
    writer = writes()
    if not writer:  # only process 0 reports
        log, progress = _quiet, False
    bar = io.progress_bar(total, progress)
    try:
        g, states, hist = orchestrate(engine, [run_dir], ref, resume, total, t_start, bar, log,
                                      writer)
    finally:
        bar.close()
    if not writer:  # the front process 0 writes, from this process's own copy
        return Outcome(cfg, run_dir, *io.front_arrays(states[0].algo), hist[0], g, False)
    with np.load(run_dir / "front.npz") as z:
        X, F = z["X"], z["F"]
    return Outcome(cfg, run_dir, X, F, hist[0], g)


def _quiet(*_):
    pass


def run(config, out=None, overrides=(), progress: bool = True) -> Outcome:
    """Run an experiment: ``config`` is a YAML path, a config name (``default``),
    a dict or a :class:`Config`; ``overrides`` are ``key=value`` strings. JAX's
    persistent compilation cache is on (:mod:`gaitevo.runner.xla_cache`) unless
    this process compiled something before."""
    xla_cache.enable()
    if isinstance(config, Config):
        cfg = config_from_dict(_plain(config), overrides=overrides) if overrides else config
    elif isinstance(config, dict):
        cfg = config_from_dict(config, overrides=overrides)
    else:
        from gaitevo.runner.shipped import config_path
        cfg = load_config(config_path(config), overrides)
    run_dir = Path(out) if out else free_run_dir(Path(cfg.output_dir) / cfg.name)
    return execute(cfg, run_dir, resume=False, progress=progress,
                   source=None if isinstance(config, (Config, dict)) else str(config))


def holds_run(d: Path) -> bool:
    """Whether folder ``d`` holds a run (a checkpoint, or a finished front)."""
    ck = d / "checkpoints"
    return (ck.is_dir() and any(ck.iterdir())) or (d / "front.npz").exists()


def free_run_dir(d: Path) -> Path:
    """``d``, or where it holds a run the first of ``d-2``, ``d-3``, ... that does
    not (runs are numbered, never refused, when no ``--out`` is given)."""
    if not holds_run(d):
        return d
    i = 2
    while holds_run(d.with_name(f"{d.name}-{i}")):
        i += 1
    return d.with_name(f"{d.name}-{i}")


def _plain(cfg: Config) -> dict:
    return to_dict(cfg)


def resume(run_dir, generations: int | None = None, progress: bool = True,
           overrides=()) -> Outcome:
    """Continue ``run_dir`` from its newest checkpoint; ``overrides`` (``key=value``,
    keys of :data:`RESUME_KEYS`) change its loop's settings, saved to its
    ``config.yaml`` before it goes on."""
    xla_cache.enable()
    run_dir = Path(run_dir)
    if not (run_dir / "config.yaml").exists():
        raise GaitevoError("not a gaitevo run directory (no config.yaml)", run_dir)
    if generations is not None and generations < 0:
        raise GaitevoError(f"--generations {generations}: must be >= 0")
    cfg = load_run_config(run_dir / "config.yaml")
    if overrides:
        for item in overrides:
            key = item.split("=", 1)[0].strip()
            if key not in RESUME_KEYS:
                raise ConfigError(f"--set {item}: resume changes only "
                                  f"{', '.join(RESUME_KEYS)} (the rest would not restore)")
        cfg = config_from_dict(to_dict(cfg), overrides=overrides)
        if writes():
            from gaitevo.runner.config import save_config
            save_config(cfg, run_dir / "config.yaml")
    return execute(cfg, run_dir, resume=True, generations=generations, progress=progress,
                   source=str(run_dir / "config.yaml"))


def check(config, overrides=()) -> str:
    """``gaitevo run --check``: every check a run makes before it starts, and a
    one-line summary; no folder is made."""
    from gaitevo.runner.shipped import config_path
    path = config_path(config)
    cfg = load_config(path, overrides)
    try:
        cfg, ref, engine = prepare(cfg, None)
    except ConfigError as e:
        raise ConfigError(str(e), path) from None
    pb = engine.pb
    return (f"{path}: ok: {cfg.robot} on {', '.join(ref.meta.get('source', []))}, "
            f"{pb.context.reference_distance_m:.2f} m over {pb.episode_s:g} s, population "
            f"{cfg.population} x {cfg.episode.trials} trials, {pb.n_params} weights, backend "
            f"{engine.ev.backend}, about {estimate_bytes(engine) / 2**20:.0f} MiB")

