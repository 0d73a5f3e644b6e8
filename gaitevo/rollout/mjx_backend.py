"""The MJX backend: the episode of :mod:`gaitevo.rollout.step` as a pure
function, vmapped over episodes and split over every local device.

``episode(params, key, horizon, scale) -> EpisodeStats`` is a
``lax.while_loop`` over :func:`gaitevo.rollout.step.control_step`, whose
``physics`` is ``substeps`` ``mjx.step`` calls. The episode's world (pushes,
noise, randomised physics) is :func:`gaitevo.rollout.perturb.draw` of
``key``, scaled by ``scale``.

The loop ends when the individual falls or reaches ``horizon`` (at most the
episode's steps). Under ``vmap`` the batch then stops as soon as every
individual has stopped, so a generation costs as many sequential steps as its
longest walker, not the whole episode; a finished lane's carry stays as it was.

:class:`MjxBackend` runs a batch: each device runs the same jitted
single-device program on its share (padded to a multiple of the device count);
with several processes (``jax.distributed``) each process runs its share on its
own devices and every process gathers all shares.
With ``microbatch`` set, each device runs its share in chunks of that many
episodes, one call of one jitted program a chunk, so a chunk's code, and its
floating-point results, are the same on 1 device and on 8, whatever the batch
(and a new population size compiles nothing new). (An SPMD program over several
devices, ``shard_map`` or ``pmap``, is compiled differently from the 1-device
one, and contact dynamics amplify the last-bit differences.)
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import copy
import functools
import importlib.util
import inspect
import io
import os
import threading

import jax
from jax.experimental import multihost_utils
import jax.numpy as jnp
import mujoco
import numpy as np

with contextlib.redirect_stdout(io.StringIO()):  # it prints "Failed to import warp" without warp
    from mujoco import mjx

from gaitevo.errors import ConfigError
from gaitevo.rollout.backends import pad_batch
from gaitevo.rollout import perturb as P
from gaitevo.rollout import step as S
from gaitevo.rollout.problem import Problem

# mjx.Data fields that mjx.step reads from one step to the next (MuJoCo's
# integration state); the rest is recomputed from them by the step's forward pass.
STATE_FIELDS = ("time", "qpos", "qvel", "act", "history", "qacc_warmstart", "plugin_state")


def _state(d) -> dict:
    return {k: getattr(d, k) for k in STATE_FIELDS}


# Most contact points one geom pair makes (MuJoCo's and MuJoCo Warp's colliders:
# sphere and ellipsoid against a plane 1, capsule 2, box and cylinder 4; 8 for the
# rest, meshes among them).
_POINTS = {mujoco.mjtGeom.mjGEOM_SPHERE: 1, mujoco.mjtGeom.mjGEOM_ELLIPSOID: 1,
           mujoco.mjtGeom.mjGEOM_CAPSULE: 2, mujoco.mjtGeom.mjGEOM_BOX: 4,
           mujoco.mjtGeom.mjGEOM_CYLINDER: 4}


def constraint_rows(m: mujoco.MjModel) -> int:
    """An upper bound on the constraint rows one world of ``m`` can have at once:
    every geom pair that may collide with all its contact points active (each
    ``2 (condim - 1)`` rows with MuJoCo's pyramidal cone, ``condim`` elliptic), one
    row a limited joint or tendon, every dof with friction loss, every equality's
    rows. MuJoCo Warp allocates ``njmax`` rows a world (its default a guess from
    ``nv``, 64 for these robots) and drops the rest with only a printed warning:
    the OP3's feet alone make 64 contact rows and its 20 servos' friction loss 20
    more, so on its default a walking OP3 lost constraints."""
    plane = mujoco.mjtGeom.mjGEOM_PLANE
    body, parent = m.geom_bodyid, m.body_parentid
    weld = m.body_weldid
    filter_parent = not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT

    def rows(condim):
        return 1 if condim == 1 else (2 * (condim - 1) if m.opt.cone == 0 else condim)

    def points(a, b):  # against a plane by the other geom's type, else 8
        ta, tb = int(m.geom_type[a]), int(m.geom_type[b])
        return _POINTS.get(tb if ta == plane else ta, 8) if plane in (ta, tb) else 8

    total = 0
    for a in range(m.ngeom):
        for b in range(a + 1, m.ngeom):
            ba, bb = weld[body[a]], weld[body[b]]
            if ba == bb:
                continue
            if filter_parent and ba and bb and (weld[parent[ba]] == bb or weld[parent[bb]] == ba):
                continue
            if not (m.geom_contype[a] & m.geom_conaffinity[b]
                    or m.geom_contype[b] & m.geom_conaffinity[a]):
                continue
            total += points(a, b) * rows(max(m.geom_condim[a], m.geom_condim[b]))
    for i in range(m.npair):
        a, b = m.pair_geom1[i], m.pair_geom2[i]
        total += points(a, b) * rows(int(m.pair_dim[i]))
    eq_rows = {int(mujoco.mjtEq.mjEQ_CONNECT): 3, int(mujoco.mjtEq.mjEQ_WELD): 6}
    total += sum(eq_rows.get(int(t), 1) for t in m.eq_type)
    total += int(np.sum(m.jnt_limited)) + int(np.sum(m.tendon_limited))
    total += int(np.sum(m.dof_frictionloss > 0)) + int(np.sum(m.tendon_frictionloss > 0))
    return total


#: The modules of MuJoCo Warp a step loads whatever the model (the rest of its
#: kernels are made per model as the first step runs): 29 s of compilation on a
#: CPU one after another, the longest 9 s (smooth).
WARP_STEP_MODULES = ("mujoco.mjx.warp.ffi",) + tuple(
    "mujoco.mjx.third_party.mujoco_warp._src." + n
    for n in ("smooth", "passive", "sensor", "forward", "solver", "support", "constraint"))


#: :func:`put_model` compiles :data:`WARP_STEP_MODULES` at once
#: (``scripts/bench_rollout.py --no-preload`` turns it off to time the difference).
PRELOAD_WARP = True


@functools.cache  # once a device: put_model runs for every batch shape
def preload_warp(device) -> None:
    """Compile (or load from Warp's kernel cache) :data:`WARP_STEP_MODULES` for the JAX
    ``device`` at once, one thread a module, instead of one after another as the
    first step reaches each: on a machine whose kernel cache is empty the first
    step then waits about as long as the longest module takes."""
    import warp as wp
    mods = []
    for name in WARP_STEP_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            continue
        mods.append(wp.get_module(name))
    wp.force_load(device=wp.device_from_jax(device), modules=mods,
                  max_workers=max(1, min(len(mods), os.cpu_count() or 1)))


def put_model(pb: Problem, device=None, worlds: int = 1):
    """``(mx, d0)``: ``pb.model`` on ``device`` in ``pb.mjx_impl``, and a data
    template of its sizes (every value an episode reads is set from the reference).
    MuJoCo Warp refuses the disabled auto-reset the native backend relies on (it
    would hide a blow-up); neither MJX implementation ever resets, so its copy drops
    the flag, and it builds its data from the host model. Its contact buffer is one
    for all the ``worlds`` a vmapped call steps at once (``naconmax``, MJX's own
    default being one world's): sized here at MuJoCo Warp's per-world default times
    ``worlds``, since a world past the buffer's end gets no contacts at all (its
    robot falls through the floor); its constraint rows a world, ``njmax``, are
    :func:`constraint_rows`, since MuJoCo Warp drops the rows past its own default."""
    m = pb.model
    if pb.mjx_impl != "warp":
        mx = mjx.put_model(m, impl="jax", device=device)
        return mx, mjx.make_data(mx, impl="jax", device=device)
    if importlib.util.find_spec("warp") is None:  # MJX would raise a RuntimeError
        raise ConfigError("physics.impl: warp needs warp-lang (pip install 'gaitevo[gpu]')")
    m = copy.copy(m)
    m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    if PRELOAD_WARP:
        preload_warp(device or jax.devices()[0])
    mx = _quiet_iteration_limits(mjx.put_model(m, impl="warp", device=device))
    per_world = mjx.make_data(m, impl="warp", device=device)._impl.naconmax
    njmax = -(-constraint_rows(m) // 16) * 16  # rows a world, a multiple of 16
    return mx, mjx.make_data(m, impl="warp", device=device, naconmax=per_world * worlds,
                             njmax=njmax)


def _quiet_iteration_limits(mx):
    """``mx`` without MuJoCo Warp's printed warnings that a world's solver or line
    search reached its iteration limit. The limits are a budget the recipe sets
    (``physics``), reached by design in hard contacts; printed from the kernels for
    each world and physics step they flooded a run's terminal (300-490 MB of log in
    a 280 s ``gaitevo run gpu`` on one H100). The other overflows (contacts,
    constraint rows: a world past them loses its contacts) still print."""
    from mujoco.mjx.third_party.mujoco_warp import OverflowType
    opt = mx.opt._impl
    mask = int(OverflowType.ITERATIONS | OverflowType.LS_ITERATIONS)
    return mx.replace(opt=mx.opt.replace(_impl=opt.replace(
        warn_overflow=int(opt.warn_overflow) & ~mask)))


#: MuJoCo Warp: a control step's physics steps as one call (:func:`run_substeps`).
#: Off: on one H100 it made a batched physics step slower, 1.26 against 1.10 ms at
#: 2,048 worlds and 2.06 against 1.89 ms at 8,192 (the kernels' time the same, the
#: time between them longer); ``scripts/bench_rollout.py --fused`` times it.
FUSE_STEPS = False
_SHIM_LOCK = threading.Lock()  # devices' threads may trace at once (MjxBackend.episodes)


@functools.cache
def _warp_steps(n: int):
    """``step(m, d)``: ``n`` MuJoCo Warp steps in one call of MJX's own step, whose
    body (the generated ``_step_shim``: point MuJoCo Warp's model and data at the
    call's buffers, then ``mujoco_warp.step``) runs ``n`` times over the same
    buffers, so the ``n`` steps are one CUDA graph: one launch, one set of the
    call's buffer copies, instead of ``n``. The steps are MuJoCo Warp's own: the
    episodes are those of ``n`` calls to the last bit (tests/test_rollout.py).
    ``None`` where this MJX has no such step (then ``fori_loop``)."""
    try:
        from mujoco.mjx.warp import ffi, forward as wf
        shim, impl = wf._step_shim, wf._step_jax_impl
    except (ImportError, AttributeError):
        return None

    def shim_n(*args):
        for _ in range(n):
            shim(*args)

    shim_n.__signature__ = inspect.signature(shim)
    shim_n.__annotations__ = dict(shim.__annotations__)

    def impl_n(m, d):  # MJX's step traced with the n-step body in place of its own
        with _SHIM_LOCK:
            wf._step_shim = shim_n
            try:
                return impl(m, d)
            finally:
                wf._step_shim = shim

    step = jax.custom_batching.custom_vmap(ffi.marshal_jax_warp_callable(impl_n))

    @step.def_vmap
    @ffi.marshal_custom_vmap
    def _(axis_size, is_batched, m, d):
        return step(m, d), is_batched[1]

    return step


def run_substeps(pb: Problem, m, d):
    """``pb.substeps`` physics steps of ``d`` under model ``m``: one MuJoCo Warp call
    (:func:`_warp_steps`) where it can, else a ``fori_loop`` of ``mjx.step``."""
    fused = _warp_steps(pb.substeps) if (pb.mjx_impl == "warp" and FUSE_STEPS
                                         and pb.substeps > 1) else None
    if fused is not None:
        return fused(m, d)
    return jax.lax.fori_loop(0, pb.substeps, lambda _, dd: mjx.step(m, dd), d)


def perturbed_model(mx, dr: P.Draw):
    """``mx`` with one episode's friction, masses, centres of mass and motor gains."""
    fields = {k: getattr(mx, k) for k in S.MODEL_FIELDS}
    return mx.replace(**S.scaled_model_fields(jnp, fields, dr))


def make_episode(problem: Problem, worlds: int = 1):
    """``episode(params[n_params], key, horizon, scale, member) -> EpisodeStats``
    (scalars), jit/vmap-able; ``horizon`` (int32) caps the control steps, ``scale``
    the perturbations, ``member`` (int32) picks the reference of a problem of
    several (:func:`~gaitevo.rollout.problem.stack_problems`; else unread);
    ``worlds``: how many episodes one vmapped call runs (MuJoCo Warp's contact
    buffer, :func:`put_model`; MJX-JAX ignores it)."""
    pb = problem
    pcfg = pb.episode.perturb
    L = pb.layout
    # On this process's own device: with several processes, jax.devices()[0]
    # may belong to another one, and a jitted function cannot close over it.
    mx, d0 = put_model(pb, device=jax.local_devices()[0], worlds=worlds)
    T = S.tables(jnp, pb)  # qpos0 in the default float (x64 or not)
    qj = jnp.asarray(L.qpos_joint)
    torso = L.torso_body

    feet = jnp.asarray(L.feet_body)

    def read(d):
        return S.Reading(d.qpos, d.qvel, d.sensordata, d.xpos[torso, 2], d.xmat[torso, 2, 2],
                         d.actuator_force, d.xpos[feet], d.xmat[torso, 2])

    def episode(params, key, horizon, scale, member=0):
        member = member if pb.members else None
        params = S.weights(jnp, pb, params)
        dr = P.draw(key, pcfg, *pb.draw_sizes, scale=scale)
        model = perturbed_model(mx, dr) if pcfg.model_varies else mx
        d = d0.replace(qpos=S.first(T.qpos0, member).at[qj].add(dr.init_dq),
                       ctrl=S.at(T.q_ref, member, 0))
        d = mjx.forward(model, d)
        horizon = jnp.minimum(horizon, pb.n_steps)

        # The loop carries only the simulation state and what the next step
        # observes: every other field of mjx.Data is recomputed by the next
        # mjx.step, so ``d`` serves as the template. A small carry keeps the
        # freeze (and the select vmap adds to a batched while loop) cheap.
        def physics(state, ctrl, push, active):
            d1 = d.replace(ctrl=ctrl, **state)
            if push is not None:
                d1 = d1.replace(xfrc_applied=d1.xfrc_applied.at[torso, :2].set(push))
            d1 = run_substeps(pb, model, d1)
            return _state(d1), read(d1)

        def step(c):
            noise = (dr.obs_scale * P.obs_noise(dr.k_obs, c.t, pb.n_obs)
                     if pcfg.sensor_noise > 0 else None)
            return S.control_step(jnp, pb, T, params, c, dr, horizon, noise, physics)

        c0 = S.begin(jnp, pb, T, read(d), sim=_state(d), horizon=horizon, member=member)
        c0 = c0._replace(t=jnp.zeros((), jnp.int32))
        c = jax.lax.while_loop(lambda c: (c.t < horizon) & c.alive, step, c0)
        return S.finish(jnp, pb, c)

    return episode


def bare_step_batch(problem: Problem, worlds: int = 1):
    """``run(qpos[worlds, nq]) -> qpos``: bare ``mjx.step`` over a whole episode with
    the reference as open-loop targets and no controller, for the overhead benchmark."""
    pb = problem
    mx, d0 = put_model(pb, worlds=worlds)
    q_ref = pb.reference.as_jax().q[: pb.n_steps]

    def one(qpos):
        d = mjx.forward(mx, d0.replace(qpos=qpos))

        def step(d, t):
            d = d.replace(ctrl=q_ref[t])
            return run_substeps(pb, mx, d), None

        d, _ = jax.lax.scan(step, d, jnp.arange(pb.n_steps))
        return d.qpos

    return jax.vmap(one)


def qpos0_batch(problem: Problem, n: int):
    """``float32[n, nq]``: the start state, for :func:`bare_step_batch`."""
    return np.broadcast_to(problem.qpos0.astype(np.float32), (n, problem.model.nq)).copy()


class MjxBackend:
    """Episodes on MJX (module docstring): device arrays in, device arrays out."""

    name = "mjx"
    #: each new batch shape is a new compiled program; several processes split a batch
    compiles_per_shape = True
    multi_process = True

    def __init__(self, problem: Problem, microbatch: int | None = None,
                 n_devices: int | None = None):
        self.pb, self.microbatch, self.n_devices = problem, microbatch, n_devices
        self._episodes = {}  # worlds of one vmapped call -> episodes (MuJoCo Warp: put_model)
        self._local = jax.jit(self._local_episodes)
        self._episodes_of(1)  # puts the model: outside any trace

    def _episodes_of(self, worlds: int):
        """The vmapped episode for calls of ``worlds`` episodes, built (and its model
        put) on first use; one for every size on MJX-JAX."""
        worlds = worlds if self.pb.mjx_impl == "warp" else 1
        if worlds not in self._episodes:
            self._episodes[worlds] = jax.vmap(make_episode(self.pb, worlds))
        return self._episodes[worlds]

    @property
    def wide_batches_are_cheap(self) -> bool:
        """Whether a batch of thousands of episodes steps in about the time of a
        smaller one (a GPU: latency-bound below thousands), so a smaller batch is
        better padded to a size already compiled than compiled for its own."""
        return any(d.platform == "gpu" for d in self.devices())

    @staticmethod
    def auto_solver() -> str:
        """Newton on a GPU; CG on a CPU, where MJX's Newton can freeze in LAPACK."""
        return "newton" if any(d.platform == "gpu" for d in jax.devices()) else "cg"

    @staticmethod
    def physics_steps(xp, steps_run, substeps: int):
        """Physics steps of a batch whose episodes ran ``steps_run`` control steps
        each: every lane is stepped (a stopped one frozen, but computed) until
        the batch's last one stops."""
        return xp.max(steps_run) * steps_run.size * substeps

    def episode_bytes(self) -> int:
        """Memory of one episode: its ``mjx.Data`` and the loop's temporaries
        (about three copies)."""
        mx = mjx.put_model(self.pb.model)
        shapes = jax.eval_shape(lambda: mjx.make_data(mx))
        return 3 * int(sum(np.prod(x.shape) * x.dtype.itemsize
                           for x in jax.tree_util.tree_leaves(shapes)))

    def devices(self):
        devs = jax.local_devices()
        return devs[: self.n_devices] if self.n_devices else devs

    def _local_episodes(self, X, keys, horizon, scale, member):
        """One chunk, or without ``microbatch`` one device's share (jitted once per
        shape, the same code on every device)."""
        return self._episodes_of(X.shape[0])(X, keys, horizon, scale, member)

    def episodes(self, X, keys, horizon, scale, member=None, on_step=None):
        if on_step is not None:
            raise ValueError("on_step (recording every control step) needs the native backend")
        devs = self.devices()
        # Several processes (jax.distributed): each runs its share of the batch on
        # its own devices, and every process gathers all the shares.
        procs, me = jax.process_count(), jax.process_index()
        E, n = X.shape[0], len(devs)
        unit = procs * n * (self.microbatch or 1)
        pad = -(-E // unit) * unit - E
        X, horizon, scale = jnp.asarray(X), jnp.asarray(horizon), jnp.asarray(scale)
        member = jnp.zeros(E, jnp.int32) if member is None else jnp.asarray(member, jnp.int32)
        X, keys, horizon, scale, member = pad_batch((X, keys, horizon, scale, member), E + pad)
        per = (E + pad) // (procs * n)
        self._episodes_of(self.microbatch or per)  # outside the trace of self._local

        def launch(i):
            sl = slice((me * n + i) * per, (me * n + i + 1) * per)
            share = jax.device_put((X[sl], keys[sl], horizon[sl], scale[sl], member[sl]),
                                   devs[i])
            mb = self.microbatch or per
            parts = [self._local(*(a[j:j + mb] for a in share)) for j in range(0, per, mb)]
            return parts[0] if len(parts) == 1 else \
                jax.tree_util.tree_map(lambda *p: jnp.concatenate(p), *parts)

        # Each device compiles the same program for itself on its first call: in
        # threads, those compiles run side by side; after that, a call only
        # dispatches, and the devices run at once.
        if n == 1:
            outs = [launch(0)]
        else:
            with concurrent.futures.ThreadPoolExecutor(n) as pool:
                outs = list(pool.map(launch, range(n)))
        first = devs[0]
        out = jax.tree_util.tree_map(lambda *a: jnp.concatenate(jax.device_put(a, first)), *outs)
        if procs > 1:  # every process's share, in process order, on this process's device
            out = jax.device_put(multihost_utils.process_allgather(out, tiled=True), first)
        return jax.tree_util.tree_map(lambda v: v[:E], out) if pad else out
