r"""Opt-in GPU kernels for the two-objective front peeling (Pallas/Triton).

The portable ranking (:func:`gaitevo.evo.ranking.rank_2d`, ``impl="xla"``)
peels each front with one ``lax.cummin`` over the leaders. Here the whole peel
loop runs inside GPU kernels instead:

* ``"pallas"``: one Triton program over all points (no kernel launch or
  device-to-host predicate per front);
* ``"chain"``: a pipeline of programs of 1,024 points each that hand each
  front's prefix minimum on to the next (:func:`_chain_kernel`).

They pay only at very large populations (survival of 2N = 65,536 in about 1 ms
against about 2.4 ms for XLA's loop on an H100, docs/BENCHMARKS.md) and rest on
JAX's private Triton lowering (a ``cummin`` rule registered into
``jax._src.pallas.triton.lowering``) and on spin-waits that the GPU's
scheduler must honour. So they are never on the default path: NSGA-II uses
them only with ``algorithm.ranking: pallas | chain | auto``, after
:func:`probe` has compiled them once at start-up, outside any trace, and found
them equal to the XLA ranking; otherwise it warns and uses XLA. Importing
``gaitevo`` never imports this module.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from gaitevo.evo.ranking import KERNELS, _next_front, rank_2d

def _peel_kernel(v_ref, w_ref, o_ref, *, stop: int, big: int):
    v, w = v_ref[...], w_ref[...]

    def body(c):
        remaining, rank, k, done = c
        front = _next_front(remaining, v, big)
        return (remaining & ~front, jnp.where(front, k, rank), k + 1,
                done + jnp.sum(jnp.where(front, w, 0), dtype=jnp.int32))

    init = (w > 0, jnp.full(v.shape, big, jnp.int32), jnp.int32(0), jnp.int32(0))
    remaining, rank, k, _ = jax.lax.while_loop(lambda c: c[3] < stop, body, init)
    o_ref[...] = jnp.where(remaining, jnp.minimum(rank, k), rank)


def _register_triton_cummin():
    """Pallas' Triton lowering has ``cumsum`` but not ``cummin``; both are one
    ``tt.scan``, so give ``cummin`` the same rule."""
    from jax._src.pallas.triton import lowering as tl
    if jax.lax.cummin_p not in tl.triton_lowering_rules:
        def rule(ctx, x, *, axis, reverse):
            if reverse:
                raise NotImplementedError("reverse cummin")
            return tl._associative_scan_lowering(jnp.minimum, ctx, x, (axis,))[0]
        tl.register_lowering(jax.lax.cummin_p)(rule)


def _peel_pallas(v, size, stop: int, interpret: bool):
    """The same peeling as :func:`gaitevo.evo.ranking._peel_xla`, the whole loop inside one GPU
    kernel (one Triton program over all points): no kernel launch or
    device-to-host predicate per front."""
    from jax.experimental import pallas as pl
    N = v.shape[0]
    P = max(16, 1 << (N - 1).bit_length())  # Triton blocks are powers of two
    vp, wp = _pad_leaders(v, size, P)
    out = pl.pallas_call(functools.partial(_peel_kernel, stop=stop, big=P),
                         out_shape=jax.ShapeDtypeStruct((P,), jnp.int32),
                         **_kernel_options(interpret, min(32, max(4, P // 2048))))(vp, wp)
    return jnp.where(out[:N] >= P, N, out[:N])


def _pad_leaders(v, size, P: int):
    """``v`` and ``size`` padded to ``P`` with non-leaders (``v = P``, size 0)."""
    N = v.shape[0]
    return (jnp.concatenate([v, jnp.full(P - N, P, jnp.int32)]),
            jnp.concatenate([size, jnp.zeros(P - N, jnp.int32)]))


def _kernel_options(interpret: bool, num_warps: int) -> dict:
    """``pallas_call`` keywords for the peel kernels: interpreted, or Triton
    (with its ``cummin`` lowering registered) at ``num_warps``."""
    if interpret:
        return {"interpret": True}
    from jax.experimental.pallas import triton as pltriton
    _register_triton_cummin()
    return {"compiler_params": pltriton.CompilerParams(num_warps=num_warps, num_stages=1)}


_SPIN_MAX = 1 << 22  # polls of one slot before a chain program gives up (see _chain_kernel)
_LAG = 2  # fronts the last program's count lags its peel (see _chain_kernel)


def _chain_kernel(v_ref, w_ref, z_ref, o_ref, s_ref, *, C: int, nb: int, stop: int, big: int,
                  gpu: bool):
    """One program of the chained peeling: ``C`` consecutive leaders of the
    ``(f1, f2)`` order, all fronts.

    Program ``t`` (a ticket drawn at start, so a program only ever waits on
    one that is already running) peels front ``k`` with the prefix minimum of
    programs ``< t`` for that front, ``carry[k, t-1]``, which program ``t - 1``
    publishes before its own scan: ``carry[k, t]`` = min(carry in, its own
    unranked minimum). So the programs form a pipeline over the fronts: the
    last one finishes front ``k`` about ``k + nb`` hand-offs after the start,
    not ``k * nb``. Each program also stores its front-``k`` weight in
    ``count[k, t]``. The last program sums ``count[k - 2, :]`` (two fronts
    behind, :data:`_LAG`: those are written by then, so the read goes out with
    its wait for the carry, not after it) and, once ``stop`` points are
    ranked, sets the stop flag that every program polls.

    ``s_ref`` (int32, zeros on entry): ``[0]`` ticket counter, ``[1]`` the
    stop's front index (or ``big`` after an error), ``[2]`` error flag (a
    wait that timed out), then ``carry[K, nb]`` and ``count[K, nb]``.
    ``carry`` slots hold ``(carry << 8 | e) + 1`` (0: not yet written), ``e``
    the number of leading programs with nothing left unranked (they leave, and
    store no more); ``count`` slots hold the weight + 1. Every slot is one
    32-bit word, stored once with a plain store and polled with volatile
    loads until it is non-zero, so no fence or atomic is needed: an atomic
    (acquire-release, all Pallas offers) costs a memory round trip per front.
    Only the ticket is an atomic. A wait gives up after :data:`_SPIN_MAX`
    polls and raises the error flag; only the benchmarks read it (the probe,
    :func:`probe`, sees a timeout as ranks that differ):
    with tickets a wait can only outlast that if a running program stalls,
    which the GPU's scheduler does not let happen.
    """
    from jax.experimental import pallas as pl
    from jax.experimental.pallas import triton as plt
    del z_ref  # aliased with s_ref

    def i32(x):  # numpy scalars for constants: a traced body may not capture arrays
        return np.int32(x) if isinstance(x, (int, np.integer)) else x.astype(jnp.int32)

    def read(i, mask, n=None):
        """Slot ``i`` (or slots ``i .. i + n``) where ``mask``, else 0."""
        at = s_ref.at[i32(i)] if n is None else s_ref.at[pl.ds(i32(i), n)]
        if gpu:
            if mask is True:
                return plt.load(at, volatile=True)
            return plt.load(at, mask=mask, other=0, volatile=True)
        return jnp.where(mask, at[...], 0)  # interpreted: programs run one after another

    def write(i, x):
        s_ref[i32(i)] = i32(x)

    K = (s_ref.shape[0] - 3 - 32) // (2 * nb)
    car0, cnt0 = 3, 3 + K * nb
    if gpu:
        t = plt.atomic_add(s_ref, (np.int32(0),), np.int32(1))
    else:
        t = s_ref[0]
        write(0, t + 1)
    v = v_ref[pl.ds(t * C, C)]
    w = w_ref[pl.ds(t * C, C)]
    last = t == nb - 1
    lanes = jax.lax.broadcasted_iota(jnp.int32, (32,), 0)

    def body(c):
        k, remaining, rank, up_done, e1, e2, e3, cum, fin = c  # e_j: e_in j fronts ago
        vm = jnp.where(remaining, v, big)
        m = jnp.min(vm)
        need = ~up_done
        # The last program counts front k - 2: the programs that had not left
        # before it, those from e3 on (e_in three fronts ago).
        check = last & (k >= _LAG)
        xi = car0 + jnp.maximum(k * nb + t - 1, 0)
        yi = cnt0 + jnp.maximum(k - _LAG, 0) * nb

        # Count lanes in pieces of 32 (one warp; masked past nb): wider vectors
        # or a reduction in the wait's condition gave wrong ranks on the GPU.
        on = [check & (lanes + j >= e3) & (lanes + j < nb) for j in range(0, nb, 32)]

        def polls():
            """The carry, the counts and the stop flag, all loads in flight at
            once, and whether one is still unset (computed here, so the
            loop's condition is one scalar)."""
            x = read(xi, need)
            ys = tuple(read(yi + j, on[i], 32) for i, j in enumerate(range(0, nb, 32)))
            st = read(1, True)
            unset = need & (x == 0)
            for o, y in zip(on, ys):
                unset = unset | (jnp.sum(jnp.where(o & (y == 0), 1, 0), dtype=jnp.int32) > 0)
            return x, ys, st, unset & (st == 0)

        x, ys, st, pending, _ = jax.lax.while_loop(
            lambda c: c[3] & (c[4] < _SPIN_MAX), lambda c: (*polls(), c[4] + 1),
            (*polls(), np.int32(0)))

        @pl.when(pending)  # timed out
        def _():
            write(2, 1)
            write(1, big)  # release everyone; the error flag says why

        x = jnp.where(need, x - 1, (big << 8) | t)
        cin, e_in = x >> 8, x & 255
        done_out = (e_in == t) & (m == big)
        write(car0 + k * nb + t, (jnp.minimum(cin, m) << 8 | jnp.where(done_out, t + 1, e_in)) + 1)
        front = remaining & (jnp.minimum(cin, jax.lax.cummin(vm, axis=0)) == v)
        write(cnt0 + k * nb + t, jnp.sum(jnp.where(front, w, 0), dtype=jnp.int32) + 1)
        for o, y in zip(on, ys):
            cum = cum + jnp.sum(jnp.where(o, y - 1, 0), dtype=jnp.int32)
        reached = check & (cum >= stop) & (st == 0)

        @pl.when(reached)
        def _():
            write(1, k - _LAG + 1)  # fronts 0 .. k - LAG hold `stop` points

        # The last program runs on (past its own last points) until it has
        # counted `stop` ranked points: the stop flag is what ends the run.
        return (k + 1, remaining & ~front, jnp.where(front, k, rank), e_in == t, e_in, e1, e2,
                cum, (st != 0) | (done_out & ~last) | reached | (k + 1 == K))

    init = (np.int32(0), w > 0, jnp.full((C,), big, jnp.int32), t == 0, np.int32(0),
            np.int32(0), np.int32(0), np.int32(0), np.bool_(False))
    rank = jax.lax.while_loop(lambda c: ~c[8], body, init)[2]
    o_ref[pl.ds(t * C, C)] = rank


def chain_shape(N: int, chunk: int = 1024, max_programs: int = 128):
    """``(P, C, nb)``: padded size, leaders per program, programs."""
    P = max(16, 1 << (N - 1).bit_length())
    C = min(P, max(chunk, P // max_programs))
    return P, C, P // C


def _peel_chain(v, size, stop: int, interpret: bool, chunk: int = 1024, num_warps: int = 8):
    """The peeling of :func:`gaitevo.evo.ranking._peel_xla` as a pipeline of GPU programs, each
    owning ``chunk`` consecutive leaders (:func:`_chain_kernel`): one kernel,
    and per front a hand-off between neighbouring programs instead of a
    prefix minimum over the whole array. ``(rank, error)``."""
    from jax.experimental import pallas as pl
    N = v.shape[0]
    P, C, nb = chain_shape(N, chunk)
    # Fronts with slots. The stop's front is at most `stop` (each front before
    # it holds a point), and the last program sets the stop _LAG fronts after
    # it; programs ahead of it leave at front K - 1 (their later fronts would
    # be cut to the stop's anyway).
    K = min(P, stop) + _LAG + 2
    assert P < 1 << 22 and nb < 256, "carry slots pack a point index << 8"
    vp, wp = _pad_leaders(v, size, P)
    # Zeros, but batched like v under vmap: each batch element needs its own slots.
    slots = jnp.zeros(3 + 2 * K * nb + 32, jnp.int32) + 0 * v[:1]  # + 32: count pieces
    out, s = pl.pallas_call(
        functools.partial(_chain_kernel, C=C, nb=nb, stop=stop, big=P, gpu=not interpret),
        out_shape=(jax.ShapeDtypeStruct((P,), jnp.int32), jax.ShapeDtypeStruct(slots.shape, jnp.int32)),
        grid=(nb,), input_output_aliases={2: 1},
        **_kernel_options(interpret, num_warps))(vp, wp, slots)
    rank = jnp.minimum(out[:N], s[1])  # past the stop: the stop's front (s[1] = P on error)
    return jnp.where(rank >= P, N, rank), s[2]


# Where the chained peeling fails its probe, the one-program one is used up to
# this many points (H100: 0.40 against 1.69 ms for XLA's at 8,192 points; 3.0
# against 2.3 ms at 32,768, where one GPU core for all points loses).
PALLAS_MAX_N = 16384


@functools.lru_cache(maxsize=None)
def probe(impl: str) -> str | None:
    """``None`` if the peeling kernel ``impl`` (``"pallas"`` or ``"chain"``)
    compiles and agrees with the XLA peeling on this process's default backend,
    else why not (GPU only; checked once per kind, unbatched and vmapped, on
    small cases, and for the chain unbatched at 64 programs). Call it outside
    any trace: it compiles and runs programs of its own."""
    if jax.default_backend() != "gpu":
        return "needs a GPU"
    try:
        # Compiled ahead and called on host arrays: this may be asked while a
        # caller is being traced, and the probe must not join that trace.
        same = True
        # The chain: 8 programs of 1,024 points, and unbatched only, 64 (two
        # pieces of count lanes: the layout that once miscompiled).
        for n, batched in ((1000, True),) if impl == "pallas" else ((5000, True), (40000, False)):
            F = np.random.default_rng(0).random((2, n, 2)).round(2).astype(np.float32)

            def ranks(impl, stop):
                f = functools.partial(rank_2d, stop_count=stop, impl=impl)  # noqa: B023
                out = [jax.jit(f).lower(F[0]).compile()(F[0])]
                return out + [jax.jit(jax.vmap(f)).lower(F).compile()(F)] if batched else out

            for stop in (None, n // 2):
                got, want = ranks(impl, stop), ranks("xla", stop)
                for g, w in zip(got, want):  # unbatched, then vmapped: row by row
                    for a, b in zip(np.asarray(g).reshape(-1, n), np.asarray(w).reshape(-1, n)):
                        k = a.max() if stop else n  # XLA ranks a few more fronts past a stop
                        same &= np.array_equal(a[a < k], b[a < k]) and bool(np.all(b[a == k] >= k))
        return None if same else "differs from the XLA ranking"
    except Exception as e:  # noqa: BLE001 - any import, lowering or compile failure: use XLA
        return f"{type(e).__name__}: {str(e).splitlines()[0][:300]}"


def resolve(impl: str, n_points: int) -> tuple[str, str | None]:
    """``(impl to use, why another was not)`` for a requested ``impl`` of
    ``xla | pallas | chain | auto`` at ``n_points``; probes at most once each.
    ``auto``: the chain where it passes its probe, else the one-program kernel
    up to :data:`PALLAS_MAX_N` points, else XLA."""
    if impl == "xla":
        return "xla", None
    if impl == "auto":
        if probe("chain") is None:
            return "chain", None
        if n_points <= PALLAS_MAX_N and probe("pallas") is None:
            return "pallas", None
        return "xla", probe("chain")
    why = probe(impl)
    return (impl, None) if why is None else ("xla", why)


def peel(v, size, stop: int, impl: str):
    """The peeling of :func:`gaitevo.evo.ranking.peel` by kernel ``impl``
    (interpreted off a GPU)."""
    interpret = jax.default_backend() != "gpu"
    if impl == "pallas":
        return _peel_pallas(v, size, stop, interpret)
    return _peel_chain(v, size, stop, interpret)[0]


KERNELS["pallas"] = lambda v, size, stop: peel(v, size, stop, "pallas")
KERNELS["chain"] = lambda v, size, stop: peel(v, size, stop, "chain")
