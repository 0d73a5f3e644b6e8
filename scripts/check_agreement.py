"""Re-simulate a run's whole front in MJX and in native MuJoCo, per solver setting.

Any MJX result should be re-checkable outside JAX; with contacts, how well the two
agree depends on how far the constraint solver is converged. Example (dev box)::

    python scripts/check_agreement.py results/qrio_default --physics 2,6 4,8 10,20
    python scripts/check_agreement.py results/qrio_default --physics run --impl warp

prints each solution's duration and distance in both backends for each
``iterations,ls_iterations`` pair (solver Newton) and writes JSON (``--json``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import jax
import numpy as np

from gaitevo.rollout import make_evaluator
from gaitevo.runner.build import make_problem_from, open_run


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--physics", nargs="+", default=["4,8"],
                    help="iterations,ls_iterations pairs (Newton); 'run' = the run's own")
    ap.add_argument("--impl", default="jax", choices=["jax", "warp"],
                    help="MJX implementation on the mjx side (warp: needs mujoco-warp)")
    ap.add_argument("--json", default="agreement.json")
    a = ap.parse_args()
    files = open_run(a.run_dir)
    dev = jax.devices()[0]
    rows = []
    for spec in a.physics:
        phys = files.cfg.physics
        if spec != "run":
            it, ls = (int(v) for v in spec.split(","))
            phys = dataclasses.replace(phys, solver="newton", iterations=it, ls_iterations=ls)
        cfg = dataclasses.replace(files.cfg, physics=dataclasses.replace(phys, impl=a.impl))
        out = {}
        for be in ("native", "mjx"):
            pb = make_problem_from(cfg, files.ref, be)
            ev = make_evaluator(pb, cfg.objectives, be)
            t = time.perf_counter()
            _, d = ev(files.X, jax.random.key(0))
            out[be] = {"duration_s": d["duration_s"].mean(1).tolist(),
                       "distance_m": d["distance_m"].mean(1).tolist(),
                       "wall_s": time.perf_counter() - t}
        dd = np.abs(np.subtract(out["mjx"]["duration_s"], out["native"]["duration_s"]))
        rows.append({"physics": spec, "iterations": int(pb.model.opt.iterations),
                     "ls_iterations": int(pb.model.opt.ls_iterations), **out,
                     "max_duration_diff_s": float(dd.max())})
        print(f"physics {spec}: Newton {pb.model.opt.iterations}/{pb.model.opt.ls_iterations} "
              f"on {getattr(dev, 'device_kind', dev.platform)}")
        print(f"{'k':>3s} {'native s':>9s} {'mjx s':>7s} {'native m':>9s} {'mjx m':>7s}")
        for k in range(len(files.X)):
            print(f"{k:3d} {out['native']['duration_s'][k]:9.2f} {out['mjx']['duration_s'][k]:7.2f} "
                  f"{out['native']['distance_m'][k]:9.2f} {out['mjx']['distance_m'][k]:7.2f}")
    with open(a.json, "w") as f:
        json.dump({"run_dir": a.run_dir, "device": getattr(dev, "device_kind", dev.platform),
                   "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
