"""``gaitevo`` command line: the I/O edge around the pure core.

Every user error (bad file, bad config, missing file) ends as one line on
stderr, ``gaitevo: error: <file>:<line>: <what>``, exit status 2, and no
output file written; nothing else prints a traceback unless ``GAITEVO_DEBUG=1``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from gaitevo.errors import GaitevoError

MOCAP_DATA = Path(__file__).resolve().parent.parent / "mocap_data"


def _ref_options(a):
    from gaitevo.reference.build import ReferenceOptions
    ts = a.time_scale if a.time_scale == "froude" else float(a.time_scale)
    return ReferenceOptions(control_hz=a.control_hz, duration_s=a.duration, time_scale=ts,
                            speed=a.speed, ramp_in_s=a.ramp_in, sole_tilt=a.sole_tilt,
                            symmetric=a.symmetric, amplitude=a.amplitude)


def _add_ref_options(p):
    p.add_argument("--robot", default="qrio", help="built-in robot name or robot YAML path")
    p.add_argument("--control-hz", type=float, default=50.0, help="control rate (Hz)")
    p.add_argument("--duration", type=float, default=20.0, help="episode length covered (s)")
    p.add_argument("--time-scale", default="froude",
                   help="'froude' or robot seconds per human second")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed multiplier")
    p.add_argument("--ramp-in", type=float, default=1.0, help="blend-in from stance (s)")
    p.add_argument("--sole-tilt", type=float, default=0.0,
                   help="share of the human's sole tilt (heel strike, toe-off); 0: level soles")
    p.add_argument("--symmetric", action="store_true", help="mirror-average the stride")
    p.add_argument("--amplitude", type=float, default=1.0,
                   help="scale of the joints' excursions from the stance pose")


def cmd_mocap_import(a) -> int:
    from gaitevo.reference import build_reference, save_reference
    from gaitevo.robot import load_robot
    robot = load_robot(a.robot)
    files = [Path(f) for f in a.files]
    if len(files) == 1 and files[0].suffix.lower() != ".bvh":
        raise GaitevoError("one file must be a .bvh; give ASF and AMC together", files[0])
    ref = build_reference(files, robot, _ref_options(a),
                          bvh_unit=a.bvh_unit if a.bvh_unit == "auto" else float(a.bvh_unit))
    out = Path(a.output) if a.output else MOCAP_DATA / f"{files[-1].stem}_{robot.name}.npz"
    save_reference(out, ref)
    m = ref.meta
    print(f"wrote {out}: {ref.n_steps} steps @ {m['control_hz']:g} Hz, stride "
          f"{m['stride_s_human']:.3f} s human -> {m['stride_s']:.3f} s robot, "
          f"{m['reference_distance_m']:.2f} m over {m['duration_s']:g} s")
    clipped = {k: v for k, v in m["clipped_fraction"].items() if v > 0}
    print("clipped: " + (", ".join(f"{k} {100 * v:.1f}%" for k, v in clipped.items()) or "none"))
    return 0


def cmd_mocap_normative(a) -> int:
    from gaitevo.reference import save_reference
    from gaitevo.reference.normative import normative_reference
    from gaitevo.robot import load_robot
    robot = load_robot(a.robot)
    ref = normative_reference(robot, _ref_options(a))
    out = Path(a.output) if a.output else MOCAP_DATA / f"normative_{robot.name}.npz"
    save_reference(out, ref)
    print(f"wrote {out}: {ref.n_steps} steps, {ref.meta['reference_distance_m']:.2f} m")
    return 0


def cmd_mocap_show(a) -> int:
    import numpy as np

    from gaitevo.reference import load_reference
    from gaitevo.viz.plots import plot_joint_curves
    ref = load_reference(a.reference)
    t = np.arange(ref.n_steps) * ref.control_dt
    out = plot_joint_curves(a.output, t, ref.joint_names,
                            {"human (mapped)": ref.q_human, "robot (clipped)": ref.arrays.q},
                            title=f"{', '.join(ref.meta.get('source', []))} on "
                                  f"{ref.meta.get('robot')}", max_seconds=a.seconds)
    print(f"wrote {out}")
    return 0


def cmd_mocap_fetch(a) -> int:
    from gaitevo.mocap.fetch import DEFAULT_BASE_URL, fetch
    asf, amc = fetch(a.trial, a.dest, a.base_url or DEFAULT_BASE_URL, timeout_s=a.timeout)
    print(f"{asf}\n{amc}")
    return 0


def cmd_replay(a) -> int:
    from gaitevo.reference import load_reference
    from gaitevo.robot import load_robot
    from gaitevo.rollout.replay import replay
    ref = load_reference(a.reference)
    robot = load_robot(a.robot or ref.meta.get("robot", "qrio"))
    if a.video:
        from gaitevo.viz.video import write_video
    res = replay(ref, robot, duration_s=a.duration, render=bool(a.video), fps=a.fps)
    if res.fell:
        print(f"open-loop replay fell at {res.fall_time_s:.2f} s "
              f"(walked {res.distance_m:.2f} m of the reference's "
              f"{res.reference_distance_m:.2f} m)")
    else:
        print(f"open-loop replay walked the whole {res.duration_s:.2f} s without falling "
              f"({res.distance_m:.2f} m of {res.reference_distance_m:.2f} m)")
    if a.video:
        write_video(a.video, res.frames, fps=a.fps)
        print(f"wrote {a.video} ({len(res.frames)} frames)")
    if a.json:
        print(json.dumps({"fell": res.fell, "fall_time_s": res.fall_time_s,
                          "distance_m": res.distance_m,
                          "reference_distance_m": res.reference_distance_m}))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gaitevo", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    mocap = sub.add_parser("mocap", help="import, show and fetch motion capture")
    msub = mocap.add_subparsers(dest="mocap_command", required=True)
    imp = msub.add_parser("import", help="ASF+AMC or BVH -> reference .npz")
    imp.add_argument("files", nargs="+", help="ASF AMC, or one BVH")
    imp.add_argument("-o", "--output", help="output .npz (default mocap_data/<clip>_<robot>.npz)")
    imp.add_argument("--bvh-unit", default="auto", help="BVH length unit in metres, or 'auto'")
    _add_ref_options(imp)
    imp.set_defaults(func=cmd_mocap_import)
    nrm = msub.add_parser("normative", help="rebuild the built-in normative reference")
    nrm.add_argument("-o", "--output")
    _add_ref_options(nrm)
    nrm.set_defaults(func=cmd_mocap_normative)
    show = msub.add_parser("show", help="plot joint curves, human vs robot")
    show.add_argument("reference")
    show.add_argument("-o", "--output", required=True, help="image file (.png)")
    show.add_argument("--seconds", type=float, default=3.0, help="time span shown (s)")
    show.set_defaults(func=cmd_mocap_show)
    fet = msub.add_parser("fetch", help="download a CMU trial (ASF + AMC)")
    fet.add_argument("trial", help="subject_trial, e.g. 35_01")
    fet.add_argument("--dest", help="cache folder (default ~/.cache/gaitevo/cmu)")
    fet.add_argument("--base-url", help="database root (default http://mocap.cs.cmu.edu)")
    fet.add_argument("--timeout", type=float, default=60.0, help="seconds per file")
    fet.set_defaults(func=cmd_mocap_fetch)

    rep = sub.add_parser("replay", help="play a reference open loop in native MuJoCo")
    rep.add_argument("reference")
    rep.add_argument("--robot", help="robot (default: the one the reference was made for)")
    rep.add_argument("--duration", type=float, help="seconds to play (default: all)")
    rep.add_argument("--video", help="write an mp4 here")
    rep.add_argument("--fps", type=int, default=30)
    rep.add_argument("--json", action="store_true", help="also print a JSON line")
    rep.set_defaults(func=cmd_replay)

    try:
        from gaitevo.runner.cli import add_run_commands
    except ImportError:  # pragma: no cover - runner not installed
        pass
    else:
        add_run_commands(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GaitevoError as e:
        if os.environ.get("GAITEVO_DEBUG"):
            raise
        print(f"gaitevo: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gaitevo: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
