"""``gaitevo runs [DIR]`` and ``gaitevo compare RUN...``: run folders at a glance.

Both read only what a run folder holds (``config.yaml``, ``metrics.jsonl``,
``front.npz``, an export's ``robustness.json`` and ``similarity.json``, the run
folder's own, or the ``robustness_K.json`` / ``similarity_K.json`` that ``gaitevo
evaluate`` writes for the chosen walker),
so they cost no simulation: a run never exported shows ``-`` where a table
would need one (``gaitevo export RUN`` writes them).
"""

from __future__ import annotations

import json
from pathlib import Path

from gaitevo.errors import GaitevoError

COLUMNS = (("run", "run", "{}"), ("status", "status", "{}"), ("generation", "gen", "{}"),
           ("best_s", "walked (s)", "{:.2f}"), ("distance_m", "dist (m)", "{:.2f}"),
           ("heading_deg", "heading", "{:+.1f}"), ("robust", "robust", "{}"),
           ("all_at_once", "all at once", "{:.0%}"), ("human_likeness", "human", "{:.0f}"),
           ("wall_s", "wall (s)", "{:.0f}"))


def _json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _rows(path: Path) -> list[dict]:
    try:
        return [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]
    except (OSError, ValueError):
        return []


def is_run(d: Path) -> bool:
    return (d / "config.yaml").is_file() and ((d / "metrics.jsonl").is_file()
                                             or (d / "checkpoints").is_dir())


def run_row(d: Path) -> dict:
    """One run folder's line (module docstring); every value None where unknown."""
    import yaml

    from gaitevo.runner.checkpoint import is_locked
    from gaitevo.analysis.robustness import is_robust
    d = Path(d)
    hist = _rows(d / "metrics.jsonl")
    last = hist[-1] if hist else {}
    try:
        cfg = yaml.safe_load((d / "config.yaml").read_text()) or {}
    except (OSError, yaml.YAMLError):
        cfg = {}
    cfg = cfg if isinstance(cfg, dict) else {}
    total = cfg.get("generations")
    g = last.get("generation")
    check = last.get("walker_check_share")
    share = cfg.get("walker_share", 0.85)
    episode_s = (cfg.get("episode") or {}).get("duration_s", 20.0)
    walked = last.get("best_duration_s", 0.0) >= episode_s - 1e-6 and \
        last.get("best_walk_share", 0.0) >= 1.0
    if is_locked(d) is not None:
        status = "running"
    elif not hist:
        status = "started"
    elif (check is not None and check >= share) or (check is None and walked and
                                                     cfg.get("stop_at_walker", True)):
        status = "walker"  # the check passed, or a run without one stopped at its walker
    elif total is not None and g is not None and g >= total:
        status = "finished"
    else:
        status = "stopped"
    k = last.get("walker_check_solution")

    def table(name):  # the export's, the run folder's, or evaluate's of the chosen walker
        for p in (d / "export" / f"{name}.json", d / f"{name}.json",
                  d / f"{name}_{k}.json"):
            got = _json(p) if p.exists() else None
            if got is not None:
                return got
        return None

    rob, sim = table("robustness"), table("similarity")
    shares = {n: v["walk_share"] for n, v in (rob or {}).get("kinds", {}).items()}
    hl = (sim or {}).get("human_likeness")
    if hl is None:
        hl = last.get("human_likeness")
        hl = hl if hl is not None and hl == hl else None
    own = sim is not None  # the walker in the robot's own world, else the run's worlds
    return {"run": str(d) + ("" if own or not hist else " *"), "status": status, "generation": g,
            "best_s": sim["walked_s"] if own else last.get("best_duration_s"),
            "distance_m": sim["distance_m"] if own else last.get("best_distance_m"),
            "heading_deg": sim["summary"]["heading_deg"] if own else last.get("best_heading_deg"),
            "robust": None if not shares else ("yes" if is_robust(shares) else "no"),
            "all_at_once": shares.get("all at once"), "human_likeness": hl,
            "wall_s": last.get("wall_s"), "robustness": shares or None, "own_world": own,
            "report": str(d / "export" / "report.html")
            if (d / "export" / "report.html").exists() else None,
            "curve": ([r["generation"] for r in hist], [r["best_duration_s"] for r in hist])}


def find_runs(root) -> list[Path]:
    """Run folders in ``root`` (itself, its children and grandchildren: a sweep's members)."""
    root = Path(root)
    if not root.is_dir():
        raise GaitevoError("no such folder", root)
    if is_run(root):
        return [root]
    out = []
    for child in sorted(root.iterdir()):
        if child.is_dir():
            if is_run(child):
                out.append(child)
            else:
                out += [c for c in sorted(child.iterdir()) if c.is_dir() and is_run(c)]
    return out


def format_table(rows: list[dict]) -> str:
    """The rows as a plain-text table (``-`` where a value is unknown)."""
    cells = [[h for _, h, _ in COLUMNS]]
    for r in rows:
        cells.append(["-" if r.get(k) is None else f.format(r[k]) for k, _, f in COLUMNS])
    widths = [max(len(c[i]) for c in cells) for i in range(len(COLUMNS))]
    return "\n".join("  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                               for i, (c, w) in enumerate(zip(row, widths))) for row in cells)


NOTE = ("walked, distance and heading: the chosen walker in the robot's own world, or "
        "(* a run not exported) the best of the run's worlds")


def runs_table(root="runs") -> str:
    rows = [run_row(d) for d in find_runs(root)]
    if not rows:
        return f"no runs in {root}"
    return format_table(rows) + "\n" + NOTE


def compare(run_dirs, out) -> tuple[str, Path]:
    """The runs side by side: a text table and a page ``out`` (.html) with their
    numbers, robustness, best walking time over generations and links to their
    reports."""
    from gaitevo.viz.report import sweep_page
    out = Path(out)
    if out.suffix.lower() != ".html":
        raise GaitevoError("the page must end in .html", out)
    if not out.parent.is_dir():
        raise GaitevoError("its folder does not exist", out)
    rows = []
    for d in run_dirs:
        if not is_run(Path(d)):
            raise GaitevoError("not a gaitevo run folder (no config.yaml and metrics)", d)
        rows.append(run_row(Path(d)))
    members = []
    for r in rows:
        m = {"label": r["run"], **{k: r[k] for k, _, _ in COLUMNS[1:]}}
        for kind, v in (r["robustness"] or {}).items():
            m[kind] = f"{100 * v:.0f} %"
        rep = r["report"]
        m["report"] = None if rep is None else Path(rep).resolve().as_uri()
        m["curve"] = r["curve"]
        members.append(m)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(sweep_page("", members, title=f"gaitevo compare: {len(rows)} runs"))
    tmp.replace(out)
    return format_table(rows) + "\n" + NOTE, out
