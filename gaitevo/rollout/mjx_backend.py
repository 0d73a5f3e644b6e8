"""The MJX backend: one episode as a pure function, vmapped over the population.

``episode(params, key) -> EpisodeStats`` is a loop over control steps; each
step reads the reference at step ``t``, adds the controller's bounded
corrections, takes ``substeps`` ``mjx.step`` calls and updates the statistics.
A fallen individual's state is frozen (every later step is discarded), and a
step whose state is not finite is never accepted, so NaN cannot spread.

The loop is a ``lax.while_loop`` that ends when the individual falls or the
episode ends. Under ``vmap`` the batch then stops as soon as every individual
has fallen, so a generation costs as many sequential steps as its longest
walker, not the whole episode (early generations, where all fall within a few
seconds, run several times faster). Each individual still stops changing at
its fall: ``vmap`` of a while loop keeps a finished lane's carry unchanged.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from gaitevo.objectives import EpisodeStats
from gaitevo.policy import apply as policy_apply
from gaitevo.policy import observe
from gaitevo.rollout.logic import fallen, push_force, stats_update
from gaitevo.rollout.problem import Problem


# mjx.Data fields that mjx.step reads from one step to the next (MuJoCo's
# integration state); the rest is recomputed from them by the step's forward pass.
STATE_FIELDS = ("time", "qpos", "qvel", "act", "history", "qacc_warmstart", "plugin_state")


def _state(d) -> dict:
    return {k: getattr(d, k) for k in STATE_FIELDS}


def make_episode(problem: Problem):
    """``episode(params[n_params], key) -> EpisodeStats`` (scalars), jit/vmap-able."""
    pb = problem
    cfg = pb.episode
    L = pb.layout
    # On this process's own device: with several processes, jax.devices()[0]
    # may belong to another one, and a jitted function cannot close over it.
    mx = mjx.put_model(pb.model, device=jax.local_devices()[0])
    ref = pb.reference.as_jax()
    q_ref, phase = ref.q[: pb.n_steps], ref.phase[: pb.n_steps]
    cj = jnp.asarray(pb.corrected)
    qj, vj = jnp.asarray(L.qpos_joint), jnp.asarray(L.qvel_joint)
    lo, hi = jnp.asarray(pb.ctrl_lo), jnp.asarray(pb.ctrl_hi)
    qpos0 = jnp.asarray(pb.qpos0)  # the default float (x64 or not)
    n_push = int(pb.n_steps * pb.dt / cfg.push_every_s) + 2
    dt = pb.dt
    torso = L.torso_body
    pace_x = jnp.asarray(pb.pace_x)

    def episode(params, key):
        k_init, k_dr, k_push, k_obs = jax.random.split(key, 4)
        model = mx
        if cfg.randomised:
            kf, km = jax.random.split(k_dr)
            f = jax.random.uniform(kf, (), minval=cfg.friction_range[0],
                                   maxval=cfg.friction_range[1])
            m = jax.random.uniform(km, (), minval=cfg.mass_range[0], maxval=cfg.mass_range[1])
            model = mx.replace(geom_friction=mx.geom_friction.at[:, 0].multiply(f),
                               body_mass=mx.body_mass * m, body_inertia=mx.body_inertia * m)
        qpos = qpos0
        if cfg.init_noise_rad > 0:
            qpos = qpos.at[qj].add(cfg.init_noise_rad * jax.random.normal(k_init, qj.shape))
        d = mjx.make_data(model).replace(qpos=qpos, ctrl=q_ref[0])
        d = mjx.forward(model, d)
        z0 = d.xpos[torso, 2]
        x0 = d.qpos[0]
        push_dir = jax.random.uniform(k_push, (n_push,), maxval=2 * jnp.pi)
        zero = jnp.zeros(())

        def step(carry):
            t, state, sensordata, alive, alive_steps, st = carry
            err = (q_ref[t] - state["qpos"][qj])[cj] if pb.policy.joint_errors else None
            obs = observe(jnp, sensordata[L.quat], sensordata[L.gyro], sensordata[L.touch],
                          L.weight_n, phase[t], err)
            if cfg.sensor_noise > 0:
                obs = obs + cfg.sensor_noise * jax.random.normal(jax.random.fold_in(k_obs, t),
                                                                 obs.shape)
            delta = policy_apply(jnp, pb.policy, params, obs)
            ctrl = jnp.clip(q_ref[t].at[cj].add(delta), lo, hi)
            d1 = d.replace(ctrl=ctrl, **state)
            if cfg.push_n > 0:
                fxy = push_force(jnp, t * dt, push_dir, cfg)
                d1 = d1.replace(xfrc_applied=d1.xfrc_applied.at[torso, :2].set(fxy))
            d1 = jax.lax.fori_loop(0, pb.substeps, lambda _, dd: mjx.step(model, dd), d1)
            finite = jnp.all(jnp.isfinite(d1.qpos)) & jnp.all(jnp.isfinite(d1.qvel))
            fell = fallen(jnp, d1.xpos[torso, 2], z0, d1.xmat[torso, 2, 2], finite, cfg.fall,
                          pace_x[t] - (d1.qpos[0] - x0))
            st = stats_update(jnp, st, alive, delta, q_ref[t], d1.qpos[qj], d1.actuator_force,
                              d1.qvel[vj], dt)
            keep = alive & finite
            state, sensordata = jax.tree_util.tree_map(
                lambda n, o: jnp.where(keep, n, o), (_state(d1), d1.sensordata),
                (state, sensordata))
            alive_next = alive & ~fell
            return t + 1, state, sensordata, alive_next, alive_steps + alive_next, st

        # The loop carries only the simulation state and the sensors (the next
        # observation): every other field of mjx.Data is recomputed by the
        # next mjx.step, so ``d`` serves as the template. A small carry keeps
        # the freeze (and the select vmap adds to a batched while loop) cheap.
        init = (jnp.zeros((), jnp.int32), _state(d), d.sensordata, jnp.array(True),
                jnp.zeros((), jnp.int32), (zero, zero, zero))
        _, state, _, alive, alive_steps, st = jax.lax.while_loop(
            lambda c: (c[0] < pb.n_steps) & c[3], step, init)
        dist = state["qpos"][0] - x0
        return EpisodeStats(alive_steps=alive_steps.astype(zero.dtype),
                            fell=(~alive).astype(zero.dtype),
                            distance_m=jnp.where(jnp.isfinite(dist), dist, 0.0),
                            abs_correction_sum=st[0], energy_j=st[1], sq_tracking_sum=st[2])

    return episode


def bare_step_batch(problem: Problem):
    """``run(qpos[B, nq], n_steps) -> qpos`` : bare ``mjx.step`` with the reference
    as open-loop targets and no controller, for the overhead benchmark."""
    pb = problem
    mx = mjx.put_model(pb.model)
    q_ref = pb.reference.as_jax().q[: pb.n_steps]

    def one(qpos):
        d = mjx.forward(mx, mjx.make_data(mx).replace(qpos=qpos))

        def step(d, t):
            d = d.replace(ctrl=q_ref[t])
            return jax.lax.fori_loop(0, pb.substeps, lambda _, dd: mjx.step(mx, dd), d), None

        d, _ = jax.lax.scan(step, d, jnp.arange(pb.n_steps))
        return d.qpos

    return jax.vmap(one)


def qpos0_batch(problem: Problem, n: int) -> np.ndarray:
    return np.broadcast_to(problem.qpos0.astype(np.float32), (n, problem.model.nq)).copy()
