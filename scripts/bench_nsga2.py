"""NSGA-II survival time (rank + crowding + select N of 2N) vs 2N, JAX on the
default device against moocore + numpy on the CPU, same arrays.

    python scripts/bench_nsga2.py --sizes 2048 8192 32768 65536 --json bench_nsga2.json

Objectives: two (or --objectives 3), uniform random in [0, 1] (many fronts:
about 2 sqrt(2N) for two objectives). Times are medians of --repeats runs
after a warm-up (compile).
"""

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

from gaitevo.evo import crowding_distance, non_dominated_rank, rank_2d, survive
from gaitevo.evo import ranking
from gaitevo.evo.ranking import kernel_ranking_available


def crowding_np(F, rank):
    N, M = F.shape
    d = np.zeros(N)
    for m in range(M):
        order = np.lexsort((F[:, m], rank))
        r, f = rank[order], F[order, m]
        first = np.r_[True, r[1:] != r[:-1]]
        last = np.r_[r[1:] != r[:-1], True]
        lo = np.full(N, np.inf)
        hi = np.full(N, -np.inf)
        np.minimum.at(lo, r, f)
        np.maximum.at(hi, r, f)
        span = (hi - lo)[r]
        gap = np.zeros(N)
        inner = ~(first | last)
        gap[inner] = (f[2:][inner[1:-1]] - f[:-2][inner[1:-1]]) / np.where(span[inner] > 0,
                                                                             span[inner], 1)
        gap[first | last] = np.inf
        d[order] += gap
    return d


def survive_moocore(F, n):
    import moocore
    rank = np.asarray(moocore.pareto_rank(F))  # 0 = first front
    cd = crowding_np(F, rank)
    return np.lexsort((-cd, rank))[:n]


def timeit(fn, repeats):
    fn()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def kernel_profile(fn, calls: int, log_dir: str):
    """Device-side time of ``fn()`` by kernel, from a jax.profiler trace of
    ``calls`` calls: ``[(name, us_per_call, launches_per_call)]``, largest
    first. Off a GPU the trace holds host ops only."""
    import collections
    import glob
    import gzip
    fn()
    with jax.profiler.trace(log_dir):
        for _ in range(calls):
            fn()
    path = max(glob.glob(f"{log_dir}/plugins/profile/*/*.trace.json.gz"), key=os.path.getmtime)
    with gzip.open(path) as f:
        trace = json.load(f)
    gpu = {e["pid"] for e in trace["traceEvents"] if e.get("ph") == "M"
           and e.get("name") == "process_name" and "GPU" in str(e.get("args", {}).get("name"))}
    tot, cnt = collections.Counter(), collections.Counter()
    for e in trace["traceEvents"]:
        if e.get("ph") == "X" and (e["pid"] in gpu or not gpu):
            tot[e["name"][:70]] += e.get("dur", 0) / calls
            cnt[e["name"][:70]] += 1 / calls
    return [(k, tot[k], cnt[k]) for k, _ in tot.most_common()]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[2048, 8192, 32768, 65536])
    ap.add_argument("--objectives", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-moocore", action="store_true")
    ap.add_argument("--parts", action="store_true",
                    help="also time the pieces: rank (stopping at N), crowding, final select "
                         "(the public crowding_distance and jnp.lexsort, i.e. the general path; "
                         "survival's two-objective path shares one sort order instead)")
    ap.add_argument("--unroll", type=int, nargs="+", default=[],
                    help="also time the 2-objective rank (stopping at N, XLA peeling) with these unrolls")
    ap.add_argument("--impls", nargs="+", default=[], choices=["xla", "pallas", "chain"],
                    help="also time survival with each peeling of the 2-objective rank")
    ap.add_argument("--profile", default=None, metavar="DIR",
                    help="also trace survival at the last of --sizes (jax.profiler, into DIR) "
                         "and print its device time by kernel")
    ap.add_argument("--json", default="bench_nsga2.json")
    a = ap.parse_args()
    rows = []
    for n2 in a.sizes:
        F = np.random.default_rng(0).random((n2, a.objectives)).astype(np.float32)
        X = np.zeros((n2, 8), np.float32)
        Fj, Xj = jnp.asarray(F), jnp.asarray(X)
        surv = jax.jit(lambda X, F: survive(X, F, n2 // 2))
        t_jax = timeit(lambda: jax.block_until_ready(surv(Xj, Fj)), a.repeats)
        rank = np.asarray(non_dominated_rank(Fj))
        t_moo = None if a.no_moocore else timeit(lambda: survive_moocore(F.astype(np.float64),
                                                                         n2 // 2), a.repeats)
        if t_moo is not None:  # same selection, same fronts
            import moocore
            assert np.array_equal(rank, np.asarray(moocore.pareto_rank(F.astype(np.float64))))
        row = {"two_n": n2, "fronts": int(rank.max() + 1), "jax_ms": 1e3 * t_jax,
               "moocore_numpy_ms": None if t_moo is None else 1e3 * t_moo,
               "speedup": None if t_moo is None else t_moo / t_jax}
        if a.parts:
            rk = jax.jit(lambda F: non_dominated_rank(F, stop_count=n2 // 2))
            r_stop = rk(Fj)
            cd = jax.jit(crowding_distance)
            c = cd(Fj, r_stop)
            sel = jax.jit(lambda c, r: jnp.lexsort((-c, r))[: n2 // 2])
            row["rank_ms"] = 1e3 * timeit(lambda: jax.block_until_ready(rk(Fj)), a.repeats)
            row["crowding_ms"] = 1e3 * timeit(lambda: jax.block_until_ready(cd(Fj, r_stop)),
                                              a.repeats)
            row["select_ms"] = 1e3 * timeit(lambda: jax.block_until_ready(sel(c, r_stop)),
                                            a.repeats)
        for u in a.unroll:
            ru = jax.jit(lambda F, u=u: rank_2d(F, stop_count=n2 // 2, unroll=u, impl="xla"))
            row[f"rank_unroll{u}_ms"] = 1e3 * timeit(lambda: jax.block_until_ready(ru(Fj)),
                                                     a.repeats)
        want = [np.asarray(x) for x in surv(Xj, Fj)[1:]]  # survivors' F, rank, crowding
        if a.impls and a.objectives == 2:  # survival's own pieces: sort, peel (per impl)
            Fc = ranking._clean(Fj)
            pi = jax.jit(ranking.peel_inputs)
            row["peel_inputs_ms"] = 1e3 * timeit(lambda: jax.block_until_ready(pi(Fc)), a.repeats)
            _, _, v, size = pi(Fc)
            for impl in a.impls:
                if impl != "xla" and jax.default_backend() != "gpu":
                    continue  # interpreted kernels: no time worth printing
                try:
                    pk = jax.jit(lambda v, s, impl=impl: ranking.peel(v, s, n2 // 2, impl))
                    row[f"peel_{impl}_ms"] = 1e3 * timeit(
                        lambda: jax.block_until_ready(pk(v, size)), a.repeats)
                except Exception as e:  # noqa: BLE001 - a kernel that fails to build: say so
                    print(f"peel {impl} failed: {type(e).__name__}: {str(e)[:300]}")
                    row[f"peel_{impl}_ms"] = float("nan")
        for impl in a.impls:
            si = jax.jit(lambda X, F, impl=impl: survive(X, F, n2 // 2, impl=impl))
            try:
                got = [np.asarray(x) for x in si(Xj, Fj)[1:]]
            except Exception as e:  # noqa: BLE001
                print(f"survive {impl} failed: {type(e).__name__}: {str(e)[:300]}")
                row[f"survive_{impl}_same"], row[f"survive_{impl}_ms"] = False, float("nan")
                continue
            row[f"survive_{impl}_same"] = all(np.array_equal(x, y) for x, y in zip(got, want))
            row[f"survive_{impl}_ms"] = 1e3 * timeit(lambda: jax.block_until_ready(si(Xj, Fj)),
                                                     a.repeats)
        rows.append(row)
    if a.profile:
        prof = kernel_profile(lambda: jax.block_until_ready(surv(Xj, Fj)), 10, a.profile)
        print(f"survival of {n2} by kernel, device us per call (sum {sum(p[1] for p in prof):.0f}):")
        for name, us, n in prof[:40]:
            print(f"  {us:9.1f} us  x{n:5.1f}  {name}")
        rows[-1]["profile"] = prof[:60]
    dev = jax.devices()[0]
    meta = {"device": getattr(dev, "device_kind", dev.platform), "cpus": len(os.sched_getaffinity(0)),
            "cpu": platform.processor(), "jax": jax.__version__, "objectives": a.objectives,
            "xla_flags": os.environ.get("XLA_FLAGS", ""),
            "kernel_ranking": {k: kernel_ranking_available(k) for k in ("pallas", "chain")},
            "kernel_ranking_errors": dict(ranking.kernel_ranking_errors)}
    print(f"device: {meta['device']}, {meta['cpus']} CPUs, ranking kernels: "
          + ", ".join(f"{k} {ok} {meta['kernel_ranking_errors'].get(k) or ''}"
                      for k, ok in meta["kernel_ranking"].items()))
    print(f"{'2N':>7s} {'fronts':>7s} {'JAX ms':>9s} {'moocore+numpy ms':>17s} {'speedup':>8s}")
    for r in rows:
        moo = "-" if r["moocore_numpy_ms"] is None else f"{r['moocore_numpy_ms']:.1f}"
        sp = "-" if r["speedup"] is None else f"{r['speedup']:.1f}x"
        print(f"{r['two_n']:7d} {r['fronts']:7d} {r['jax_ms']:9.2f} {moo:>17s} {sp:>8s}")
    extra = [k for k in rows[0] if k.endswith("_ms") and k not in ("jax_ms", "moocore_numpy_ms")]
    if extra:
        print("pieces (ms): " + " ".join(f"{k[:-3]:>14s}" for k in extra))
        for r in rows:
            print(f"{r['two_n']:12d} " + " ".join(f"{r[k]:14.3f}" for k in extra))
    same = {k: [r[k] for r in rows] for k in rows[0] if k.endswith("_same")}
    if same:
        print("same survivors as the default: " + ", ".join(f"{k[8:-5]} {v}" for k, v in same.items()))
    with open(a.json, "w") as f:
        json.dump({"meta": meta, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
