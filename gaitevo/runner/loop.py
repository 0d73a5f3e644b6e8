r"""The one generation step, ``Engine.step(states, g)``, for a run or a sweep group.

A *member* is one run (its config, algorithm, key and curriculum); a solo run
is a group of one. Generation ``g`` of every member draws from
``split(fold_in(key(seed), g), 3)`` = (ask, episodes, tell) keys, so how a run
is cut into chunks (checkpoints, a crash, a resume) never changes a number, and
a member of a sweep group gets exactly its solo run's keys. Each generation:

1. every member asks its algorithm for ``N`` controllers;
2. all members' :math:`N K` episodes run as one batch
   (:meth:`gaitevo.rollout.Evaluator.episodes`: MJX split over every device,
   or the native batch on host threads), each member with its own trial keys,
   horizon and perturbation scale;
3. each member aggregates its objectives over the K trials, tells its
   algorithm, moves its curriculum and records its metrics row.

Ask and tell are jitted (compiled once, called once per generation); between
them the evaluator runs the batch (MJX programs on every device, or the native
batch on host threads). The host sees every generation's metrics and wall time
as it ends (progress bar, ``metrics.jsonl``), and no program holds a host
callback, so JAX's persistent compilation cache keeps them all.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gaitevo.evo import hypervolume, make_algorithm
from gaitevo.objectives import aggregate_trials, hv_reference, objective_matrix
from gaitevo.policy import init_params
from gaitevo.rollout import curriculum as C
from gaitevo.rollout.backends import pad_batch
from gaitevo.rollout.engine import Evaluator, episode_keys
from gaitevo.rollout.perturb import MIX_KINDS
from gaitevo.runner.walker_check import checks
from gaitevo.rollout.problem import Problem




class RunState(NamedTuple):
    """What a checkpoint holds of one run (a pytree)."""

    algo: Any  # the algorithm's state (X, F, rank, generation, ...)
    horizon: jax.Array  # int32[]: the curriculum's horizon, control steps (past the
    #                     episode's: the stages up to curriculum.perturb_max)
    best: jax.Array  # float32[4]: best walker so far: duration_s, distance_m, heading_deg,
    #                  share of its trials walked to the horizon


ROW_KEYS = ("hypervolume", "best_duration_s", "best_distance_m", "best_heading_deg",
            "best_walk_share", "human_likeness", "front_size", "horizon_s", "perturb_scale",
            "physics_steps")


@dataclasses.dataclass
class Member:
    cfg: Any  # Config
    algo: Any
    key: jax.Array
    hv_ref: jax.Array
    parents: np.ndarray | None = None  # init_from's controllers [n, P], best first
    pb: Problem | None = None  # its own problem (its reference's), if not the engine's


def initial_population(cfg, pb: Problem, parents: np.ndarray | None = None) -> np.ndarray:
    r"""``float32[N, P]``: the no-correction controller and Gaussian neighbours of it;
    with ``parents`` (``[n, P]``, best first: ``init_from``'s population) those
    instead. Row :math:`i` is parent :math:`i \bmod n`, exactly for the first
    :math:`\min(n, N)` rows and with noise of std ``algorithm.init_sigma`` after, so
    a larger population holds every parent and neighbours of each, a smaller one
    the best :math:`N`."""
    rng = np.random.default_rng(cfg.seed)
    base = init_params(pb.policy, pb.n_obs, rng, sizes=pb.param_sizes)
    a = cfg.algorithm
    noise = a.init_sigma * rng.normal(size=(cfg.population, pb.n_params))
    if parents is None:
        X = base + noise
        X[0] = base  # the "no correction" controller is always in the first population
    else:
        parents = np.asarray(parents, np.float64)
        n = len(parents)
        X = parents[np.arange(cfg.population) % n] + noise
        X[: min(n, cfg.population)] = parents[: cfg.population]
    return np.clip(X, -a.weight_bound, a.weight_bound).astype(np.float32)


def make_member(cfg, pb: Problem) -> Member:
    return Member(cfg=cfg, algo=make_algorithm(cfg.algorithm, cfg.population, pb.n_params),
                  key=jax.random.key(cfg.seed),
                  hv_ref=jnp.asarray(hv_reference(cfg.objectives, pb.context)), pb=pb)


def _reevaluates(m) -> int:
    """How many of ``m``'s parents its generations evaluate again
    (``algorithm.reevaluate``; 0: none)."""
    f = getattr(m.algo, "reevaluated", None)
    return f() if f is not None else 0


def _longest(st, dur_s):
    """Row of the generation's longest aggregated walk, and of equally long ones
    the farthest (mean distance)."""
    dist = st.distance_m.mean(-1)
    return jnp.argmax(jnp.where(dur_s == jnp.max(dur_s), dist, -jnp.inf))


def _best(prev, st, dur_s, h):
    """The best walker so far: the longest aggregated walk, and of equally long
    ones the farthest (mean distance). Compared as a pair: a sum such as
    ``dur + 1e-3 * tanh(dist)`` cannot tell walkers of one length apart in float32."""
    dist = st.distance_m.mean(-1)
    i = _longest(st, dur_s)
    walked = jnp.mean((st.fell[i] == 0) & (st.alive_steps[i] >= h))
    cand = jnp.stack([dur_s[i], dist[i], jnp.mean(st.heading_rad[i]) * 180 / jnp.pi, walked])
    cand = cand.astype(jnp.float32)
    better = (cand[0] > prev[0]) | ((cand[0] == prev[0]) & (cand[1] > prev[1]))
    return jnp.where(better, cand, prev)


class Engine:
    """The generation step for a group of members that share one :class:`Problem`
    (or one of several references, :func:`~gaitevo.rollout.problem.stack_problems`:
    member ``i`` the ``i``-th, its episodes reading its own) and one
    :class:`Evaluator`: a jitted ask, the evaluator's batch, a jitted tell."""

    def __init__(self, members: list[Member], evaluator: Evaluator):
        self.ev, self.pb = evaluator, evaluator.problem
        if self.pb.members and len(self.pb.members) != len(members):
            raise ValueError("a problem of several references needs one member each")
        own = self.pb.members or (self.pb,) * len(members)
        self.members = [dataclasses.replace(m, pb=p) for m, p in zip(members, own)]
        self.cur = members[0].cfg.curriculum
        self._ask = jax.jit(self.ask)
        self._tell = jax.jit(self.tell)
        self._init = jax.jit(self.init)
        self._inputs0 = jax.jit(self.inputs0)
        # each lane's member in a generation's batch of episodes (offspring, and
        # parents with reevaluate)
        M = np.arange(len(members))
        self._lane_member = np.repeat(M, [
            self.pb.episode.trials * (m.cfg.population + _reevaluates(m)) for m in members])
        self._gen_E = len(self._lane_member)
        # walker_in_batch: the walker check's lanes after them in every generation's
        # batch (padding when no check is due), one block a member, so one program
        # runs them all
        cfg = members[0].cfg
        folds = bool(getattr(cfg, "walker_in_batch", False) and cfg.stop_at_walker
                     and checks(cfg, self.pb.episode.perturb))
        self._check_member = np.repeat(M, cfg.walker_candidates * cfg.walker_worlds
                                       if folds else 0)
        self.extra_E = len(self._check_member)

    # --------------------------------------------------------------- pieces
    def _batch(self, Xs, kes, horizons):
        """The group's episodes: controllers ``Xs`` (one array per member), each
        repeated K times, in its member's worlds, horizons and perturbation scales
        (and, of several references, its member's: ``member``, else None)."""
        pb, K = self.pb, self.pb.episode.trials
        sizes = [x.shape[0] for x in Xs]
        X = jnp.concatenate([jnp.repeat(x, K, axis=0) for x in Xs])
        keys = jnp.concatenate([episode_keys(k, n, K) for k, n in zip(kes, sizes)])
        h = jnp.concatenate([jnp.full(n * K, C.episode_horizon(hh, pb.n_steps), jnp.int32)
                             for n, hh in zip(sizes, horizons)])
        scale = jnp.concatenate([jnp.full(n * K, C.perturb_scale(self.cur, hh, pb.n_steps,
                                                                 pb.dt)) for n, hh in
                                 zip(sizes, horizons)])
        if pb.episode.nominal_trial and K > 1:  # trial 0 of every controller: no perturbation
            scale = jnp.where(jnp.arange(scale.shape[0]) % K == 0, 0.0, scale)
        member = jnp.concatenate([jnp.full(n * K, i, jnp.int32) for i, n in enumerate(sizes)]) \
            if pb.members else None
        return X, keys, h, scale, member

    def _split(self, st, parents: bool = True):
        """Per-member stats ``[N_m, K]`` of the group's batch stats ``[sum N_m K]``
        (``N_m + R_m`` rows with ``algorithm.reevaluate``: offspring, then the ``R_m``
        parents evaluated again, unless not ``parents``)."""
        K, out, at = self.pb.episode.trials, [], 0
        for m in self.members:
            n = m.cfg.population + (_reevaluates(m) if parents else 0)
            out.append(jax.tree_util.tree_map(lambda a, a0=at, n=n: a[a0:a0 + n * K].reshape(
                n, K), st))
            at += n * K
        return out

    def _score(self, m: Member, st, horizon, prev_best):
        pb, e = m.pb, self.pb.episode
        F = objective_matrix(jnp, st, pb.context, m.cfg.objectives, e.aggregate, e.aggregate_q)
        dur = aggregate_trials(jnp, st.alive_steps, +1, e.aggregate, e.aggregate_q)
        h = C.episode_horizon(horizon, pb.n_steps)
        best = _best(prev_best, st, dur * pb.dt, h)
        reached = (jnp.sum(dur >= h - 0.5), dur.shape[0])
        return F, best, reached

    def _row(self, m: Member, s: RunState, st) -> dict:
        pb, e = m.pb, self.pb.episode
        F = s.algo.F
        n = s.algo.X.shape[0]  # this generation's controllers (not the parents evaluated again)
        st_n = jax.tree_util.tree_map(lambda a: a[:n], st)
        dur = aggregate_trials(jnp, st_n.alive_steps, +1, e.aggregate, e.aggregate_q)
        i = _longest(st_n, dur)
        hl = jnp.mean(pb.context.human_likeness(jnp, jax.tree_util.tree_map(lambda a: a[i],
                                                                            st_n)))
        return {"hypervolume": hypervolume(F, m.hv_ref), "best_duration_s": s.best[0],
                "best_distance_m": s.best[1], "best_heading_deg": s.best[2],
                "best_walk_share": s.best[3], "human_likeness": hl.astype(jnp.float32),
                "front_size": jnp.sum(s.algo.rank == 0).astype(jnp.int32),
                "horizon_s": C.episode_horizon(s.horizon, pb.n_steps) * pb.dt,
                "perturb_scale": C.perturb_scale(self.cur, s.horizon, pb.n_steps, pb.dt),
                "physics_steps": self._physics_steps(st)}

    def _physics_steps(self, st):
        """Physics steps this member's episodes took, as its backend counts them."""
        return self.ev.physics_steps(jnp, (st.alive_steps + st.fell).astype(jnp.float32))

    @staticmethod
    def _keys(m: Member, g):
        return jax.random.split(jax.random.fold_in(m.key, g), 3)  # ask, episodes, tell

    # ----------------------------------------------------------- generations
    def ask(self, states, g):
        """Every member's candidates and the group's episode batch (jitted)."""
        keys = [self._keys(m, g) for m in self.members]
        asked = [m.algo.ask(k[0], s.algo) for m, s, k in zip(self.members, states, keys)]
        Xs = tuple(x for x, _ in asked)
        # algorithm.reevaluate: the parents again, in the offspring's worlds
        Xe = [jnp.concatenate([x, s.algo.X[:_reevaluates(m)]]) if _reevaluates(m) else x
              for m, s, x in zip(self.members, states, Xs)]
        batch = self._batch(Xe, [k[1] for k in keys], [s.horizon for s in states])
        return Xs, tuple(a for _, a in asked), batch

    def tell(self, states, Xs, asked, stats, g):
        """Every member's selection, curriculum and metrics row (jitted)."""
        new, rows = [], []
        for m, s, X, a, st in zip(self.members, states, Xs, asked, self._split(stats)):
            F, best, reached = self._score(m, st, s.horizon, s.best)
            if _reevaluates(m):  # select on the parents' scores in this generation's worlds
                a, F = m.algo.rescore(a, F[X.shape[0]:]), F[:X.shape[0]]
            a = m.algo.tell(a, X, F, self._keys(m, g)[2])
            h = C.next_horizon(self.cur, s.horizon, reached, self.pb.n_steps)
            new.append(RunState(a, h, best))
            rows.append(self._row(m, RunState(a, s.horizon, best), st))
        return tuple(new), tuple(rows)

    def inputs0(self, X0s):
        """Generation 0's episode batch: the first populations at the first horizon."""
        pb = self.pb
        h0 = jnp.int32(C.initial_horizon(self.cur, pb.n_steps, pb.dt))
        return self._batch(list(X0s), [self._keys(m, 0)[1] for m in self.members],
                           [h0] * len(X0s))

    def init(self, X0s, stats):
        """Generation 0's states and rows from its evaluated first populations."""
        pb = self.pb
        h0 = jnp.int32(C.initial_horizon(self.cur, pb.n_steps, pb.dt))
        new, rows = [], []
        for m, X, st in zip(self.members, X0s, self._split(stats, parents=False)):
            F, best, reached = self._score(m, st, h0, jnp.full(4, -1.0, jnp.float32))
            a = m.algo.init(X, F, self._keys(m, 0)[2])
            new.append(RunState(a, C.next_horizon(self.cur, h0, reached, pb.n_steps), best))
            rows.append(self._row(m, RunState(a, h0, best), st))
        return tuple(new), tuple(rows)

    def step(self, states, g: int):
        """Generation ``g``: ``(states, rows)`` (:meth:`step_with`, no check due)."""
        return self.step_with(states, g)[:2]

    def run_initial(self, X0s):
        X0s = tuple(jnp.asarray(x) for x in X0s)
        batch = self._inputs0(X0s)
        if getattr(self.ev.impl, "wide_batches_are_cheap", False):
            # with reevaluate a generation's batch is larger than generation 0's (the
            # parents scored again): on a GPU, generation 0 padded to it (lanes of one
            # step, left out of every score and count) runs the generations' program
            # instead of compiling its own
            batch = pad_batch(self._kinds(batch), self._gen_E + self.extra_E)
        return self._init(X0s, self.ev.episodes(*batch))

    def _kinds(self, batch):
        """``batch`` with its scales per kind (``[E, kinds]``, every kind the lane's
        scale: the same worlds bit for bit) when the walker check shares the batch
        (its worlds are per kind); as it is otherwise."""
        X, keys, h, scale, member = batch
        if self.extra_E and scale.ndim == 1:
            scale = jnp.broadcast_to(scale[:, None], (scale.shape[0], len(MIX_KINDS)))
        return X, keys, h, scale, member

    def step_with(self, states, g: int, plan=None, stopped=None):
        """Generation ``g`` with the walker check ``plan`` (:meth:`check_plan`; None:
        padding lanes, or none without ``walker_in_batch``) in its batch: ``(states,
        rows, stats of the check's lanes)``. ``stopped[i]``: member ``i`` stopped at
        its walker; its lanes, and its block of the check's, leave the batch (their
        stats zeros, which the caller drops), so a batch costs the members still
        searching alone: on a GPU, where a lane costs as much stepped or frozen, a
        smaller program (MJX compiles one for each batch size, at most once per
        member stopped)."""
        g = jnp.int32(g)
        Xs, asked, batch = self._ask(states, g)
        batch = self._kinds(batch)
        live = checked = None
        extra = self.extra_E
        if stopped is not None and any(stopped):
            off = np.asarray(stopped, bool)
            live = np.flatnonzero(~off[self._lane_member])
            batch = tuple(None if a is None else a[live] for a in batch)
            checked = np.flatnonzero(~off[self._check_member])  # their check's lanes
            extra = checked.size
        if plan is not None:
            more = plan.batch if checked is None else tuple(
                None if b is None else b[checked] for b in plan.batch)
            batch = tuple(None if a is None else jnp.concatenate([a, b])
                          for a, b in zip(batch, more))
        E = self._gen_E if live is None else live.size
        stats = self.ev.episodes(*pad_batch(batch, E + extra))
        gen = jax.tree_util.tree_map(lambda a: a[:E], stats)
        xst = jax.tree_util.tree_map(lambda a: a[E:], stats)
        if live is not None:  # the stopped members' lanes: zeros, dropped by the caller
            gen = jax.tree_util.tree_map(lambda a: _spread(a, live, self._gen_E), gen)
            if self.extra_E:
                xst = jax.tree_util.tree_map(lambda a: _spread(a, checked, self.extra_E), xst)
        new, rows = self._tell(states, Xs, asked, gen, g)
        return new, rows, xst

    def abstract_states(self):
        """States of the right shapes and types, for orbax's restore (no simulation)."""
        def make():
            out = []
            for m in self.members:
                X = jnp.zeros((m.cfg.population, self.pb.n_params), jnp.float32)
                F = jnp.zeros((m.cfg.population, len(m.cfg.objectives)), jnp.float32)
                out.append(RunState(m.algo.init(X, F, jax.random.key(0)), jnp.int32(0),
                                    jnp.zeros(4, jnp.float32)))
            return tuple(out)
        return jax.eval_shape(make)


def _spread(a, rows, n: int):
    """``a``'s rows at ``rows`` of ``n`` rows of zeros (numpy stays numpy, of its dtype)."""
    if isinstance(a, np.ndarray):
        out = np.zeros((n,) + a.shape[1:], a.dtype)
        out[rows] = a
        return out
    return jnp.zeros((n,) + a.shape[1:], a.dtype).at[rows].set(a)


def rows_to_host(rows, generations, wall_s) -> list[dict]:
    """Metrics rows as plain Python, one per generation (``rows`` stacked or single)."""
    out = []
    arr = {k: np.atleast_1d(np.asarray(v)) for k, v in rows.items()}
    for i, g in enumerate(generations):
        r = {"generation": int(g)}
        for k in ROW_KEYS:
            v = arr[k][i]
            r[k] = int(v) if k in ("front_size",) else float(v)
        r["wall_s"] = float(wall_s[i])
        out.append(r)
    return out
