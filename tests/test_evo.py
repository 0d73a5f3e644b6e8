"""NSGA-II pieces against moocore, hand-computed truncation, and ZDT/DTLZ convergence."""

import jax
import jax.numpy as jnp
import moocore
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitevo.evo import (ALGORITHMS, NSGA2, NSGA2Config, config_class, crowding_distance,
                         hypervolume, make_algorithm, non_dominated_rank, rank_general, survive)
from gaitevo.evo import run as evo_run
from gaitevo.evo import ranking_kernels  # noqa: F401  (registers the kernel peelings in IMPLS)
from gaitevo.evo.ranking import IMPLS



@pytest.fixture(autouse=True)
def x64():
    """Exact comparisons with moocore need float64 (only inside these tests)."""
    with jax.enable_x64(True):
        yield

values = st.sampled_from([0.0, 1.0, 2.0, 3.0, 0.5, np.inf, -np.inf, 1e9])


@settings(max_examples=150, deadline=None)
@given(st.integers(2, 3), st.lists(st.lists(values, min_size=3, max_size=3), min_size=1,
                                   max_size=40))
def test_ranks_equal_moocore(m, rows):
    F = np.array(rows)[:, :m]
    if np.isinf(F).any():
        # moocore rejects infinities; map them to large finite stand-ins of the same order.
        ref_F = np.where(F == np.inf, 1e12, np.where(F == -np.inf, -1e12, F))
    else:
        ref_F = F
    expected = np.asarray(moocore.pareto_rank(ref_F))
    expected = expected - expected.min()
    np.testing.assert_array_equal(np.asarray(non_dominated_rank(F)), expected)
    np.testing.assert_array_equal(np.asarray(rank_general(jnp.asarray(F), block=8)), expected)
    if m == 2:
        # Survival ranks only the first fronts holding stop_count points: those
        # exactly, every other point one index K after them.
        stop = max(1, len(F) // 2)
        part = np.asarray(non_dominated_rank(F, stop_count=stop))
        K = part.max()
        exact = part < K
        np.testing.assert_array_equal(part[exact], expected[exact])
        assert np.all(expected[~exact] >= K)
        assert exact.sum() >= stop or np.array_equal(part, expected)


@settings(max_examples=80, deadline=None)
@given(st.integers(2, 3), st.lists(st.lists(st.floats(0, 1, allow_nan=False), min_size=3,
                                            max_size=3), min_size=1, max_size=30))
def test_hypervolume_equals_moocore(m, rows):
    F = np.array(rows)[:, :m]
    ref = np.full(m, 1.2)
    assert float(hypervolume(F, ref)) == pytest.approx(moocore.hypervolume(F, ref=ref), abs=1e-9)


@settings(max_examples=40, deadline=None)
# A few sizes (each is a program to compile), many point sets of each.
@given(st.integers(2, 3), st.sampled_from([1, 2, 3, 8, 40]), st.integers(0, 2**31 - 1))
def test_crowding_equals_pymoo(m, n, seed):
    """On distinct points: ours = M x pymoo's per-front crowding (pymoo averages);
    pymoo gives a one-point front 0 where Deb's rule (ours) gives inf."""
    from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
    F = np.random.default_rng(seed).random((n, m))
    rank = np.asarray(non_dominated_rank(F))
    ours = np.asarray(crowding_distance(F, rank))
    for k in range(rank.max() + 1):
        idx = np.flatnonzero(rank == k)
        ref = calc_crowding_distance(F[idx]) if len(idx) > 1 else np.array([np.inf])
        np.testing.assert_array_equal(np.isinf(ours[idx]), np.isinf(ref))
        fin = ~np.isinf(ref)
        np.testing.assert_allclose(ours[idx][fin] / m, ref[fin], rtol=1e-9, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.lists(values | st.just(np.nan) | st.just(-0.0), min_size=2, max_size=2),
                min_size=24, max_size=24), st.sampled_from([1, 5, 12, 24]))
def test_two_objective_survival_equals_general_path(rows, n):
    """Survival's two-objective path (one sort shared by ranking and crowding,
    radix-sortable integer keys, ranking stopped at n) selects exactly what
    the general path (full ranking, per-objective crowding, lexsort) does, with
    the same ranks and distances; and each peeling of rank_2d gives the same fronts."""
    from gaitevo.evo.ranking import rank_2d
    F = np.array(rows)
    n = min(n, len(F))
    X = np.arange(len(F), dtype=float)[:, None]
    rank = np.asarray(rank_general(jnp.asarray(F), block=8))
    crowd = np.asarray(crowding_distance(F, rank))
    keep = np.lexsort((-crowd, rank))[:n]
    Xs, Fs, r, cd = survive(jnp.asarray(X), jnp.asarray(F), n)
    np.testing.assert_array_equal(np.asarray(Xs[:, 0]), keep)
    np.testing.assert_array_equal(np.asarray(r), rank[keep])
    np.testing.assert_array_equal(np.asarray(cd), crowd[keep])
    for impl in IMPLS:  # kernels: interpreted off a GPU
        np.testing.assert_array_equal(np.asarray(rank_2d(F, impl=impl)), rank)
    # Stopped once n points are ranked: exact below, the next index above.
    k = int(np.searchsorted(np.cumsum(np.bincount(rank)), n) + 1)
    np.testing.assert_array_equal(np.asarray(rank_general(jnp.asarray(F), 8, n)),
                                  np.minimum(rank, k))


@pytest.mark.parametrize("stop", [None, 1, 700, 1500])
def test_chained_peeling_hands_fronts_between_programs(stop):
    """The chained kernel split into 64 programs of 64 points (interpreted
    off a GPU: programs run in ticket order) ranks like the XLA peeling:
    exactly below the stop, and every point past it gets the stop's front."""
    from gaitevo.evo import ranking as R
    from gaitevo.evo import ranking_kernels as K
    rng = np.random.default_rng(3)
    F = rng.random((2500, 2)).round(2).astype(np.float32)  # many ties and duplicates
    F[:4] = np.inf
    F[4:7] = np.nan
    F[7:9] = -np.inf
    _, g, v, size = R.peel_inputs(R._clean(jnp.asarray(F)))
    full = np.asarray(R._peel_xla(v, size, len(F), 1))
    lead = np.asarray(size) > 0
    k = full[lead].max() + 1
    if stop is not None:  # fronts until `stop` points are ranked
        counts = np.bincount(full[lead], weights=np.asarray(size)[lead])
        k = int(np.searchsorted(np.cumsum(counts), stop) + 1)
    got, err = jax.jit(lambda v, s: K._peel_chain(v, s, stop or len(F), True, chunk=64))(v, size)
    assert K.chain_shape(len(F), 64)[2] == 64 and int(err) == 0
    np.testing.assert_array_equal(np.asarray(got)[lead], np.minimum(full, k)[lead])


@pytest.mark.parametrize("impl", ["pallas", "chain"])
def test_peel_kernels_lower_to_triton(impl):
    """Both peel kernels lower to Triton IR for a CUDA GPU, here on the CPU
    (cross-platform lowering: no GPU needed), at 64 programs for the chain.
    An unlowerable kernel would only fail its probe on a GPU and fall back
    silently; this catches it first."""
    from gaitevo.evo import ranking as R
    from gaitevo.evo import ranking_kernels as K
    F = np.random.default_rng(0).random((65536 if impl == "chain" else 4096, 2)).astype(np.float32)
    _, _, v, size = R.peel_inputs(R._clean(jnp.asarray(F)))
    peel = K._peel_chain if impl == "chain" else K._peel_pallas
    f = jax.jit(lambda v, s: peel(v, s, len(F) // 2, False))
    text = f.trace(v, size).lower(lowering_platforms=("cuda",)).as_text()
    assert "custom_call @__gpu$xla.gpu.triton" in text
    assert f'name = "{"_chain_kernel" if impl == "chain" else "_peel_kernel"}"' in text


def test_crowding_ties_and_duplicates_are_symmetric():
    F = np.array([[0.0, 4.0], [1.0, 3.0], [2.0, 2.0], [2.0, 2.0], [3.0, 1.0], [4.0, 0.0]])
    d = np.asarray(crowding_distance(F, np.zeros(6, np.int32)))
    # One copy of the duplicate keeps its unique point's crowding (gaps 3-1 in
    # both objectives), the other gets 0.
    assert sorted([d[2], d[3]]) == pytest.approx([0.0, 2 * (3 - 1) / 4])
    # Ties in one objective between distinct points: (0,1,2) and (0,2,1) tie
    # in f1 and both sit between f1 = 0's boundary copy and 1; swapping the
    # rows swaps their distances (no dependence on input order).
    T = np.array([[0.0, 3.0, 3.0], [0.0, 1.0, 2.0], [0.0, 2.0, 1.0], [1.0, 0.0, 3.0],
                  [2.0, 3.0, 0.0], [3.0, 0.5, 0.5]])
    rT = np.asarray(non_dominated_rank(T))
    t = np.asarray(crowding_distance(T, rT))
    perm = np.array([0, 2, 1, 3, 4, 5])
    tp = np.asarray(crowding_distance(T[perm], rT[perm]))
    np.testing.assert_array_equal(tp, t[perm])
    assert np.isinf(d[0]) and np.isinf(d[5])
    # +-inf objectives: finite neighbours still get finite distances.
    G = np.array([[-np.inf, 5.0], [1.0, 3.0], [2.0, 2.0], [3.0, -np.inf]])
    g = np.asarray(crowding_distance(G, np.asarray(non_dominated_rank(G))))
    assert np.all(np.isfinite(g[1:3])) and np.isinf(g[0]) and np.isinf(g[3])


def test_crowding_hand_computed():
    # One front on a line; boundaries infinite, inner points by normalised gaps.
    F = np.array([[0.0, 4.0], [1.0, 3.0], [3.0, 1.0], [4.0, 0.0]])
    d = np.asarray(crowding_distance(F, np.zeros(4, np.int32)))
    assert np.isinf(d[0]) and np.isinf(d[3])
    assert d[1] == pytest.approx((3 - 0) / 4 + (4 - 1) / 4)
    assert d[2] == pytest.approx((4 - 1) / 4 + (3 - 0) / 4)
    # Fronts of one or two points are infinite; a second front is independent.
    F2 = np.array([[0.0, 1.0], [1.0, 0.0], [2.0, 2.0]])
    d2 = np.asarray(crowding_distance(F2, np.asarray(non_dominated_rank(F2))))
    assert np.all(np.isinf(d2))


def test_truncation_keeps_most_spread_out():
    """Last front truncated by crowding *values*: the crowded middle points go.

    Front 1 (rank 0): x = 0, 0.1, 0.2, 5, 10 on f2 = 10 - f1. Keep 3 of 5:
    boundaries (inf) and x = 5 (gap 10 - 0.2 = 9.8) stay; 0.1 and 0.2 (gaps
    0.2 and 4.9 normalised) compete, 0.2 wins. An argsort-as-distance bug keeps
    the wrong ones.
    """
    x = np.array([0.1, 10.0, 0.2, 5.0, 0.0])
    F = np.stack([x, 10 - x], 1)
    X = np.arange(5.0)[:, None]
    Xs, Fs, r, cd = survive(jnp.asarray(X), jnp.asarray(F), 3)
    kept = sorted(np.asarray(Fs[:, 0]).tolist())
    assert kept == [0.0, 5.0, 10.0]
    Xs, Fs, r, cd = survive(jnp.asarray(X), jnp.asarray(F), 4)
    assert sorted(np.asarray(Fs[:, 0]).tolist()) == [0.0, 0.2, 5.0, 10.0]


def zdt(name, X):
    f1 = X[:, 0]
    g = 1 + 9 * jnp.mean(X[:, 1:], axis=1)
    if name == "zdt1":
        f2 = g * (1 - jnp.sqrt(f1 / g))
    elif name == "zdt2":
        f2 = g * (1 - (f1 / g) ** 2)
    else:
        f2 = g * (1 - jnp.sqrt(f1 / g) - f1 / g * jnp.sin(10 * jnp.pi * f1))
    return jnp.stack([f1, f2], 1)


def true_front(name, n=2000):
    f1 = np.linspace(0, 1, n)
    if name == "zdt1":
        F = np.stack([f1, 1 - np.sqrt(f1)], 1)
    elif name == "zdt2":
        F = np.stack([f1, 1 - f1 ** 2], 1)
    else:
        F = np.stack([f1, 1 - np.sqrt(f1) - f1 * np.sin(10 * np.pi * f1)], 1)
        r = np.asarray(non_dominated_rank(F))
        F = F[r == 0]
    return F


@pytest.mark.timeout(600)
@pytest.mark.parametrize("name", ["zdt1", "zdt2", "zdt3"])
def test_zdt_convergence(name):
    D, N, G = 10, 100, 400
    algo = NSGA2(NSGA2Config(mutation="polynomial", p_mutation=None), pop_size=N, n_dims=D,
                 lo=0.0, hi=1.0)
    key = jax.random.key(0)
    X0 = jax.random.uniform(key, (N, D))
    state = algo.init(X0, zdt(name, X0))
    run = jax.jit(lambda k, s: evo_run(algo, k, s, lambda X, _: zdt(name, X), G))
    key1 = jax.random.key(1)
    compiled = run.lower(key1, state).compile()
    # The whole run of G generations is one program: no transfer inside it.
    with jax.transfer_guard("disallow"):
        state = compiled(key1, state)
        jax.block_until_ready(state)
    ref = np.array([1.1, 1.1])
    hv = float(hypervolume(state.F, ref))
    hv_true = moocore.hypervolume(true_front(name), ref=ref)
    assert hv >= 0.99 * hv_true, (hv, hv_true)


@pytest.mark.timeout(600)
def test_dtlz2_convergence():
    D, N, G = 7, 100, 150

    def dtlz2(X):
        g = jnp.sum((X[:, 2:] - 0.5) ** 2, axis=1)
        a, b = X[:, 0] * jnp.pi / 2, X[:, 1] * jnp.pi / 2
        return jnp.stack([(1 + g) * jnp.cos(a) * jnp.cos(b), (1 + g) * jnp.cos(a) * jnp.sin(b),
                          (1 + g) * jnp.sin(a)], 1)

    algo = NSGA2(NSGA2Config(mutation="polynomial", p_mutation=None), pop_size=N, n_dims=D,
                 lo=0.0, hi=1.0)
    X0 = jax.random.uniform(jax.random.key(2), (N, D))
    state = jax.jit(lambda k, s: evo_run(algo, k, s, lambda X, _: dtlz2(X), G))(
        jax.random.key(3), algo.init(X0, dtlz2(X0)))
    ref = np.array([1.1, 1.1, 1.1])
    hv = float(hypervolume(state.F, ref))
    hv_true = 1.1 ** 3 - np.pi / 6  # cube minus the unit sphere's octant
    # 100 points cannot cover a continuous 3-D front as 2-D ones do (an even
    # 105-point spread reaches 92.8 %); this is a floor against regressions. The
    # 1 % of issue 4 takes ~32,768 points: scripts/bench_dtlz2.py, on a GPU.
    assert hv >= 0.85 * hv_true, (hv, hv_true)


def _two_sphere(X):
    a, b = jnp.full(X.shape[1], 0.5), jnp.full(X.shape[1], -0.5)
    return jnp.stack([jnp.sum((X - a) ** 2, 1), jnp.sum((X - b) ** 2, 1)], 1)


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_every_algorithm_same_contract(name):
    """Every registered algorithm, built from its registry entry, through the one
    protocol (init / ask / tell, the scan loop); the weighted-sum optimum of two
    spheres is their midpoint (0), F = (D/4, D/4)."""
    D, N = 8, 32
    cls = config_class(name)
    extra = {} if name == "nsga2" else {"weights": (0.5, 0.5), "sigma": 0.5,
                                        "learning_rate": 0.1}
    algo = make_algorithm(cls(name=name, weight_bound=3.0, **extra), N, D)
    X0 = jax.random.uniform(jax.random.key(0), (N, D), minval=-2, maxval=2)
    state = algo.init(X0, _two_sphere(X0))
    G = 300
    state = jax.jit(lambda k, s: evo_run(algo, k, s, lambda X, _: _two_sphere(X), G))(
        jax.random.key(1), state)
    assert int(state.generation) == G
    F = np.asarray(state.F)
    best = F.sum(1).min()
    assert np.all(np.isfinite(F))
    if name == "cmaes":
        # CMA-ES converges to the known optimum of the weighted sum (its mean;
        # the archive keeps a spread-out front, not only the weighted optimum).
        mean = np.asarray(state.es.mean)
        np.testing.assert_allclose(mean, 0.0, atol=1e-3)
        assert float(_two_sphere(jnp.asarray(mean)[None]).sum()) == pytest.approx(D / 2, abs=1e-5)
        assert best == pytest.approx(D / 2, abs=0.01)
    elif name in ("openes", "snes"):
        mean = jnp.asarray(state.es.mean)[None]
        assert float(_two_sphere(mean).sum()) < D / 2 + 0.2
    elif name == "random":
        assert best < _two_sphere(X0).sum(1).min()  # the archive only improves
    else:
        assert best < D / 2 + 0.5


def test_rescored_parents_lose_a_lucky_score():
    """algorithm.reevaluate: ``rescore`` replaces the parents' objectives, so a
    parent that dominated once (a lucky world) survives only on its new score;
    islands keep their scores."""
    from gaitevo.evo import make_algorithm
    algo = NSGA2(NSGA2Config(), pop_size=4, n_dims=2, lo=-1.0, hi=1.0)
    X0 = jnp.asarray([[0.1, 0.1], [0.2, 0.2], [0.3, 0.3], [0.4, 0.4]])
    state = algo.init(X0, jnp.asarray([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]))
    kids = jnp.asarray([[-0.1, 0.0], [-0.2, 0.0], [-0.3, 0.0], [-0.4, 0.0]])
    Fk = jnp.asarray([[0.4, 0.6], [0.6, 0.4], [0.5, 0.5], [0.45, 0.55]])
    kept = algo.tell(state, kids, Fk)
    assert np.any(np.all(np.asarray(kept.X) == np.asarray(X0[0]), axis=1))  # the lucky one stays
    again = algo.rescore(state, jnp.asarray([[5.0, 5.0], [1.0, 1.0], [2.0, 2.0], [jnp.nan, 3.0]]))
    new = algo.tell(again, kids, Fk)
    assert sorted(map(tuple, np.asarray(new.X).tolist())) == sorted(map(tuple, kids.tolist()))
    assert np.isinf(np.asarray(again.F)[3, 0])  # a blown-up re-score counts as the worst
    NSGA2Config(reevaluate=True, islands=2).check()  # the robust default's, with islands
    assert not hasattr(make_algorithm(NSGA2Config(reevaluate=True, islands=2), 16, 2, -1.0, 1.0),
                       "reevaluated")
    # reevaluate_top: only the best parents (the state's first rows) are scored again
    assert algo.reevaluated() == 0
    top = NSGA2(NSGA2Config(reevaluate=True, reevaluate_top=1), 4, 2, -1.0, 1.0)
    assert top.reevaluated() == 1 and NSGA2(NSGA2Config(reevaluate=True), 4, 2, -1.0,
                                            1.0).reevaluated() == 4
    one = top.rescore(state, jnp.asarray([[5.0, 5.0]]))
    np.testing.assert_array_equal(np.asarray(one.F), [[5, 5], [1, 1], [2, 2], [3, 3]])
    assert not np.any(np.all(np.asarray(top.tell(one, kids, Fk).X) == np.asarray(X0[0]), axis=1))


def test_rows_rescored_by_the_walker_check_leave_the_front():
    """``walker_rescore``: ``rescore_rows`` gives the named parents their scores in
    the check's worlds and ranks the population again, as survival would: a
    controller on the first front by a lucky score is dominated once its new
    score is in, and a blown-up score counts as the worst."""
    algo = NSGA2(NSGA2Config(), pop_size=4, n_dims=2, lo=-1.0, hi=1.0)
    X0 = jnp.asarray([[0.1, 0.1], [0.2, 0.2], [0.3, 0.3], [0.4, 0.4]])
    F0 = jnp.asarray([[-20.0, 0.3], [-20.0, 0.2], [-15.0, 0.1], [-12.0, 0.4]])
    state = algo.init(X0, F0)
    front = np.asarray(state.X)[np.asarray(state.rank) == 0]
    assert sorted(front.tolist()) == [X0[1].tolist(), X0[2].tolist()]  # [-20, .2], [-15, .1]
    lucky = int(np.flatnonzero(np.all(np.asarray(state.X) == np.asarray(X0[1]), axis=1))[0])
    blown = int(np.flatnonzero(np.all(np.asarray(state.X) == np.asarray(X0[2]), axis=1))[0])
    new = algo.rescore_rows(state, np.asarray([lucky, blown]),
                            jnp.asarray([[-13.0, 0.3], [jnp.nan, 0.1]]))
    X, F, rank = np.asarray(new.X), np.asarray(new.F), np.asarray(new.rank)
    Xs, Fs, r, _ = survive(new.X, new.F, 4)  # already in survival's order
    np.testing.assert_array_equal(X, np.asarray(Xs))
    np.testing.assert_array_equal(rank, np.asarray(r))
    row = {tuple(x): (tuple(f), k) for x, f, k in zip(X.tolist(), F.tolist(), rank.tolist())}
    assert row[tuple(X0[1].tolist())][0] == pytest.approx((-13.0, 0.3)) and row[
        tuple(X0[1].tolist())][1] > 0
    assert np.isinf(row[tuple(X0[2].tolist())][0][0])
    assert row[tuple(X0[0].tolist())][1] == 0  # the untouched walker now leads
