"""The 2-objective peel loop alone, XLA's against Pallas/Triton kernel variants
(exploration behind the PALLAS_MAX_N choice in gaitevo/evo/ranking.py).

    python scripts/bench_peel_kernels.py 8192 32768 65536     # on a GPU

Variants: "one program" (the shipped one-program kernel), "chain v3" (the shipped
chained kernel, at several points per program and warp counts; "chain v1" and "chain v2"
in docs/BENCHMARKS.md are _chain_kernel in commits 49e01b5 and cc611cb: pass
--compare PATH with a copy of that version's ranking.py to time its chained kernel
alongside, as "chain vprev"); with --old,
also "nomask" (no separate remaining-mask array) and "2d" ([rows, C] layout,
scan along rows, row carry through a reload), explored in the fourth session. Each is checked against XLA's peeling (ok=...) and
timed (median of 5 after a warm-up). Off a GPU the kernels are interpreted
(correctness only; the times mean nothing).
"""
import functools, sys, time
import numpy as np, jax, jax.numpy as jnp
from jax.experimental import pallas as pl
from gaitevo.evo import ranking as R

INTERP = jax.default_backend() != "gpu"

def k_nomask(v_ref, w_ref, o_ref, *, stop, big):
    v, w = v_ref[...], w_ref[...]
    def body(c):
        rank, k, done = c
        rem = (rank == big) & (w > 0)
        m = jax.lax.cummin(jnp.where(rem, v, big), axis=0)
        front = rem & (m == v)
        return jnp.where(front, k, rank), k + 1, done + jnp.sum(jnp.where(front, w, 0), dtype=jnp.int32)
    rank, k, _ = jax.lax.while_loop(lambda c: c[2] < stop, body, (jnp.full(v.shape, big, jnp.int32), jnp.int32(0), jnp.int32(0)))
    o_ref[...] = jnp.where((rank == big) & (w > 0), k, rank)

def k_2d(v_ref, w_ref, o_ref, s_ref, *, stop, big):
    # v, w: [Rr, C]; scan along rows, row carry via a shifted reload of the row minima.
    v, w = v_ref[...], w_ref[...]
    Rr = v.shape[0]
    ridx = jnp.arange(Rr, dtype=jnp.int32)
    def body(c):
        rank, k, done = c
        rem = (rank == big) & (w > 0)
        x = jnp.where(rem, v, big)
        rowp = jax.lax.cummin(x, axis=1)
        rowmin = jnp.min(x, axis=1)
        incl = jax.lax.cummin(rowmin, axis=0)
        s_ref[...] = incl
        if not INTERP:
            from jax.experimental.pallas import triton as plt
            plt.debug_barrier()
        excl = s_ref[jnp.maximum(ridx - 1, 0)]
        excl = jnp.where(ridx == 0, big, excl)
        if not INTERP:
            plt.debug_barrier()
        m = jnp.minimum(rowp, excl[:, None])
        front = rem & (m == v)
        return jnp.where(front, k, rank), k + 1, done + jnp.sum(jnp.where(front, w, 0), dtype=jnp.int32)
    rank, k, _ = jax.lax.while_loop(lambda c: c[2] < stop, body, (jnp.full(v.shape, big, jnp.int32), jnp.int32(0), jnp.int32(0)))
    o_ref[...] = jnp.where((rank == big) & (w > 0), k, rank)

def run(kind, v, size, stop, nw, C=128):
    N = v.shape[0]; P = max(16, 1 << (N - 1).bit_length())
    vp, wp = R._pad_leaders(v, size, P)
    kw = R._kernel_options(INTERP, nw)
    if kind == "nomask":
        out = pl.pallas_call(functools.partial(k_nomask, stop=stop, big=P), out_shape=jax.ShapeDtypeStruct((P,), jnp.int32), **kw)(vp, wp)
    else:
        C = min(C, P); Rr = P // C
        out, _ = pl.pallas_call(functools.partial(k_2d, stop=stop, big=P),
            out_shape=(jax.ShapeDtypeStruct((Rr, C), jnp.int32), jax.ShapeDtypeStruct((Rr,), jnp.int32)), **kw)(vp.reshape(Rr, C), wp.reshape(Rr, C))
        out = out.reshape(-1)
    return jnp.where(out[:N] >= P, N, out[:N])

def prep(F):
    order, g, v, size = R.peel_inputs(R._clean(jnp.asarray(F)))
    return v, size, g


def timed(f, *args, repeats=5):
    f(*args); jax.block_until_ready(f(*args)); ts = []
    for _ in range(repeats):
        t = time.perf_counter(); jax.block_until_ready(f(*args)); ts.append(time.perf_counter() - t)
    return 1e3 * float(np.median(ts))


# (points per program, warps, kernel version)
CHAIN = [(512, 4, 3), (512, 8, 3), (1024, 4, 3), (1024, 8, 3), (1024, 16, 3), (2048, 8, 3),
         (2048, 16, 3)]
args = sys.argv[1:]
# --compare PATH: also time the chained kernel of another copy of ranking.py (a
# version from git history), at 1,024 points and 8 warps, as "chain vprev".
PREV = None
if "--compare" in args:
    import importlib.util
    path = args.pop(args.index("--compare") + 1)
    spec = importlib.util.spec_from_file_location("ranking_prev", path)
    PREV = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(PREV)
old = "--old" in args  # also the one-program variants explored in the fourth session
sizes = [int(x) for x in args if not x.startswith("--")] or [2048, 8192, 32768, 65536]
for n2 in sizes:
    F = np.random.default_rng(0).random((n2, 2)).astype(np.float32)
    if n2 <= 4096: F = F.round(2)
    v, size, g = prep(F)
    stop = n2 // 2
    ref = np.asarray(R._peel_xla(v, size, stop, 1)[g])
    print(f"{n2:6d} xla unroll4                    {timed(jax.jit(lambda v, s: R._peel_xla(v, s, stop, 4)), v, size):8.3f} ms", flush=True)
    fcur = jax.jit(lambda v, s: R._peel_pallas(v, s, stop, INTERP))
    out = np.asarray(fcur(v, size)[g])
    print(f"{n2:6d} one program            ok={np.array_equal(out, ref)} {timed(fcur, v, size):8.3f} ms", flush=True)
    variants = [(C, nw, ver, R) for C, nw, ver in CHAIN]
    if PREV is not None:
        variants = [(1024, 8, "prev", PREV)] + variants
    for C, nw, ver, mod in variants:
        try:
            f = jax.jit(lambda v, s, C=C, nw=nw, mod=mod: mod._peel_chain(v, s, stop, INTERP, chunk=C, num_warps=nw))
            out, err = f(v, size)
            ok = np.array_equal(np.asarray(out)[np.asarray(g)], ref)
            print(f"{n2:6d} chain v{ver} C={C:4d} nw={nw}  programs={mod.chain_shape(n2, C)[2]:3d} ok={ok} err={int(err)} "
                  f"{timed(f, v, size):8.3f} ms", flush=True)
        except Exception as e:
            print(f"{n2:6d} chain v{ver} C={C:4d} nw={nw} FAILED {type(e).__name__}: {str(e).splitlines()[0][:300]}", flush=True)
    if not old:
        continue
    for kind, nw, C in [("nomask", 8, 0), ("nomask", 16, 0), ("nomask", 32, 0), ("2d", 8, 128), ("2d", 16, 256), ("2d", 32, 256), ("2d", 32, 512)]:
        try:
            f = jax.jit(lambda v, s, kind=kind, nw=nw, C=C: run(kind, v, s, stop, nw, C))
            out = np.asarray(f(v, size)[g])
            print(f"{n2:6d} {kind:7s} nw={nw:2d} C={C:3d} ok={np.array_equal(out, ref)} {timed(f, v, size):8.3f} ms", flush=True)
        except Exception as e:
            print(f"{n2:6d} {kind:7s} nw={nw:2d} C={C:3d} FAILED {type(e).__name__}: {str(e).splitlines()[0][:200]}", flush=True)
