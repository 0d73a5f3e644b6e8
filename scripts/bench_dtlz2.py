"""NSGA-II on DTLZ2 (3 objectives) at large populations: how close the final
population's hypervolume comes to the true front's, and how long the run takes.

    python scripts/bench_dtlz2.py --pops 1000 8192 32768 --generations 300 --json dtlz2.json

A 3-objective front is a surface: N points leave a staircase whose gap to the
true hypervolume shrinks only like N^-1/2 (the Das-Dennis column: N points
spread evenly on the front, about the best N points can do). So the 1 % ask of
issue 4 needs thousands of points, a GPU's work; tests/test_evo.py runs the
same problem at population 100 as a regression floor.

Each run is one jitted ``lax.scan`` of G generations; the hypervolume is exact
(moocore, float64), against the reference point (1.1, 1.1, 1.1); the true
front's is 1.1^3 - pi/6 (the cube minus the unit sphere's octant).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

from gaitevo.evo.nsga2 import NSGA2, NSGA2Config

REF = np.array([1.1, 1.1, 1.1])
HV_TRUE = 1.1 ** 3 - np.pi / 6


def dtlz2(X):
    """DTLZ2, M = 3, ``X[N, D]`` in [0, 1]: the front is the unit sphere's octant."""
    g = jnp.sum((X[:, 2:] - 0.5) ** 2, axis=1)
    a, b = X[:, 0] * jnp.pi / 2, X[:, 1] * jnp.pi / 2
    return jnp.stack([(1 + g) * jnp.cos(a) * jnp.cos(b), (1 + g) * jnp.cos(a) * jnp.sin(b),
                      (1 + g) * jnp.sin(a)], 1)


def das_dennis(n: int) -> np.ndarray:
    """The smallest simplex-lattice set of at least ``n`` directions, on the sphere."""
    p = 1
    while (p + 1) * (p + 2) // 2 < n:
        p += 1
    W = np.array([(i, j, p - i - j) for i in range(p + 1) for j in range(p + 1 - i)], float) / p
    return W / np.linalg.norm(W, axis=1, keepdims=True)


def main():
    import moocore
    ap = argparse.ArgumentParser()
    ap.add_argument("--pops", type=int, nargs="+", default=[100, 1000, 8192, 32768])
    ap.add_argument("--generations", type=int, default=300)
    ap.add_argument("--dims", type=int, default=12, help="D = M + k - 1 with k = 10 (Deb's DTLZ2)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default="bench_dtlz2.json")
    a = ap.parse_args()
    rows = []
    for N in a.pops:
        algo = NSGA2(NSGA2Config(pop_size=N, n_dims=a.dims, lo=0.0, hi=1.0))
        k0, k1 = jax.random.split(jax.random.key(a.seed))
        X0 = jax.random.uniform(k0, (N, a.dims))
        state = algo.init(X0, dtlz2(X0))
        run = jax.jit(lambda k, s: algo.run(k, s, lambda X, _: dtlz2(X), a.generations))
        t = time.perf_counter()
        compiled = run.lower(k1, state).compile()
        t_compile = time.perf_counter() - t
        t = time.perf_counter()
        out = jax.block_until_ready(compiled(k1, state))
        t_run = time.perf_counter() - t
        F = np.asarray(out.F, np.float64)
        hv = float(moocore.hypervolume(F, ref=REF))
        W = das_dennis(N)
        row = {"pop": N, "generations": a.generations, "dims": a.dims,
               "hv_ratio": hv / HV_TRUE, "first_front": int(np.sum(np.asarray(out.rank) == 0)),
               "das_dennis_n": len(W),
               "das_dennis_ratio": float(moocore.hypervolume(W, ref=REF)) / HV_TRUE,
               "compile_s": t_compile, "run_s": t_run,
               "ms_per_generation": 1e3 * t_run / a.generations}
        rows.append(row)
        print(f"pop {N:6d}: HV {100 * row['hv_ratio']:6.2f} % of the true front's "
              f"(Das-Dennis {row['das_dennis_n']}: {100 * row['das_dennis_ratio']:6.2f} %), "
              f"{row['ms_per_generation']:.1f} ms/generation", flush=True)
    dev = jax.devices()[0]
    meta = {"device": getattr(dev, "device_kind", dev.platform), "cpus": len(os.sched_getaffinity(0)),
            "cpu": platform.processor(), "jax": jax.__version__, "ref": REF.tolist()}
    print(f"device: {meta['device']}")
    print(f"{'pop':>7s} {'G':>5s} {'HV / true %':>12s} {'Das-Dennis n':>13s} {'its %':>7s} "
          f"{'ms/gen':>8s} {'compile s':>10s}")
    for r in rows:
        print(f"{r['pop']:7d} {r['generations']:5d} {100 * r['hv_ratio']:12.2f} "
              f"{r['das_dennis_n']:13d} {100 * r['das_dennis_ratio']:7.2f} "
              f"{r['ms_per_generation']:8.1f} {r['compile_s']:10.1f}")
    with open(a.json, "w") as f:
        json.dump({"meta": meta, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
