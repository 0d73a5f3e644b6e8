#!/usr/bin/env python
"""Robust-walker benchmark: time to a walker and how robust it is, per capture and seed.

For every capture and seed it runs a config (a shipped name or a file; ``--set``
adds overrides), stopping at the generation whose best controller walked the
whole episode in every one of its trial worlds at full perturbation strength
(``stop_at_walker``) or at the budget; then it re-simulates the run's longest
walker in ``--trials`` native worlds of each robustness kind
(:mod:`gaitevo.analysis.robustness`: pushes of 10 and 20 N, sensor noise, start
pose, friction, masses, motors, all at once). One table, with the machine or
card, and a JSON file::

    python scripts/bench_robust.py --config qrio_robust --captures builtin cmu:35_01 \\
        --seeds 0 1 2 --budget 1200 --json bench_robust.json

``--runs DIR ...`` measures finished runs instead (made elsewhere: a GPU sitting's
``gaitevo run gpu``), their robustness re-simulated here; ``--machine``
names what ran them.

A walker counts as robust when it walks the whole episode in at least 90 % of the
worlds of every single kind and 80 % of "all at once" (``--need``, ``--need-all``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from bench_walkers import files_of, similarity_columns  # noqa: E402  (shared with the walker benchmark)


def machine() -> str:
    import jax
    dev = jax.devices()[0]
    if dev.platform == "gpu":
        return getattr(dev, "device_kind", "gpu")
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo")
                if ln.startswith("model name")), platform.processor()) \
        if os.path.exists("/proc/cpuinfo") else platform.processor()
    return f"{cpu}, {len(os.sched_getaffinity(0))} cores"


def one(config, capture, seed, budget_s, sets, trials, root: Path, need, need_all) -> dict:
    import gaitevo
    out = root / f"{capture.replace(':', '_').replace('/', '_')}_s{seed}"
    over = [f"seed={seed}", f"time_limit_s={budget_s}", "generations=100000", "export=false",
            f"reference.files={json.dumps(files_of(capture))}", *sets]
    t = time.perf_counter()
    res = gaitevo.run(config, out=out, overrides=over, progress=False)
    return measured(res, capture, seed, trials, need, need_all, time.perf_counter() - t)


def measured(res, capture, seed, trials, need, need_all, wall=None) -> dict:
    """The row of a finished run (``gaitevo.run``'s or ``gaitevo.load_run``'s result):
    its reported walker's robustness in ``trials`` native worlds of each kind."""
    from gaitevo.analysis.robustness import is_robust, robustness
    out, k = res.run_dir, res.best
    rob = robustness(out, k, trials)
    shares = {n: r["walk_share"] for n, r in rob["kinds"].items()}
    return {"capture": capture, "seed": seed, "generation": res.generation,
            "run_wall_s": res.last["wall_s"], "process_wall_s": wall,
            "physics_steps": sum(r["physics_steps"] for r in res.history),
            "walked_s": float(res.duration_s[k]) if res.duration_s is not None else None,
            "shares": shares,
            "robust": is_robust(shares, need, need_all),
            **similarity_columns(out, k),
            "run_dir": str(out)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="qrio_robust")
    ap.add_argument("--captures", nargs="+", default=["builtin"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument("--budget", type=float, default=1200.0, help="seconds a run")
    ap.add_argument("--trials", type=int, default=50, help="worlds per robustness kind")
    ap.add_argument("--need", type=float, default=0.9)
    ap.add_argument("--need-all", type=float, default=0.8)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--out", default="runs/bench_robust")
    ap.add_argument("--json", default="bench_robust.json")
    ap.add_argument("--runs", nargs="+", metavar="RUN_DIR",
                    help="measure these finished runs instead (runs made elsewhere, e.g. "
                         "on a GPU; robustness re-simulated here, natively)")
    ap.add_argument("--machine", help="what ran --runs (default: this machine)")
    a = ap.parse_args()
    rows, where = [], a.machine or machine()

    def runs():
        if not a.runs:
            for capture in a.captures:
                for seed in a.seeds:
                    yield capture, seed, one(a.config, capture, seed, a.budget, a.set,
                                             a.trials, Path(a.out), a.need, a.need_all)
            return
        import gaitevo
        for d in a.runs:
            res = gaitevo.load_run(d)
            capture = ",".join(map(str, res.config.reference.files)) or "builtin"
            yield capture, res.config.seed, measured(res, capture, res.config.seed, a.trials,
                                                     a.need, a.need_all)

    for capture, seed, r in runs():
        rows.append(r)
        kinds = " ".join(f"{100 * v:.0f}" for v in r["shares"].values())
        print(f"{capture:28s} seed {seed}: generation {r['generation']:4d} "
              f"{r['run_wall_s']:7.0f} s  walked {r['walked_s']:.2f} s  robust "
              f"{'yes' if r['robust'] else 'no '}  shares % [{kinds}]", flush=True)
    print(f"machine: {where}; kinds: {', '.join(rows[0]['shares']) if rows else '-'}")
    Path(a.json).write_text(json.dumps({"machine": where, "config": None if a.runs else a.config,
                                        "runs": a.runs, "sets": a.set,
                                        "budget_s": a.budget, "trials": a.trials,
                                        "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
