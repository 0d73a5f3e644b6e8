"""The walker check: before a run in randomised worlds stops at a walker, the walker
must also walk fresh worlds.

One object, one code path: :meth:`WalkerCheck.plan` picks each member's candidates
(up to ``walker_candidates`` of its first front, longest walk first, then least
modification) and their ``walker_worlds`` episodes (full length, drawn from
``fold_in(key, VALID_TAG)`` and the generation; with ``walker_strength: table`` at
the robustness table's strengths, each kind a scale of the episodes' ranges,
else at the episodes' full strength); the episodes run
either at once (:meth:`WalkerCheck.run`) or, with ``walker_in_batch``, in the
next generation's batch (:meth:`gaitevo.runner.loop.Engine.step_with`); and
:meth:`WalkerCheck.outcome` turns their statistics into the verdict: each
member's best share of worlds walked (with ``walker_apart`` the lesser of the
two halves', every kind of perturbation at once and one kind alone), that
controller's weights (``walker_pick: human``: of the candidates that walk
``walker_share``, the most human-like in the check's worlds), the physics steps
taken, and the states, where with ``walker_rescore`` a failed member's candidates
carry the check's scores so a controller lucky in its generation's few worlds
leaves the first front.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gaitevo.objectives import longest_first, objective_matrix
from gaitevo.rollout.perturb import MIX_KINDS, apart_scales, is_neutral, table_scales
from gaitevo.rollout.problem import robot_mass

VALID_TAG = 2**31 - 2  # the walker check's worlds (build.EVAL_TAG: the evaluation's)
#: ``walker_pick``: which candidate walking the share the run takes
WALKER_PICKS = ("first", "human")
#: ``walker_strength``: the check's worlds at the robustness table's strengths or at
#: the episodes' full ones
WALKER_STRENGTHS = ("table", "full")


class CheckPlan(NamedTuple):
    """A walker check's candidates and episodes (:meth:`WalkerCheck.plan`)."""

    generation: int  # whose front the candidates are from
    cands: tuple  # each member's candidate rows (int arrays), in check order
    X: tuple  # each member's candidates' weights [n, P]
    sizes: tuple  # each member's episodes in ``batch``
    worlds: int
    apart: bool
    batch: tuple  # (X, keys, horizon, scale, member or None) of every member's episodes


class Verdict(NamedTuple):
    """A walker check's outcome (:meth:`WalkerCheck.outcome`)."""

    shares: list  # each member's best share of the check's worlds walked
    winners: list  # that controller's weights, per member
    likeness: list  # its mean human-likeness in the check's worlds (NaN: no human gait)
    steps: float  # physics steps the check took
    states: tuple  # the members' states (rescored where the check failed)
    passed: bool  # every member walked at least walker_share


def checks(cfg, perturb) -> bool:
    """Whether runs of ``cfg`` make a walker check at all: fresh worlds (``perturb``,
    the episodes') differ from the robot's own and ``walker_worlds`` asks for some."""
    return bool(cfg.walker_worlds) and not is_neutral(perturb)


class WalkerCheck:
    """The walker check of an :class:`~gaitevo.runner.loop.Engine`'s members, with the
    settings of their config (module docstring)."""

    def __init__(self, engine, cfg):
        self.engine = engine
        self.worlds, self.most = cfg.walker_worlds, cfg.walker_candidates
        self.apart, self.share = cfg.walker_apart, cfg.walker_share
        self.by_human = cfg.walker_pick == "human" and bool(engine.pb.context.gait_target)
        self.rescore_below = cfg.walker_share if cfg.walker_rescore else None
        #: ``walker_strength: table``: each kind's scale of the episodes' ranges that
        #: draws the robustness table's worlds (None: every kind at full strength)
        p = engine.pb.episode.perturb
        self.kind_scale = table_scales(p, robot_mass(engine.pb.model)) \
            if cfg.walker_strength == "table" else None
        #: a check is made at all: fresh worlds differ from the robot's own
        self.active = checks(cfg, p)
        #: its episodes ride in the next generation's batch (``walker_in_batch``)
        self.in_batch = engine.extra_E > 0

    def plan(self, states, g: int, fixed: bool = True, due=None) -> CheckPlan:
        """The candidates of generation ``g``'s ``states`` and their episodes; with
        ``fixed`` each member has ``most`` candidates (the last repeated: one batch
        shape whatever the size of its front), else only its own. ``due[i]``: the
        check is member ``i``'s (default all); the others' episodes run one control
        step (their verdicts are not read)."""
        eng = self.engine
        pb, cands, Xc, sizes, parts = eng.pb, [], [], [], []
        worlds, most = self.worlds, self.most
        per = self.kind_scale
        rows = apart_scales(pb.episode.perturb, worlds, per_kind=per) if self.apart else None
        for i, (m, s) in enumerate(zip(eng.members, states)):
            X, F = np.asarray(s.algo.X), np.asarray(s.algo.F)
            front = np.flatnonzero(np.asarray(s.algo.rank) == 0)
            cand = front[longest_first(F[front], m.cfg.objectives)][:most]
            key = jax.random.fold_in(jax.random.fold_in(m.key, VALID_TAG), g)
            n = len(cand)
            E = (most if fixed else n) * worlds
            keys = jax.random.split(key, worlds)[jnp.arange(E) % worlds]
            pad = np.concatenate([cand, np.full(E // worlds - n, cand[-1])])
            if self.apart:
                scale = jnp.asarray(np.tile(rows, (E // worlds, 1)))
            elif per is not None:  # every kind in every world, each at the table's
                scale = jnp.asarray(np.tile(per, (E, 1)))
            else:
                scale = jnp.ones((E, len(MIX_KINDS)) if eng.extra_E else E, jnp.float32)
            parts.append((jnp.repeat(jnp.asarray(X[pad]), worlds, axis=0), keys,
                          jnp.full(E, pb.n_steps if due is None or due[i] else 1,
                                   jnp.int32), scale,
                          jnp.full(E, i, jnp.int32) if pb.members else None))
            cands.append(cand)
            Xc.append(X[cand])
            sizes.append(E)
        batch = tuple(None if p[0] is None else jnp.concatenate(p) for p in zip(*parts))
        return CheckPlan(int(g), tuple(cands), tuple(Xc), tuple(sizes), worlds, self.apart,
                         batch)

    def run(self, plan: CheckPlan):
        """The plan's episodes now, one batch a member: their statistics (numpy,
        the lanes of all members in a row)."""
        ev, st, at = self.engine.ev, [], 0
        for E in plan.sizes:
            st.append(ev.episodes(*(None if a is None else a[at:at + E] for a in plan.batch)))
            at += E
        return jax.tree_util.tree_map(lambda *a: np.concatenate([np.asarray(x) for x in a]),
                                      *st)

    def now(self, states, g: int, due=None) -> Verdict:
        """The check of generation ``g``'s ``states``, its episodes run at once
        (``due``: as in :meth:`plan`)."""
        plan = self.plan(states, g, fixed=self.engine.ev.impl.compiles_per_shape, due=due)
        return self.outcome(states, plan, self.run(plan))

    def outcome(self, states, plan: CheckPlan, stats, locate: bool = False) -> Verdict:
        """The verdict of the plan's episode ``stats``. With ``locate`` (the episodes
        ran in a later generation's batch: ``states`` are a generation past the
        plan's) the candidates are found in ``states`` by their weights for the
        rescoring; one that left the population is not scored again."""
        eng = self.engine
        pb, shares, winners, likeness, steps, out = eng.pb, [], [], [], 0.0, []
        worlds, at = plan.worlds, 0
        for m, s, cand, Xc, E in zip(eng.members, states, plan.cands, plan.X, plan.sizes):
            pb = m.pb  # its own reference's (the objectives' context)
            st = jax.tree_util.tree_map(lambda a, a0=at: a[a0:a0 + E], stats)
            at += E
            fell, alive = np.asarray(st.fell), np.asarray(st.alive_steps)
            # the steps the backend took, padded candidates included
            steps += float(eng.ev.physics_steps(np, (alive + fell).astype(np.float64)))
            n = len(cand)
            fell, alive = fell[: n * worlds], alive[: n * worlds]
            ok = ((fell == 0) & (alive >= pb.n_steps)).reshape(n, worlds)
            walked = np.minimum(ok[:, 0::2].mean(1), ok[:, 1::2].mean(1)) if plan.apart \
                else ok.mean(1)
            # each candidate's mean over its worlds (finite, or NaN without a human gait)
            hl = np.asarray(pb.context.human_likeness(np, jax.tree_util.tree_map(
                lambda a: np.asarray(a)[: n * worlds], st)), np.float64).reshape(n, worlds).mean(1)
            i = int(np.argmax(walked))  # the first of the best, in the order above
            if self.by_human and walked[i] >= self.share:  # the most human of those that pass
                i = int(np.argmax(np.where(walked >= self.share, hl, -np.inf)))
            likeness.append(float(hl[i]))
            shares.append(float(walked[i]))
            winners.append(Xc[i])
            rescore = getattr(m.algo, "rescore_rows", None)
            below = self.rescore_below
            if below is not None and walked[i] < below and rescore is not None:
                e, names = pb.episode, list(m.cfg.objectives)
                # the candidates' episode stats [n, worlds], as a generation's are split
                per = jax.tree_util.tree_map(
                    lambda a: jnp.asarray(a)[: n * worlds].reshape(n, worlds), st)
                Fc = objective_matrix(jnp, per, pb.context, names, e.aggregate, e.aggregate_q)
                rows = np.asarray(cand)
                if locate:  # where the candidates are now, if still in the population
                    Xn = np.asarray(s.algo.X)
                    hit = [np.flatnonzero(np.all(Xn == x, axis=1)) for x in Xc]
                    keep = np.array([h.size > 0 for h in hit], bool)
                    rows = np.array([h[0] for h in hit if h.size], np.int64)
                    Fc = Fc[np.flatnonzero(keep)]
                if rows.size:
                    s = s._replace(algo=rescore(s.algo, rows, Fc))
            out.append(s)
        return Verdict(shares, winners, likeness, steps, tuple(out),
                       all(v >= self.share for v in shares))
