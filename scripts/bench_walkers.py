#!/usr/bin/env python
"""Walker benchmark: captures x robots x seeds, default settings, a time budget per run.

For every combination it runs ``gaitevo run`` with the built-in defaults (only the
capture, the robot and the seed named; ``--set`` adds more), stopping at the
generation a 20 s walker appears (``stop_at_walker``) or at the budget, then
re-simulates the run's longest walker in native MuJoCo. One table (capture, robot, seed,
time and generation of the first 20 s walker, distance / reference distance, heading
drift, mean correction, and how human the walk is: stride length and cadence against
the capture's, Froude-normalised, and the joints' DTW distance over the gait cycle,
from :func:`gaitevo.analysis.similarity.similarity`) and a JSON file::

    python scripts/bench_walkers.py --budget 900 --seeds 0 1 2 --json bench_walkers.json
    python scripts/bench_walkers.py --captures cmu:35_01 --robots op3 --budget 900

Native backend on a CPU; MJX where JAX sees a GPU (``--backend`` overrides). On a
bigger machine ``--jobs J`` runs J combinations side by side, each process pinned to its
own share of the CPUs (``--jobs 8`` on 16 cores: 2 cores a run, as on the dev box)::

    python scripts/bench_walkers.py --seeds 0 1 2 --jobs 8 --backend native --json b.json
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import multiprocessing
import os
import sys
import tempfile
import time
from pathlib import Path

CAPTURES = {
    "35_01": "cmu:35_01",
    "02_01": "cmu:02_01",
    "16_15": "data:more/16_15.amc",
    "sfu_0007": "data:more/0007_Walking001.bvh",
    "bandai_1": "data:more/dataset-1_walk_normal_001.bvh",
    "bandai_2": "data:more/dataset-2_walk_normal_001.bvh",
}
ROBOTS = {"qrio": "qrio", "op3": str(Path(__file__).resolve().parents[2] / "shared" / "robots"
                                     / "robotis_op3" / "scene.xml")}


def files_of(capture: str) -> list[str]:
    if capture == "builtin":  # the built-in normative gait (configs/default.yaml)
        return []
    if capture.endswith(".amc"):  # its ASF beside it: subject number before the '_'
        stem = Path(capture).name.split("_")[0]
        return [capture.rsplit("/", 1)[0] + f"/{stem}.asf", capture]
    return [capture]


def similarity_columns(run_dir, k) -> dict:
    """The similarity summary of solution ``k`` as benchmark columns (None where the
    walk has too few strides to measure): stride length and cadence as ratios to the
    human's (Froude-normalised: 1.0 is the human's), joint DTW (deg), and the walk in
    the robot's own world (walked s, distance, heading, lateral drift), its
    human-likeness, gait features and which of the similarity targets it meets."""
    from gaitevo.analysis.similarity import similarity
    sim = similarity(run_dir, k)
    s, st = sim["summary"], sim["summary"]["stride_time_ratio"]
    return {"own_world": {"walked_s": sim["walked_s"], "distance_m": sim["distance_m"],
                          "heading_deg": s["heading_deg"], "lateral_m": s["lateral_m"]},
            "stride_ratio": s["stride_length_ratio"],
            "reference_stride_ratio": s["reference_stride_length_ratio"],
            "cadence_ratio": 1.0 / st if st else None, "joint_dtw_deg": s["joint_dtw_deg"],
            "human_likeness": sim.get("human_likeness"),
            "gait": {k: v["robot"] for k, v in (sim.get("gait") or {}).items()},
            "targets_met": {t["feature"]: t["met"] for t in sim.get("targets", ())}}


def one(capture, robot, seed, budget_s, backend, sets, root: Path,
        config: str = "default") -> dict:
    import gaitevo
    from gaitevo.robot import load_robot
    from gaitevo.analysis.evaluate import evaluate
    name = f"{Path(capture).stem.replace(':', '_')}_{Path(robot).stem}_s{seed}"
    cfg = {"name": name, "robot": robot, "reference": {"files": files_of(capture)},
           "seed": seed, "backend": backend, "time_limit_s": budget_s, "generations": 100000,
           "stop_at_walker": True, "export": False, "checkpoint": {"every": 2}}
    t0 = time.perf_counter()
    res = gaitevo.run(config, out=root / name, overrides=[f"{k}={v}" for k, v in
                                                            _flatten(cfg)] + list(sets),
                      progress=False)
    wall = time.perf_counter() - t0
    ep = res.config.episode.duration_s
    first = next((r for r in res.history if r["best_duration_s"] >= ep - 1e-6), None)
    k = res.best
    ev = evaluate(res.run_dir, k, native=True)
    return {"capture": capture, "robot": load_robot(res.config.robot).name, "seed": seed,
            "walker": first is not None, "first_walker_s": first["wall_s"] if first else None,
            "first_walker_generation": first["generation"] if first else None,
            "run_wall_s": wall, "generations": res.generation,
            "native_duration_s": ev["duration_s"], "native_fell": ev["fell"],
            "distance_m": ev["distance_m"], "reference_distance_m": ev["reference_distance_m"],
            "distance_ratio": ev["distance_m"] / max(ev["reference_distance_m"], 1e-9),
            "heading_deg": ev["heading_deg"], "lateral_m": ev["lateral_m"],
            "mean_correction_rad": ev["mean_correction_rad"],
            **similarity_columns(res.run_dir, k)}


def _pin(cores) -> None:
    """Worker initializer: take one share of the CPUs before anything imports JAX."""
    os.sched_setaffinity(0, cores.get())


def run_all(combos, jobs: int, budget_s, backend, sets, root: Path, log=None,
            config: str = "default") -> list[dict]:
    """:func:`one` for every ``(capture, robot, seed)``, ``jobs`` processes side by
    side, each on ``len(cpus) // jobs`` cores; rows in the order of ``combos``."""
    if jobs <= 1:
        rows = []
        for c in combos:
            rows.append(one(*c, budget_s, backend, sets, root, config))
            if log:
                log(rows[-1])
        return rows
    cpus = sorted(os.sched_getaffinity(0))
    per = len(cpus) // jobs
    if per < 1:
        raise SystemExit(f"--jobs {jobs}: only {len(cpus)} CPUs")
    ctx = multiprocessing.get_context("spawn")
    cores = ctx.Queue()
    for j in range(jobs):
        cores.put(set(cpus[j * per:(j + 1) * per]))
    rows = [None] * len(combos)
    with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_pin,
                                                initargs=(cores,)) as pool:
        futs = {pool.submit(one, *c, budget_s, backend, sets, root, config): i
                for i, c in enumerate(combos)}
        for f in concurrent.futures.as_completed(futs):
            rows[futs[f]] = f.result()
            if log:
                log(rows[futs[f]])
    return rows


def _flatten(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flatten(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", json.dumps(v)


def _f(v, w, d):
    return f"{v:{w}.{d}f}" if v is not None else f"{'-':>{w}s}"


def table(rows) -> str:
    head = (f"{'capture':34s} {'robot':5s} {'seed':>4s} {'walker at (s)':>13s} {'gen':>5s} "
            f"{'dist/ref':>8s} {'heading':>8s} {'lateral':>8s} {'corr (rad)':>10s} "
            f"{'stride':>6s} {'cadence':>7s} {'DTW deg':>7s}")
    out = [head]
    for r in rows:
        at = f"{r['first_walker_s']:.0f}" if r["walker"] else f"none ({r['run_wall_s']:.0f})"
        gen = str(r["first_walker_generation"]) if r["walker"] else str(r["generations"])
        out.append(f"{r['capture']:34s} {r['robot']:5s} {r['seed']:4d} {at:>13s} {gen:>5s} "
                   f"{r['distance_ratio']:8.2f} {r['heading_deg']:+8.1f} "
                   f"{r['lateral_m']:+8.2f} {r['mean_correction_rad']:10.4f} "
                   f"{_f(r.get('stride_ratio'), 6, 2)} {_f(r.get('cadence_ratio'), 7, 2)} "
                   f"{_f(r.get('joint_dtw_deg'), 7, 1)}")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--captures", nargs="+", default=list(CAPTURES.values()),
                   help="capture names or paths, or builtin (default: every walk in "
                   "../shared/mocap)")
    p.add_argument("--robots", nargs="+", default=["qrio"], help="qrio, op3 or paths")
    p.add_argument("--seeds", nargs="+", type=int, default=[0])
    p.add_argument("--budget", type=float, default=900.0, help="seconds per run")
    p.add_argument("--backend", default="auto", help="auto, native or mjx")
    p.add_argument("--set", action="append", default=[], help="more config overrides")
    p.add_argument("--config", default="default", help="the recipe: a shipped config name "
                   "or a file (default: the built-in defaults)")
    p.add_argument("--out", help="keep the run folders here (default: a temporary folder)")
    p.add_argument("--jobs", type=int, default=1,
                   help="runs side by side, each pinned to its share of the CPUs")
    p.add_argument("--json", help="write the rows here")
    a = p.parse_args(argv)
    combos = [(capture, ROBOTS.get(robot, robot), seed) for robot in a.robots
              for capture in a.captures for seed in a.seeds]
    with tempfile.TemporaryDirectory() as tmp:
        rows = run_all(combos, a.jobs, a.budget, a.backend, a.set, Path(a.out or tmp),
                       log=lambda r: print(table([r]).splitlines()[1], file=sys.stderr,
                                           flush=True), config=a.config)
    import platform
    import jax
    info = {"machine": platform.node(), "processor": platform.processor(),
            "cpus": os.cpu_count(), "jax_devices": [str(d) for d in jax.devices()],
            "budget_s": a.budget, "config": a.config, "sets": a.set, "jobs": a.jobs,
            "cores_per_run": len(os.sched_getaffinity(0)) // max(a.jobs, 1)}
    print(table(rows))
    if a.json:
        Path(a.json).write_text(json.dumps({"info": info, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
