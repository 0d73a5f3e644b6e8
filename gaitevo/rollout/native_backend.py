"""The native backend: the same episode on MuJoCo (C) with ``mujoco.batch.Batch``.

All individuals are simulations of one batch, stepped on a thread pool; the
controller runs batched in numpy between control steps, through the same
:func:`gaitevo.policy.apply`, :func:`gaitevo.policy.observe`,
:func:`gaitevo.rollout.logic.fallen` and
:func:`gaitevo.rollout.logic.stats_update` as the MJX backend. Fallen
individuals are simply no longer stepped (``step(ids=alive)``), so their
state is frozen.
"""

from __future__ import annotations

import os

import mujoco
import mujoco.batch
import numpy as np

from gaitevo.objectives import EpisodeStats
from gaitevo.policy import apply as policy_apply
from gaitevo.policy import observe
from gaitevo.rollout.logic import fallen, push_force, stats_update
from gaitevo.rollout.problem import Problem


def default_threads() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


class NativeRunner:
    """Reusable batch of ``nsim`` simulations for one :class:`Problem`."""

    def __init__(self, problem: Problem, nsim: int, nthread: int | None = None):
        self.pb = problem
        self.nsim = nsim
        self.batch = mujoco.batch.Batch(problem.model, nsim=nsim,
                                        nthread=nthread or default_threads(), persistent=True)
        b = self.batch
        self.qpos, self.qvel, self.ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self.sensordata, self.xpos, self.xmat = b.bind("sensordata"), b.bind("xpos"), b.bind("xmat")
        self.actuator_force = b.bind("actuator_force")
        self.xfrc = b.bind("xfrc_applied") if problem.episode.push_n > 0 else None
        self._expanded = False

    def _randomise(self, rng: np.random.Generator):
        cfg = self.pb.episode
        if not cfg.randomised:
            return
        b, m = self.batch, self.pb.model
        fric = b.expand("geom_friction")
        mass = b.expand("body_mass")
        inertia = b.expand("body_inertia")
        f = rng.uniform(*cfg.friction_range, size=self.nsim)
        s = rng.uniform(*cfg.mass_range, size=self.nsim)
        fric[:] = m.geom_friction[None]
        fric[:, :, 0] *= f[:, None]
        mass[:] = m.body_mass[None] * s[:, None]
        inertia[:] = m.body_inertia[None] * s[:, None, None]
        b.set_const()

    def run(self, params: np.ndarray, seed: int = 0, on_step=None) -> EpisodeStats:
        """Simulate ``params[n, n_params]`` (``n <= nsim``) for one episode.

        ``on_step(t, runner, alive)``, if given, is called after every control
        step (recording, rendering).
        """
        pb, L, cfg = self.pb, self.pb.layout, self.pb.episode
        n = params.shape[0]
        params = np.asarray(params, dtype=np.float64)
        rng = np.random.default_rng(seed)
        b = self.batch
        b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        self._randomise(rng)
        qpos0 = np.broadcast_to(pb.qpos0, (self.nsim, pb.model.nq)).copy()
        if cfg.init_noise_rad > 0:
            qpos0[:, L.qpos_joint] += cfg.init_noise_rad * rng.normal(size=(self.nsim, len(L.qpos_joint)))
        self.qpos[:] = qpos0
        self.qvel[:] = 0
        q_ref = pb.reference.arrays.q.astype(np.float64)
        self.ctrl[:] = q_ref[0]
        b.forward()
        torso = L.torso_body
        z0 = self.xpos[:n, torso, 2].copy()
        x0 = self.qpos[:n, 0].copy()
        x_last = x0.copy()  # root x of the last accepted (alive, finite) state
        phase = pb.reference.arrays.phase
        alive = np.ones(n, bool)
        alive_steps = np.zeros(n)
        st = (np.zeros(n), np.zeros(n), np.zeros(n))
        n_push = int(pb.n_steps * pb.dt / cfg.push_every_s) + 2
        push_dir = rng.uniform(0, 2 * np.pi, size=(n, n_push))
        cj, qj, vj = pb.corrected, L.qpos_joint, L.qvel_joint
        for t in range(pb.n_steps):
            ids = np.flatnonzero(alive)
            if len(ids) == 0:
                break
            sd = self.sensordata[:n]
            err = (q_ref[t] - self.qpos[:n][:, qj])[:, cj] if pb.policy.joint_errors else None
            obs = observe(np, sd[:, L.quat], sd[:, L.gyro], sd[:, L.touch], L.weight_n,
                          np.float64(phase[t]), err)
            if cfg.sensor_noise > 0:
                obs = obs + cfg.sensor_noise * rng.normal(size=obs.shape)
            delta = policy_apply(np, pb.policy, params, obs)
            target = np.repeat(q_ref[t][None], n, axis=0)
            target[:, cj] += delta
            self.ctrl[:n] = np.clip(target, pb.ctrl_lo, pb.ctrl_hi)
            if self.xfrc is not None:
                self.xfrc[:n, torso, :2] = push_force(np, t * pb.dt, push_dir, cfg)
            b.step(ids=ids, nstep=pb.substeps)
            qpos, qvel = self.qpos[:n], self.qvel[:n]
            finite = np.all(np.isfinite(qpos), axis=1) & np.all(np.isfinite(qvel), axis=1)
            with np.errstate(invalid="ignore"):
                fell = fallen(np, self.xpos[:n, torso, 2], z0, self.xmat[:n, torso, 8], finite,
                              cfg.fall, pb.pace_x[t] - (qpos[:, 0] - x0))
            with np.errstate(invalid="ignore", over="ignore"):
                st = stats_update(np, st, alive, delta, q_ref[t], qpos[:, qj],
                                  self.actuator_force[:n], qvel[:, vj], pb.dt)
            x_last = np.where(alive & finite, qpos[:, 0], x_last)
            alive = alive & ~fell
            alive_steps += alive
            if on_step is not None:
                on_step(t, self, alive)
        dist = x_last - x0
        return EpisodeStats(alive_steps=alive_steps, fell=(~alive).astype(float),
                            distance_m=np.where(np.isfinite(dist), dist, 0.0),
                            abs_correction_sum=st[0], energy_j=st[1], sq_tracking_sum=st[2])

    def bare(self, n_steps: int) -> None:
        """Bare ``Batch.step`` over all simulations with open-loop targets (benchmark)."""
        pb = self.pb
        self.batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.qpos[:] = pb.qpos0
        self.batch.forward()
        q_ref = pb.reference.arrays.q
        for t in range(n_steps):
            self.ctrl[:] = q_ref[t]
            self.batch.step(nstep=pb.substeps)
