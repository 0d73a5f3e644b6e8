#!/usr/bin/env python
"""How robust a run's walker was, generation by generation: its checkpoints re-simulated.

A run that stops at its time limit reports the last generation's front, and
the front's longest walker of generation 85 may walk more perturbed worlds than
that of generation 115 (docs/RESULTS.md has such a run). For each kept
checkpoint of ``RUN_DIR`` (every ``checkpoint.every`` generations; keep more
than the default two with ``checkpoint.max_to_keep``) this takes the first
front's ``--top`` longest walkers (the least corrected first among equals) and
re-simulates each natively in ``--trials`` worlds of each robustness kind
(:mod:`gaitevo.analysis.robustness`; ``--kinds`` a subset, such as the pushes and
"all at once" that decide most runs), drawn apart from evolution's. One table
and a JSON file::

    python scripts/robust_history.py RUN_DIR --every 2 --kinds "push 0.14 m/s" "all at once" \\
        --json history.json

(``--every 2``: every second kept checkpoint, counted back from the last.)

A controller counts as robust when it walks at least ``--need`` of every
single kind's worlds and ``--need-all`` of "all at once" (of the kinds asked).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def front_of(abstract, ckpt, step: int):
    """``(X, F)`` of checkpoint ``step``'s first front (as ``front.npz`` has it)."""
    from gaitevo.runner.files import front_arrays
    # as numpy: read on this host whatever devices wrote it (a GPU run's)
    state, _ = ckpt.restore(step, abstract, host=True)
    return front_arrays(state.algo)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--every", type=int, default=1,
                    help="every this many kept checkpoints (the last one always)")
    ap.add_argument("--from-generation", type=int, default=0)
    ap.add_argument("--top", type=int, default=1, help="longest walkers of each front")
    ap.add_argument("--trials", type=int, default=50, help="worlds per kind")
    ap.add_argument("--seed", type=int, default=0, help="evaluation seed")
    ap.add_argument("--kinds", nargs="+", default=None, help="robustness kinds (default: all)")
    ap.add_argument("--need", type=float, default=0.9)
    ap.add_argument("--need-all", type=float, default=0.8)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)

    import numpy as np
    from gaitevo.errors import GaitevoError
    from gaitevo.objectives import longest_first, natural_values
    from gaitevo.reference import load_reference
    from gaitevo.runner.build import RunFiles
    from gaitevo.runner.config import load_run_config
    from gaitevo.analysis.robustness import KINDS, is_robust, robustness
    from gaitevo.runner.run import read_checkpoints

    run = a.run_dir
    bad = [f"--kinds {k!r}: not a kind ({', '.join(KINDS)})" for k in (a.kinds or [])
           if k not in KINDS]
    for name, v, lo, hi in (("--every", a.every, 1, 10**6), ("--top", a.top, 1, 64),
                            ("--trials", a.trials, 1, 4096), ("--seed", a.seed, 0, 2**31 - 1)):
        if not lo <= v <= hi:
            bad.append(f"{name} {v}: must be in [{lo}, {hi}]")
    for name, v in (("--need", a.need), ("--need-all", a.need_all)):
        if not 0 <= v <= 1:  # NaN fails too
            bad.append(f"{name} {v}: must be a share in [0, 1]")
    if bad:
        print(f"robust_history: {bad[0]}", file=sys.stderr)
        return 2
    try:
        cfg = load_run_config(run / "config.yaml")
        ref = load_reference(run / "reference.npz")
        ckpt, abstract = read_checkpoints(run, cfg, ref)
        steps = [s for s in ckpt.steps() if s >= a.from_generation]
        if not steps:
            raise GaitevoError("no checkpoints (at or past --from-generation)", run)
    except GaitevoError as e:
        print(f"robust_history: {e}", file=sys.stderr)
        return 2
    steps = sorted(set(steps[::-1][::a.every]))
    kinds = {k: KINDS[k] for k in (a.kinds or KINDS)}
    rows = []
    head = f"{'gen':>5} {'sol':>4} {'dur s':>6} " + " ".join(f"{k[:12]:>12}" for k in kinds)
    print(head + "  robust")
    for step in steps:
        try:
            X, F = front_of(abstract, ckpt, step)
        except ValueError as e:
            print(f"{step:>5}  unreadable ({e})")
            continue
        files = RunFiles(run, cfg, ref, X, F, step)
        v = natural_values(F, cfg.objectives)  # duration: a share of the episode
        dur = v[:, list(cfg.objectives).index("duration")] * cfg.episode.duration_s \
            if "duration" in cfg.objectives else np.full(len(F), np.nan)
        for k in longest_first(F, cfg.objectives)[:a.top].tolist():
            t = time.perf_counter()
            rob = robustness(run, k, a.trials, a.seed, kinds=kinds, files=files)
            sh = {n: r["walk_share"] for n, r in rob["kinds"].items()}
            ok = is_robust(sh, a.need, a.need_all)
            rows.append({"generation": step, "solution": k, "duration_s": float(dur[k]),
                         "shares": sh, "robust": bool(ok), "wall_s": time.perf_counter() - t,
                         "X": X[k].tolist()})
            print(f"{step:>5} {k:>4} {dur[k]:6.2f} " + " ".join(
                f"{100 * sh[n]:>11.0f}%" for n in kinds) + f"  {'yes' if ok else 'no'}",
                flush=True)
    if a.json:
        a.json.write_text(json.dumps({"run": str(run), "trials": a.trials, "seed": a.seed,
                                      "need": a.need, "need_all": a.need_all,
                                      "kinds": kinds, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
