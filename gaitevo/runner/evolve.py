"""A minimal evolution loop: NSGA-II over the population evaluator.

Rollouts run on the chosen backend; selection (ranking, crowding, survival,
variation) runs in JAX. Progress per generation: best walking time,
hypervolume of (duration, modification) against ``(0, max_delta)``, steps/s.
The full runner (configs, checkpoints, resume, sweeps, export) builds on this.
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from gaitevo.evo import NSGA2, NSGA2Config, hypervolume
from gaitevo.policy import PolicyConfig, init_params
from gaitevo.rollout import EpisodeConfig, make_evaluator, make_problem


def evolve(robot, reference, pop_size=32, generations=10, duration_s=4.0, seed=0,
           backend="auto", out_dir=None, weight_bound=3.0, init_sigma=0.3, log=print):
    pb = make_problem(robot, reference, EpisodeConfig(duration_s=duration_s), PolicyConfig())
    ev = make_evaluator(pb, ("duration", "modification"), backend=backend)
    algo = NSGA2(NSGA2Config(pop_size=pop_size, n_dims=pb.n_params, lo=-weight_bound,
                             hi=weight_bound, mutation="gaussian", sigma=0.02, p_mutation=0.1))
    rng = np.random.default_rng(seed)
    base = init_params(pb.policy, pb.n_obs, rng)
    X = base + init_sigma * rng.normal(size=(pop_size, pb.n_params)).astype(np.float32)
    X[0] = base
    key = jax.random.key(seed)
    key, k = jax.random.split(key)
    F, diag = ev(X, k)
    state = algo.init(jnp.asarray(X), jnp.asarray(F))
    ref_pt = jnp.array([0.0, PolicyConfig().max_delta_rad])
    history = []
    ask, tell = jax.jit(algo.ask), jax.jit(algo.tell)
    t0 = time.perf_counter()
    for g in range(1, generations + 1):
        key, ka, ke = jax.random.split(key, 3)
        Xo, state = ask(ka, state)
        Fo, _ = ev(np.asarray(Xo), ke)
        state = tell(state, Xo, jnp.asarray(Fo))
        Fp = np.asarray(state.F)
        hv = float(hypervolume(jnp.asarray(Fp), ref_pt))
        row = {"generation": g, "best_duration_s": float(-Fp[:, 0].min() * duration_s),
               "hypervolume": hv, "front_size": int((np.asarray(state.rank) == 0).sum()),
               "steps_per_s": ev.steps_per_s, "wall_s": time.perf_counter() - t0}
        history.append(row)
        log(f"gen {g:4d}  best duration {row['best_duration_s']:6.2f} s  HV {hv:.4f}  "
            f"front {row['front_size']:3d}  {row['steps_per_s'] / 1e3:7.1f} k steps/s")
    front = np.asarray(state.rank) == 0
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        Fp = np.asarray(state.F)[front]
        with open(out / "front.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["duration_fraction", "modification_rad"])
            for r in Fp:
                w.writerow([-r[0], r[1]])
        np.savez(out / "front.npz", F=Fp, X=np.asarray(state.X)[front])
        (out / "metrics.jsonl").write_text("".join(json.dumps(h) + "\n" for h in history))
    return state, history
