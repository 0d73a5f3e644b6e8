"""A finished sweep compared: each member exported where its config asks (``export:
true``, as ``gaitevo run`` does), then ``summary.csv``, a table and ``report.html``.

A member's row: its search (generations, final hypervolume, best walk, wall time),
whether and when it found a walker (``status`` as ``gaitevo runs`` says it;
``walker_s``: the run's time at the walker its check passed) and, where exported, its
chosen walker's robustness (robust, all at once) and its walk in its own world.
"""

from __future__ import annotations

import csv
from pathlib import Path

from gaitevo.analysis.export import export
from gaitevo.analysis.runs import _rows, run_row

NAN = float("nan")

HEADER = (f"{'run':36s} {'group':>5s} {'gens':>5s} {'final HV':>9s} {'best (s)':>9s} "
          f"{'dist (m)':>9s} {'head (deg)':>10s} {'human':>6s} {'wall (s)':>9s} "
          f"{'walker (s)':>10s} {'robust':>6s} {'all (%)':>7s}")


def member_row(label: str, size: int, d: Path, run: dict) -> dict:
    """The summary row of member ``label`` (run folder ``d``, a group of ``size``;
    ``run``: its :func:`gaitevo.analysis.runs.run_row`)."""
    h = _rows(d / "metrics.jsonl")
    best = max(h, key=lambda r: (r["best_duration_s"], r.get("best_distance_m", 0.0)))

    def num(v):
        return NAN if v is None else v

    own = run["own_world"]
    return {"run": label, "group_size": size, "generations": h[-1]["generation"],
            "final_hypervolume": h[-1]["hypervolume"], "best_duration_s": best["best_duration_s"],
            "best_distance_m": best.get("best_distance_m", NAN),
            "best_heading_deg": best.get("best_heading_deg", NAN),
            "human_likeness": num(run["human_likeness"]),
            "wall_s": h[-1]["wall_s"], "status": run["status"],
            "walker_s": h[-1]["wall_s"] if run["status"] == "walker" else NAN,
            "robust": run["robust"] or "", "all_at_once": num(run["all_at_once"]),
            "own_distance_m": num(run["distance_m"]) if own else NAN,
            "own_heading_deg": num(run["heading_deg"]) if own else NAN}


def summarise(name: str, root: Path, members, log=print) -> list[dict]:
    """Export the members that ask and are not yet exported, then write
    ``ROOT/summary.csv`` and ``ROOT/report.html``; ``members``: ``[(label, config, run
    folder, group size)]`` (:func:`gaitevo.runner.sweep.sweep`)."""
    root = Path(root)
    for _, cfg, d, _ in members:
        if cfg.export and not (d / "export" / "report.html").exists():
            export(d, log=log)
    runs = [run_row(d) for _, _, d, _ in members]
    rows = [member_row(lab, size, d, run) for (lab, _, d, size), run in zip(members, runs)]
    with open(root / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    log(HEADER)
    for r in rows:
        log(f"{r['run']:36s} {r['group_size']:5d} {r['generations']:5d} "
            f"{r['final_hypervolume']:9.4f} {r['best_duration_s']:9.2f} "
            f"{r['best_distance_m']:9.2f} {r['best_heading_deg']:+10.1f} "
            f"{r['human_likeness']:6.0f} {r['wall_s']:9.1f} {r['walker_s']:10.1f} "
            f"{r['robust'] or '-':>6s} {100 * r['all_at_once']:7.0f}")
    write_report(root, name, rows, runs)
    log(f"wrote {root / 'summary.csv'} and {root / 'report.html'}")
    return rows


def write_report(root: Path, name: str, rows: list[dict], runs: list[dict]) -> Path:
    """``report.html`` comparing the members (``rows``, and ``runs``, their
    :func:`gaitevo.analysis.runs.run_row`): the summary table, each member's best
    walking time over generations, and links to members' own reports
    (``RUN/export/report.html``, where they were exported)."""
    from gaitevo.viz.report import sweep_page
    members = [{"label": r["run"], **{k: v for k, v in r.items() if k != "run"},
                "curve": run["curve"],
                "report": f"{r['run']}/export/report.html" if run["report"] else None}
               for r, run in zip(rows, runs)]
    path = root / "report.html"
    path.write_text(sweep_page(name, members))
    return path
