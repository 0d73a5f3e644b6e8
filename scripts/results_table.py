"""The flagship runs' tables for docs/RESULTS.md, from their exports (no simulation).

    python scripts/results_table.py [RESULTS_DIR] [--json out.json]

One Markdown table of the walkers (own world, robustness per kind, run time) and one of how
human they walk (human-likeness and the walker targets), from each ``RUN/export/``'s
``robustness.json`` and ``similarity.json`` and the run's ``metrics.jsonl`` and ``config.yaml``;
a sweep's folder (its ``summary.csv``) gives a row per member, ``SWEEP/MEMBER``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml


def _robot_name(robot: str) -> str:
    """The robot's own name (its robot YAML's), else the file's."""
    from gaitevo.errors import GaitevoError
    from gaitevo.robot import load_robot
    try:
        return load_robot(robot).name
    except GaitevoError:
        return Path(robot).stem


def run_dirs(root: Path) -> list[Path]:
    """The exported runs under ``root``: its run folders, and each sweep's members
    (a folder with a ``summary.csv``)."""
    found = []
    for p in sorted(root.iterdir()):
        if (p / "summary.csv").is_file():
            found += [m for m in sorted(p.iterdir()) if (m / "export" / "similarity.json").exists()]
        elif (p / "export" / "similarity.json").exists():
            found.append(p)
    return found


def rows(root: Path) -> list[dict]:
    out = []
    for d in run_dirs(root):
        ex = d / "export"
        sim = json.loads((ex / "similarity.json").read_text())
        rob = json.loads((ex / "robustness.json").read_text())
        cfg = yaml.safe_load((d / "config.yaml").read_text())
        hist = [json.loads(ln) for ln in (d / "metrics.jsonl").read_text().splitlines() if ln]
        last = hist[-1]
        t = {x["feature"]: x for x in sim.get("targets", [])}
        out.append({
            "run": d.relative_to(root).as_posix(), "robot": _robot_name(str(cfg["robot"])),
            "capture": ", ".join(cfg["reference"]["files"]) or "built-in",
            "solution": sim["solution"], "generation": last["generation"],
            "wall_s": last.get("walker_check_wall_s", last["wall_s"]),
            "checked": last.get("walker_check_share"),
            "walked_s": sim["walked_s"], "distance_m": sim["distance_m"],
            "heading_deg": sim["summary"]["heading_deg"], "lateral_m": sim["summary"]["lateral_m"],
            "shares": {k: v["walk_share"] for k, v in rob["kinds"].items()},
            "human_likeness": sim.get("human_likeness"),
            "targets": {k: (v["ratio"] if v["ratio"] is not None else v["robot"], v["met"])
                        for k, v in t.items()}})
    return out


def fmt(x, f="{:.2f}"):
    return "-" if x is None else f.format(x)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default="results")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    rs = rows(Path(a.root))
    if not rs:
        print(f"results_table: no exported runs in {a.root}", file=sys.stderr)
        return 2
    kinds = ["push"] + [k for k in rs[0]["shares"] if not k.startswith("push")] + ["strong push"]
    print("| run | robot, capture | generation, run time | own world: distance, heading, "
          "sideways | pushes | " + " / ".join(kinds) + " (%) |")
    print("|---|---|---|---|---|---|")
    for r in rs:
        push = [k for k in r["shares"] if k.startswith("push")]
        print(f"| `{r['run']}` | {r['robot']}, {r['capture']} | {r['generation']}, "
              f"{r['wall_s']:.0f} s | {r['distance_m']:.2f} m, {r['heading_deg']:+.1f} deg, "
              f"{r['lateral_m']:+.2f} m | {' and '.join(k[5:] for k in push)} | "
              + "/".join(f"{100 * v:.0f}" for v in r["shares"].values()) + " |")
    print()
    names = list(rs[0]["targets"])
    print("| run | human-likeness | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for r in rs:
        cells = []
        for n in names:
            v, met = r["targets"].get(n, (None, None))
            cells.append(fmt(v) + ("" if met is None else (" ✓" if met else " ✗")))
        print(f"| `{r['run']}` | {fmt(r['human_likeness'], '{:.0f}')} | " + " | ".join(cells)
              + " |")
    if a.json:
        Path(a.json).write_text(json.dumps(rs, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
