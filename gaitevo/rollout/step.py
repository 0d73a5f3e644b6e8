r"""The control step, written once over an array namespace (numpy or jax.numpy).

Both backends run the same episode: :func:`begin`, then :func:`control_step`
until the horizon or the fall, then :func:`finish`. A step reads the
reference at step ``t`` and the sensors of the last accepted state, and

1. observes (:func:`gaitevo.policy.observe`) and adds the world's sensor noise;
2. asks the controller for bounded corrections of the corrected joints and
   clips the targets to the actuators' ranges (with a phase-rate output,
   ``controller.phase_rate``, the reference is read at a running position
   ``s``, linearly between its steps, and ``s`` advances ``1 + r`` steps);
3. applies last step's targets instead where the world delays the action;
4. pushes the torso where a push is under way;
5. hands the targets and the push to the backend's ``physics`` (``substeps``
   physics steps: ``mjx.step`` in a loop, or the native batch);
6. tests for a fall (:func:`gaitevo.rollout.logic.fallen`: low, tilted,
   behind the paced reference, or not finite), adds the step's statistics and
   freezes what fell.

Only *how* the physics is batched belongs to a backend (``jax.vmap`` of a
``lax.while_loop`` over :func:`control_step`, or a Python loop over MuJoCo's
C batch), so a new observation, controller output or perturbation is one
edit here. The functions work on one episode (``jax.vmap`` adds the batch) or
on a batch ``[E, ...]`` alike: every index is on the last axes.

A state whose step is not finite is never accepted: the step's readings are
kept only where the episode was active and the new state finite, so NaN
cannot reach the next observation, the statistics or the final pose.
"""

from __future__ import annotations

import math

from typing import Any, Callable, NamedTuple

import numpy as np

from gaitevo.objectives import EpisodeStats, StepInputs
from gaitevo.objectives.gait import CONTACT_SHARE, GaitStep, heading
from gaitevo.policy import apply as policy_apply
from gaitevo.policy import observe
from gaitevo.policy.symmetry import expand
from gaitevo.rollout.logic import fallen, root_pose, stats_update, stats_zero
from gaitevo.rollout.perturb import Draw, push_force
from gaitevo.rollout.problem import Problem


class Tables(NamedTuple):
    """The episode's per-step tables in the backend's namespace and precision.

    Attributes:
      q_ref: ``[R, nu]`` reference targets, rad. phase: ``[R]`` gait phase
        (``R``: :attr:`Problem.ref_steps`).
      pace_x: ``[T]`` the pace to keep (:attr:`Problem.pace_x`), m.
      lo, hi: ``[nu]`` actuator control ranges, rad.
      q_human: ``[T, nu]`` the human's joint angles at each step's phase, rad
        (None where the reference does not hold the human's gait cycle).
      qpos0: ``[nq]`` the start state (:attr:`Problem.qpos0`).
      ramp: ``[]`` the reference's ramp-in, control steps (:attr:`Problem.ramp_steps`).
      stride: ``[]`` the reference's stride, control steps (the heading's window,
        :func:`gaitevo.objectives.gait.heading`).

    A problem of several references (:func:`~gaitevo.rollout.problem.stack_problems`)
    has one of each per member in front (``q_ref[M, R, nu]``, ..., ``ramp[M]``; ``lo``
    and ``hi`` the robot's): :func:`at` reads an episode's row of its member's.
    """

    q_ref: Any
    phase: Any
    pace_x: Any
    lo: Any
    hi: Any
    q_human: Any = None
    qpos0: Any = None
    ramp: Any = None
    stride: Any = None


def stride_steps(pb: Problem) -> int:
    """The reference's stride, whole control steps (at least 1; the episode's
    length where the reference has no gait phase)."""
    s = pb.reference.stride_s / pb.dt
    return int(min(max(round(s), 1), pb.n_steps)) if math.isfinite(s) else pb.n_steps


def tables(xp, pb: Problem, dtype=None) -> Tables:
    """:class:`Tables` of ``pb`` as ``xp`` arrays (``dtype``: the backend's float);
    stacked per member for a problem of several references."""
    def arr(a):
        return xp.asarray(np.asarray(a), dtype=dtype)

    def host(p):
        ref = p.reference.arrays
        human = p.reference.human_at(ref.phase[: p.n_steps]) \
            if p.reference.human_cycle is not None else None
        return (ref.q[: p.ref_steps], ref.phase[: p.ref_steps], p.pace_x, human, p.qpos0)
    if not pb.members:
        q, ph, pace, human, qpos0 = host(pb)
        return Tables(arr(q), arr(ph), arr(pace), arr(pb.ctrl_lo), arr(pb.ctrl_hi),
                      None if human is None else arr(human), arr(qpos0),
                      xp.asarray(pb.ramp_steps, xp.int32), xp.asarray(stride_steps(pb), xp.int32))
    cols = list(zip(*(host(p) for p in pb.members)))
    q, ph, pace, human, qpos0 = (None if c[0] is None else arr(np.stack(c)) for c in cols)
    return Tables(q, ph, pace, arr(pb.ctrl_lo), arr(pb.ctrl_hi), human, qpos0,
                  xp.asarray([p.ramp_steps for p in pb.members], xp.int32),
                  xp.asarray([stride_steps(p) for p in pb.members], xp.int32))


def at(a, member, t):
    """Row ``t`` of table ``a`` (``[..., ·]`` indexed on its first axis), of episode
    ``member``'s member where the tables are stacked (``member`` not None)."""
    return a[t] if member is None else a[member, t]


def first(a, member):
    """A per-member entry of the tables (``qpos0``, ``ramp``): the member's, or the one."""
    return a if member is None else a[member]


class Reading(NamedTuple):
    """What the episode reads of the simulation after a control step
    (``[..., ·]``): the state, the sensors, the torso's height (m) and the
    z component of its up axis, the actuator forces (N·m), the feet's
    positions (``[..., 2, 3]``, m) and the torso frame's last row
    (``[..., 3]``: its roll and pitch)."""

    qpos: Any
    qvel: Any
    sensordata: Any
    torso_z: Any
    up_z: Any
    actuator_force: Any
    feet: Any
    torso_row: Any


class Carry(NamedTuple):
    """An episode between control steps.

    Attributes:
      t: the next control step. sim: the backend's own simulation state (MJX:
        its integration state; native: ``None``, the batch holds it).
      qpos, sensordata: of the last accepted state (what the next step observes).
      prev: last step's clipped targets (a delayed action applies them).
      alive: not fallen. alive_steps: steps completed standing.
      sums: the per-step statistics (:data:`gaitevo.objectives.STEP_STATS`).
      z0, x0, y0: the torso's start height and the root's start position, m.
      s: the reference position (control steps) with a phase-rate output, else None.
      stride: the share of the reference's stride these episodes walk
        (:func:`stride_share`), or None: all of it.
      member: each episode's member of stacked tables (:class:`Tables`), or None.
    """

    t: Any
    sim: Any
    qpos: Any
    sensordata: Any
    prev: Any
    alive: Any
    alive_steps: Any
    sums: dict
    z0: Any
    x0: Any
    y0: Any
    s: Any = None
    stride: Any = None
    member: Any = None


def _where(xp, cond, new, old):
    """``new`` where ``cond`` (one flag per episode), else ``old``, for any pytree."""
    if new is None:
        return None
    if isinstance(new, dict):
        return {k: _where(xp, cond, new[k], old[k]) for k in new}
    if isinstance(new, tuple):
        return type(new)(*(_where(xp, cond, n, o) for n, o in zip(new, old)))
    c = cond.reshape(cond.shape + (1,) * (new.ndim - cond.ndim))
    return xp.where(c, new, old)


def add_at(xp, a, idx, v):
    """``a`` with ``v`` added at ``a[..., idx]`` (a new array in either namespace)."""
    if xp is np:
        out = np.array(a, copy=True)
        out[..., idx] += v
        return out
    return a.at[..., idx].add(v)


#: The model fields a world randomises (:func:`scaled_model_fields`).
MODEL_FIELDS = ("geom_friction", "body_mass", "body_inertia", "body_ipos", "actuator_gainprm",
                "actuator_biasprm", "actuator_forcerange")


def scaled_model_fields(xp, fields: dict, dr: Draw) -> dict:
    """The world's friction, link masses, inertias, centres of mass and motor
    strengths applied to model ``fields`` (``geom_friction``, ``body_mass``,
    ``body_inertia``, ``body_ipos``, ``actuator_gainprm``, ``actuator_biasprm``,
    ``actuator_forcerange``, each ``[..., ·]`` with the draw's batch in front).
    A position actuator's gain and its bias ``-kp q`` scale together."""
    f, kp = fields, dr.kp
    fr = xp.asarray(dr.friction)[..., None]
    gain = f["actuator_gainprm"]
    bias = f["actuator_biasprm"]
    return {
        "geom_friction": _set_col(xp, f["geom_friction"], 0, f["geom_friction"][..., 0] * fr),
        "body_mass": f["body_mass"] * dr.mass,
        "body_inertia": f["body_inertia"] * dr.mass[..., None],
        "body_ipos": f["body_ipos"] + dr.com,
        "actuator_gainprm": _set_col(xp, gain, 0, gain[..., 0] * kp),
        "actuator_biasprm": _set_col(xp, bias, 1, bias[..., 1] * kp),
        "actuator_forcerange": f["actuator_forcerange"] * kp[..., None],
    }


def _set_col(xp, a, j: int, v):
    if xp is np:
        out = np.array(np.broadcast_to(a, np.broadcast_shapes(a.shape, v.shape + a.shape[-1:])))
        out[..., j] = v
        return out
    return a.at[..., j].set(v)


def stride_share(xp, pb: Problem, horizon):
    """The share of the reference's stride an episode of ``horizon`` control steps
    walks under :attr:`Problem.stride_ramp` ``(s0, h0)``: ``s0`` at ``h0``, growing
    linearly to 1 at the full episode (as the curriculum's perturbations grow), so
    the walker check, the evaluations and every table, at full length, walk the
    whole stride. The reference's targets are then
    ``q[0] + share * (q[t] - q[0])`` (its first pose is the stance it walks out of:
    the excursions of every joint scaled, as ``reference.amplitude`` scales them)
    and its pace ``share`` of its own."""
    s0, h0 = pb.stride_ramp
    span = max(pb.n_steps - h0, 1)
    g = xp.clip((xp.asarray(horizon, xp.float32) - h0) / span, 0.0, 1.0)
    return s0 + (1.0 - s0) * g


def weights(xp, pb: Problem, params):
    """The network's weights of the searched ``params`` (float32, ``[..., n_params]``):
    themselves, or a symmetric controller's expanded
    (:func:`gaitevo.policy.symmetry.expand`); once an episode, before its first step."""
    return expand(xp, pb.expansion, params)


def begin(xp, pb: Problem, T: Tables, read: Reading, sim=None, batch=(),
          horizon=None, member=None) -> Carry:
    """The carry of episodes whose start state was just computed (``read``);
    ``horizon`` (``[...]``, control steps) sets their stride (:func:`stride_share`);
    ``member`` (``[...]``): each episode's member of stacked tables (None: one
    reference's)."""
    L = pb.layout
    x0, y0, _ = root_pose(xp, read.qpos, L.root_qpos)
    stride = None
    if pb.stride_ramp:
        h = pb.n_steps if horizon is None else horizon
        stride = xp.broadcast_to(stride_share(xp, pb, h), batch).astype(x0.dtype)
    q0 = at(T.q_ref, member, 0)
    return Carry(t=0, sim=sim, qpos=read.qpos, sensordata=read.sensordata, stride=stride,
                 member=member, prev=xp.broadcast_to(q0, batch + T.q_ref.shape[-1:]),
                 alive=xp.ones(batch, bool), alive_steps=xp.zeros(batch, xp.int32),
                 sums=stats_zero(xp, batch), z0=read.torso_z, x0=x0, y0=y0,
                 s=xp.zeros(batch, x0.dtype) if pb.policy.phase_rate > 0 else None)


def reference_at(xp, T: Tables, s, member=None):
    """The reference's targets ``[..., nu]`` and gait phase ``[...]`` at running
    position ``s`` (control steps, ``[...]``), linearly between steps (the phase
    forward, across its wrap), held at the last step past the end."""
    i = xp.clip(xp.floor(s).astype(xp.int32), 0, T.q_ref.shape[-2] - 2)
    f = xp.clip(s - i, 0.0, 1.0)
    q = at(T.q_ref, member, i) * (1 - f[..., None]) + at(T.q_ref, member, i + 1) * f[..., None]
    p0, p1 = at(T.phase, member, i), at(T.phase, member, i + 1)
    return q, p0 + f * ((p1 - p0) % 1.0)


def control_step(xp, pb: Problem, T: Tables, params, c: Carry, dr: Draw, horizon,
                 noise, physics: Callable) -> Carry:
    """One control step of every episode (module docstring).

    Args:
      params: ``[..., n_weights]`` the controllers' network weights (:func:`weights`).
      dr: the episodes' worlds (delay flags, pushes). horizon: ``[...]`` steps.
      noise: ``[..., n_obs]`` this step's scaled sensor noise, or ``None``.
      physics: ``physics(sim, targets, push_xy, active) -> (sim, Reading)``:
        the backend's ``substeps`` physics steps of the active episodes with
        those actuator targets and that horizontal push on the torso (N).
    """
    L, cfg, pcfg, t = pb.layout, pb.episode, pb.episode.perturb, c.t
    cj, qj, vj = pb.corrected, L.qpos_joint, L.qvel_joint
    active = c.alive & (t < horizon)
    rate = pb.policy.phase_rate > 0
    m = c.member
    q_ref, phase = reference_at(xp, T, c.s, m) if rate else (at(T.q_ref, m, t),
                                                             at(T.phase, m, t))
    pace = at(T.pace_x, m, t)
    if c.stride is not None:
        q0 = at(T.q_ref, m, 0)
        q_ref = q0 + c.stride[..., None] * (q_ref - q0)
        pace = pace * c.stride
    err = (q_ref - c.qpos[..., qj])[..., cj] if pb.policy.joint_errors else None
    sd = c.sensordata
    obs = observe(xp, sd[..., L.quat], sd[..., L.gyro], sd[..., L.touch], L.weight_n,
                  phase, err, pb.policy.heading,
                  sd[..., L.vel] if pb.policy.velocity else None, pb.policy.phase_velocity)
    if noise is not None:
        obs = obs + noise
    out = policy_apply(xp, pb.policy, params, obs)  # corrections [, phase rate]
    delta = out[..., :len(cj)] if rate else out
    ctrl = xp.clip(add_at(xp, xp.broadcast_to(q_ref, c.prev.shape), cj, delta), T.lo, T.hi)
    applied = xp.where(xp.asarray(dr.delay)[..., None], c.prev, ctrl) if pcfg.delay_p > 0 \
        else ctrl
    push = push_force(xp, t * pb.dt, dr.push_t0, dr.push_f, pcfg.push_s) if pcfg.pushes \
        else None
    sim, r = physics(c.sim, applied, push, active)
    finite = xp.all(xp.isfinite(r.qpos), axis=-1) & xp.all(xp.isfinite(r.qvel), axis=-1)
    x, y, yaw = root_pose(xp, r.qpos, L.root_qpos)
    fell = fallen(xp, r.torso_z, c.z0, r.up_z, finite, cfg.fall, pace - (x - c.x0),
                  y - c.y0, yaw)
    q_human = None if T.q_human is None else at(T.q_human, m, t)
    sums = stats_update(xp, c.sums, active,
                        StepInputs(out, q_ref, r.qpos[..., qj], r.actuator_force,
                                   r.qvel[..., vj], pb.dt, q_human,
                                   gait_step(xp, pb, t, r, c.qpos, yaw, q_human,
                                             first(T.ramp, m),
                                             t >= horizon - first(T.stride, m))))
    keep = active & finite
    alive = c.alive & ~(fell & active)
    return c._replace(t=t + 1, sim=_where(xp, keep, sim, c.sim),
                      qpos=_where(xp, keep, r.qpos, c.qpos),
                      sensordata=_where(xp, keep, r.sensordata, c.sensordata),
                      prev=ctrl, alive=alive, s=c.s + 1 + out[..., -1] if rate else None,
                      alive_steps=c.alive_steps + (active & alive).astype(c.alive_steps.dtype),
                      sums=sums)


def gait_step(xp, pb: Problem, t, r: Reading, qpos_before, yaw, q_human,
              ramp=None, last=None) -> GaitStep:
    """The gait's inputs of control step ``t`` (:mod:`gaitevo.objectives.gait`):
    feet on the ground where their touch sensors bear ``CONTACT_SHARE`` of the
    weight; the ramp-in's steps (``ramp``, default the problem's) left out;
    ``last``: where ``t`` is in the episode's last stride."""
    L = pb.layout
    ramp = pb.ramp_steps if ramp is None else ramp
    on = xp.where(t >= ramp, 1.0, 0.0) * xp.ones_like(r.torso_z)
    contact = (r.sensordata[..., L.touch] > CONTACT_SHARE * L.weight_n).astype(r.torso_z.dtype)
    row = r.torso_row
    rp = xp.stack([xp.arcsin(xp.clip(row[..., 1], -1, 1)),
                   -xp.arcsin(xp.clip(row[..., 0], -1, 1))], axis=-1)
    dx = r.qpos[..., L.root_qpos] - qpos_before[..., L.root_qpos]
    jsq = None
    if q_human is not None and len(pb.gait_joints):
        g = pb.gait_joints
        jsq = xp.mean((q_human[..., g] - r.qpos[..., L.qpos_joint[g]]) ** 2, axis=-1)
    last = None if last is None else xp.where(last, 1.0, 0.0) * xp.ones_like(r.torso_z)
    return GaitStep(on, contact, r.feet, yaw, rp, dx, jsq, last)


def finish(xp, pb: Problem, c: Carry) -> EpisodeStats:
    """The episodes' statistics from their last carry (non-finite values as 0)."""
    x, y, yaw = root_pose(xp, c.qpos, pb.layout.root_qpos)

    def clean(v):
        return xp.where(xp.isfinite(v), v, 0.0)

    dtype = xp.zeros(()).dtype  # the namespace's default float
    return EpisodeStats(alive_steps=c.alive_steps.astype(dtype),
                        fell=(~c.alive).astype(dtype), distance_m=clean(x - c.x0),
                        lateral_m=clean(y - c.y0),
                        heading_rad=clean(heading(xp, c.sums, yaw)), sums=c.sums)
