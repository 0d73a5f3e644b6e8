"""The human gait features of captures (gaitevo.objectives.gait), and their mean over walks.

    python scripts/human_gait.py [--robot qrio] [--json out.json] [CAPTURE ...]

Each CAPTURE is a file or a name (``cmu:35_01``, ``data:mocap/more/16.asf+data:mocap/more/16_15.amc``
for an ASF + AMC pair); with none, the six walks the built-in gait's missing features
(gaitevo.reference.human.NORMATIVE_EXTRA) are the mean of. Prints one row a capture, the mean
and the spread between walks (of the log for a ratio feature).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

SIX = ["cmu:35_01", "data:mocap/cmu/02_01.bvh", "data:mocap/more/16.asf+data:mocap/more/16_15.amc",
       "data:mocap/more/0007_Walking001.bvh", "data:mocap/more/dataset-1_walk_normal_001.bvh",
       "data:mocap/more/dataset-2_walk_normal_001.bvh"]
EXTRA = ("step_width", "clearance", "pitch_sway", "roll_sway")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("captures", nargs="*")
    ap.add_argument("--robot", default="qrio")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    from gaitevo.errors import GaitevoError
    from gaitevo.mocap.data import resolve_files
    from gaitevo.objectives.gait import BY_NAME, FEATURES
    from gaitevo.reference.capture import human_walk
    from gaitevo.reference.human import gait_target
    from gaitevo.robot import load_robot
    robot = load_robot(a.robot)
    rows = {}
    for c in a.captures or SIX:
        try:
            files = [str(p) for p in resolve_files(c.split("+"))]
        except GaitevoError as e:
            print(f"human_gait: {c}: {e}", file=sys.stderr)
            return 2
        feats, spread, _ = gait_target(human_walk(files, robot))
        rows[c] = feats
    names = [f.name for f in FEATURES if not f.human_zero]
    print(f"{'capture':48s} " + " ".join(f"{n[:10]:>10s}" for n in names))
    for c, f in rows.items():
        print(f"{c[-48:]:48s} " + " ".join(f"{f[n]:10.3f}" for n in names))
    mean, sd = {}, {}
    for n in names:
        v = np.array([f[n] for f in rows.values()])
        lv = np.log(v) if BY_NAME[n].log else v
        mean[n] = float(np.exp(lv.mean()) if BY_NAME[n].log else lv.mean())
        sd[n] = float(lv.std(ddof=1)) if len(v) > 1 else float("nan")
    print(f"{'mean (geometric for ratios)':48s} " + " ".join(f"{mean[n]:10.3f}" for n in names))
    print(f"{'spread between walks':48s} " + " ".join(f"{sd[n]:10.3f}" for n in names))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"captures": rows, "mean": mean, "spread": sd}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
