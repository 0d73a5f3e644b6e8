"""``gaitevo sweep SWEEP.yaml``: a grid (and zip) of runs over config keys and seeds.

Sweep file::

    base: default.yaml           # config to start from (relative to the sweep file,
                                 # or a shipped config's name: ``base: gpu``)
    set: {generations: 10}       # overrides for every run
    grid: {algorithm.sigma: [0.02, 0.05]}   # every combination ...
    zip: {seed: [0, 1]}          # ... with these lists taken side by side

Each run gets ``OUT/<sweep>/<key=value,...>/``, the layout of ``gaitevo run``,
so each can be resumed, exported and evaluated on its own. A member that
changes ``algorithm.name`` starts from that algorithm's defaults (the base's
settings of its own algorithm do not carry over), keeping the base's
``weight_bound`` and ``init_sigma``. Runs that share every shape (all but
seed, name, algorithm and the reference's capture and retargeting: the same
robot, episode, controller and reference length) are one group: each
generation evaluates all their controllers in **one batched rollout** through
the same loop as ``gaitevo run`` (:mod:`gaitevo.runner.loop`), each with its
own keys and its own reference's tables, so every member equals its solo run
(a sweep of every capture is one batch). A sweep run again skips finished runs and resumes
unfinished ones; each member whose config says ``export: true`` is exported as
``gaitevo run`` would; ``summary.csv`` compares final hypervolume, best duration,
distance, wall time, the time to a walker and, where exported, the walker's
robustness and its walk in its own world (:mod:`gaitevo.analysis.sweep`).
"""

from __future__ import annotations

import itertools
import json
import time
from pathlib import Path

import numpy as np

from gaitevo.errors import ConfigError
from gaitevo.reference import load_reference
from gaitevo.robot import load_robot
from gaitevo.runner.config import config_from_dict, to_dict
from gaitevo.runner.build import make_reference, resolved
from gaitevo.runner.run import make_engine, orchestrate, walked_row
from gaitevo.runner.walker_check import checks
from gaitevo.yamlio import read_yaml_mapping

GROUP_FREE = ("seed", "name", "algorithm", "output_dir")
#: what of ``reference`` members of one group share: their tables' length
REFERENCE_SHAPE = ("duration_s", "control_hz")
COMMON_ALGO = ("weight_bound", "init_sigma")


def _set(d, dotted, value):
    parts = dotted.split(".")
    for p in parts[:-1]:
        d = d.setdefault(p, {})
        if not isinstance(d, dict):
            raise ConfigError(f"{dotted}: {p!r} is not a mapping")
    d[parts[-1]] = value


def _base_path(path: Path, base) -> Path:
    """A sweep's ``base``: the file beside the sweep file, else the shipped config of
    that name (``gpu`` or ``gpu.yaml``)."""
    from gaitevo.runner.shipped import shipped, shipped_config
    p = path.parent / str(base)
    if p.exists():
        return p
    configs = shipped()  # reads every shipped file: once
    found = shipped_config(base, configs)
    if found is not None:
        return found
    raise ConfigError(f"base: {str(base)!r} is neither a file beside the sweep file nor a "
                      f"shipped config ({', '.join(configs)})", path)


def _member(base: dict, values: dict) -> dict:
    raw = json.loads(json.dumps(base))
    new_algo = values.get("algorithm.name")
    algo = raw.get("algorithm") or {}
    if new_algo is not None and new_algo != algo.get("name", "nsga2"):
        raw["algorithm"] = {k: v for k, v in algo.items() if k in COMMON_ALGO}
    for k, v in values.items():
        _set(raw, k, v)
    return raw


def _label(v) -> str:
    """A value as a member's label: a list of capture files by their names
    (``reference.files=35_01``, ``16_15+16``; ``builtin``: none, the built-in gait)."""
    if isinstance(v, list):
        return "+".join(Path(str(x).split(":")[-1]).stem for x in v) or "builtin"
    return str(v)


def expand(path) -> tuple[str, list[tuple[str, object]]]:
    """``(sweep name, [(label, Config)])`` of a sweep file."""
    path = Path(path)
    raw = read_yaml_mapping(path, ConfigError, "sweep file")
    extra = set(raw) - {"base", "set", "grid", "zip", "name"}
    if extra:
        raise ConfigError(f"unknown sweep key {sorted(extra)[0]!r} (base, set, grid, zip, name)",
                          path)
    base_path = _base_path(path, raw["base"]) if raw.get("base") else None
    base = read_yaml_mapping(base_path, ConfigError, "config") if base_path else {}
    for k, v in (raw.get("set") or {}).items():
        _set(base, k, v)
    grid, zipped = raw.get("grid") or {}, raw.get("zip") or {}
    for section, d in (("grid", grid), ("zip", zipped)):
        if not isinstance(d, dict) or not all(isinstance(v, list) and v for v in d.values()):
            raise ConfigError(f"{section}: a mapping of key -> non-empty list", path)
    if len({len(v) for v in zipped.values()}) > 1:
        raise ConfigError("zip lists must have equal lengths", path)
    zip_rows = [dict(zip(zipped, vals)) for vals in zip(*zipped.values())] or [{}]
    grid_rows = [dict(zip(grid, vals)) for vals in itertools.product(*grid.values())] or [{}]
    members = []
    for g in grid_rows:
        for z in zip_rows:
            values = {**g, **z}
            label = ",".join(f"{k}={_label(v)}" for k, v in values.items()) or "run"
            raw_cfg = _member(base, values)
            raw_cfg["name"] = label.replace("/", "_")
            cfg = config_from_dict(raw_cfg, str(path),
                                   base=base_path.parent if base_path else path.parent)
            members.append((label, cfg))
    return str(raw.get("name", path.stem)), members


def shape_key(cfg) -> str:
    d = to_dict(cfg)
    for k in GROUP_FREE:
        d.pop(k, None)
    d["reference"] = {k: v for k, v in (d.get("reference") or {}).items()
                      if k in REFERENCE_SHAPE}
    return json.dumps(d, sort_keys=True)


def groups(members):
    out: dict[str, list] = {}
    for m in members:
        out.setdefault(shape_key(m[1]), []).append(m)
    return list(out.values())


def _finished(run_dir: Path, cfg) -> bool:
    """Whether the member ran all its generations, or stopped at its walker (its
    last row a walker of the whole episode that passed the walker check, if any)."""
    f = run_dir / "front.npz"
    if not f.exists():
        return False
    with np.load(f) as z:
        if int(z["generation"]) >= cfg.generations:
            return True
    try:
        row = json.loads((run_dir / "metrics.jsonl").read_text().splitlines()[-1])
        walked = walked_row(row, cfg.episode.duration_s)
    except (OSError, IndexError, ValueError, KeyError):
        return False
    checked = checks(cfg, cfg.episode.perturb)
    return bool(cfg.stop_at_walker and walked and row.get(
        "walker_check_share", 0.0 if checked else 1.0) >= cfg.walker_share)


def run_group(members, root: Path, log=print) -> list[tuple[str, object, Path]]:
    """Run members (same shapes) together (those not yet finished); ``[(label,
    config, run folder)]`` of every member."""
    todo = [(lab, resolved(cfg), root / cfg.name) for lab, cfg in members
            if not _finished(root / cfg.name, cfg)]
    if todo:
        _run_together(todo, log)
    return [(lab, cfg, root / cfg.name) for lab, cfg in members]


def _run_together(todo, log):
    dirs = [d for _, _, d in todo]
    robot, made = load_robot(todo[0][1].robot), {}
    refs = []
    for _, c, d in todo:  # each member's own (members of one capture: one reference)
        if (d / "reference.npz").exists():
            refs.append(load_reference(d / "reference.npz"))
        else:
            key = json.dumps(to_dict(c).get("reference"), sort_keys=True)
            if key not in made:
                made[key] = make_reference(c, robot)
            refs.append(made[key])
    same = all(_same_reference(r, refs[0]) for r in refs)
    ref = refs[0] if same else refs
    cfg0 = todo[0][1]
    engine = make_engine([c for _, c, _ in todo], ref)
    g, states, hist = orchestrate(engine, dirs, ref, True, cfg0.generations,
                                  time.perf_counter(), log=log)
    log(f"group of {len(todo)}: generation {g}/{cfg0.generations}, best duration "
        + ", ".join(f"{h[-1]['best_duration_s']:.2f}" for h in hist) + " s")


def _same_reference(a, b) -> bool:
    """Whether two references are the same tables (a member's saved one and another's
    built anew are: a seed sweep stays one problem)."""
    return a is b or all(np.array_equal(x, y) for x, y in zip(a.arrays, b.arrays))


def sweep(path, out=None, log=print):
    """Run every member of sweep file ``path``, a group at a time: ``(name, root,
    [(label, config, run folder, group size)])``; :func:`gaitevo.analysis.sweep.summarise`
    exports and compares them (what ``gaitevo sweep`` does next)."""
    name, members = expand(path)
    root = Path(out) if out else Path(members[0][1].output_dir) / name
    done = []
    for grp in groups(members):
        log(f"group of {len(grp)} run(s): {', '.join(lab for lab, _ in grp)}")
        done += [(*m, len(grp)) for m in run_group(grp, root, log=log)]
    return name, root, done
