"""The MJX backend: one episode as a pure function, vmapped over episodes.

``episode(params, key, horizon, scale) -> EpisodeStats`` is a loop over
control steps; each step reads the reference at step ``t``, adds the
controller's bounded corrections, takes ``substeps`` ``mjx.step`` calls and
updates the statistics. The episode's world (pushes, noise, randomised
physics) is :func:`gaitevo.rollout.perturb.draw` of ``key``, scaled by
``scale``. A fallen individual's state is frozen (every later step is
discarded), and a step whose state is not finite is never accepted, so NaN
cannot spread.

The loop is a ``lax.while_loop`` that ends when the individual falls or
reaches ``horizon`` (at most the episode's steps). Under ``vmap`` the batch
then stops as soon as every individual has fallen, so a generation costs as
many sequential steps as its longest walker, not the whole episode. Each
individual still stops changing at its fall: ``vmap`` of a while loop keeps a
finished lane's carry unchanged.
"""

from __future__ import annotations

import contextlib
import copy
import io

import jax
import jax.numpy as jnp
import mujoco

with contextlib.redirect_stdout(io.StringIO()):  # it prints "Failed to import warp" without warp
    from mujoco import mjx

from gaitevo.objectives import EpisodeStats, StepInputs
from gaitevo.policy import apply as policy_apply
from gaitevo.policy import observe
from gaitevo.rollout import perturb as P
from gaitevo.rollout.logic import fallen, root_pose, stats_update, stats_zero
from gaitevo.rollout.problem import Problem

# mjx.Data fields that mjx.step reads from one step to the next (MuJoCo's
# integration state); the rest is recomputed from them by the step's forward pass.
STATE_FIELDS = ("time", "qpos", "qvel", "act", "history", "qacc_warmstart", "plugin_state")


def _state(d) -> dict:
    return {k: getattr(d, k) for k in STATE_FIELDS}


def put_model(pb: Problem, device=None):
    """``(mx, d0)``: ``pb.model`` on ``device`` in ``pb.mjx_impl``, and a data
    template of its sizes (every value an episode reads is set from the reference).
    MuJoCo Warp refuses the disabled auto-reset the native backend relies on (it
    would hide a blow-up); neither MJX implementation ever resets, so its copy drops
    the flag, and it builds its data from the host model."""
    m = pb.model
    if pb.mjx_impl == "warp":
        m = copy.copy(m)
        m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    mx = mjx.put_model(m, impl=pb.mjx_impl, device=device)
    d0 = mjx.make_data(m if pb.mjx_impl == "warp" else mx, impl=pb.mjx_impl, device=device)
    return mx, d0


def perturbed_model(mx, dr: P.Draw):
    """``mx`` with one episode's friction, masses, centres of mass and motor gains."""
    kp = dr.kp
    return mx.replace(
        geom_friction=mx.geom_friction.at[:, 0].multiply(dr.friction),
        body_mass=mx.body_mass * dr.mass, body_inertia=mx.body_inertia * dr.mass[:, None],
        body_ipos=mx.body_ipos + dr.com,
        actuator_gainprm=mx.actuator_gainprm.at[:, 0].multiply(kp),
        actuator_biasprm=mx.actuator_biasprm.at[:, 1].multiply(kp),
        actuator_forcerange=mx.actuator_forcerange * kp[:, None])


def make_episode(problem: Problem):
    """``episode(params[n_params], key, horizon, scale) -> EpisodeStats`` (scalars),
    jit/vmap-able; ``horizon`` (int32) caps the control steps, ``scale`` the
    perturbations."""
    pb = problem
    cfg, pcfg = pb.episode, pb.episode.perturb
    L = pb.layout
    # On this process's own device: with several processes, jax.devices()[0]
    # may belong to another one, and a jitted function cannot close over it.
    mx, d0 = put_model(pb, device=jax.local_devices()[0])
    ref = pb.reference.as_jax()
    q_ref, phase = ref.q[: pb.n_steps], ref.phase[: pb.n_steps]
    cj = jnp.asarray(pb.corrected)
    qj, vj = jnp.asarray(L.qpos_joint), jnp.asarray(L.qvel_joint)
    lo, hi = jnp.asarray(pb.ctrl_lo), jnp.asarray(pb.ctrl_hi)
    qpos0 = jnp.asarray(pb.qpos0)  # the default float (x64 or not)
    dt, torso, adr = pb.dt, L.torso_body, L.root_qpos
    pace_x = jnp.asarray(pb.pace_x)
    sizes = (len(L.qpos_joint), pb.model.nbody, pb.model.nu, pb.episode_s)

    def episode(params, key, horizon, scale):
        dr = P.draw(key, pcfg, *sizes, scale=scale)
        model = perturbed_model(mx, dr) if pcfg.model_varies else mx
        d = d0.replace(qpos=qpos0.at[qj].add(dr.init_dq), ctrl=q_ref[0])
        d = mjx.forward(model, d)
        z0 = d.xpos[torso, 2]
        x0, y0, _ = root_pose(jnp, d.qpos, adr)
        horizon = jnp.minimum(horizon, pb.n_steps)

        def step(carry):
            t, state, sensordata, prev, alive, alive_steps, sums = carry
            err = (q_ref[t] - state["qpos"][qj])[cj] if pb.policy.joint_errors else None
            obs = observe(jnp, sensordata[L.quat], sensordata[L.gyro], sensordata[L.touch],
                          L.weight_n, phase[t], err, pb.policy.heading)
            if pcfg.sensor_noise > 0:
                obs = obs + dr.obs_scale * P.obs_noise(dr.k_obs, t, obs.shape[-1])
            delta = policy_apply(jnp, pb.policy, params, obs)
            ctrl = jnp.clip(q_ref[t].at[cj].add(delta), lo, hi)
            applied = jnp.where(dr.delay, prev, ctrl) if pcfg.delay_p > 0 else ctrl
            d1 = d.replace(ctrl=applied, **state)
            if pcfg.pushes:
                fxy = P.push_force(jnp, t * dt, dr.push_t0, dr.push_f, pcfg.push_s)
                d1 = d1.replace(xfrc_applied=d1.xfrc_applied.at[torso, :2].set(fxy))
            d1 = jax.lax.fori_loop(0, pb.substeps, lambda _, dd: mjx.step(model, dd), d1)
            finite = jnp.all(jnp.isfinite(d1.qpos)) & jnp.all(jnp.isfinite(d1.qvel))
            fell = fallen(jnp, d1.xpos[torso, 2], z0, d1.xmat[torso, 2, 2], finite, cfg.fall,
                          pace_x[t] - (d1.qpos[adr] - x0))
            sums = stats_update(jnp, sums, alive, StepInputs(delta, q_ref[t], d1.qpos[qj],
                                                             d1.actuator_force, d1.qvel[vj], dt))
            keep = alive & finite
            state, sensordata = jax.tree_util.tree_map(
                lambda n, o: jnp.where(keep, n, o), (_state(d1), d1.sensordata),
                (state, sensordata))
            alive_next = alive & ~fell
            return t + 1, state, sensordata, ctrl, alive_next, alive_steps + alive_next, sums

        # The loop carries only the simulation state and the sensors (the next
        # observation): every other field of mjx.Data is recomputed by the
        # next mjx.step, so ``d`` serves as the template. A small carry keeps
        # the freeze (and the select vmap adds to a batched while loop) cheap.
        zero = jnp.zeros(())
        init = (jnp.zeros((), jnp.int32), _state(d), d.sensordata, q_ref[0], jnp.array(True),
                jnp.zeros((), jnp.int32), stats_zero(jnp))
        _, state, _, _, alive, alive_steps, sums = jax.lax.while_loop(
            lambda c: (c[0] < horizon) & c[4], step, init)
        x, y, yaw = root_pose(jnp, state["qpos"], adr)

        def clean(v):
            return jnp.where(jnp.isfinite(v), v, 0.0)

        return EpisodeStats(alive_steps=alive_steps.astype(zero.dtype),
                            fell=(~alive).astype(zero.dtype), distance_m=clean(x - x0),
                            lateral_m=clean(y - y0), heading_rad=clean(yaw), sums=sums)

    return episode


def bare_step_batch(problem: Problem):
    """``run(qpos[B, nq]) -> qpos``: bare ``mjx.step`` over a whole episode with the
    reference as open-loop targets and no controller, for the overhead benchmark."""
    pb = problem
    mx, d0 = put_model(pb)
    q_ref = pb.reference.as_jax().q[: pb.n_steps]

    def one(qpos):
        d = mjx.forward(mx, d0.replace(qpos=qpos))

        def step(d, t):
            d = d.replace(ctrl=q_ref[t])
            return jax.lax.fori_loop(0, pb.substeps, lambda _, dd: mjx.step(mx, dd), d), None

        d, _ = jax.lax.scan(step, d, jnp.arange(pb.n_steps))
        return d.qpos

    return jax.vmap(one)


def qpos0_batch(problem: Problem, n: int):
    """``float32[n, nq]``: the start state, for :func:`bare_step_batch`."""
    import numpy as np
    return np.broadcast_to(problem.qpos0.astype(np.float32), (n, problem.model.nq)).copy()
