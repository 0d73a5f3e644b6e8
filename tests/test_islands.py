"""Island-model NSGA-II: ring migration by hand, ZDT1 convergence, and a run
with islands that checkpoints and resumes exactly."""

import jax
import jax.numpy as jnp
import moocore
import numpy as np
import pytest
from test_evo import true_front, zdt
from test_runner import SMALL, cli, front

from gaitevo.evo import Islands, NSGA2Config, hypervolume, non_dominated_rank
from gaitevo.evo import run as evo_run


def test_ring_migration_moves_each_islands_best_to_the_next():
    # 3 islands of 4 points on the line f2 = 10 - f1 (each island one front):
    # an island's first row in (rank, -crowding) order is a boundary point,
    # its last row an interior one.
    algo = Islands(NSGA2Config(islands=3, migrate_every=1, migrants=1), pop_size=12, n_dims=1,
                   lo=0.0, hi=1.0)
    f1 = np.array([[0.0, 0.1, 0.2, 0.3], [1.0, 1.1, 1.2, 1.3], [2.0, 2.1, 2.2, 2.3]])
    F = np.stack([f1.ravel(), 10 - f1.ravel()], 1).astype(np.float32)
    X = f1.reshape(-1, 1).astype(np.float32)
    s = algo.init(X, F)
    best = np.asarray(s.islands.X[:, 0, 0])  # each island's first in survival order
    worst = np.asarray(s.islands.X[:, -1, 0])
    moved = algo.migrate(s.islands)
    for i in range(3):
        got = set(np.asarray(moved.X[i, :, 0]).round(3).tolist())
        assert round(float(best[i - 1]), 3) in got  # island i-1's best arrived
        assert round(float(worst[i]), 3) not in got  # island i's worst left
        assert len(got) == 4
    # The union rank is the rank of the whole population.
    np.testing.assert_array_equal(s.rank, non_dominated_rank(s.F))
    assert s.X.shape == (12, 1) and s.F.shape == (12, 2)


def test_islands_converge_on_zdt1():
    D, N, G = 10, 96, 300
    algo = Islands(NSGA2Config(mutation="polynomial", p_mutation=None, islands=4,
                               migrate_every=5, migrants=2), pop_size=N, n_dims=D, lo=0.0, hi=1.0)
    X0 = jax.random.uniform(jax.random.key(0), (N, D))
    state = algo.init(X0, zdt("zdt1", X0))
    state = jax.jit(lambda k, s: evo_run(algo, k, s, lambda X, _: zdt("zdt1", X), G))(
        jax.random.key(1), state)
    assert int(state.generation) == G
    ref = np.array([1.1, 1.1])
    first = np.asarray(state.rank) == 0
    hv = float(hypervolume(jnp.asarray(np.asarray(state.F)[first]), ref))
    hv_true = moocore.hypervolume(true_front("zdt1"), ref=ref)
    assert hv >= 0.98 * hv_true, (hv, hv_true)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_run_with_islands_resumes_exactly(tmp_path):
    isl = ["--set", "algorithm.islands=2", "--set", "algorithm.migrants=1",
           "--set", "algorithm.migrate_every=2"]
    full, part = tmp_path / "full", tmp_path / "part"
    r = cli("run", "configs/smoke.yaml", "--out", str(full), *SMALL, *isl)
    assert r.returncode == 0, r.stderr[-3000:]
    r = cli("run", "configs/smoke.yaml", "--out", str(part), *SMALL, *isl,
            "--set", "generations=3")
    assert r.returncode == 0, r.stderr[-3000:]
    r = cli("resume", str(part), "--generations", "6", "--quiet")
    assert r.returncode == 0, r.stderr[-3000:]
    for a, b in zip(front(part), front(full)):
        np.testing.assert_array_equal(a, b)
    X, F = front(full)
    assert len(X) >= 1 and np.asarray(non_dominated_rank(jnp.asarray(F))).max() == 0
    assert len(np.unique(X, axis=0)) == len(X)  # distinct controllers only
    r = cli("run", "configs/smoke.yaml", "--out", str(tmp_path / "bad"), *SMALL,
            "--set", "algorithm.islands=3")
    assert r.returncode == 2 and "algorithm.islands" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
