"""The native backend: the episode of :mod:`gaitevo.rollout.step` on MuJoCo (C).

All episodes are simulations of one ``mujoco.batch.Batch``, stepped on a
thread pool; :func:`gaitevo.rollout.step.control_step` runs batched in numpy
(float64) between control steps, its ``physics`` stepping only the active
simulations (``step(ids=active)``), so a fallen one's state is frozen. The
worlds are the same :func:`gaitevo.rollout.perturb.draw` as MJX's, as numpy
arrays. Randomised model fields are set per simulation with ``Batch.expand``
and, as in MJX, the constants ``mj_setConst`` derives from them (constraint
weights) stay the robot's own.
"""

from __future__ import annotations

import functools
import os

import jax
import jax.numpy as jnp
import mujoco
import mujoco.batch
import numpy as np

from gaitevo.objectives import EpisodeStats
from gaitevo.rollout import perturb as P
from gaitevo.rollout import step as S
from gaitevo.rollout.problem import Problem



def default_threads() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


class NativeRunner:
    """Reusable batch of ``nsim`` simulations for one :class:`Problem`."""

    #: during an ``on_step`` hook: each episode's next reference position (a
    #: phase-rate output's ``Carry.s``), else None
    ref_pos = None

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
        self.tables = S.tables(np, problem, np.float64)
        self.last_steps = 0

    def _randomise(self, dr: P.Draw, n: int):
        if not self.pb.episode.perturb.model_varies:
            return
        b, m = self.batch, self.pb.model
        fields = {k: b.expand(k) for k in S.MODEL_FIELDS}
        for k, v in fields.items():
            v[:] = getattr(m, k)[None]
        scaled = S.scaled_model_fields(np, {k: v[:n] for k, v in fields.items()}, dr)
        for k, v in scaled.items():
            fields[k][:n] = v

    def _read(self, n: int) -> S.Reading:
        torso, feet = self.pb.layout.torso_body, self.pb.layout.feet_body
        return S.Reading(self.qpos[:n], self.qvel[:n], self.sensordata[:n],
                         self.xpos[:n, torso, 2], self.xmat[:n, torso, 8],
                         self.actuator_force[:n], self.xpos[:n][:, feet],
                         self.xmat[:n, torso, 6:9])

    def run(self, params: np.ndarray, draws: P.Draw, horizon: np.ndarray,
            obs_noise: np.ndarray | None = None, on_step=None,
            member: np.ndarray | None = None) -> EpisodeStats:
        """Simulate episodes ``e < n`` of ``params[n, n_params]`` (``n <= nsim``)
        in the worlds ``draws`` (numpy, ``[n, ...]``) for at most ``horizon[n]``
        control steps; ``obs_noise[n, T, n_obs]`` is each step's scaled sensor
        noise; ``member[n]``: each episode's reference of a problem of several
        (else unread). ``on_step(t, runner, alive)``, if given, runs after every
        control step (recording, rendering)."""
        pb, L, T = self.pb, self.pb.layout, self.tables
        n = params.shape[0]
        if pb.expansion is not None:  # a symmetric controller's network, in float32
            params = S.weights(np, pb, np.asarray(params, np.float32))
        params = np.asarray(params, dtype=np.float64)
        horizon = np.minimum(np.asarray(horizon), pb.n_steps)
        b = self.batch
        b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        self._randomise(draws, n)
        m = None
        if pb.members:
            m = np.zeros(n, np.int64) if member is None else np.asarray(member, np.int64)[:n]
        qpos0 = np.broadcast_to(pb.qpos0, (self.nsim, pb.model.nq)).copy()
        self.ctrl[:] = T.q_ref[0] if m is None else T.q_ref[0, 0]  # member 0's (pb's)
        if m is not None:  # each episode its own member's start
            qpos0[:n] = T.qpos0[m]
            self.ctrl[:n] = T.q_ref[m, 0]
        qpos0[:n, L.qpos_joint] += draws.init_dq
        self.qpos[:] = qpos0
        self.qvel[:] = 0
        b.forward()
        steps = 0

        def physics(sim, ctrl, push, active):
            nonlocal steps
            self.ctrl[:n] = ctrl
            if push is not None:
                self.xfrc[:n, L.torso_body, :2] = push
            ids = np.flatnonzero(active)
            b.step(ids=ids, nstep=pb.substeps)
            steps += len(ids)
            return None, self._read(n)

        c = S.begin(np, pb, T, S.Reading(*(np.array(v) for v in self._read(n))), batch=(n,),
                    horizon=horizon, member=m)
        with np.errstate(invalid="ignore", over="ignore"):
            for t in range(int(horizon.max(initial=0))):
                if not np.any(c.alive & (t < horizon)):
                    break
                noise = None if obs_noise is None else obs_noise[:, t]
                c = S.control_step(np, pb, T, params, c, draws, horizon, noise, physics)
                if on_step is not None:
                    self.ref_pos = c.s  # the reference position each episode reads next
                    on_step(t, self, c.alive)
        self.last_steps = steps * pb.substeps
        return S.finish(np, pb, c)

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


@functools.partial(jax.jit, static_argnums=(1, 2))
def _step_noise(k_obs, n_steps: int, n_obs: int):
    """``float[E, n_steps, n_obs]``: :func:`gaitevo.rollout.perturb.obs_noise` of
    every step of ``E`` episodes (before their ``obs_scale``)."""
    t = jnp.arange(n_steps)
    return jax.vmap(lambda k: jax.vmap(lambda tt: P.obs_noise(k, tt, n_obs))(t))(k_obs)


class NativeBackend:
    """Episodes on native MuJoCo: any arrays in, numpy statistics (float64) out.

    The worlds' draws are the jitted :func:`gaitevo.rollout.perturb.draw` of
    the episode keys, or, without any perturbation
    (:func:`gaitevo.rollout.perturb.is_neutral`), the constant ones, with
    nothing to compile. Sensor noise is drawn for every step up front."""

    name = "native"
    compiles_per_shape = False
    multi_process = False  # every process would run the whole batch

    def __init__(self, problem: Problem, microbatch: int | None = None,
                 n_devices: int | None = None):
        self.pb = problem
        self._runner = None
        self.last_physics_steps = 0

    @staticmethod
    def auto_solver() -> str:
        """Newton: MuJoCo's default, and what a GPU run evolves with, so a laptop's
        ``evaluate --native`` re-simulates it with the same solver."""
        return "newton"

    @staticmethod
    def physics_steps(xp, steps_run, substeps: int):
        """Physics steps of a batch whose episodes ran ``steps_run`` control
        steps each: each simulation is stepped until it stops."""
        return xp.sum(steps_run) * substeps

    def episode_bytes(self) -> int:
        """Memory of one simulation (its ``mjData``) and its sensor noise."""
        pb = self.pb
        out = int(mujoco.MjData(pb.model).nbuffer) + 8 * (pb.model.nq + pb.model.nv) * 4
        if pb.episode.perturb.sensor_noise > 0:
            out += 4 * pb.n_steps * pb.n_obs
        return out

    def draws(self, keys, scale) -> P.Draw:
        """:func:`gaitevo.rollout.perturb.draws` of episodes ``keys[E]``."""
        pb = self.pb
        return P.draws(keys, pb.episode.perturb, pb.draw_sizes, scale)

    def host_draws(self, keys, scale) -> P.Draw:
        """The draws of episodes ``keys[E]`` (class docstring)."""
        pb = self.pb
        if P.is_neutral(pb.episode.perturb):
            return P.neutral_draws(pb.episode.perturb, len(keys), *pb.draw_sizes)
        return self.draws(keys, scale)

    def obs_noise(self, draws: P.Draw):
        """``float[E, T, n_obs]`` scaled sensor noise, or None."""
        pb = self.pb
        if pb.episode.perturb.sensor_noise <= 0:
            return None
        return np.asarray(_step_noise(draws.k_obs, pb.n_steps, pb.n_obs)
                          * draws.obs_scale[:, None, None])

    def runner(self, E: int) -> NativeRunner:
        if self._runner is None or self._runner.nsim < E:
            self._runner = NativeRunner(self.pb, E)
        return self._runner

    def episodes(self, X, keys, horizon, scale, member=None, on_step=None) -> EpisodeStats:
        draws = self.host_draws(keys, scale)
        noise = self.obs_noise(draws)
        draws = jax.tree_util.tree_map(np.asarray, draws._replace(k_obs=None))
        X = np.asarray(X)
        runner = self.runner(X.shape[0])
        st = runner.run(X, draws, np.asarray(horizon), noise, on_step=on_step,
                        member=None if member is None else np.asarray(member))
        self.last_physics_steps = runner.last_steps
        return st
