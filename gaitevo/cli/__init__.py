"""``gaitevo`` command line: the I/O edge around the pure core.

Every user error (bad file, bad config, bad argument, missing file) ends as
one line on stderr, ``gaitevo: error: <file>:<line>: <what>``, exit status 2,
and no output file written; nothing prints a traceback unless
``GAITEVO_DEBUG=1``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import typing
import warnings
from pathlib import Path

from gaitevo.argparsing import Formatter, Parser, sub_parser
from gaitevo.errors import ConfigError, GaitevoError

DESCRIPTION = """\
gaitevo turns recorded human walking (motion capture) into a dynamically balanced
walk for a humanoid robot: a small neural network corrects the hip and ankle joints
(eight by default) on top of the retargeted capture, and NSGA-II evolves its weights
for walking time against how much the human's walk is modified, reporting how
robust and how human the walk is."""

EPILOG = """\
examples:
  gaitevo run nominal                                # the quick one-world search (minutes)
  gaitevo run default                                # the robust search (up to 20 min, 2 cores)
  gaitevo runs                                       # every run: status, walker, robustness
  gaitevo run configs/qrio_cmu35.yaml --set population=256
  gaitevo mocap import cmu:35_01 -o 35_01.npz        # a CMU trial by name
  gaitevo export runs/default                        # tables, plots, motions, videos
  gaitevo evaluate runs/default --solution 0 --native --perturb push=10 --trials 50
"""


# ------------------------------------------------------------------ mocap

def _add_ref_options(p) -> None:
    """``mocap import`` options, one per ReferenceOptions field (same names, defaults, docs)."""
    from gaitevo.reference import ReferenceOptions
    hints = typing.get_type_hints(ReferenceOptions)
    for f in dataclasses.fields(ReferenceOptions):
        if f.name == "files":
            continue
        flag = "--" + f.name.removesuffix("_s").removesuffix("_m").removesuffix("_rad") \
            .replace("_", "-")
        unit = f" ({f.metadata['unit']})" if f.metadata.get("unit") else ""
        tp = hints[f.name]
        if tp is bool:
            p.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction,
                           default=f.default, help=f.metadata["doc"])
        elif typing.get_origin(tp) in (typing.Union, getattr(__import__("types"), "UnionType")) \
                and any(typing.get_origin(a) is tuple for a in typing.get_args(tp)):
            p.add_argument(flag, dest=f.name, nargs=2, type=float, metavar=("START", "END"),
                           default=f.default, help=f.metadata["doc"] + unit)
        else:
            p.add_argument(flag, dest=f.name, default=f.default, help=f.metadata["doc"] + unit)
    p.add_argument("--robot", default="qrio", help="built-in robot, robot YAML, MJCF path or "
                   "menagerie:NAME")


def _ref_options(a, files):
    """The ReferenceOptions the arguments name, read and checked like a config section."""
    import yaml

    from gaitevo.reference import ReferenceOptions
    from gaitevo.runner.config import _convert
    from gaitevo.schema import validate
    raw = {}
    for f in dataclasses.fields(ReferenceOptions):
        v = getattr(a, f.name, f.default)
        if isinstance(v, str):
            try:
                v = yaml.safe_load(v)
            except yaml.YAMLError:
                pass
        raw[f.name] = list(v) if isinstance(v, (list, tuple)) else v
    raw["files"] = list(files)
    try:
        return validate(_convert(raw, ReferenceOptions, "reference"))
    except ConfigError as e:
        text = str(e)
        key = text.split(":", 1)[0].removeprefix("reference.")
        flag = "--" + key.removesuffix("_s").removesuffix("_m").removesuffix("_rad") \
            .replace("_", "-")
        raise ConfigError(flag + text[text.index(":"):]) from None


def cmd_mocap_import(a) -> int:
    from gaitevo.mocap.data import resolve_files
    from gaitevo.reference import build_reference, save_reference
    from gaitevo.robot import load_robot
    robot = load_robot(a.robot)
    files = resolve_files(a.files)
    if len(files) == 1 and files[0].suffix.lower() != ".bvh":
        from gaitevo.mocap.formats import unsupported
        raise GaitevoError(unsupported(files[0]), files[0])
    opts = _ref_options(a, [str(f) for f in files])
    out = Path(a.output) if a.output else Path.cwd() / f"{files[-1].stem}_{robot.name}.npz"
    _check_output(out, ".npz")
    ref = build_reference(files, robot, opts)
    save_reference(out, ref)
    m = ref.meta
    print(f"wrote {out}: {ref.n_steps} steps @ {m['control_hz']:g} Hz, stride "
          f"{m['stride_s_human']:.3f} s human -> {m['stride_s']:.3f} s robot, "
          f"{m['reference_distance_m']:.2f} m over {m['duration_s']:g} s")
    if "walk_span_s" in m:
        print(f"walk: {m['walk_span_s'][0]:.2f}-{m['walk_span_s'][1]:.2f} s of the capture")
    clipped = {k: v for k, v in m["clipped_fraction"].items() if v > 0}
    print("clipped: " + (", ".join(f"{k} {100 * v:.1f}%" for k, v in clipped.items()) or "none"))
    return 0


def _check_output(out: Path, suffix: str) -> None:
    if out.is_dir():
        raise GaitevoError("is a folder, expected an output file", out)
    if out.suffix.lower() != suffix:
        raise GaitevoError(f"the output must end in {suffix}", out)
    if not out.parent.exists():
        raise GaitevoError("its folder does not exist", out)


def cmd_mocap_normative(a) -> int:
    from gaitevo.reference import save_reference
    from gaitevo.reference.normative import normative_reference
    from gaitevo.robot import load_robot
    robot = load_robot(a.robot)
    out = Path(a.output) if a.output else Path.cwd() / f"normative_{robot.name}.npz"
    _check_output(out, ".npz")
    ref = normative_reference(robot, _ref_options(a, []))
    save_reference(out, ref)
    print(f"wrote {out}: {ref.n_steps} steps, {ref.meta['reference_distance_m']:.2f} m")
    return 0


def cmd_mocap_show(a) -> int:
    import numpy as np

    from gaitevo.reference import load_reference
    from gaitevo.viz.plots import plot_joint_curves
    ref = load_reference(a.reference)
    out = Path(a.output)
    _check_output(out, ".png")
    t = np.arange(ref.n_steps) * ref.control_dt
    plot_joint_curves(out, t, ref.joint_names,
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
        _check_output(Path(a.video), ".mp4")
    res = replay(ref, robot, duration_s=a.duration, render=bool(a.video), fps=a.fps)
    behind = " (behind the reference's pace: the distance guard)" if res.behind else ""
    verb = f"fell at {res.fall_time_s:.2f} s{behind}" if res.fell else \
        f"walked the whole {res.duration_s:.2f} s without falling"
    print(f"open-loop replay {verb} (walked {res.distance_m:.2f} m of the reference's "
          f"{res.reference_distance_m:.2f} m)")
    if a.video:
        from gaitevo.viz.video import write_video
        write_video(a.video, res.frames, fps=1.0 / res.frame_dt_s)
        print(f"wrote {a.video} ({len(res.frames)} frames at {1.0 / res.frame_dt_s:g} fps)")
    if a.json:
        print(json.dumps({"fell": res.fell, "fall_time_s": res.fall_time_s, "behind": res.behind,
                          "distance_m": res.distance_m,
                          "reference_distance_m": res.reference_distance_m}))
    return 0


def _mocap_commands(sub) -> None:
    mocap = sub_parser(sub, "mocap", "import, show and fetch motion capture")
    msub = mocap.add_subparsers(dest="mocap_command", required=True, parser_class=Parser)
    imp = sub_parser(msub, "import", "capture (ASF + AMC, BVH, or a name) -> reference .npz",
                     "  gaitevo mocap import cmu:35_01\n"
                     "  gaitevo mocap import walk.bvh --skeleton-map map.yaml -o walk.npz\n")
    imp.add_argument("files", nargs="+", help="ASF and AMC, one BVH, or a name (cmu:35_01)")
    imp.add_argument("-o", "--output", help="output .npz (default: <clip>_<robot>.npz here)")
    _add_ref_options(imp)
    imp.set_defaults(func=cmd_mocap_import)
    nrm = sub_parser(msub, "normative", "rebuild the built-in normative reference")
    nrm.add_argument("-o", "--output", help="output .npz (default: normative_<robot>.npz here)")
    _add_ref_options(nrm)
    nrm.set_defaults(func=cmd_mocap_normative)
    show = sub_parser(msub, "show", "plot a reference's joint curves, human vs robot",
                      "  gaitevo mocap show 35_01_qrio.npz -o curves.png\n")
    show.add_argument("reference", help="reference .npz")
    show.add_argument("-o", "--output", required=True, help="image file (.png)")
    show.add_argument("--seconds", type=float, default=3.0, help="time span shown (s)")
    show.set_defaults(func=cmd_mocap_show)
    fet = sub_parser(msub, "fetch", "download a CMU trial (ASF + AMC) into the data cache",
                     "  gaitevo mocap fetch 35_01\n")
    fet.add_argument("trial", help="subject_trial, e.g. 35_01")
    fet.add_argument("--dest", help="folder (default: the user cache, $GAITEVO_CACHE/cmu)")
    fet.add_argument("--base-url", help="database root (default https://mocap.cs.cmu.edu)")
    fet.add_argument("--timeout", type=float, default=60.0, help="seconds per file")
    fet.set_defaults(func=cmd_mocap_fetch)
    rep = sub_parser(sub, "replay", "play a reference open loop in native MuJoCo",
                     "  gaitevo replay 35_01_qrio.npz --video replay.mp4\n")
    rep.add_argument("reference", help="reference .npz")
    rep.add_argument("--robot", help="robot (default: the one the reference was made for)")
    rep.add_argument("--duration", type=float, help="seconds to play (default: all)")
    rep.add_argument("--video", help="write an mp4 here")
    rep.add_argument("--fps", type=int, default=25, help="video frames per simulated second")
    rep.add_argument("--json", action="store_true", help="also print a JSON line")
    rep.set_defaults(func=cmd_replay)


def build_parser() -> argparse.ArgumentParser:
    from gaitevo import __version__
    p = Parser(prog="gaitevo", description=DESCRIPTION, epilog=EPILOG, formatter_class=Formatter)
    p.add_argument("--version", action="version", version=f"gaitevo {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    _mocap_commands(sub)
    from gaitevo.cli.run_commands import add_run_commands
    add_run_commands(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.filterwarnings("ignore", message=".*os.fork.*", category=RuntimeWarning)
    try:
        from gaitevo.runner import xla_cache
        xla_cache.enable()  # compiled programs kept on disk for the next command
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
