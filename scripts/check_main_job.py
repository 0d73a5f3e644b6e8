"""The README's first command end to end: ``gaitevo run nominal`` finds a 20 s walker.

Runs the quick job on the built-in gait (no overrides but ``--out``; ``--config
default`` for the robust search), then checks what the
README promises and prints a table (and writes JSON): the generation and wall
time of the first walker, its distance and heading, the curriculum's first and
last horizon. Exit status 1 when a promise does not hold. Minutes on 2 cores::

    python scripts/check_main_job.py --out /tmp/main_job --json main_job.json
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/check_main_job")
    ap.add_argument("--json", default="main_job.json")
    ap.add_argument("--config", default="nominal", help="nominal (the README's first "
                    "command) or default (the robust search)")
    a = ap.parse_args()
    out = Path(a.out)
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "gaitevo", "run", a.config, "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()] \
        if (out / "metrics.jsonl").exists() else []
    last = rows[-1] if rows else {}
    checks = {
        "exit status 0": r.returncode == 0,
        "progress bar shown": "HV" in r.stderr and "steps/s" in r.stderr,
        "stopped at a walker": "a walker of the whole episode at generation" in r.stdout,
        "curriculum from 2 s to 20 s": bool(rows) and rows[0]["horizon_s"] == 2.0
        and last.get("horizon_s") == 20.0,
        "the reference alone falls (gen 0 < 3 s)": bool(rows) and rows[0]["best_duration_s"] < 3,
        "walked 20 s in every trial": last.get("best_duration_s", 0) >= 20.0 - 1e-6
        and last.get("best_walk_share") == 1.0,
        "stopped at the walker's own generation": len(rows) > 1
        and (rows[-2]["best_duration_s"] < 20.0 or "walker_check_share" in last),
        "travelled > 4.3 m (the distance guard)": last.get("best_distance_m", 0) > 4.3,
        "exported a video": (out / "export" / "video_0.mp4").exists()
        or any((out / "export").glob("video_*.mp4")),
        "printed the robustness table": "share of 50 worlds walked" in r.stdout,
        "wrote report.html and controller.json": (out / "export" / "report.html").exists()
        and (out / "export" / "controller.json").exists(),
    }
    res = {"wall_s": wall, "generation": last.get("generation"),
           "walker_wall_s": last.get("wall_s"), "distance_m": last.get("best_distance_m"),
           "heading_deg": last.get("best_heading_deg"), "checks": checks}
    print(f"{'check':44s} ok")
    for k, v in checks.items():
        print(f"{k:44s} {'yes' if v else 'NO'}")
    print(f"walker at generation {res['generation']} after {res['walker_wall_s'] or 0:.0f} s, "
          f"{res['distance_m'] or 0:.2f} m, heading {res['heading_deg'] or 0:+.1f} deg; "
          f"whole command {wall:.0f} s")
    Path(a.json).write_text(json.dumps(res, indent=1))
    sys.exit(0 if all(checks.values()) else 1)


if __name__ == "__main__":
    main()
