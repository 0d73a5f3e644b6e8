"""Physics steps/s of the whole engine vs population size, per backend, the
bare-stepping baseline (no controller) for the overhead ratio, and the time of one
batched physics step (what bounds a GPU generation at small populations).

    python scripts/bench_rollout.py --backend native --pops 64 256 --seconds 2
    python scripts/bench_rollout.py --backend mjx --pops 2048 32768 --timestep 0.01  # GPU

Steps are physics steps actually simulated (pop x control steps x substeps for
MJX; native stops stepping the fallen, so the episode here uses a standing
reference to keep every individual alive). Prints a table, writes JSON.
"""

import argparse
import json
import platform
import time

import jax
import mujoco
import numpy as np

from gaitevo.policy import init_params
from gaitevo.reference.normative import normative_reference
from gaitevo.reference.options import ReferenceOptions
from gaitevo.robot import PhysicsConfig, load_robot
from gaitevo.rollout import EpisodeConfig, make_evaluator, make_problem


def profile(call, physics_steps: int) -> dict:
    """One ``call()`` under JAX's profiler: the device's kernels (on a GPU, every
    stream's, MuJoCo Warp's through its FFI calls too) summed by name, their time and
    launches per batched physics step and their mean length. (The profiler slows the
    launches themselves, so the traced wall time is no measure of idle time: compare the
    kernels' time a step with the unprofiled ms a step.) On a CPU, XLA's ops stand in."""
    import glob
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        with jax.profiler.trace(d):
            call()
        wall = time.perf_counter() - t
        (path,) = glob.glob(f"{d}/**/*.xplane.pb", recursive=True)
        data = jax.profiler.ProfileData.from_file(path)
    planes = [p for p in data.planes if p.name.startswith("/device:GPU")]
    if planes:
        lines = [ln for p in planes for ln in p.lines if ln.name.startswith("Stream")]
    else:  # a CPU: the XLA client's threads
        lines = [ln for p in data.planes if p.name == "/host:CPU" for ln in p.lines
                 if "PjRt" in ln.name]
    by = {}
    for ln in lines:
        for e in ln.events:
            if e.duration_ns <= 0 or e.name.startswith("ThreadpoolListener"):
                continue
            n, t_ns = by.get(e.name, (0, 0.0))
            by[e.name] = (n + 1, t_ns + e.duration_ns)
    total = sum(t for _, t in by.values()) or 1.0
    kernels = sorted(({"name": k, "launches": n, "ms": t / 1e6, "share": t / total}
                      for k, (n, t) in by.items()), key=lambda r: -r["ms"])
    launches = sum(n for n, _ in by.values())
    return {"traced_wall_s": wall, "kernel_s": total / 1e9,
            "launches": launches, "physics_steps": physics_steps,
            "launches_per_physics_step": launches / physics_steps,
            "kernel_ms_per_physics_step": total / 1e6 / physics_steps,
            "mean_kernel_us": total / 1e3 / max(launches, 1),
            "kernels": kernels[:40]}


def warp_graphs() -> list[dict]:
    """MuJoCo Warp's calls and the CUDA graphs Warp holds for each (one per set of buffer
    addresses seen, up to its cache's size: a full cache captures again)."""
    try:
        from mujoco.mjx.warp import ffi as mf
        reg = dict(mf._JAX_CALLABLE_VARIADIC_TUPLE_REGISTRY)
    except (ImportError, AttributeError):
        return []
    return [{"call": getattr(key[0], "__name__", str(key[0])),
             "graphs": len(getattr(c, "captures", ())),
             "cache": getattr(c, "graph_cache_max", None)}
            for key, c in reg.items()]


def print_profile(p: dict, pop: int, ms_per_step: float) -> None:
    print(f"profile at {pop}: kernels {p['kernel_ms_per_physics_step']:.3f} ms of each batched "
          f"physics step's {ms_per_step:.3f} ms, {p['launches_per_physics_step']:.1f} launches "
          f"a step, {p['mean_kernel_us']:.1f} us a launch on average")
    print(f"{'kernel':60s} {'launches':>9s} {'ms':>9s} {'share':>6s}")
    for k in p["kernels"][:20]:
        print(f"{k['name'][:60]:60s} {k['launches']:9d} {k['ms']:9.1f} {100 * k['share']:5.1f}%")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--backend", default="native", choices=["native", "mjx"])
    ap.add_argument("--robot", default="qrio", help="a robot name or MJCF (default: qrio)")
    ap.add_argument("--pops", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--seconds", type=float, default=2.0, help="episode length (s)")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--solver", default="auto", choices=["auto", "newton", "cg"])
    ap.add_argument("--iterations", type=int, default=None,
                    help="solver iterations (default: gaitevo's physics default)")
    ap.add_argument("--ls-iterations", type=int, default=None)
    ap.add_argument("--timestep", type=float, default=None, help="physics step, s (default: MJCF)")
    ap.add_argument("--impl", default="jax", choices=["jax", "warp"], help="MJX implementation")
    ap.add_argument("--no-bare", action="store_true", help="skip the bare-stepping baseline")
    ap.add_argument("--no-preload", action="store_true",
                    help="MuJoCo Warp: compile its modules as the first step reaches each")
    ap.add_argument("--fused", action="store_true",
                    help="MuJoCo Warp: one call a control step (the default: one a physics step)")
    ap.add_argument("--no-joint-limits", action="store_true",
                    help="disable joint-limit constraints (targets stay clipped to the range)")
    ap.add_argument("--profile", action="store_true",
                    help="trace one evaluation at the first population (JAX's profiler; on a GPU "
                         "its kernels through CUPTI): time per kernel, kernel time and launches "
                         "per physics step")
    ap.add_argument("--json", default="bench_rollout.json")
    a = ap.parse_args()
    from gaitevo.rollout import mjx_backend
    mjx_backend.FUSE_STEPS = a.fused
    mjx_backend.PRELOAD_WARP = not a.no_preload
    robot = load_robot(a.robot)
    # A very long ramp-in holds the stance pose: nobody falls, so every
    # individual is simulated for the whole episode in both backends.
    ref = normative_reference(robot, ReferenceOptions(ramp_in_s=1e9, duration_s=a.seconds))
    given = {"iterations": a.iterations, "ls_iterations": a.ls_iterations,
             "timestep_s": a.timestep}
    phys = PhysicsConfig(solver=a.solver, impl=a.impl,
                         **{k: v for k, v in given.items() if v is not None})
    pb = make_problem(robot, ref, EpisodeConfig(duration_s=a.seconds), physics=phys,
                      backend=a.backend)
    if a.no_joint_limits:
        pb.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_LIMIT
    rows = []
    for pop in a.pops:
        rng = np.random.default_rng(0)
        P = (init_params(pb.policy, pb.n_obs, rng, sizes=pb.param_sizes)
             + 0.01 * rng.normal(size=(pop, pb.n_params))).astype(np.float32)
        ev = make_evaluator(pb, backend=a.backend)
        t = time.perf_counter()
        ev(P, jax.random.key(0))  # compile / warm up
        first = time.perf_counter() - t
        ev(P, jax.random.key(1))
        engine = ev.steps_per_s
        steps = pop * pb.n_steps * pb.substeps
        if a.no_bare:
            bare = float("nan")
        elif a.backend == "native":
            from gaitevo.rollout.native_backend import NativeRunner
            nr = NativeRunner(pb, pop, a.threads or None)
            t = time.perf_counter()
            nr.bare(pb.n_steps)
            bare = steps / (time.perf_counter() - t)
        else:
            from gaitevo.rollout.mjx_backend import bare_step_batch, qpos0_batch
            fn = jax.jit(bare_step_batch(pb, pop))
            q = jax.numpy.asarray(qpos0_batch(pb, pop))
            jax.block_until_ready(fn(q))
            t = time.perf_counter()
            jax.block_until_ready(fn(q))
            bare = steps / (time.perf_counter() - t)
        if a.profile and not rows:
            prof = profile(lambda: ev(P, jax.random.key(2)), pb.n_steps * pb.substeps)
        rows.append({"backend": a.backend, "pop": pop, "engine_steps_per_s": engine,
                     "bare_steps_per_s": bare, "ratio": engine / bare, "first_call_s": first,
                     "ms_per_batched_step": 1e3 * pop / engine,
                     "ms_per_control_step": 1e3 * pop * pb.substeps / engine,
                     "warp_graphs": warp_graphs() if a.impl == "warp" else []})
    dev = jax.devices()[0]
    meta = {"device": getattr(dev, "device_kind", dev.platform), "platform": platform.processor(),
            "cpus": len(__import__("os").sched_getaffinity(0)), "jax": jax.__version__,
            "episode_s": a.seconds, "substeps": pb.substeps, "solver": int(pb.model.opt.solver),
            "iterations": int(pb.model.opt.iterations), "timestep_s": float(pb.model.opt.timestep),
            "xla_flags": __import__("os").environ.get("XLA_FLAGS", ""),
            "ls_iterations": int(pb.model.opt.ls_iterations),
            "joint_limits": not a.no_joint_limits, "impl": a.impl, "robot": robot.name,
            "fused": a.impl == "warp" and a.fused,
            "preload": a.impl == "warp" and not a.no_preload}
    print(f"solver {meta['solver']} iterations {meta['iterations']} "
          f"ls_iterations {meta['ls_iterations']} on {meta['device']}")
    print(f"{'backend':8s} {'pop':>7s} {'engine steps/s':>15s} {'bare steps/s':>13s} {'ratio':>6s} "
          f"{'ms/step':>8s} {'ms/control step':>16s}")
    for r in rows:
        print(f"{r['backend']:8s} {r['pop']:7d} {r['engine_steps_per_s']:15,.0f} "
              f"{r['bare_steps_per_s']:13,.0f} {r['ratio']:6.2f} {r['ms_per_batched_step']:8.3f} "
              f"{r['ms_per_control_step']:16.3f}")
    for r in rows:
        if r["warp_graphs"]:
            print(f"after {r['pop']}: Warp's graphs " + ", ".join(
                f"{g['call']} {g['graphs']} (cache {g['cache']})" for g in r["warp_graphs"]))
    out = {"meta": meta, "rows": rows}
    if a.profile:
        print_profile(prof, a.pops[0], rows[0]["ms_per_batched_step"])
        out["profile"] = prof
    with open(a.json, "w") as f:
        json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
