"""The native backend: the same episode on MuJoCo (C) with ``mujoco.batch.Batch``.

All episodes are simulations of one batch, stepped on a thread pool; the
controller runs batched in numpy between control steps, through the same
:func:`gaitevo.policy.apply`, :func:`gaitevo.policy.observe`,
:func:`gaitevo.rollout.logic.fallen` and
:func:`gaitevo.rollout.logic.stats_update` as the MJX backend, and the same
per-episode :class:`gaitevo.rollout.perturb.Draw` (as numpy arrays). Fallen
individuals are simply no longer stepped (``step(ids=alive)``), so their
state is frozen. Randomised model fields are set per simulation with
``Batch.expand`` and, as in MJX, the constants ``mj_setConst`` derives from
them (constraint weights) stay the robot's own.
"""

from __future__ import annotations

import os

import mujoco
import mujoco.batch
import numpy as np

from gaitevo.objectives import EpisodeStats, StepInputs
from gaitevo.policy import apply as policy_apply
from gaitevo.policy import observe
from gaitevo.rollout.logic import fallen, root_pose, stats_update, stats_zero
from gaitevo.rollout.perturb import Draw, push_force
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
        self.xfrc = b.bind("xfrc_applied") if problem.episode.perturb.pushes else None
        self.last_steps = 0

    def _randomise(self, dr: Draw, n: int):
        if not self.pb.episode.perturb.model_varies:
            return
        b, m = self.batch, self.pb.model
        fields = {k: b.expand(k) for k in ("geom_friction", "body_mass", "body_inertia",
                                           "body_ipos", "actuator_gainprm", "actuator_biasprm",
                                           "actuator_forcerange")}
        for k, v in fields.items():
            v[:] = getattr(m, k)[None]
        kp = np.ones((self.nsim, m.nu))
        kp[:n] = dr.kp
        fields["geom_friction"][:n, :, 0] *= dr.friction[:, None]
        fields["body_mass"][:n] *= dr.mass
        fields["body_inertia"][:n] *= dr.mass[:, :, None]
        fields["body_ipos"][:n] += dr.com
        fields["actuator_gainprm"][:, :, 0] *= kp
        fields["actuator_biasprm"][:, :, 1] *= kp
        fields["actuator_forcerange"][:] *= kp[:, :, None]

    def run(self, params: np.ndarray, draws: Draw, horizon: np.ndarray,
            obs_noise: np.ndarray | None = None, on_step=None) -> EpisodeStats:
        """Simulate episodes ``e < n`` of ``params[n, n_params]`` (``n <= nsim``)
        in the worlds ``draws`` (numpy, ``[n, ...]``) for at most ``horizon[n]``
        control steps; ``obs_noise[n, T, n_obs]`` is each step's scaled sensor
        noise. ``on_step(t, runner, alive)``, if given, runs after every control
        step (recording, rendering)."""
        pb, L, cfg = self.pb, self.pb.layout, self.pb.episode
        n = params.shape[0]
        params = np.asarray(params, dtype=np.float64)
        horizon = np.minimum(np.asarray(horizon), pb.n_steps)
        b = self.batch
        b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        self._randomise(draws, n)
        qpos0 = np.broadcast_to(pb.qpos0, (self.nsim, pb.model.nq)).copy()
        qpos0[:n, L.qpos_joint] += draws.init_dq
        self.qpos[:] = qpos0
        self.qvel[:] = 0
        q_ref = pb.reference.arrays.q.astype(np.float64)
        self.ctrl[:] = q_ref[0]
        b.forward()
        torso, adr = L.torso_body, L.root_qpos
        z0 = self.xpos[:n, torso, 2].copy()
        x0, y0, _ = (np.array(v) for v in root_pose(np, self.qpos[:n], adr))
        last = self.qpos[:n].copy()  # the last accepted (alive, finite) state
        phase = pb.reference.arrays.phase
        alive = np.ones(n, bool)
        alive_steps = np.zeros(n)
        sums = stats_zero(np, n)
        prev = np.repeat(q_ref[0][None], n, axis=0)
        delay = np.asarray(draws.delay, bool)[:, None]
        cj, qj, vj = pb.corrected, L.qpos_joint, L.qvel_joint
        steps = 0
        for t in range(int(horizon.max(initial=0))):
            active = alive & (t < horizon)
            ids = np.flatnonzero(active)
            if len(ids) == 0:
                break
            sd = self.sensordata[:n]
            err = (q_ref[t] - self.qpos[:n][:, qj])[:, cj] if pb.policy.joint_errors else None
            obs = observe(np, sd[:, L.quat], sd[:, L.gyro], sd[:, L.touch], L.weight_n,
                          np.float64(phase[t]), err, pb.policy.heading)
            if obs_noise is not None:
                obs = obs + obs_noise[:, t]
            delta = policy_apply(np, pb.policy, params, obs)
            target = np.repeat(q_ref[t][None], n, axis=0)
            target[:, cj] += delta
            ctrl = np.clip(target, pb.ctrl_lo, pb.ctrl_hi)
            self.ctrl[:n] = np.where(delay, prev, ctrl)
            prev = ctrl
            if self.xfrc is not None:
                self.xfrc[:n, torso, :2] = push_force(np, t * pb.dt, draws.push_t0, draws.push_f,
                                                      cfg.perturb.push_s)
            b.step(ids=ids, nstep=pb.substeps)
            steps += len(ids)
            qpos, qvel = self.qpos[:n], self.qvel[:n]
            finite = np.all(np.isfinite(qpos), axis=1) & np.all(np.isfinite(qvel), axis=1)
            with np.errstate(invalid="ignore"):
                fell = fallen(np, self.xpos[:n, torso, 2], z0, self.xmat[:n, torso, 8], finite,
                              cfg.fall, pb.pace_x[t] - (qpos[:, adr] - x0))
            with np.errstate(invalid="ignore", over="ignore"):
                sums = stats_update(np, sums, active, StepInputs(
                    delta, q_ref[t], qpos[:, qj], self.actuator_force[:n], qvel[:, vj], pb.dt))
            last = np.where((active & finite)[:, None], qpos, last)
            alive = alive & ~(fell & active)
            alive_steps += active & alive
            if on_step is not None:
                on_step(t, self, alive)
        self.last_steps = steps * pb.substeps
        x, y, yaw = root_pose(np, last, adr)

        def clean(v):
            return np.where(np.isfinite(v), v, 0.0)

        return EpisodeStats(alive_steps=alive_steps, fell=(~alive).astype(float),
                            distance_m=clean(x - x0), lateral_m=clean(y - y0),
                            heading_rad=clean(yaw), sums=sums)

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
