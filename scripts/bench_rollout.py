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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--backend", default="native", choices=["native", "mjx"])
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
    ap.add_argument("--no-joint-limits", action="store_true",
                    help="disable joint-limit constraints (targets stay clipped to the range)")
    ap.add_argument("--json", default="bench_rollout.json")
    a = ap.parse_args()
    robot = load_robot()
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
        P = (init_params(pb.policy, pb.n_obs, rng)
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
        rows.append({"backend": a.backend, "pop": pop, "engine_steps_per_s": engine,
                     "bare_steps_per_s": bare, "ratio": engine / bare, "first_call_s": first,
                     "ms_per_batched_step": 1e3 * pop / engine,
                     "ms_per_control_step": 1e3 * pop * pb.substeps / engine})
    dev = jax.devices()[0]
    meta = {"device": getattr(dev, "device_kind", dev.platform), "platform": platform.processor(),
            "cpus": len(__import__("os").sched_getaffinity(0)), "jax": jax.__version__,
            "episode_s": a.seconds, "substeps": pb.substeps, "solver": int(pb.model.opt.solver),
            "iterations": int(pb.model.opt.iterations), "timestep_s": float(pb.model.opt.timestep),
            "xla_flags": __import__("os").environ.get("XLA_FLAGS", ""),
            "ls_iterations": int(pb.model.opt.ls_iterations),
            "joint_limits": not a.no_joint_limits, "impl": a.impl}
    print(f"solver {meta['solver']} iterations {meta['iterations']} "
          f"ls_iterations {meta['ls_iterations']} on {meta['device']}")
    print(f"{'backend':8s} {'pop':>7s} {'engine steps/s':>15s} {'bare steps/s':>13s} {'ratio':>6s} "
          f"{'ms/step':>8s} {'ms/control step':>16s}")
    for r in rows:
        print(f"{r['backend']:8s} {r['pop']:7d} {r['engine_steps_per_s']:15,.0f} "
              f"{r['bare_steps_per_s']:13,.0f} {r['ratio']:6.2f} {r['ms_per_batched_step']:8.3f} "
              f"{r['ms_per_control_step']:16.3f}")
    with open(a.json, "w") as f:
        json.dump({"meta": meta, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
