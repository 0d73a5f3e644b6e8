"""``gaitevo sweep SWEEP.yaml``: a grid (and zip) of runs over config keys and seeds.

Sweep file::

    base: default.yaml           # config to start from (relative to the sweep file)
    set: {generations: 10}       # overrides for every run
    grid: {algorithm.sigma: [0.02, 0.05]}   # every combination ...
    zip: {seed: [0, 1]}          # ... with these lists taken side by side

Each run gets ``OUT/<sweep>/<key=value,...>/``, the layout of ``gaitevo run``,
so each can be resumed, exported and evaluated on its own. Runs whose configs
differ only in ``seed`` and algorithm hyperparameters share every shape and
are run as one group: each generation evaluates all their offspring in **one
batched rollout** (one vmapped MJX program, or one native batch); selection
stays per run (jitted ask/tell), because a vmapped selection rounds
differently in the last bit and a member would no longer reproduce its run
alone. Other runs go in sequence. A sweep run again skips finished runs and resumes unfinished ones;
``summary.csv`` compares final hypervolume, best duration and wall time.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import yaml

from gaitevo.errors import ConfigError
from gaitevo.reference import load_reference, save_reference
from gaitevo.robot import load_robot
from gaitevo.runner.checkpoint import Checkpointer, RunLock
from gaitevo.runner.config import config_from_dict, save_config, to_dict
from gaitevo.runner.run import Runner, _write_front, _write_metrics, make_reference, resolved

VMAPPABLE = ("seed", "algorithm.sigma", "algorithm.p_mutation", "algorithm.p_crossover",
             "algorithm.eta_c", "algorithm.eta_m", "algorithm.init_sigma", "name")


def _get(d, dotted):
    for p in dotted.split("."):
        d = d[p]
    return d


def _set(d, dotted, value):
    parts = dotted.split(".")
    for p in parts[:-1]:
        d = d.setdefault(p, {})
    d[parts[-1]] = value


def expand(path) -> tuple[str, list[tuple[str, object]]]:
    path = Path(path)
    if not path.exists():
        raise ConfigError("file not found", path)
    raw = yaml.safe_load(path.read_text()) or {}
    extra = set(raw) - {"base", "set", "grid", "zip", "name"}
    if extra:
        raise ConfigError(f"unknown sweep key {sorted(extra)[0]!r} (base, set, grid, zip, name)",
                          path)
    base_path = (path.parent / raw["base"]) if raw.get("base") else None
    base = yaml.safe_load(base_path.read_text()) if base_path else {}
    for k, v in (raw.get("set") or {}).items():
        _set(base, k, v)
    grid = raw.get("grid") or {}
    zipped = raw.get("zip") or {}
    lens = {len(v) for v in zipped.values()}
    if len(lens) > 1:
        raise ConfigError("zip lists must have equal lengths", path)
    zip_rows = [dict(zip(zipped, vals)) for vals in zip(*zipped.values())] or [{}]
    grid_rows = [dict(zip(grid, vals)) for vals in itertools.product(*grid.values())] or [{}]
    members = []
    for g in grid_rows:
        for z in zip_rows:
            raw_cfg = json.loads(json.dumps(base))
            values = {**g, **z}
            for k, v in values.items():
                _set(raw_cfg, k, v)
            label = ",".join(f"{k}={v}" for k, v in values.items()) or "run"
            raw_cfg["name"] = label
            cfg = config_from_dict(raw_cfg, str(path))
            files = tuple(str((base_path.parent / f).resolve()) if base_path else f
                          for f in cfg.reference.files)
            cfg = dataclasses.replace(cfg, reference=dataclasses.replace(cfg.reference,
                                                                         files=files))
            members.append((label, cfg))
    return raw.get("name", path.stem), members


def shape_key(cfg, keys=VMAPPABLE) -> str:
    d = to_dict(cfg)
    for k in keys:
        parts = k.split(".")
        node = d
        for p in parts[:-1]:
            node = node[p]
        node.pop(parts[-1], None)
    d.pop("output_dir", None)
    return json.dumps(d, sort_keys=True)


def groups(members):
    out: dict[str, list] = {}
    for m in members:
        out.setdefault(shape_key(m[1]), []).append(m)
    return list(out.values())


def _finished(run_dir: Path, cfg) -> bool:
    f = run_dir / "front.npz"
    if not f.exists():
        return False
    with np.load(f) as z:
        return int(z["generation"]) >= cfg.generations


def run_group(members, root: Path, progress=print):
    """Run members (same shapes) together; returns one summary row per member."""
    todo = [(lab, cfg, root / lab) for lab, cfg in members if not _finished(root / lab, cfg)]
    rows = []
    if todo:
        from contextlib import ExitStack
        with ExitStack() as stack:
            for _, _, d in todo:
                stack.enter_context(RunLock(d))
            ref = None
            runners, ckpts, states, hist, gens = [], [], [], [], []
            for lab, cfg, d in todo:
                if (d / "reference.npz").exists():
                    r_ref = load_reference(d / "reference.npz")
                else:
                    ref = ref or make_reference(cfg, load_robot(cfg.robot))
                    r_ref = ref
                    save_config(resolved(cfg), d / "config.yaml")
                    save_reference(d / "reference.npz", r_ref)
                rn = Runner(cfg, d, r_ref)
                if runners:
                    rn.ev = runners[0].ev  # one batched rollout for the whole group
                runners.append(rn)
                ck = stack.enter_context(_closing(Checkpointer(d / "checkpoints",
                                                               cfg.checkpoint.max_to_keep)))
                ckpts.append(ck)
                g, st, h = rn.start(ck, restore=True, log=progress)
                states.append(st)
                hist.append(h)
                gens.append(g)
            g = min(gens)
            if len(set(gens)) > 1:
                raise ConfigError(f"sweep members of one group stopped at different "
                                  f"generations {sorted(set(gens))}; resume them one by one")
            total = todo[0][1].generations
            every = todo[0][1].checkpoint.every
            t0 = time.perf_counter()
            while g < total:
                n = min(every - g % every, total - g)
                for gg in range(g + 1, g + n + 1):
                    states = _generation(runners, states, gg, hist, t0)
                g += n
                for i, (rn, ck) in enumerate(zip(runners, ckpts)):
                    ck.save(g, states[i], {"generation": g, "history": hist[i]})
                    _write_metrics(rn.run_dir, hist[i])
                progress(f"group of {len(todo)}: generation {g}/{total}, best duration "
                         + ", ".join(f"{h[-1]['best_duration_s']:.2f}" for h in hist) + " s")
            for rn, st, h in zip(runners, states, hist):
                _write_metrics(rn.run_dir, h)
                _write_front(rn.run_dir, st, rn.cfg)
    for lab, cfg in members:
        d = root / lab
        h = [json.loads(line) for line in (d / "metrics.jsonl").read_text().splitlines()]
        rows.append({"run": lab, "group_size": len(members), "generations": h[-1]["generation"],
                     "final_hypervolume": h[-1]["hypervolume"],
                     "best_duration_s": max(r["best_duration_s"] for r in h),
                     "wall_s": h[-1]["wall_s"]})
    return rows


class _closing:
    def __init__(self, c):
        self.c = c

    def __enter__(self):
        return self.c

    def __exit__(self, *a):
        self.c.close()


def _generation(runners, states, g, hist, t0):
    keys = [rn.gen_keys(g) for rn in runners]
    Xs, asked = [], []
    for rn, st, k in zip(runners, states, keys):
        x, st = rn._ask(k[0], st)
        Xs.append(x)
        asked.append(st)
    sizes = [x.shape[0] for x in Xs]
    ev = runners[0].ev
    F_all, diag = ev(np.concatenate([np.asarray(x) for x in Xs]), keys[0][1])
    splits = np.cumsum(sizes)[:-1]
    Fs = np.split(F_all, splits)
    durs = np.split(diag["duration_s"], splits)
    states = [rn._tell(st, x, jnp.asarray(f), k[2])
              for rn, st, x, f, k in zip(runners, asked, Xs, Fs, keys)]
    for i, rn in enumerate(runners):
        hist[i].append(rn._row(g, states[i], durs[i].max(), ev.steps_per_s,
                               time.perf_counter() - t0))
    return states


def sweep(path, out=None, log=print) -> list[dict]:
    name, members = expand(path)
    root = Path(out) if out else Path(members[0][1].output_dir) / name
    root.mkdir(parents=True, exist_ok=True)
    rows = []
    for grp in groups(members):
        log(f"group of {len(grp)} run(s): {', '.join(lab for lab, _ in grp)}")
        rows += run_group(grp, root, progress=log)
    with open(root / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    log(f"{'run':36s} {'group':>5s} {'gens':>5s} {'final HV':>9s} {'best dur (s)':>12s} {'wall (s)':>9s}")
    for r in rows:
        log(f"{r['run']:36s} {r['group_size']:5d} {r['generations']:5d} "
            f"{r['final_hypervolume']:9.4f} {r['best_duration_s']:12.2f} {r['wall_s']:9.1f}")
    log(f"wrote {root / 'summary.csv'}")
    return rows
